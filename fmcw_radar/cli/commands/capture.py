"""``fmcw-radar capture --source serial|dca1000|ifx ... --out BAG``: record a front end, no ROS.

Opens the source through the same source table as ``driver_node`` (the flags become the
driver settings: ``--port`` is ``serial.port``, ``--cfg`` is ``dca1000.cli_config``, ...) and
writes the raw frames (``/radar/frames``, sensor_msgs/Image, stamped at acquisition in host
time) and the configuration (``/radar/config``) to a rosbag2 bag. Live sources reconnect when
the device goes away. Ends after ``--frames`` complete frames are written, ``--duration``
seconds or Ctrl-C, and prints the good, incomplete, lost and corrupt frame counts.

Sources:

- ``serial`` (default): this package's wire protocol on any pyserial URL (``/dev/ttyUSB0``, a
  pty path, ``socket://127.0.0.1:PORT``, ``loop://``); ``--port``, ``--baud``, ``--read-size``,
  ``--config`` (radar configuration the front end runs).
- ``dca1000``: a TI radar + DCA1000EVM; ``--cfg FILE``, ``--cli-port DEVICE|URL|none``,
  ``--cli-baud``, ``--host-ip``, ``--fpga-ip``, ``--config-port``, ``--data-port``,
  ``--publish-incomplete``, ``--iq-order``, ``--board``.
- ``ifx``: an Infineon BGT60 through Infineon's Radar SDK; ``--config`` (radar configuration)
  or ``--ifx-config-json`` (an ifxdaq ``config.json``), ``--device UUID``.
"""

from __future__ import annotations

import argparse
import queue
import signal
import sys
import threading
import time
from types import FrameType
from typing import Any

from fmcw_radar.core.config import ConfigError, build
from fmcw_radar.core.device import open_source
from fmcw_radar.core.device.settings import DriverSettings
from fmcw_radar.core.frame import RadarFrame

#: Frames held between the reader thread and the bag writer before frames are dropped.
QUEUE_FRAMES = 64


def settings_from_args(args: argparse.Namespace) -> DriverSettings:
    """The driver settings the flags describe (validated like the node's parameters)."""
    document: dict[str, Any] = {'source': args.source, 'frame_id': args.frame_id,
                                'reconnect_max_s': 2.0}
    if args.config:
        document['config_file'] = args.config
    if args.encoding:
        document['encoding'] = args.encoding
    if args.source == 'serial':
        if not args.port:
            raise ConfigError('port', args.port, 'a device path or pyserial URL (--port; '
                              'source serial)')
        document['serial'] = {'port': args.port, 'baud': args.baud, 'read_size': args.read_size}
    elif args.source == 'dca1000':
        if not args.cfg:
            raise ConfigError('cfg', args.cfg, 'the mmWave .cfg file (--cfg; source dca1000)')
        cli_port = '' if args.cli_port in (None, 'none') else args.cli_port
        document['dca1000'] = {
            'cli_config': args.cfg, 'cli_port': cli_port, 'cli_baud': args.cli_baud,
            'host_ip': args.host_ip, 'fpga_ip': args.fpga_ip, 'config_port': args.config_port,
            'data_port': args.data_port, 'publish_incomplete': args.publish_incomplete,
            'iq_order': args.iq_order, 'board': args.board}
    else:
        document['ifx'] = {'config_json': args.ifx_config_json or '',
                           'device': args.device or ''}
    return build(DriverSettings, document)


def _run(args: argparse.Namespace) -> int:
    from fmcw_radar.core.io import BagWriter
    from fmcw_radar.core.io import messages as bag_messages
    from fmcw_radar.core.io.bag import TOPIC_FRAMES_INCOMPLETE

    if args.frames is not None and args.frames < 1:
        raise ConfigError('frames', args.frames, 'a positive number of frames')
    if args.duration is not None and args.duration <= 0:
        raise ConfigError('duration', args.duration, 'a positive duration (s)')
    settings = settings_from_args(args)
    frames: queue.Queue[RadarFrame] = queue.Queue(QUEUE_FRAMES)
    dropped = 0
    stop = threading.Event()

    def on_frame(frame: RadarFrame) -> None:
        nonlocal dropped
        try:
            frames.put_nowait(frame)
        except queue.Full:
            dropped += 1

    def on_event(level: str, message: str) -> None:
        if not args.quiet or level != 'info':
            print(f'{level}: {message}', file=sys.stderr, flush=True)

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stop.set()

    source = open_source(settings, on_frame, on_event=on_event)
    config = source.config
    encoding = '16SC2' if config.complex_samples else '16SC1'
    encoding_of = None if settings.sample_encoding == 'float32' else encoding
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    written = 0
    complete = 0      # written frames with every byte (--frames counts these)
    unwritable = 0
    deadline = time.monotonic() + args.duration if args.duration else float('inf')
    with BagWriter(args.out, storage=args.storage) as bag:
        source.start()
        try:
            while not stop.is_set() and time.monotonic() < deadline and \
                    (args.frames is None or complete < args.frames):
                try:
                    frame = frames.get(timeout=0.1)
                except queue.Empty:
                    if not source.running:
                        break       # a finite or failed source ended
                    continue
                if written == 0:
                    bag.write_config(config, frame.stamp_ns)
                try:
                    bag.write_frame(frame, frame_id=settings.frame_id, encoding=encoding_of)
                except ValueError as error:   # FrameError: not whole counts for int16
                    unwritable += 1
                    on_event('warn', f'frame {frame.sequence} not written: {error}')
                    continue
                written += 1
                complete += frame.missing_bytes == 0
                if frame.missing_bytes:       # marked as driver_node marks it on ROS
                    bag.write_message(TOPIC_FRAMES_INCOMPLETE, bag_messages.HEADER,
                                      frame.stamp_ns,
                                      bag_messages.header(frame.stamp_ns, settings.frame_id))
        finally:
            source.stop()
            if written == 0:
                bag.write_config(config, time.time_ns())
    stats = source.stats()
    extras = ', '.join(f'{key} {value}' for key, value in stats.extras.items())
    zero_filled = f' ({written - complete} zero-filled)' if written > complete else ''
    print(f'{args.out}: {written} frames written{zero_filled}; good {stats.frames}, incomplete '
          f'{stats.incomplete}, lost {stats.lost}, corrupt {stats.corrupt}, reconnects '
          f'{stats.reconnects}, dropped by the writer {dropped}, not written {unwritable}'
          + (f' ({extras})' if extras else '')
          + (f'; source ended: {stats.finished}' if stats.finished else ''), flush=True)
    if stats.failed:
        return 1
    return 0 if written or args.frames is None else 1


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        'capture', help='record a live front end (serial, dca1000, ifx) to a rosbag2 bag '
        '(no ROS needed)', description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--source', choices=('serial', 'dca1000', 'ifx'), default='serial',
                        help='front end (default serial)')
    parser.add_argument('--out', required=True, metavar='BAG', help='bag directory to create')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='rosbag2 storage (default mcap)')
    parser.add_argument('--frame-id', default='radar_link', help='frame_id of the images')
    parser.add_argument('--encoding', choices=('auto', 'float32', 'int16'),
                        help='stored samples (default auto: int16 for dca1000, else float32)')
    parser.add_argument('--config', help='radar configuration file or preset (serial, ifx)')
    limit = parser.add_mutually_exclusive_group()
    limit.add_argument('--frames', type=int, help='stop after N complete frames are written')
    limit.add_argument('--duration', type=float, help='stop after S seconds')
    parser.add_argument('--quiet', action='store_true', help='only warnings on stderr')
    serial = parser.add_argument_group('serial source')
    serial.add_argument('--port',
                        help='pyserial URL: /dev/ttyUSB0, a pty path, socket://HOST:PORT, loop://')
    serial.add_argument('--baud', type=int, default=921_600, help='baud rate (serial devices)')
    serial.add_argument('--read-size', type=int, default=1 << 16,
                        help='largest read from the port (bytes)')
    dca = parser.add_argument_group('dca1000 source')
    dca.add_argument('--cfg', metavar='FILE', help='mmWave .cfg sent to the radar CLI')
    dca.add_argument('--cli-port', metavar='DEVICE|URL|none',
                     help='radar CLI port; none: someone else configures the radar')
    dca.add_argument('--cli-baud', type=int, default=115_200, help='CLI baud rate')
    dca.add_argument('--host-ip', default='192.168.33.30', help='this computer on the card LAN')
    dca.add_argument('--fpga-ip', default='192.168.33.180', help='the card\'s address')
    dca.add_argument('--config-port', type=int, default=4096, help='UDP command port')
    dca.add_argument('--data-port', type=int, default=4098, help='UDP data port')
    dca.add_argument('--publish-incomplete', action='store_true',
                     help='write frames with missing bytes zero-filled instead of dropping them')
    dca.add_argument('--iq-order', choices=('auto', 'iq', 'qi'), default='auto',
                     help="I/Q order (auto: adcbufCfg's sample swap)")
    dca.add_argument('--board', default='iwr6843isk',
                     help='antenna layout preset (iwr6843isk, iwr6843aop, iwr1843boost, '
                     'awr1843boost)')
    ifx = parser.add_argument_group('ifx source')
    ifx.add_argument('--ifx-config-json', metavar='FILE',
                     help='ifxdaq config.json giving the sequence (default: --config)')
    ifx.add_argument('--device', metavar='UUID', help='board to open (default the first)')
    parser.set_defaults(func=_run)
