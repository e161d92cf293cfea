"""driver_node: radar frames from the simulator, a serial front end or a bag, onto ROS.

Topics (relative, so that a namespace separates radars)::

    frames        sensor_msgs/Image        out  system default QoS (REP 2003); docs/raw-frames.md
    config        std_msgs/String (YAML)   out  reliable, transient local, depth 1
    /diagnostics  diagnostic_msgs/DiagnosticArray: frame rate, CRC and header errors, resyncs,
                  bytes skipped, frames lost by counter gaps, reconnects, link state

Parameters: the fields of :class:`fmcw_radar.core.device.settings.DriverSettings` (``source``,
``port``, ``baud``, ``config_file``, ``scenario``, ``bag``, ``frame_rate``, ``frame_id``,
``encoding`` (float32 or int16 ADC counts), reconnect backoff, ...), all read-only, plus
``qos.*`` (:mod:`fmcw_radar.nodes.qos`).

Stamps: the serial source maps each frame's device timestamp (first chirp) to ROS time with
the min-offset window of :class:`fmcw_radar.core.device.DeviceClock`; the simulator and bag
sources stamp with the node clock when the frame is generated. The node only converts: reading,
decoding, reconnecting and pacing live in the ROS-free ``fmcw_radar.core.device``.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from rclpy._rclpy_pybind11 import RCLError
from rclpy.node import Node
from sensor_msgs.msg import Image
from std_msgs.msg import String

from fmcw_radar.core.config import ConfigError, RadarConfig, load_radar_config
from fmcw_radar.core.device import Backoff, SerialFrameSource
from fmcw_radar.core.device.paced import PacedFrameSource, bag_samples, simulator_samples
from fmcw_radar.core.device.settings import DEFAULT_SERIAL_CONFIG, DriverSettings
from fmcw_radar.core.frame import FrameError, RadarFrame
from fmcw_radar.nodes.diagnostics import ERROR, WARN, DiagnosticsPublisher
from fmcw_radar.nodes.frame_input import run_node
from fmcw_radar.nodes.messages import config_to_message, frame_to_image
from fmcw_radar.nodes.parameters import SectionParameters, parameter_specs
from fmcw_radar.nodes.qos import declare_qos_parameters

#: Decoder counters reported in diagnostics (cumulative).
DECODER_KEYS = ('frames_ok', 'crc_errors', 'header_errors', 'dimension_mismatches', 'resyncs',
                'bytes_skipped', 'frames_lost', 'counter_resets')


class DriverNode(Node):
    """Publishes raw frames and the radar configuration from one source."""

    def __init__(self, node_name: str = 'driver_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        #: Set when the node is being destroyed: the source thread publishes no more.
        self._closing = threading.Event()
        read_only = [spec.name for spec in parameter_specs(DriverSettings, '')]
        self.settings: DriverSettings = SectionParameters(
            self, DriverSettings, '', read_only=read_only).value
        qos = declare_qos_parameters(self)
        self.frames_publisher = self.create_publisher(Image, 'frames', qos.publisher)
        self.config_publisher = self.create_publisher(String, 'config', qos.config)
        settings = self.settings
        self.config, self.source = self._create_source(settings)
        self.expected_rate_hz = settings.frame_rate or 1.0 / self.config.frame_period_s
        hardware = settings.port if settings.source == 'serial' else settings.source
        self.diagnostics = DiagnosticsPublisher(self, 'radar driver', hardware_id=hardware,
                                                stale_after_s=settings.stale_after_s)
        self.diagnostics.set_value('source', settings.source)
        self.diagnostics.set_value('expected_rate_hz', self.expected_rate_hz)
        self._last_errors = 0
        self._last_good = 0
        self._last_rate_time = time.monotonic()
        self.create_timer(self.diagnostics.period_s, self._update_diagnostics)
        self.config_publisher.publish(config_to_message(self.config))
        self.get_logger().info(
            f'{settings.source} source, {self.config.name or "radar"} frames '
            f'{self.config.frame_shape} at {self.expected_rate_hz:.4g} Hz on '
            f'{self.resolve_topic_name("frames")} (frame_id {settings.frame_id})')
        self.source.start()

    # ---- sources -------------------------------------------------------------------------
    def _clock_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _create_source(self, settings: DriverSettings
                       ) -> tuple[RadarConfig, PacedFrameSource | SerialFrameSource]:
        if settings.source == 'serial':
            config = load_radar_config(settings.config_file or DEFAULT_SERIAL_CONFIG)
            source = SerialFrameSource(
                settings.port, config, lambda frame, header: self._publish(frame),
                baud=settings.baud, read_size=settings.read_size,
                read_timeout_s=settings.read_timeout_s,
                backoff=Backoff(settings.reconnect_initial_s, settings.reconnect_max_s),
                clock_window=settings.clock_window, clock_warmup=settings.clock_warmup,
                on_event=self._on_event,
                clock_ns=self._clock_ns)
            return config, source
        if settings.source == 'simulator':
            from fmcw_radar.core.simulation import Simulator, load_scenario
            scenario = load_scenario(settings.scenario)
            override = load_radar_config(settings.config_file) if settings.config_file else None
            simulator = Simulator(scenario, override)
            config = simulator.config
            next_samples: Callable[[], np.ndarray | None] = simulator_samples(simulator)
        else:
            from fmcw_radar.core.io import BagError, BagReader, read_frames
            try:
                with BagReader(settings.bag) as reader:
                    recorded = reader.config()
            except (BagError, OSError) as error:
                raise ConfigError('bag', settings.bag, f'a readable raw-frame bag ({error})') \
                    from None
            chosen = load_radar_config(settings.config_file) if settings.config_file \
                else recorded
            if chosen is None:
                raise ConfigError('config_file', settings.config_file,
                                  'a radar configuration (the bag has no /radar/config)')
            config = chosen
            next_samples = bag_samples(lambda: read_frames(settings.bag, chosen), settings.loop)
        period = 1.0 / settings.frame_rate if settings.frame_rate else config.frame_period_s
        return config, PacedFrameSource(next_samples, period,
                                        self._publish, clock_ns=self._clock_ns)

    def _on_event(self, level: str, message: str) -> None:
        # One call site per severity: rclpy refuses a call site whose severity changes.
        logger = self.get_logger()
        if level == 'info':
            logger.info(message)
        elif level == 'warn':
            logger.warning(message)
        else:
            logger.error(message)

    # ---- publishing (on the source thread) -------------------------------------------------
    def _encoding(self, frame: RadarFrame) -> str | None:
        """Image encoding of a frame: None (float32, by sample kind) or the int16 one."""
        if self.settings.encoding == 'float32':
            return None
        return '16SC2' if np.iscomplexobj(frame.samples) else '16SC1'

    def _publish(self, frame: RadarFrame) -> None:
        if self._closing.is_set():
            return  # shutting down: the source is being stopped
        started = time.monotonic()
        self.diagnostics.input_received()
        try:
            frame.check(self.config)
            message = frame_to_image(frame, self.settings.frame_id, self._encoding(frame))
        except FrameError as error:
            self.diagnostics.dropped()
            self.diagnostics.error()
            self.get_logger().warning(f'frame {frame.sequence} not published: {error}',
                                      throttle_duration_sec=5.0)
            return
        try:
            self.frames_publisher.publish(message)
        except RCLError:
            if not self.context.ok():
                return  # the context was shut down under us (rclpy.shutdown elsewhere)
            raise
        self.diagnostics.output_published()
        self.diagnostics.latency(time.monotonic() - started)

    def _update_diagnostics(self) -> None:
        diagnostics = self.diagnostics
        if isinstance(self.source, SerialFrameSource):
            stats = self.source.stats()
            decoder = stats.decoder.as_dict()
            for key in DECODER_KEYS:
                diagnostics.set_value(key, decoder[key])
            diagnostics.set_value('reconnects', stats.reconnects)
            diagnostics.set_value('open_failures', stats.open_failures)
            diagnostics.set_value('connected', stats.connected)
            diagnostics.set_value('bytes_read', stats.bytes_read)
            if stats.clock_offset_ns is not None:
                diagnostics.set_value('clock_offset_s', stats.clock_offset_ns * 1e-9)
            if not stats.connected:
                diagnostics.set_condition('link', ERROR, f'port {self.settings.port} not open')
            else:
                diagnostics.clear_condition('link')
            errors = stats.decoder.corrupt + stats.decoder.frames_lost
            if errors > self._last_errors:
                diagnostics.set_condition('stream', WARN, f'{errors - self._last_errors} corrupt '
                                          'or lost frames in the last period')
            else:
                diagnostics.clear_condition('stream')
            self._last_errors = errors
            # Frame rate from the decoder count: WARN below 80 % of the expected rate.
            now = time.monotonic()
            good = stats.decoder.frames_ok
            rate = (good - self._last_good) / max(now - self._last_rate_time, 1e-3)
            self._last_good, self._last_rate_time = good, now
            diagnostics.set_value('frame_rate_hz', rate)
            if stats.connected and rate < 0.8 * self.expected_rate_hz:
                diagnostics.set_condition('rate', WARN, f'{rate:.3g} frames/s, expected '
                                          f'{self.expected_rate_hz:.3g}')
            else:
                diagnostics.clear_condition('rate')
        else:
            diagnostics.set_value('frames_generated', self.source.frames)
            diagnostics.set_value('ticks_skipped', self.source.skipped_ticks)
            if not self.source.running:
                diagnostics.set_condition('source', WARN, 'source ended (end of the bag)')

    def destroy_node(self) -> None:
        """Stop the source (no publish after this), then destroy the node."""
        self._closing.set()
        self.source.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run fmcw_radar driver_node``."""
    return run_node(DriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
