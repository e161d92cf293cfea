"""Board presets (TI antenna layouts): the derivation from TI's notation, and a simulated target
at a known azimuth and elevation coming out there through the board's array geometry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fmcw_radar.core.array_geometry import steering_vectors
from fmcw_radar.core.config import ConfigError, load_radar_config
from fmcw_radar.core.config.boards import BOARDS, apply_board, correct_rx_signs, get_board
from fmcw_radar.core.simulation import Simulator
from fmcw_radar.core.simulation.scenario import scenario_from_document

AZIMUTHS = np.deg2rad(np.arange(-60.0, 60.01, 0.5))
ELEVATIONS = np.deg2rad(np.arange(-40.0, 40.01, 0.5))


def board_config(name: str):
    """The 60 GHz preset profile (77 GHz for the 1843 boards) with the board's layout."""
    config = load_radar_config('iwr6843_60ghz')
    if '1843' in name:
        profile = dataclasses.replace(config.profile, start_frequency_hz=77.0e9)
        config = dataclasses.replace(config, profile=profile)
    return apply_board(config, name)


def estimate_direction(config, samples: np.ndarray) -> tuple[float, float]:
    """Bartlett (delay-and-sum) peak over an azimuth x elevation grid at the target's range bin."""
    spectrum = np.fft.fft(samples, axis=-1)
    range_bin = int(np.argmax(np.abs(spectrum).mean(axis=(0, 1))))
    snapshot = spectrum[:, :, range_bin]                       # (chirps, channels)
    covariance = snapshot.T @ snapshot.conj() / snapshot.shape[0]
    steering = steering_vectors(config.virtual_positions_m, config.wavelength_m,
                                AZIMUTHS[:, None], ELEVATIONS[None, :])
    power = np.einsum('ael,lm,aem->ae', steering.conj(), covariance, steering).real
    azimuth_index, elevation_index = np.unravel_index(np.argmax(power), power.shape)
    return float(AZIMUTHS[azimuth_index]), float(ELEVATIONS[elevation_index])


def simulate(config, azimuth_deg: float, elevation_deg: float, seed: int = 1) -> np.ndarray:
    scenario = scenario_from_document({
        'radar': 'iwr6843_60ghz', 'num_frames': 1, 'seed': seed, 'noise': {'snr_db': 20.0},
        'targets': [{'range_m': 3.0, 'azimuth_deg': azimuth_deg,
                     'elevation_deg': elevation_deg, 'velocity_mps': 0.0}]})
    return Simulator(scenario, config).frame(0).samples


@pytest.mark.parametrize('name', sorted(BOARDS))
def test_every_board_is_a_separable_tx_plus_rx_array(name: str) -> None:
    board = get_board(name)
    assert board.is_separable()
    config = board_config(name)
    assert config.num_tx == 3 and config.num_rx == 4
    # The configuration's virtual elements are TI's antGeometry (half wavelengths), REP 103 signs.
    virtual = config.virtual_positions_m / config.wavelength_m
    ti_azimuth = np.asarray(board.ant_geometry0, float) * 0.5
    ti_elevation = np.asarray(board.ant_geometry1, float) * 0.5
    np.testing.assert_allclose(virtual[:, 1] - virtual[0, 1], -(ti_azimuth - ti_azimuth[0]))
    np.testing.assert_allclose(virtual[:, 2] - virtual[0, 2], ti_elevation - ti_elevation[0])


def test_isk_board_matches_the_isk_preset_and_aop_is_two_dimensional() -> None:
    isk = get_board('IWR6843ISK')
    preset = load_radar_config('iwr6843_60ghz')
    preset_tx = np.asarray(preset.antenna.tx_positions).reshape(-1, 3)
    # The preset lists TX by its own index: (TX1, TX3, TX2) physically.
    np.testing.assert_allclose(isk.tx_positions()[[0, 2, 1]], preset_tx)
    rx = isk.rx_positions()
    np.testing.assert_allclose(rx[:, 1], np.asarray(preset.antenna.rx_positions)[1::3])
    aop = get_board('iwr6843aop').antenna()
    aop_rx = np.asarray(aop.rx_positions).reshape(-1, 3)
    assert len(set(aop_rx[:, 1])) == 2 and len(set(aop_rx[:, 2])) == 2    # a 2 x 2 RX block
    virtual = board_config('iwr6843aop').virtual_positions_m
    assert len({tuple(np.round(p, 6)) for p in virtual}) == 12
    assert len(set(np.round(virtual[:, 2], 6))) == 4                        # four rows


@pytest.mark.parametrize('name', sorted(BOARDS))
@pytest.mark.parametrize('azimuth_deg, elevation_deg', [(20.0, 10.0), (-35.0, -5.0)])
def test_simulated_target_comes_out_at_its_direction(name: str, azimuth_deg: float,
                                                     elevation_deg: float) -> None:
    config = board_config(name)
    samples = simulate(config, azimuth_deg, elevation_deg)
    # The board's polarity quirk (AOP: RX2 and RX4 negated) as the hardware delivers it,
    # then undone the way the importer / live source does.
    board = get_board(name)
    raw = samples * np.tile(board.rx_signs(), config.num_tx)[None, :, None]
    corrected = correct_rx_signs(raw, name, config.num_tx)
    azimuth, elevation = estimate_direction(config, corrected)
    assert np.rad2deg(azimuth) == pytest.approx(azimuth_deg, abs=1.0)
    assert np.rad2deg(elevation) == pytest.approx(elevation_deg, abs=1.5)


def test_aop_without_the_polarity_correction_points_elsewhere() -> None:
    config = board_config('iwr6843aop')
    samples = simulate(config, 20.0, 10.0)
    raw = samples * np.tile(get_board('iwr6843aop').rx_signs(), 3)[None, :, None]
    azimuth, elevation = estimate_direction(config, raw)
    assert abs(np.rad2deg(azimuth) - 20.0) > 5.0 or abs(np.rad2deg(elevation) - 10.0) > 5.0


def test_apply_board_subsets_and_errors() -> None:
    config = load_radar_config('iwr6843_60ghz')
    two_rx = apply_board(dataclasses.replace(config, antenna=dataclasses.replace(
        config.antenna, rx_positions=config.antenna.rx_positions[:6])), 'iwr6843isk',
        rx_antennas=(0, 3))
    rx = np.asarray(two_rx.antenna.rx_positions).reshape(-1, 3)
    np.testing.assert_allclose(rx[:, 1], [0.0, 1.5])
    assert two_rx.profile == config.profile
    with pytest.raises(ConfigError, match='board.*iwr6843isk'):
        get_board('iwr9999')
    with pytest.raises(ConfigError, match='rx_antennas'):
        apply_board(config, 'iwr6843aop', rx_antennas=(0, 4))
