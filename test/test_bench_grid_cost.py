"""The grid-cost benchmark's model and its compiled SAMV (numba, benchmark-only: skipped
without it)."""

from __future__ import annotations

import numpy as np
import pytest

from bench import compiled_samv
from bench.bench_grid_cost import fixed_for_ratio, ratio_bound
from fmcw_radar.core.array_geometry import steering_vectors
from fmcw_radar.core.config import load_radar_config
from fmcw_radar.core.imaging.estimators import Samv
from fmcw_radar.core.imaging.estimators.features import coarray_features

COARSE, FINE, DENSE = (114, 15), (532, 20), (9234, 20)


def test_ratio_bound_is_the_point_iteration_ratio_without_fixed_cost():
    assert ratio_bound(0.0, 1e-8, COARSE, FINE, DENSE) == pytest.approx(
        9234 * 20 / (114 * 15 + 532 * 20))
    # A pure fixed cost: the ratio of iteration counts.
    assert ratio_bound(1e-6, 0.0, COARSE, FINE, DENSE) == pytest.approx(20 / 35)


def test_fixed_for_ratio_inverts_ratio_bound():
    per_point = 7e-9
    fixed = fixed_for_ratio(10.0, per_point, COARSE, FINE, DENSE)
    assert fixed > 0
    assert ratio_bound(fixed, per_point, COARSE, FINE, DENSE) == pytest.approx(10.0)
    # Beyond the point-iteration ratio no fixed cost is small enough.
    assert fixed_for_ratio(20.0, per_point, COARSE, FINE, DENSE) < 0


@pytest.mark.skipif(not compiled_samv.AVAILABLE, reason='numba not installed (bench only)')
def test_compiled_samv2_matches_numpy_samv2():
    config = load_radar_config('iwr6843_60ghz')
    positions = np.asarray(config.virtual_positions_m)
    wavelength = config.wavelength_m
    rng = np.random.default_rng(3)
    azimuth = np.deg2rad(np.linspace(-30, 30, 61))
    elevation = np.deg2rad(np.linspace(-10, 10, 9))
    grid_azimuth, grid_elevation = np.meshgrid(azimuth, elevation)
    dictionary = steering_vectors(positions, wavelength, grid_azimuth.ravel(),
                                  grid_elevation.ravel()).astype(np.complex64)
    sources = steering_vectors(positions, wavelength, np.deg2rad([-12.0, 7.0]),
                               np.deg2rad([2.0, -4.0]))  # (2, L)
    snapshots = 96
    amplitudes = (rng.standard_normal((2, snapshots)) + 1j * rng.standard_normal((2, snapshots)))
    noise = 0.1 * (rng.standard_normal((len(positions), snapshots))
                   + 1j * rng.standard_normal((len(positions), snapshots)))
    samples = sources.T @ amplitudes + noise
    covariances = (samples @ samples.conj().T / snapshots)[None].astype(np.complex64)
    maps = coarray_features(positions)
    features = maps.grid(dictionary)
    for relaxation in (1.0, 2.0):
        estimator = Samv(variant=2, iterations=20, relaxation=relaxation)
        reference = estimator.estimate(covariances, dictionary, (maps, features))
        power, noise_power = compiled_samv.CompiledSamv2(estimator, maps).power(
            covariances, dictionary, features)
        assert np.max(np.abs(power - reference.power)) <= 0.02 * reference.power.max()
        assert noise_power == pytest.approx(reference.noise_power, rel=1e-2)
        strongest = np.sort(np.argsort(reference.power[0])[-2:])
        assert np.array_equal(np.sort(np.argsort(power[0])[-2:]), strongest)
