"""tracking_node: raw radar frames in, line-of-sight displacement, velocity and range out.

Topics (relative)::

    frames                 sensor_msgs/Image               in   sensor-data QoS (REP 2003)
    config                 std_msgs/String (YAML)          in   reliable, transient local, 1
    displacement           geometry_msgs/Vector3Stamped    out  vector.x: displacement (m)
                                                                vector.y: segment index
    velocity               geometry_msgs/TwistStamped      out  twist.linear.x: radial m/s
    target_range           geometry_msgs/PointStamped      out  point.x: absolute range (m)
    vibration              geometry_msgs/Vector3Stamped    out  x: dominant frequency (Hz),
                                                                y: peak-to-peak (m), z: RMS (m)
    vital_signs            geometry_msgs/QuaternionStamped out  x: breathing rate (Hz),
                                                                y: its confidence (0..1),
                                                                z: heart rate (Hz, NaN when not
                                                                confident), w: its confidence
    track_<k>/displacement, track_<k>/velocity, ..., track_<k>/vital_signs   (track k >= 1)

``vibration`` and ``vital_signs`` are the periodic motion over the last
``tracking.periodic_window_s`` (``core/tracking/periodic.py``), published every
``tracking.periodic_update_s`` once half a window of one segment is in, stamped at the window's
last sample; ``vital_signs`` only while the breathing rate is confident
(``tracking.vital_min_confidence``).

The publishers of every track the parameters ask for (``len(tracking.initial_ranges_m)``
tracks, else ``tracking.max_tracks``; at most 16) exist from start-up, so ``ros2 topic echo``
finds them before the first valid sample; a parameter update asking for more tracks adds theirs.

One message per output sample of the tracker (per chirp, or per output sample when the
tracker decimates), stamped with that sample's acquisition time, exact to the ns
(``TrackOutput.stamps_ns``: frame stamp + chirp offset; velocity: ``velocity_stamps_ns``, the
window centre); ``max_output_rate_hz`` thins
them for slow consumers. Samples of an invalid track output (too weak, saturated) are not
published; the reason is held in diagnostics.

Parameters: every field of :class:`fmcw_radar.core.tracking.TrackingParams` as
``tracking.<field>`` (``--params-file config/tracking.yaml``); an accepted update rebuilds the
tracker (its state restarts) between two frames. Plus ``max_output_rate_hz``, ``radar_config``,
``frame_id`` and ``qos.*``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
from geometry_msgs.msg import PointStamped, QuaternionStamped, TwistStamped, Vector3Stamped
from rclpy.publisher import Publisher

from fmcw_radar.core.config import RadarConfig
from fmcw_radar.core.frame import RadarFrame
from fmcw_radar.core.tracking import Tracker, TrackingParams, TrackOutput
from fmcw_radar.core.tracking.periodic import (
    PeriodicEstimate,
    PeriodicTracks,
    estimate_stamp_ns,
    vital_signs,
)
from fmcw_radar.core.tracking.reasons import InvalidReason, ReasonTally
from fmcw_radar.nodes.diagnostics import WARN
from fmcw_radar.nodes.frame_input import FrameConsumerNode, run_node
from fmcw_radar.nodes.messages import header
from fmcw_radar.nodes.parameters import SectionParameters, declare_simple

#: Frames queued for the tracker by default (one second at 20 frames/s).
QUEUE_FRAMES = 20

#: Most tracks given publishers (a bound: each track adds three topics).
MAX_TRACKS = 16
#: Keep-last history of the output topics until a frame says how many samples it carries: two
#: frames of 128 chirps (the presets have 64 and 96). A frame with more samples recreates the
#: publishers of its track with the depth it needs, before its first message on them.
STARTUP_DEPTH = 256


def track_topic(track_index: int, name: str) -> str:
    """Relative topic of output ``name`` for track ``track_index`` (0: no prefix)."""
    return name if track_index == 0 else f'track_{track_index}/{name}'


class TrackingNode(FrameConsumerNode[Tracker]):
    """ETBF displacement tracking of one or more targets, sample by sample."""

    def __init__(self, node_name: str = 'tracking_node', **kwargs: Any) -> None:
        # Every frame counts for phase continuity: queue about a second of them rather than
        # keeping only the newest (tracking costs ~1 ms a frame, so the queue only absorbs
        # scheduling hiccups).
        super().__init__(node_name, 'radar tracking', queue_frames=QUEUE_FRAMES, **kwargs)
        self.params: SectionParameters[TrackingParams] = SectionParameters(
            self, TrackingParams, 'tracking', on_change=self._on_params)
        self.max_output_rate_hz = declare_simple(
            self, 'max_output_rate_hz', 0.0,
            'most output samples per second and track (0: every sample)', low=0.0)
        self._track_publishers_by_index: dict[int, tuple[Publisher, Publisher, Publisher]] = {}
        self._periodic_publishers_by_index: dict[int, tuple[Publisher, Publisher]] = {}
        self._periodic: tuple[Tracker, PeriodicTracks] | None = None
        self._track_publisher_depth: dict[int, int] = {}
        # Publishers are made by the worker (publishing) and by parameter updates.
        self._publishers_lock = threading.Lock()
        self._next_sample_ns: dict[int, int] = {}
        self._create_expected_publishers(self.params.value)
        #: Invalid frames per track and failed test since the tracker (re)started.
        self._reasons: dict[int, ReasonTally] = {}
        self.start()

    def create_processor(self, config: RadarConfig) -> Tracker:
        return Tracker(config, self.params.value)

    def _on_params(self, params: TrackingParams) -> None:
        self.replace_processor(lambda config: Tracker(config, params))
        self._next_sample_ns.clear()
        self._create_expected_publishers(params)
        self._reasons.clear()
        self.get_logger().info('tracking parameters updated; the tracker restarts at the next '
                               'frame')

    def _create_expected_publishers(self, params: TrackingParams) -> None:
        """Publishers of every track ``params`` ask for (before any sample exists)."""
        tracks = len(params.initial_ranges_m) or params.max_tracks
        for index in range(min(tracks, MAX_TRACKS)):
            self._track_publishers(index, 0)
            self._periodic_publishers(index)

    def _periodic_publishers(self, index: int) -> tuple[Publisher, Publisher]:
        """``vibration`` and ``vital_signs`` of track ``index`` (about one message a second)."""
        with self._publishers_lock:
            if index not in self._periodic_publishers_by_index:
                self._periodic_publishers_by_index[index] = (
                    self.create_publisher(Vector3Stamped, track_topic(index, 'vibration'),
                                          self.qos.publisher),
                    self.create_publisher(QuaternionStamped, track_topic(index, 'vital_signs'),
                                          self.qos.publisher))
            return self._periodic_publishers_by_index[index]

    def _periodic_tracks_params(self) -> TrackingParams:
        return self._periodic[1].params if self._periodic is not None else self.params.value

    def _periodic_tracks(self, processor: Tracker) -> PeriodicTracks:
        """The periodic-motion estimators of ``processor`` (new ones for a new tracker)."""
        if self._periodic is None or self._periodic[0] is not processor:
            self._periodic = (processor, PeriodicTracks(processor.params,
                                                        processor.channels[0]))
        return self._periodic[1]

    def _track_publishers(self, index: int, samples_per_frame: int
                          ) -> tuple[Publisher, Publisher, Publisher]:
        # A frame's samples leave in one burst: the keep-last history holds two frames of
        # them, so that a reliable subscriber loses none while it catches up.
        depth = max(self.qos.publisher.depth, 2 * samples_per_frame, STARTUP_DEPTH)
        with self._publishers_lock:
            held = self._track_publishers_by_index.get(index)
            if held is not None and self._track_publisher_depth[index] >= depth:
                return held
            if held is not None:
                for publisher in held:
                    self.destroy_publisher(publisher)
            qos = copy.copy(self.qos.publisher)
            qos.depth = depth
            made = (
                self.create_publisher(Vector3Stamped, track_topic(index, 'displacement'), qos),
                self.create_publisher(TwistStamped, track_topic(index, 'velocity'), qos),
                self.create_publisher(PointStamped, track_topic(index, 'target_range'), qos))
            self._track_publishers_by_index[index] = made
            self._track_publisher_depth[index] = depth
            return made

    def _selected(self, index: int, stamps_ns: np.ndarray) -> np.ndarray:
        """Indices of the samples to publish under ``max_output_rate_hz``."""
        if self.max_output_rate_hz <= 0.0 or stamps_ns.size == 0:
            return np.arange(stamps_ns.size)
        period_ns = int(1e9 / self.max_output_rate_hz)
        # One sample per output period: the first sample of each new period bucket.
        buckets = stamps_ns // period_ns
        first = np.flatnonzero(np.r_[True, np.diff(buckets) > 0])
        keep = first[stamps_ns[first] >= self._next_sample_ns.get(index, 0)]
        if keep.size:
            self._next_sample_ns[index] = int((buckets[keep[-1]] + 1) * period_ns)
        return keep

    def process_frame(self, processor: Tracker, frame: RadarFrame, frame_id: str) -> int:
        outputs: list[TrackOutput] = processor.update(frame, checked=True)
        published = 0
        problems = []
        seen: set[int] = set()
        for output in outputs:
            track = int(output.track_id)
            # One output per track is published: that of its first tracked channel (the
            # topics describe an object, not a channel).
            if track in seen or track >= MAX_TRACKS:
                continue
            seen.add(track)
            self._describe(track, output)
            if not output.valid:
                problems.append(f'track {track}: {output.reason}')
                self._count_reason(track, output)
                continue
            published += self._publish(track, frame_id, output)
        for track, estimate in self._periodic_tracks(processor).add(outputs).items():
            if track < MAX_TRACKS:
                published += self._publish_periodic(track, frame_id, estimate)
        if problems:
            self.diagnostics.set_condition('tracks', WARN, '; '.join(problems))
        else:
            self.diagnostics.clear_condition('tracks')
        self.diagnostics.set_value('tracks', len(seen))
        if processor.acquiring:
            self.diagnostics.set_value('state', 'acquiring')
        else:
            self.diagnostics.set_value('state', 'tracking')
        return published

    def _publish(self, track: int, frame_id: str,
                 output: TrackOutput) -> int:
        stamps = output.stamps_ns
        chosen = self._selected(track, stamps)
        publishers = self._track_publishers(track, stamps.size)
        # The mean velocity describes the centre of its window, and is stamped there.
        def set_displacement(message: Any, value: float) -> None:
            _set_displacement(message, value, output.segment)

        series: tuple[tuple[np.ndarray, np.ndarray, Any, Callable[[Any, float], None]], ...] = (
            (np.asarray(output.displacement_m, dtype=np.float64), stamps,
             Vector3Stamped, set_displacement),
            (np.asarray(output.velocity_mps, dtype=np.float64),
             output.velocity_stamps_ns, TwistStamped, _set_velocity),
            (np.asarray(output.range_m, dtype=np.float64), stamps, PointStamped, _set_range),
        )
        published = 0
        for (values, value_stamps, kind, assign), publisher in zip(series, publishers,
                                                                   strict=True):
            # A value not yet defined (the velocity before its window has filled) is NaN and
            # not published; the others still are.
            keep = chosen[np.isfinite(values[chosen])]
            # One message per output sample is what the topics promise; the loop is over the
            # samples to publish (tolist() keeps numpy scalars out of the message setters).
            for stamp, value in zip(value_stamps[keep].tolist(), values[keep].tolist(),
                                    strict=True):
                message = kind(header=header(stamp, frame_id))
                assign(message, value)
                publisher.publish(message)
            published += keep.size
        return published

    def _publish_periodic(self, track: int, frame_id: str,
                          estimate: PeriodicEstimate) -> int:
        """``vibration`` always, ``vital_signs`` when the breathing rate is confident."""
        vibration, vital = self._periodic_publishers(track)
        stamp = estimate_stamp_ns(estimate)
        message = Vector3Stamped(header=header(stamp, frame_id))
        message.vector.x = float(estimate.dominant_frequency_hz)
        message.vector.y = float(estimate.peak_to_peak_m)
        message.vector.z = float(estimate.rms_m)
        vibration.publish(message)
        prefix = f'track_{track}'
        self.diagnostics.set_value(f'{prefix}.dominant_frequency_hz',
                                   float(estimate.dominant_frequency_hz))
        self.diagnostics.set_value(f'{prefix}.peak_to_peak_m', float(estimate.peak_to_peak_m))
        rates = vital_signs(estimate, self._periodic_tracks_params().vital_min_confidence)
        if rates is None:
            return 1
        signs = QuaternionStamped(header=header(stamp, frame_id))
        signs.quaternion.x, signs.quaternion.y, signs.quaternion.z, signs.quaternion.w = rates
        vital.publish(signs)
        self.diagnostics.set_value(f'{prefix}.breathing_rate_hz', rates[0])
        self.diagnostics.set_value(f'{prefix}.heart_rate_hz', rates[2])
        return 2

    def _count_reason(self, track: int, output: TrackOutput) -> None:
        tally = self._reasons.setdefault(track, ReasonTally())
        failure = output.failure or InvalidReason('invalid', detail=output.reason or '-')
        tally.add(failure)
        self.diagnostics.set_value(f'track_{track}.invalid_frames', tally.frames)
        self.diagnostics.set_value(f'track_{track}.invalid_reasons', tally.describe())

    def _describe(self, track: int, output: TrackOutput) -> None:
        prefix = f'track_{track}'
        self.diagnostics.set_value(f'{prefix}.valid', bool(output.valid))
        self.diagnostics.set_value(f'{prefix}.reason', output.reason or '-')
        if isinstance(getattr(output.quality, 'fit_mode', None), str):
            self.diagnostics.set_value(f'{prefix}.fit_mode', output.quality.fit_mode)
        quality = output.quality
        items = dataclasses.asdict(quality).items() if dataclasses.is_dataclass(quality) \
            else ()
        for key, value in items:
            if isinstance(value, int | float) and not isinstance(value, bool) and \
                    math.isfinite(value):
                self.diagnostics.set_value(f'{prefix}.{key}', float(value))
        ranges = np.asarray(output.range_m, dtype=np.float64)
        if ranges.size and np.isfinite(ranges[-1]):
            self.diagnostics.set_value(f'{prefix}.range_m', float(ranges[-1]))


def _set_displacement(message: Vector3Stamped, value: float, segment: int = 0) -> None:
    message.vector.x = value
    message.vector.y = float(segment)


def _set_velocity(message: TwistStamped, value: float) -> None:
    message.twist.linear.x = value


def _set_range(message: PointStamped, value: float) -> None:
    message.point.x = value


def main(args: list[str] | None = None) -> int:
    """Entry point of ``ros2 run fmcw_radar tracking_node``."""
    return run_node(TrackingNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
