"""Range processing: window, FFT size, clutter removal, non-coherent integration (eq 7-10)."""

from __future__ import annotations

import numpy as np
import pytest

from fmcw_radar.core.config import load_radar_config
from fmcw_radar.core.imaging.range_processing import (
    bin_ranges_m,
    integrate_noncoherent,
    parabolic_offset,
    range_fft,
    range_window,
    remove_static_clutter,
)
from fmcw_radar.core.simulation import Noise, Scenario, Simulator, Target

# Numpy warnings (overflow, invalid, divide) from the imaging code fail the test (issue 12).
pytestmark = pytest.mark.filterwarnings('error::RuntimeWarning')


@pytest.fixture(scope='module')
def config():
    return load_radar_config('iwr6843_60ghz')


def test_target_lands_in_its_range_bin(config) -> None:
    scenario = Scenario(radar='iwr6843_60ghz', num_frames=1, seed=0, noise=Noise(snr_db=20.0),
                        targets=(Target(range_m=5.05, velocity_mps=1.0),))
    samples = Simulator(scenario).frame(0).samples
    spectrum = range_fft(samples, range_window('hann', 96), 96, True)
    profile = integrate_noncoherent(remove_static_clutter(spectrum), 'log')
    assert int(np.argmax(profile)) == 60  # paper Table 2: bin 60
    assert bin_ranges_m(config, 96, 96)[60] == pytest.approx(5.05, abs=0.01)
    # Eq 9: D = 10 lg((sum |x|)^2).
    expected = 10 * np.log10(np.abs(remove_static_clutter(spectrum)).sum(axis=(0, 1)) ** 2)
    assert profile == pytest.approx(expected, rel=1e-5)


def test_zero_padding_scales_bins_by_n_over_k(config) -> None:
    ranges = bin_ranges_m(config, 384, 384)
    assert ranges[240] == pytest.approx(bin_ranges_m(config, 96, 96)[60])


def test_clutter_removal_cancels_static_and_keeps_moving(config) -> None:
    scenario = Scenario(radar='iwr6843_60ghz', num_frames=1, seed=0,
                        targets=(Target(range_m=2.0), Target(range_m=4.0, velocity_mps=1.5)))
    samples = Simulator(scenario).frame(0).samples
    spectrum = range_fft(samples, range_window('rectangular', 96), 96, True)
    power = integrate_noncoherent(remove_static_clutter(spectrum), 'square_law')
    static_bin, moving_bin = (int(round(r / config.range_resolution_m)) for r in (2.0, 4.0))
    # What is left at the static bin is the moving target's rectangular-window leakage.
    assert power[static_bin] < 1e-3 * power[moving_bin]
    kept = integrate_noncoherent(spectrum, 'square_law')
    assert kept[static_bin] > 1e3 * power[static_bin]  # switched off: the wall stays


def test_real_samples_keep_the_positive_half() -> None:
    samples = np.cos(2 * np.pi * 10 * np.arange(64) / 64).astype(np.float32)[None, None, :]
    spectrum = range_fft(samples, range_window('rectangular', 64), 64, False)
    assert spectrum.shape == (1, 1, 32)
    assert int(np.argmax(np.abs(spectrum[0, 0]))) == 10


def test_parabolic_offset_refines_a_peak() -> None:
    x = np.arange(10.0)
    curve = -((x - 4.3) ** 2)
    assert parabolic_offset(curve[3], curve[4], curve[5]) == pytest.approx(0.3)


def test_unknown_window_is_rejected() -> None:
    with pytest.raises(ValueError, match='unknown window'):
        range_window('kaiser', 8)
