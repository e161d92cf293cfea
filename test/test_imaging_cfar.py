"""CFAR: closed-form thresholds, Monte Carlo false-alarm rates, edges, openradar's examples."""

from __future__ import annotations

import numpy as np
import pytest

from fmcw_radar.core.imaging.cfar import (
    Cfar,
    alpha_for_pfa,
    calibrate_integrated_square_law,
    calibrate_log_offsets,
    integrated_log_noise,
    pfa_cago,
    pfa_caso,
    reduced_2d_cfar,
)

# Numpy warnings (overflow, invalid, divide) from the imaging code fail the test (issue 12).
pytestmark = pytest.mark.filterwarnings('error::RuntimeWarning')


def test_closed_form_thresholds_match_the_reference_example() -> None:
    # REFERENCE C: N = 16 (8 per side), Pfa = 1e-4.
    assert alpha_for_pfa('ca', 8, 1e-4) == pytest.approx(12.45, abs=0.01)
    assert alpha_for_pfa('caso', 8, 1e-4) == pytest.approx(19.56, abs=0.01)
    assert alpha_for_pfa('cago', 8, 1e-4) == pytest.approx(10.87, abs=0.01)
    assert pfa_caso(alpha_for_pfa('caso', 8, 1e-4), 8) == pytest.approx(1e-4, rel=1e-9)
    assert pfa_cago(alpha_for_pfa('cago', 8, 1e-4), 8) == pytest.approx(1e-4, rel=1e-9)


@pytest.mark.parametrize('kind', ['ca', 'caso', 'cago', 'os'])
def test_false_alarm_rate_on_a_million_noise_cells(kind: str) -> None:
    """Square-law (exponential) noise, 10^6 cells, requested 1e-3: within +-20 %."""
    rng = np.random.default_rng(7)
    noise = rng.exponential(size=(1000, 1000))
    detector = Cfar.from_pfa(kind, guard=2, train=8, pfa=1e-3)
    detections, _ = detector.detect(noise, axis=-1)
    rate = detections.mean()
    assert 0.8e-3 <= rate <= 1.2e-3, f'{kind}: measured Pfa {rate:.3g}'


def test_edges_use_one_sided_windows_without_zero_padding() -> None:
    rng = np.random.default_rng(8)
    noise = rng.exponential(size=(4000, 64))
    detector = Cfar.from_pfa('caso', guard=2, train=8, pfa=1e-2)
    detections, threshold = detector.detect(noise, axis=-1)
    # Edge cells (one window cut) hold their false-alarm rate too: no zero-padding bias.
    edge_rate = detections[:, :10].mean()
    assert 0.7e-2 <= edge_rate <= 1.3e-2
    # Cell 0's threshold is alpha_1 x the mean of cells 3..10 exactly.
    alpha_one = alpha_for_pfa('caso', 8, 1e-2, sides=1)
    assert threshold[:, 0] == pytest.approx(alpha_one * noise[:, 3:11].mean(axis=1))


def test_partial_windows_fall_back_to_ca_over_the_cells_there_are() -> None:
    values = np.array([1.0, 2.0, 30.0, 2.0, 1.0])
    detector = Cfar.from_pfa('caso', guard=0, train=4, pfa=1e-2)
    detections, threshold = detector.detect(values)
    assert np.all(np.isfinite(threshold))
    assert detections.tolist() == [False, False, True, False, False]


def test_openradar_documented_caso_example() -> None:
    """openradar mmwave.dsp.cfar.caso / caso_ docstring, non-wrapping ('constant') mode.

    signal [41, 76, 95, 28, 25, 53, 10, 93, 54, 85], l_bound=20, guard_len=1, noise_len=3:
    thresholds (as int) [69, 55, 49, 72, 72, 86, 69, 55, 49, 72] and detections
    [F, T, T, F, F, F, F, T, T, T]. openradar uses the right window for the first
    guard + noise cells and the left one for the last: our one-sided edge rule.
    """
    signal = np.array([41, 76, 95, 28, 25, 53, 10, 93, 54, 85], dtype=float)
    detector = Cfar.log_offset('caso', guard=1, train=3, offset_db=20.0)
    detections, threshold = detector.detect(signal)
    assert threshold.astype(int).tolist() == [69, 55, 49, 72, 72, 86, 69, 55, 49, 72]
    assert detections.tolist() == [False, True, True, False, False, False, False, True, True,
                                   True]


def test_log_detector_offset_is_calibrated_for_its_pfa() -> None:
    """The eq-9 log detector (20 lg of a sum over L M looks) with its calibrated offset."""
    looks = 12 * 96
    two_sided, _ = calibrate_log_offsets('caso', 8, 1e-3, looks)
    rng = np.random.default_rng(11)
    profile = integrated_log_noise(rng, (2000, 500), looks)
    detector = Cfar.log_offset('caso', guard=0, train=8, offset_db=two_sided)
    rate = detector.detect(profile, axis=-1)[0][:, 8:-8].mean()
    assert 0.8e-3 <= rate <= 1.2e-3
    # The integrated log statistic is narrow: the offset is a fraction of a dB, which is why
    # the pipeline also applies range_cfar_min_offset_db.
    assert 0.1 < two_sided < 1.0


def test_integrated_square_law_calibration_reduces_to_closed_forms() -> None:
    assert calibrate_integrated_square_law('caso', 8, 1e-3, 1)[0] == pytest.approx(
        alpha_for_pfa('caso', 8, 1e-3))
    # With many looks the noise is far less spread: a much smaller scale suffices.
    assert calibrate_integrated_square_law('caso', 8, 1e-3, 64)[0] < 2.0


def test_reduced_2d_cfar_finds_a_peak_and_its_split_neighbour() -> None:
    spectrum = np.full((6, 19), -40.0)
    spectrum[2, 9] = 0.0
    spectrum[2, 10] = -2.0  # a source between two cells lights both
    detector = Cfar.log_offset('caso', guard=0, train=2, offset_db=3.0)
    detected = reduced_2d_cfar(spectrum[None], detector, detector)[0]
    assert set(zip(*np.nonzero(detected), strict=True)) == {(2, 9), (2, 10)}


def test_unknown_kind_is_rejected() -> None:
    with pytest.raises(ValueError, match='unknown CFAR kind'):
        Cfar.log_offset('median', 1, 2, 3.0)


@pytest.mark.parametrize('kind', ['ca', 'caso', 'cago', 'os'])
@pytest.mark.parametrize('domain', ['log', 'linear'])
def test_small_array_detector_matches_the_general_one(kind, domain) -> None:
    """``detect_small`` (window-mean operators) = ``detect`` (cumulative sums), edges,
    partial windows and cells without training cells included, along either axis."""
    rng = np.random.default_rng(11)
    for guard, train, size in ((0, 2, 6), (0, 2, 19), (1, 3, 5), (2, 4, 3), (0, 1, 2)):
        if domain == 'log':
            detector = Cfar.log_offset(kind, guard, train, 3.0, 4.0)
            values = 10 * np.log10(rng.exponential(size=(4, size + 1, size)))
        else:
            detector = Cfar.from_pfa(kind, guard, train, 1e-2)
            values = rng.exponential(size=(4, size + 1, size))
        values[:, 1, 1] += 30.0  # a target among the noise
        for axis in (-1, -2):
            expected, _ = detector.detect(values, axis=axis)
            assert np.array_equal(detector.detect_small(values, axis=axis), expected), (
                guard, train, size, axis)
