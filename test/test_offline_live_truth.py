"""core/offline/live_truth.py: recorded frames of a simulator stream get their own truth."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fmcw_radar.core.config import ConfigError
from fmcw_radar.core.io import BagWriter
from fmcw_radar.core.io.truth import read_truth
from fmcw_radar.core.offline.live_truth import write_live_truth
from fmcw_radar.core.simulation import Simulator, load_scenario

SCENARIO = 'vibration_2mm_1hz'     # 24 GHz, one channel: small frames


def record(path: Path, frames) -> None:
    with BagWriter(path) as bag:
        bag.write_config(Simulator(load_scenario(SCENARIO)).config, 1)
        for stamp_ns, frame in frames:
            bag.write_frame(dataclasses.replace(frame, stamp_ns=stamp_ns))


def test_recorded_frames_with_losses_get_the_truth_of_their_index(tmp_path: Path) -> None:
    simulator = Simulator(load_scenario(SCENARIO))
    # The recorder joined at frame 2 and lost frame 4; the driver's clock is its own.
    indices = [2, 3, 5, 6]
    stamps = [7_000_000_000 + 256_000_000 * i for i in range(len(indices))]
    record(tmp_path / 'recorded', list(zip(stamps, [simulator.frame(i) for i in indices],
                                           strict=True)))
    assert write_live_truth(tmp_path / 'recorded', SCENARIO, tmp_path / 'truth') == 4
    truths = list(read_truth(tmp_path / 'truth'))
    assert [t.stamp_ns for t in truths] == stamps
    for index, truth in zip(indices, truths, strict=True):
        expected = simulator.truth(index).range_m.reshape(1, -1)
        np.testing.assert_array_equal(truth.chirp_ranges_m, expected)


def test_a_frame_of_another_scene_is_refused(tmp_path: Path) -> None:
    simulator = Simulator(load_scenario(SCENARIO))
    foreign = simulator.frame(1)
    foreign = dataclasses.replace(foreign, samples=foreign.samples * np.float32(1.001))
    record(tmp_path / 'recorded', [(1, simulator.frame(0)), (2, foreign)])
    with pytest.raises(ConfigError, match='frame 1'):
        write_live_truth(tmp_path / 'recorded', SCENARIO, tmp_path / 'truth')
