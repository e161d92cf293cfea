"""Ground truth of simulated frames as bag messages (docs/raw-frames.md, "Ground truth").

Per frame, stamped like the frame (acquisition time of its first chirp):

``/radar/truth/targets`` (``sensor_msgs/PointCloud2``)
    One point per target at the frame's first chirp, fields :data:`TRUTH_TARGET_DTYPE`:
    float32 ``x, y, z`` (m, REP 103), ``range`` (m), ``azimuth``, ``elevation`` (rad),
    ``velocity`` (radial, m/s, positive receding) and uint32 ``target_id`` (index in the
    scenario's target list).
``/radar/truth/chirp_ranges`` (``std_msgs/Float64MultiArray``)
    Range of each target at the start of each chirp, metres, dims ``[target, chirp]`` with the
    chirps in firing order (``chirps_per_frame * num_tx`` of them: chirp ``m`` of TDM slot ``t``
    is column ``m * num_tx + t``).
``/radar/truth/chirp_velocities`` (``std_msgs/Float64MultiArray``)
    Radial velocity of each target at each chirp start, m/s, same dims.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from fmcw_radar.core.io import messages
from fmcw_radar.core.io.bag import (
    TOPIC_TRUTH_CHIRP_RANGES,
    TOPIC_TRUTH_TARGETS,
    BagError,
    BagReader,
    BagWriter,
)
from fmcw_radar.core.io.messages import MessageError
from fmcw_radar.core.pointcloud import PointCloudError

TOPIC_TRUTH_CHIRP_VELOCITIES = '/radar/truth/chirp_velocities'
TRUTH_TOPICS = (TOPIC_TRUTH_TARGETS, TOPIC_TRUTH_CHIRP_RANGES, TOPIC_TRUTH_CHIRP_VELOCITIES)

TRUTH_TARGET_DTYPE = np.dtype([('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('range', '<f4'),
                               ('azimuth', '<f4'), ('elevation', '<f4'), ('velocity', '<f4'),
                               ('target_id', '<u4')])


class TruthLike(Protocol):
    """What is needed of ``fmcw_radar.core.simulation.FrameTruth`` (read-only, as it is frozen)."""

    @property
    def stamp_ns(self) -> int: ...

    @property
    def azimuth_rad(self) -> np.ndarray: ...

    @property
    def elevation_rad(self) -> np.ndarray: ...

    @property
    def range_m(self) -> np.ndarray: ...

    @property
    def positions_m(self) -> np.ndarray: ...

    @property
    def chirp_ranges_m(self) -> np.ndarray: ...

    @property
    def chirp_velocities_mps(self) -> np.ndarray: ...


def truth_targets(truth: TruthLike) -> np.ndarray:
    """Target states at the frame's first chirp, shape (targets,), :data:`TRUTH_TARGET_DTYPE`."""
    count = len(truth.azimuth_rad)
    points = np.zeros(count, TRUTH_TARGET_DTYPE)
    if count:
        positions = truth.positions_m
        points['x'], points['y'], points['z'] = positions[:, 0], positions[:, 1], positions[:, 2]
        points['range'] = truth.chirp_ranges_m[:, 0]
        points['azimuth'] = truth.azimuth_rad
        points['elevation'] = truth.elevation_rad
        points['velocity'] = truth.chirp_velocities_mps[:, 0]
        points['target_id'] = np.arange(count)
    return points


def write_truth(bag: BagWriter, truth: TruthLike,
                frame_id: str = messages.DEFAULT_FRAME_ID) -> None:
    """Write the three truth messages of one frame, stamped ``truth.stamp_ns``."""
    stamp = int(truth.stamp_ns)
    bag.write_message(TOPIC_TRUTH_TARGETS, messages.POINTCLOUD2, stamp,
                      messages.pointcloud_message(truth_targets(truth), stamp, frame_id))
    bag.write_message(TOPIC_TRUTH_CHIRP_RANGES, messages.FLOAT64_MULTI_ARRAY, stamp,
                      messages.float64_array_message(truth.chirp_ranges_m, ('target', 'chirp')))
    bag.write_message(TOPIC_TRUTH_CHIRP_VELOCITIES, messages.FLOAT64_MULTI_ARRAY, stamp,
                      messages.float64_array_message(truth.chirp_velocities_mps,
                                                     ('target', 'chirp')))


@dataclass(frozen=True)
class BagTruth:
    """The truth of one frame as read back from a bag.

    Attributes
    ----------
    index : int
        Per-topic message index (= frame index of a simulated bag).
    stamp_ns : int
        Stamp of the frame it describes.
    targets : ndarray, shape (targets,), TRUTH_TARGET_DTYPE
    chirp_ranges_m, chirp_velocities_mps : ndarray, shape (targets, chirps * num_tx)
        (``chirp_velocities_mps`` is None for bags without that topic.)
    """

    index: int
    stamp_ns: int
    targets: np.ndarray
    chirp_ranges_m: np.ndarray
    chirp_velocities_mps: np.ndarray | None


def read_truth(path: str | os.PathLike[str]) -> Iterator[BagTruth]:
    """Yield the truth of each frame of a simulated bag, in order.

    Raises
    ------
    BagError
        No truth topics, or a truth message that does not decode (naming topic and index).
    """
    with BagReader(path) as reader:
        topics = [topic for topic in TRUTH_TOPICS if topic in reader.topics]
        if TOPIC_TRUTH_TARGETS not in topics or TOPIC_TRUTH_CHIRP_RANGES not in topics:
            raise BagError(f'bag holds no ground truth ({TOPIC_TRUTH_TARGETS} and '
                           f'{TOPIC_TRUTH_CHIRP_RANGES})', path=reader.path)
        pending: dict[int, dict[str, Any]] = {}
        for topic, index, _, message in reader.messages(topics):
            try:
                if topic == TOPIC_TRUTH_TARGETS:
                    cloud = messages.expect(message, messages.PointCloud2)
                    value: Any = (messages.stamp_ns(cloud.header.stamp),
                                  messages.points_from_cloud(cloud))
                else:
                    value = messages.array_from_float64_message(
                        messages.expect(message, messages.Float64MultiArray))
            except (MessageError, PointCloudError) as error:
                raise BagError(f'bad truth message: {error}', path=reader.path, topic=topic,
                               index=index) from None
            entry = pending.setdefault(index, {})
            entry[topic] = value
            if all(name in entry for name in topics):
                stamp, targets = entry[TOPIC_TRUTH_TARGETS]
                del pending[index]
                yield BagTruth(index=index, stamp_ns=stamp,
                               targets=targets.astype(TRUTH_TARGET_DTYPE, copy=False),
                               chirp_ranges_m=entry[TOPIC_TRUTH_CHIRP_RANGES],
                               chirp_velocities_mps=entry.get(TOPIC_TRUTH_CHIRP_VELOCITIES))
        if pending:
            index = min(pending)
            missing = [topic for topic in topics if topic not in pending[index]]
            raise BagError(f'truth of frame {index} is incomplete (missing '
                           f'{", ".join(missing)})', path=path, topic=missing[0], index=index)


__all__ = ['TOPIC_TRUTH_CHIRP_VELOCITIES', 'TRUTH_TARGET_DTYPE', 'TRUTH_TOPICS', 'BagTruth',
           'read_truth', 'truth_targets', 'write_truth']
