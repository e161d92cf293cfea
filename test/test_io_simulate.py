"""`fmcw-radar simulate` and simulated bags with ground truth (core/io/simulated.py, truth.py)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest

from fmcw_radar.cli.main import main
from fmcw_radar.core.io import (
    TOPIC_CONFIG,
    TOPIC_FRAMES,
    TOPIC_TRUTH_CHIRP_RANGES,
    TOPIC_TRUTH_CHIRP_VELOCITIES,
    TOPIC_TRUTH_TARGETS,
    TRUTH_TARGET_DTYPE,
    BagError,
    BagReader,
    BagWriter,
    messages,
    read_frames,
    read_truth,
)
from fmcw_radar.core.io.simulated import write_simulated_bag
from fmcw_radar.core.io.truth import truth_targets
from fmcw_radar.core.simulation import Simulator, load_scenario


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_simulate_command_writes_frames_config_and_truth(tmp_path: Path, storage: str,
                                                         capsys) -> None:
    out = tmp_path / 'sim'
    assert main(['simulate', 'table2_two_targets', '--out', str(out), '--storage', storage,
                 '--frames', '3', '--start-time', '1700000000.25']) == 0
    assert '3 frames' in capsys.readouterr().out
    simulator = Simulator(dataclasses.replace(load_scenario('table2_two_targets'),
                                              start_time_s=1700000000.25))
    with BagReader(out) as reader:
        assert reader.topics == {
            TOPIC_FRAMES: messages.IMAGE, TOPIC_CONFIG: messages.STRING,
            TOPIC_TRUTH_TARGETS: messages.POINTCLOUD2,
            TOPIC_TRUTH_CHIRP_RANGES: messages.FLOAT64_MULTI_ARRAY,
            TOPIC_TRUTH_CHIRP_VELOCITIES: messages.FLOAT64_MULTI_ARRAY}
        assert reader.message_counts[TOPIC_FRAMES] == 3
        assert reader.message_counts[TOPIC_CONFIG] == 1
        assert reader.storage == storage
        assert reader.config() == simulator.config
    for index, frame in read_frames(out):
        expected = simulator.frame(index)
        assert frame.stamp_ns == expected.stamp_ns
        np.testing.assert_array_equal(frame.samples, expected.samples)
    truths = list(read_truth(out))
    assert [truth.index for truth in truths] == [0, 1, 2]
    for truth in truths:
        expected = simulator.truth(truth.index)
        assert truth.stamp_ns == expected.stamp_ns
        assert truth.targets.dtype == TRUTH_TARGET_DTYPE
        np.testing.assert_array_equal(truth.targets['target_id'], [0, 1])
        np.testing.assert_allclose(truth.targets['range'], expected.range_m[:, 0, 0],
                                   rtol=1e-7)
        np.testing.assert_allclose(truth.targets['azimuth'], expected.azimuth_rad, rtol=1e-7)
        np.testing.assert_allclose(
            np.stack([truth.targets[a] for a in 'xyz'], axis=1), expected.positions_m,
            rtol=1e-6)
        np.testing.assert_allclose(truth.targets['velocity'],
                                   expected.radial_velocity_mps[:, 0, 0], rtol=1e-7)
        # dims [target, chirp], chirps in firing order (chirp m of slot t: m * num_tx + t).
        assert truth.chirp_ranges_m.shape == (2, 96 * 3)
        np.testing.assert_array_equal(truth.chirp_ranges_m, expected.chirp_ranges_m)
        np.testing.assert_array_equal(truth.chirp_ranges_m[:, 5 * 3 + 2],
                                      expected.range_m[:, 5, 2])
        np.testing.assert_array_equal(truth.chirp_velocities_mps,
                                      expected.chirp_velocities_mps)


def test_simulate_stamps_start_now_or_at_start_time_and_are_never_zero(tmp_path: Path,
                                                                        capsys) -> None:
    before = time.time()
    assert main(['simulate', 'table2_two_targets', '--out', str(tmp_path / 'now'),
                 '--frames', '2', '--quiet']) == 0
    after = time.time()
    period_ns = round(Simulator(load_scenario('table2_two_targets')).config.frame_period_s * 1e9)
    with BagReader(tmp_path / 'now') as reader:
        records = [(log_ns, message.header.stamp) for _, _, log_ns, message in
                   reader.messages([TOPIC_FRAMES, TOPIC_TRUTH_TARGETS])]
    stamps = [stamp.sec * 10**9 + stamp.nanosec for _, stamp in records]
    assert min(log_ns for log_ns, _ in records) > 0 and min(stamps) > 0
    first = min(stamps)
    # Frame 0 at the wall-clock time of the run (whole milliseconds), frame 1 a period later.
    assert before - 1e-3 <= first * 1e-9 <= after
    assert sorted(set(stamps)) == [first, first + period_ns]
    # --start-time: exactly; 0 (tf2's "latest") and negative times are refused.
    assert main(['simulate', 'table2_two_targets', '--out', str(tmp_path / 'fixed'),
                 '--frames', '1', '--quiet', '--start-time', '1700000000.5']) == 0
    assert [frame.stamp_ns for _, frame in read_frames(tmp_path / 'fixed')] == \
        [1_700_000_000_500_000_000]
    for bad in ('0', '-3', 'soon'):
        assert main(['simulate', 'table2_two_targets', '--out', str(tmp_path / f'bad{bad}'),
                     '--frames', '1', '--start-time', bad]) == 2
        assert '--start-time' in capsys.readouterr().err
        assert not (tmp_path / f'bad{bad}').exists()


def test_simulate_real_preset_without_truth_and_frame_id(tmp_path: Path) -> None:
    scenario = load_scenario('vibration_2mm_1hz')
    simulator = Simulator(scenario)
    result = write_simulated_bag(simulator, tmp_path / 'sim', num_frames=2, truth=False,
                                 frame_id='radar_front')
    assert result.frames == 2 and set(result.message_counts) == {TOPIC_FRAMES, TOPIC_CONFIG}
    with BagReader(tmp_path / 'sim') as reader:
        image = next(m for _, _, _, m in reader.messages([TOPIC_FRAMES]))
    assert image.encoding == ('32FC2' if simulator.config.complex_samples else '32FC1')
    assert image.header.frame_id == 'radar_front'
    with pytest.raises(BagError, match='no ground truth'):
        list(read_truth(tmp_path / 'sim'))


def test_simulate_command_errors(tmp_path: Path, capsys) -> None:
    out = tmp_path / 'sim'
    out.mkdir()
    assert main(['simulate', 'table2_two_targets', '--out', str(out), '--quiet']) == 2
    assert 'does not exist yet' in capsys.readouterr().err
    assert main(['simulate', 'no_such_scenario', '--out', str(tmp_path / 'x')]) == 2
    assert 'scenario' in capsys.readouterr().err
    assert not (tmp_path / 'x').exists() and not (tmp_path / 'x.partial').exists()
    with pytest.raises(SystemExit):
        main(['simulate', 'table2_two_targets', '--out', str(tmp_path / 'y'), '--frames', '0'])


def test_incomplete_truth_is_reported(tmp_path: Path) -> None:
    simulator = Simulator(load_scenario('table2_two_targets'))
    truth = simulator.truth(0)
    with BagWriter(tmp_path / 'bag') as bag:
        bag.write_message(TOPIC_TRUTH_TARGETS, messages.POINTCLOUD2, truth.stamp_ns,
                          messages.pointcloud_message(truth_targets(truth), truth.stamp_ns))
        bag.write_message(TOPIC_TRUTH_CHIRP_RANGES, messages.FLOAT64_MULTI_ARRAY, 0,
                          messages.float64_array_message(truth.chirp_ranges_m))
        bag.write_message(TOPIC_TRUTH_TARGETS, messages.POINTCLOUD2, 10,
                          messages.pointcloud_message(truth_targets(truth), 10))
    with pytest.raises(BagError, match=r'truth of frame 1 is incomplete.*chirp_ranges'):
        list(read_truth(tmp_path / 'bag'))
