"""Frames from a TI xWR68xx / xWR18xx radar streaming raw ADC data through a DCA1000EVM.

The radar is configured over its UART CLI (:class:`~fmcw_radar.core.device.mmwave_cli.
MmwaveCli`, optional), the card over UDP (:class:`~fmcw_radar.core.device.dca1000_card.
Dca1000Card`); the ADC bytes arrive as UDP datagrams and are reassembled by byte count
(:class:`~fmcw_radar.core.device.dca1000_assembler.FrameAssembler`) on the source's own
receive thread, decoded with the same code as ``fmcw-radar import`` and handed to ``on_frame``.

Start-up (on the thread; a failure is reported through ``on_event('error', ...)`` and
``finished``, and everything already started is stopped again)::

    bind data + command sockets on host_ip  ->  CLI: sensorStop, flushCfg, the .cfg lines
    ->  card: SYSTEM_CONNECT, READ_FPGA_VERSION, CONFIG_PACKET_DATA, CONFIG_FPGA_GEN,
        SYSTEM_CONNECT until it answers  ->  RECORD_START  ->  CLI: sensorStart

Shutdown (on :meth:`stop`, after an error, at the end of the thread) in reverse: CLI
``sensorStop``, the last packets drained, card RECORD_STOP, sockets closed. A later start
configures everything again: no power cycle is needed.

**Stamps.** The stream carries no time. Frame ``k`` (its first byte at ``k * frame_bytes``) is
acquired at ``t0 + k * T`` (``T`` the frame period of the ``.cfg``, ``t0`` unknown); its last
packet leaves the card after its last chirp, so it arrives at ``t0 + k * T + A + d_k``
(``A`` = chirps x chirp loop time, ``d_k >= 0`` the transfer and scheduling latency). The
:class:`~fmcw_radar.core.device.clock.DeviceClock` keeps the minimum over a sliding window of
``arrival - k * T - A``, which is ``t0`` plus the smallest latency in the window; the stamp is
``k * T`` plus that. The error is that smallest latency (the last packet's transfer and the
host's scheduling; 0.85 ms measured on loopback against the emulator on a loaded machine) plus
the drift of the radar's clock against the host's over the window (ppm x window length).
Stamps are made strictly increasing; a frame with missing bytes does not update the estimate
(its arrival says nothing about its last byte).
"""

from __future__ import annotations

import errno
import os
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from fmcw_radar.core.config import RadarConfig
from fmcw_radar.core.device.clock import DeviceClock
from fmcw_radar.core.device.dca1000_assembler import AssembledFrame, FrameAssembler
from fmcw_radar.core.device.dca1000_card import CardError, Dca1000Card, bind_error
from fmcw_radar.core.device.mmwave_cli import CliError, MmwaveCli
from fmcw_radar.core.device.serial_port import OpenPort, open_serial_port
from fmcw_radar.core.device.source import SourceContext, SourceStats
from fmcw_radar.core.device.streaming import Backoff
from fmcw_radar.core.frame import RadarFrame
from fmcw_radar.core.protocol.dca1000 import (
    DATA_HEADER_LENGTH,
    DEFAULT_PACKET_DELAY_US,
    MAX_BYTE_COUNT,
    MAX_DATA_PAYLOAD,
    check_streaming_cfg,
    decode_board_frames,
    frame_bytes,
    parse_data_header,
)
from fmcw_radar.core.protocol.mmwave_cfg import (
    MmwaveCfg,
    config_from_mmwave_cfg,
    read_mmwave_cfg,
    resolve_iq_order,
    rx_antennas,
)

if TYPE_CHECKING:
    from fmcw_radar.core.device.settings import DriverSettings

FrameCallback = Callable[[RadarFrame], None]
EventCallback = Callable[[str, str], None]

#: Receive buffer asked for by default (bytes): ~0.1 s of the card's top rate.
DEFAULT_RECEIVE_BUFFER = 8 << 20
#: A quiet stream for this long ends the wait of frames with holes.
IDLE_EXPIRE_S = 0.1
#: Unsolicited card messages are read this often while streaming (ns).
POLL_NS = 100_000_000
#: Senders remembered for the "datagram from an unexpected sender" message.
MAX_REPORTED_SENDERS = 16


def _noop_event(level: str, message: str) -> None:
    pass


class StreamStalledError(RuntimeError):
    """No data for ``stall_timeout_s`` while streaming."""


def request_receive_buffer(sock: socket.socket, requested: int) -> int:
    """Ask for ``requested`` bytes of receive buffer (0: keep the OS default); return what the
    kernel reports.

    ``SO_RCVBUFFORCE`` is tried first (it passes ``net.core.rmem_max`` with CAP_NET_ADMIN),
    then ``SO_RCVBUF``. Linux reports twice the usable size it set (bookkeeping included), so
    the figure returned is halved on Linux: the payload bytes the socket holds.
    """
    force = getattr(socket, 'SO_RCVBUFFORCE', None)
    done = requested <= 0                    # 0: keep the OS default
    if force is not None:
        try:
            sock.setsockopt(socket.SOL_SOCKET, force, requested)
            done = True
        except OSError:
            pass
    if not done:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, requested)
    granted = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    return granted // 2 if os.uname().sysname == 'Linux' else granted


@dataclass
class Dca1000Counters:
    """What the receive thread saw (cumulative)."""

    frames_published: int = 0
    incomplete_published: int = 0
    callback_errors: int = 0
    rejected_datagrams: int = 0
    malformed_packets: int = 0
    absurd_byte_counts: int = 0
    receive_errors: int = 0
    bytes_read: int = 0
    starts: int = 0
    receive_buffer_requested: int = 0
    receive_buffer_granted: int = 0
    rejected_senders: set[tuple[str, int]] = field(default_factory=set)


class Dca1000FrameSource:
    """A radar + DCA1000EVM as a frame source (see the module notes).

    Parameters
    ----------
    cfg : path or MmwaveCfg
        The mmWave ``.cfg``: sent to the radar and the radar configuration of the frames.
        Refused (ConfigError, before anything starts) when invalid or when the card cannot
        stream it (:func:`~fmcw_radar.core.protocol.dca1000.check_streaming_cfg`).
    on_frame : callable
        ``on_frame(frame)`` on the receive thread; ``frame.sequence`` is the frame number from
        the byte count (gaps = lost or dropped frames), ``frame.missing_bytes`` > 0 marks a
        zero-filled incomplete frame (only with ``publish_incomplete``).
    cli_port : str
        Radar CLI port; '' (or 'none') = the radar is configured by another tool.
    host_ip, fpga_ip, config_port, data_port
        Addresses and ports (REFERENCE part F defaults).
    publish_incomplete : bool
        Hand frames with missing bytes over zero-filled instead of dropping them.
    iq_order : {'auto', 'iq', 'qi'}
        As ``import --iq-order``.
    board : str, optional
        Antenna layout preset applied to the configuration (None: the .cfg-derived layout).
    receive_buffer_bytes : int
        SO_RCVBUF asked for (0: the OS default, typically 208 KiB on Linux).
    clock_window : int
        Frames in the stamp estimator's window.
    ring_frames : int
        Frames the reassembly holds at once.
    packet_delay_us : float
        Inter-packet delay configured on the card (5-500 us; 25 us: about 59 MB/s).
    cli_baud, cli_timeout_s, start_timeout_s : int, float, float
        CLI baud rate, wait for one reply, wait for the reply to ``sensorStart``.
    card_timeout_s, card_attempts : float, int
        Wait for one ack, sends of a command before the start-up fails.
    retry : Backoff, optional
        Try a failed start-up again after these delays (a card not powered yet, a CLI port
        busy after power-up), and start again when the stream stalls; a refused ``.cfg`` line
        or the playback bitfile end the source at once. None (default): the first failure
        ends the source.
    stall_timeout_s : float, optional
        With ``retry``: no data for this long while streaming restarts the session (default
        10 frame periods, at least 2 s).
    on_event : callable, optional
        ``on_event(level, message)``.
    clock_ns : callable
        Host clock for the stamps (the node passes its ROS clock).
    open_port : callable
        pyserial opener of the CLI port.
    """

    kind = 'dca1000'

    def __init__(self, cfg: str | os.PathLike[str] | MmwaveCfg, on_frame: FrameCallback, *,
                 cli_port: str = '', cli_baud: int = 115_200,
                 host_ip: str = '192.168.33.30', fpga_ip: str = '192.168.33.180',
                 config_port: int = 4096, data_port: int = 4098,
                 publish_incomplete: bool = False, iq_order: str = 'auto',
                 board: str | None = None,
                 receive_buffer_bytes: int = DEFAULT_RECEIVE_BUFFER, clock_window: int = 64,
                 ring_frames: int = 4, packet_delay_us: float = DEFAULT_PACKET_DELAY_US,
                 cli_timeout_s: float = 2.0, start_timeout_s: float = 5.0,
                 card_timeout_s: float = 0.5, card_attempts: int = 3,
                 retry: Backoff | None = None, stall_timeout_s: float | None = None,
                 on_event: EventCallback | None = None,
                 clock_ns: Callable[[], int] = time.time_ns,
                 open_port: OpenPort = open_serial_port) -> None:
        self.cfg = cfg if isinstance(cfg, MmwaveCfg) else read_mmwave_cfg(str(cfg))
        config, _, self.notes = config_from_mmwave_cfg(self.cfg, board=board)
        self.board = board
        self.rx_antennas = rx_antennas(self.cfg)
        check_streaming_cfg(self.cfg, config)
        self.config: RadarConfig = config
        self.iq_swap, iq_note = resolve_iq_order(self.cfg, iq_order)
        self.notes.append(iq_note)
        self.on_frame = on_frame
        self.on_event = on_event or _noop_event
        self.clock_ns = clock_ns
        self.cli_port = '' if cli_port.strip().lower() in ('', 'none') else cli_port
        self.cli_baud = cli_baud
        self.host_ip, self.fpga_ip = host_ip, fpga_ip
        self.config_port, self.data_port = config_port, data_port
        self.publish_incomplete = publish_incomplete
        self.receive_buffer_bytes = receive_buffer_bytes
        self.ring_frames = ring_frames
        self.packet_delay_us = packet_delay_us
        self.cli_timeout_s, self.start_timeout_s = cli_timeout_s, start_timeout_s
        self.card_timeout_s, self.card_attempts = card_timeout_s, card_attempts
        self.open_port = open_port
        self.retry = retry
        # With retries, a silent stream is a failure too (restarted); default: 10 frames, >= 2 s.
        self.stall_timeout_s = stall_timeout_s if stall_timeout_s is not None else (
            max(2.0, 10 * config.frame_period_s) if retry is not None else 0.0)
        #: Sessions that failed and were tried again, and why the last one failed.
        self.failed_sessions = 0
        self.last_error = ''
        self.hardware_id = f'DCA1000 {fpga_ip}' + (f' + CLI {self.cli_port}' if self.cli_port
                                                   else ' (radar configured elsewhere)')
        self.frame_bytes = frame_bytes(config)
        self.period_ns = config.frame_period_s * 1e9
        acquisition_s = min(config.chirps_per_frame * config.chirp_loop_s, config.frame_period_s)
        self.clock = DeviceClock(clock_window, round(acquisition_s * 1e9))
        self.assembler = FrameAssembler(self.frame_bytes, ring_frames=ring_frames,
                                        publish_incomplete=publish_incomplete)
        self.counters = Dca1000Counters()
        self.card: Dca1000Card | None = None
        self.cli: MmwaveCli | None = None
        #: Why the source ended on its own (None while running or after stop()).
        self.finished: str | None = None
        self.failed = False
        self.streaming = False
        #: ``time.monotonic_ns()`` of the packet that completed the frame being delivered.
        self.last_arrival_ns = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._data_socket: socket.socket | None = None
        self._last_stamp = -1
        self._epoch = 0
        self._sequence_base = 0
        self._next_sequence = 0
        self._last_data = 0      # time.monotonic_ns() of the last data packet

    # ---- life cycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the thread (bring-up, then receive); returns at once."""
        if self._thread is not None and self._thread.is_alive():
            raise RuntimeError('source already started')
        self._stop.clear()
        self.finished, self.failed = None, False
        self._thread = threading.Thread(target=self._run, name=f'dca1000:{self.fpga_ip}',
                                        daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop streaming (sensorStop, RECORD_STOP), close everything; idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def __enter__(self) -> Dca1000FrameSource:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _event(self, level: str, message: str) -> None:
        try:
            self.on_event(level, message)
        except Exception:
            pass

    # ---- the thread ------------------------------------------------------------------------
    def _run(self) -> None:
        """Sessions (start-up, streaming, shutdown) until stopped; with ``retry``, a failed or
        stalled session is followed by a new one after the backoff delay."""
        attempt = 0
        while not self._stop.is_set():
            starts = self.counters.starts
            message, permanent = self._session()
            if message is None or self._stop.is_set():
                break
            if self.retry is None or permanent:
                self._fail(message)
                break
            if self.counters.starts > starts:
                attempt = 0                       # it streamed: start the backoff again
            self.last_error = message
            self.failed_sessions += 1
            delay = self.retry.delay_s(attempt)
            attempt += 1
            self._event('error' if attempt == 1 else 'warn',
                        f'{message}; trying again in {delay:.3g} s (attempt {attempt})')
            self._stop.wait(delay)
        if not self._stop.is_set() and self.finished is None:
            self.finished = 'the receive thread ended'

    def _session(self) -> tuple[str | None, bool]:
        """One start-up, streaming and shutdown: (None, False) when stopped, else (why,
        whether trying again cannot help)."""
        cli_started = False
        try:
            self._open_sockets()
            if self.cli_port:
                self.cli = MmwaveCli(self.cli_port, self.cli_baud, timeout_s=self.cli_timeout_s,
                                     start_timeout_s=self.start_timeout_s,
                                     on_event=self._event, open_port=self.open_port)
                self.cli.open()
                self.cli.configure(self.cfg)
            if self._stop.is_set():
                return None, False
            assert self.card is not None
            self.card.bring_up(packet_delay_us=self.packet_delay_us)
            self._drain()
            self._restart_stream()
            self.card.start_record()
            if self.cli is not None:
                cli_started = True
                self.cli.start_sensor()
            self.counters.starts += 1
            self.streaming = True
            self._event('info', f'{self.hardware_id}: streaming {self.config.frame_shape} '
                        f'frames of {self.frame_bytes} bytes every '
                        f'{self.config.frame_period_s * 1e3:.4g} ms to '
                        f'{self.host_ip}:{self.data_port}')
            self._receive()
            return None, False
        except (CliError, CardError) as error:
            return str(error), error.permanent
        except StreamStalledError as error:
            return str(error), False
        except OSError as error:
            return f'{self.hardware_id}: {error}', False
        finally:
            self.streaming = False
            self._shut_down(cli_started)

    def _fail(self, message: str) -> None:
        self.finished, self.failed = message, True
        self._event('error', message)

    def _open_sockets(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        counters = self.counters
        counters.receive_buffer_requested = self.receive_buffer_bytes
        counters.receive_buffer_granted = request_receive_buffer(sock, self.receive_buffer_bytes)
        if 0 < counters.receive_buffer_granted < self.receive_buffer_bytes:
            self._event('warn', f'receive buffer: asked for {self.receive_buffer_bytes} bytes, '
                        f'the OS granted {counters.receive_buffer_granted}; a stalled reader '
                        f'loses packets sooner. Raise the limit: sudo sysctl -w '
                        f'net.core.rmem_max={2 * self.receive_buffer_bytes}')
        try:
            sock.bind((self.host_ip, self.data_port))
        except OSError as error:
            sock.close()
            raise bind_error('data', self.host_ip, self.data_port, error) from None
        sock.settimeout(0.02)
        self._data_socket = sock
        self.card = Dca1000Card(self.host_ip, self.fpga_ip, self.config_port,
                                timeout_s=self.card_timeout_s, attempts=self.card_attempts,
                                on_event=self._event)
        self.card.open()

    def _drain(self) -> None:
        """Discard datagrams left from an earlier session."""
        assert self._data_socket is not None
        self._data_socket.setblocking(False)
        try:
            for _ in range(1 << 20):
                try:
                    self._data_socket.recv(65536)
                except (BlockingIOError, InterruptedError):
                    break
        finally:
            self._data_socket.settimeout(0.02)

    def _restart_stream(self) -> None:
        """RECORD_START restarts the card's byte count: a new epoch of frame numbers."""
        self.assembler.restart()
        self.clock.reset()
        self._sequence_base = self._next_sequence
        self._epoch = self.assembler.epoch

    def _receive(self) -> None:
        """The receive loop: one datagram per iteration, lean."""
        sock = self._data_socket
        assert sock is not None and self.card is not None
        counters = self.counters
        buffer = bytearray(DATA_HEADER_LENGTH + MAX_DATA_PAYLOAD + 1)
        view = memoryview(buffer)
        expected = (self.fpga_ip, self.data_port)
        largest = len(buffer) - 1
        monotonic_ns = time.monotonic_ns
        next_poll = monotonic_ns() + POLL_NS
        self._last_data = monotonic_ns()
        stop = self._stop
        while not stop.is_set():
            try:
                size, sender = sock.recvfrom_into(buffer)
            except TimeoutError:
                self._idle()
                continue
            except OSError as error:
                if error.errno in (errno.EINTR, errno.EAGAIN):
                    continue
                counters.receive_errors += 1
                raise
            arrival = monotonic_ns()
            if sender != expected:
                self._reject(sender)
                continue
            if size <= DATA_HEADER_LENGTH or size > largest:
                counters.malformed_packets += 1
                continue
            _, byte_count = parse_data_header(view)
            if byte_count > MAX_BYTE_COUNT:
                counters.absurd_byte_counts += 1
                continue
            counters.bytes_read += size
            self._last_data = arrival
            frames = self.assembler.feed(byte_count, view[DATA_HEADER_LENGTH:size], arrival)
            for frame in frames:
                self._deliver(frame)
            if arrival > next_poll:
                next_poll = arrival + POLL_NS
                self.card.poll()

    def _idle(self) -> None:
        assert self.card is not None
        self.card.poll()
        quiet_s = (time.monotonic_ns() - self._last_data) * 1e-9
        if self.stall_timeout_s and quiet_s > self.stall_timeout_s:
            raise StreamStalledError(
                f'{self.hardware_id}: no data for {quiet_s:.3g} s while streaming (the radar '
                'stopped or was reset, the LVDS or Ethernet cable, the card): starting the '
                'radar and the card again')
        if time.monotonic_ns() - self._last_data > IDLE_EXPIRE_S * 1e9 and \
                self.assembler.pending_bytes:
            for frame in self.assembler.expire(time.monotonic_ns()):
                self._deliver(frame)

    def _reject(self, sender: tuple[str, int]) -> None:
        counters = self.counters
        counters.rejected_datagrams += 1
        if sender not in counters.rejected_senders and \
                len(counters.rejected_senders) < MAX_REPORTED_SENDERS:
            counters.rejected_senders.add(sender)
            self._event('warn', f'dropping datagrams from {sender[0]}:{sender[1]} on the data '
                        f'port {self.host_ip}:{self.data_port} (only the card '
                        f'{self.fpga_ip}:{self.data_port} is accepted)')

    def _deliver(self, assembled: AssembledFrame) -> None:
        counters = self.counters
        if assembled.epoch != self._epoch:            # the card's byte count restarted
            self._epoch = assembled.epoch
            self._sequence_base = self._next_sequence
            self.clock.reset()
            self._event('warn', f'{self.hardware_id}: the byte count jumped (card restarted '
                        'or a long outage): frame numbers and stamps restart')
        device_ns = round(assembled.index * self.period_ns)
        arrival_host = self.clock_ns() - (time.monotonic_ns() - assembled.arrival_ns)
        if assembled.missing_bytes == 0 or self.clock.offset_ns is None:
            self.clock.observe(device_ns, arrival_host)
        stamp = max(self.clock.to_host(device_ns), self._last_stamp + 1)
        self._last_stamp = stamp
        sequence = self._sequence_base + assembled.index
        self._next_sequence = sequence + 1
        samples = decode_board_frames(assembled.data.view('<i2'), self.config, self.iq_swap,
                                      self.board, self.rx_antennas)[0]
        frame = RadarFrame(samples=samples, stamp_ns=stamp, sequence=sequence,
                           missing_bytes=assembled.missing_bytes)
        self.last_arrival_ns = assembled.arrival_ns
        counters.frames_published += 1
        if assembled.missing_bytes:
            counters.incomplete_published += 1
        try:
            self.on_frame(frame)
        except Exception as error:
            counters.callback_errors += 1
            self._event('error', f'frame callback failed: {error!r}')

    def _shut_down(self, cli_started: bool) -> None:
        if self.cli is not None and cli_started:
            try:
                self.cli.stop_sensor()
            except CliError as error:
                self._event('warn', f'sensorStop: {error}')
        if self._data_socket is not None and self.card is not None and self.card.recording:
            self._drain_tail()
        if self.card is not None:
            if self.card.recording:
                self.card.stop_record()
            self.card.close()
        if self.cli is not None:
            self.cli.close()
            self.cli = None
        if self._data_socket is not None:
            for frame in self.assembler.expire(time.monotonic_ns(), everything=True):
                self._deliver(frame)
            self._data_socket.close()
            self._data_socket = None

    def _drain_tail(self, quiet_s: float = 0.05, longest_s: float = 0.5) -> None:
        """Feed the packets still in flight after sensorStop (bounded)."""
        sock = self._data_socket
        assert sock is not None
        sock.settimeout(quiet_s)
        buffer = bytearray(DATA_HEADER_LENGTH + MAX_DATA_PAYLOAD + 1)
        view = memoryview(buffer)
        deadline = time.monotonic() + longest_s
        while time.monotonic() < deadline:
            try:
                size, sender = sock.recvfrom_into(buffer)
            except (TimeoutError, OSError):
                return
            if sender != (self.fpga_ip, self.data_port) or \
                    not DATA_HEADER_LENGTH < size < len(buffer):
                continue
            _, byte_count = parse_data_header(view)
            if byte_count > MAX_BYTE_COUNT:
                continue
            for frame in self.assembler.feed(byte_count, view[DATA_HEADER_LENGTH:size],
                                             time.monotonic_ns()):
                self._deliver(frame)

    # ---- health ----------------------------------------------------------------------------
    def extras(self) -> dict[str, int | float | bool | str]:
        """Per-source counters for diagnostics."""
        counters = self.counters
        extras: dict[str, int | float | bool | str] = dict(self.assembler.stats.as_dict())
        extras.update(
            rejected_datagrams=counters.rejected_datagrams,
            malformed_packets=counters.malformed_packets,
            absurd_byte_counts=counters.absurd_byte_counts,
            incomplete_published=counters.incomplete_published,
            receive_buffer_requested=counters.receive_buffer_requested,
            receive_buffer_granted=counters.receive_buffer_granted)
        if self.last_error:
            extras['last_error'] = self.last_error
        card = self.card
        if card is not None:
            extras.update(card_system_errors=card.system_errors, card_bad_acks=card.bad_acks,
                          card_rejected_datagrams=card.rejected_datagrams)
            if card.version:
                extras['fpga_version'] = card.version
            if card.last_system_error is not None:
                extras['card_last_error'] = f'0x{card.last_system_error:04X}'
        return extras

    def seconds_since_data(self) -> float | None:
        return (time.monotonic_ns() - self._last_data) * 1e-9 if self._last_data else None

    def stats(self) -> SourceStats:
        """The common counters (frames handed over, incomplete, lost, corrupt, ...) + extras."""
        assembler = self.assembler.stats
        counters = self.counters
        return SourceStats(
            frames=counters.frames_published, incomplete=assembler.frames_incomplete,
            lost=assembler.frames_lost,
            corrupt=counters.malformed_packets + counters.absurd_byte_counts +
            assembler.out_of_window_packets,
            connected=self.streaming, reconnects=max(0, counters.starts - 1),
            open_failures=self.failed_sessions + (1 if self.failed else 0),
            read_errors=counters.receive_errors, callback_errors=counters.callback_errors,
            bytes_read=counters.bytes_read, seconds_since_data=self.seconds_since_data(),
            clock_offset_ns=self.clock.offset_ns, finished=self.finished, failed=self.failed,
            extras=self.extras())


def open_dca1000(settings: DriverSettings, context: SourceContext) -> Dca1000FrameSource:
    """Source-table factory of ``source: dca1000`` (``dca1000.*`` settings).

    Raises
    ------
    ConfigError
        A .cfg that is unreadable, invalid, or that the card cannot stream (before anything
        starts).
    """
    section = settings.dca1000
    return Dca1000FrameSource(
        section.cli_config, context.on_frame, cli_port=section.cli_port,
        cli_baud=section.cli_baud, host_ip=section.host_ip, fpga_ip=section.fpga_ip,
        config_port=section.config_port, data_port=section.data_port,
        publish_incomplete=section.publish_incomplete, iq_order=section.iq_order,
        board=section.board or None, clock_window=settings.clock_window,
        retry=Backoff(settings.reconnect_initial_s, settings.reconnect_max_s),
        on_event=context.on_event, clock_ns=context.clock_ns)


__all__ = ['DEFAULT_RECEIVE_BUFFER', 'Dca1000Counters', 'Dca1000FrameSource', 'open_dca1000',
           'request_receive_buffer']
