"""Invalid-track reasons name the failed test, its measured value, its limit and the side;
summaries count frames per test with the spread of the measured values."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fmcw_radar.core.io.simulated import write_simulated_bag
from fmcw_radar.core.offline.process import ProcessOptions, process_bag
from fmcw_radar.core.simulation import Noise, Scenario, Simulator, Target
from fmcw_radar.core.tracking import Tracker, TrackingParams
from fmcw_radar.core.tracking.reasons import InvalidReason, ReasonTally, above, below


def test_reason_text_states_test_value_limit_and_side() -> None:
    # The observed misleading text read "sagitta 100 noise widths (need ... 100)" for a
    # value just below the limit; now the value is told apart from the limit, and the side
    # is said.
    reason = below('arc sagitta', 99.996, 100.0, 'noise widths', 'arc 5.71 rad')
    assert str(reason) == ('arc sagitta 99.996 noise widths below the minimum 100 noise widths '
                           '(arc 5.71 rad)')
    assert below('arc sagitta', 100.0, 100.0) is None
    assert str(above('ellipse residual', 0.8123, 0.7)) == \
        'ellipse residual 0.8123 above the maximum 0.7'
    assert below('trajectory SNR', float('nan'), 12.0, 'dB') is not None   # NaN never passes
    assert str(InvalidReason('ellipse fit', detail='fewer than 16 points')) == \
        'ellipse fit: fewer than 16 points'


def test_tally_counts_per_test_with_min_median_max() -> None:
    tally = ReasonTally()
    for value in (3.0, 9.0, 5.0, 7.0):
        tally.add(below('trajectory SNR', value, 12.0, 'dB'))
    tally.add(above('ellipse residual', 0.9, 0.7))
    rows = tally.summaries()
    assert [row.test for row in rows] == ['trajectory SNR', 'ellipse residual']
    snr = rows[0]
    assert (snr.count, snr.minimum, snr.median, snr.maximum) == (4, 3.0, 6.0, 9.0)
    assert tally.frames == 5
    assert str(snr) == ('4 x trajectory SNR below the minimum 12 dB (min 3, median 6, max 9 '
                        'dB)')


def test_tracker_reasons_carry_the_measured_value() -> None:
    scenario = Scenario(radar='bgt24_24ghz', duration_s=3.0, seed=3,
                        noise=Noise(power_dbw=-20.0), targets=(Target(range_m=1.5),))
    sim = Simulator(scenario)
    tracker = Tracker(sim.config, TrackingParams(initial_ranges_m=(1.5,)))
    failures = [output.failure for index in range(sim.num_frames)
                for output in tracker.update(sim.frame(index))]
    assert failures and all(f is not None for f in failures)
    for failure in failures:
        assert failure.side in ('below', 'above') or failure.test == 'ellipse fit'
        if failure.side == 'below':
            assert not failure.value >= failure.limit
        elif failure.side == 'above':
            assert not failure.value <= failure.limit


def test_process_summary_counts_reasons_with_their_spread(tmp_path: Path) -> None:
    scenario = Scenario(radar='bgt24_24ghz', duration_s=6.0, seed=5,
                        noise=Noise(power_dbw=-20.0), targets=(Target(range_m=1.5),))
    write_simulated_bag(Simulator(scenario), tmp_path / 'raw')
    summary = process_bag(tmp_path / 'raw', tmp_path / 'out',
                          options=ProcessOptions(track=True, progress=False))
    stats = summary.tracks[0]
    rows = stats.reasons.summaries()
    assert sum(row.count for row in rows) == stats.invalid_frames > 5
    row = rows[0]
    assert row.test == 'motion SNR' and row.side == 'below' and row.limit == 12.0
    assert row.minimum <= row.median <= row.maximum < 12.0
    assert np.isfinite([row.minimum, row.median, row.maximum]).all()
    assert f'{stats.invalid_frames} invalid frames: {row.count} x motion SNR below the ' \
           'minimum 12 dB (min ' in summary.table()
