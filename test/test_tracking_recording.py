"""ETBF tracker on the shared Infineon BGT60TR13C recording (a person breathing, 3 RX).

No ground truth comes with the recording, so the test checks what must hold for a breathing
person: the tracker picks a range bin on its own (0.2-0.5 m in front of the radar), every
receiver shows a periodic displacement at a breathing rate with a chest-sized amplitude, and
the three receivers, which see the same chest, agree.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fmcw_radar.core.io.importers.ifx import load_ifx_recording
from fmcw_radar.core.tracking import Tracker, TrackingParams

#: The defaults on every receiver. A person's trajectory is a spiral (the reflection changes
#: with the breathing): the ellipse residual runs at 0.2-0.6 (max_ellipse_residual 0.7) and
#: fluctuates, so a fit is kept until its residual triples (refit_residual_growth 3; refits of
#: a spiral add alignment noise and can slip a cycle: measured receiver correlations with a
#: growth of 1.5 -> 0.89-0.99, 2.0 -> one slip on RX3, 2.5-10 -> 0.99).
PERSON = TrackingParams(channels=())


def _dominant_frequency(times: np.ndarray, values: np.ndarray) -> tuple[float, float]:
    """Peak frequency (Hz) of a detrended series and the share of power in its main lobe."""
    step = 0.05
    grid = np.arange(times[0], times[-1], step)
    series = np.interp(grid, times, values)
    series = series - np.polyval(np.polyfit(grid, series, 1), grid)
    # Zero-padded 8 times: the share does not depend on where the peak falls between bins.
    size = 8 * series.size
    power = np.abs(np.fft.rfft(series * np.hanning(series.size), size)) ** 2
    frequency = np.fft.rfftfreq(size, step)
    band = (frequency >= 0.05) & (frequency <= 2.0)
    peak = float(frequency[band][np.argmax(power[band])])
    # The Hann window's main lobe: +-2 frequency resolutions of the series.
    near = band & (np.abs(frequency - peak) <= 2 / (grid[-1] - grid[0]))
    return peak, float(power[near].sum() / power[band].sum())


@pytest.fixture(scope='module')
def tracked(shared_data: Path) -> tuple[Tracker, dict[int, tuple[np.ndarray, np.ndarray]]]:
    config, frames = load_ifx_recording(shared_data / 'ifx_bgt60tr13c_breathing')
    tracker = Tracker(config, PERSON)
    series: dict[int, tuple[list, list, list]] = {}
    for frame in frames:
        for output in tracker.update(frame):
            assert output.track_id == 0
            times, values, segments = series.setdefault(output.channel, ([], [], []))
            times.append(output.times_s)
            values.append(output.displacement_m)
            segments.append(np.full(output.times_s.size, output.segment))
    return tracker, {channel: (np.concatenate(t), np.concatenate(v), np.concatenate(k))
                     for channel, (t, v, k) in series.items()}


def _longest_segment(segments: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Mask of the valid samples of the segment with the most of them."""
    counts = np.bincount(segments[valid])
    return valid & (segments == int(np.argmax(counts)))


def test_recording_finds_the_person_on_its_own(tracked) -> None:
    tracker, series = tracked
    assert sorted(series) == [0, 1, 2]                      # every receiver reports
    (candidate,) = tracker.candidates
    person_range = candidate.fractional_bin / (2 * tracker.config.bandwidth_hz / 299_792_458.0)
    assert 0.2 < person_range < 0.5
    assert abs(candidate.bin - candidate.fractional_bin) <= 1.5   # the peak or a neighbour
    assert candidate.snr_db > 20


def test_recording_breathing_is_periodic_on_each_receiver(tracked) -> None:
    _, series = tracked
    for times, displacement, segments in series.values():
        valid = np.isfinite(displacement)
        assert valid.mean() > 0.8
        # Each segment has its own origin: look at the longest (most of the recording).
        valid = _longest_segment(segments, valid)
        assert np.ptp(times[valid]) > 8.0
        frequency, share = _dominant_frequency(times[valid], displacement[valid])
        assert 0.1 <= frequency <= 0.5                     # 6 to 30 breaths a minute
        assert share > 0.6                                 # one clear rhythm
        swing = np.ptp(displacement[valid])
        assert 1e-3 < swing < 20e-3                        # chest motion: millimetres


def test_recording_receivers_agree(tracked) -> None:
    """Within segments the receivers see the same motion. Compared on the longest stretch
    in which every receiver stays in one segment (each has its own origin there)."""
    _, series = tracked
    valid = np.all([np.isfinite(values) for _, values, _ in series.values()], axis=0)
    assert valid.mean() > 0.8
    times = next(iter(series.values()))[0]
    labels = np.stack([segments for _, _, segments in series.values()], axis=1)
    change = np.r_[True, np.any(labels[1:] != labels[:-1], axis=1) | ~valid[1:] | ~valid[:-1]]
    run = np.cumsum(change)
    counts = np.bincount(run[valid])
    longest = valid & (run == int(np.argmax(counts)))
    assert np.ptp(times[longest]) > 8.0
    stacked = np.stack([values[longest] for _, values, _ in series.values()])
    correlation = np.corrcoef(stacked)[np.triu_indices(3, 1)]
    assert np.all(correlation > 0.9), f'receiver correlations {np.round(correlation, 3)}'
