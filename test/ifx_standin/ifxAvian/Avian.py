# ruff: noqa: N815, N999 -- the names are the SDK's
"""Stand-in of ``ifxAvian.Avian`` (older Radar SDKs): ``Device``, ``DeviceConfig``, errors.

The device delegates to the ``ifxradarsdk`` stand-in (same signal, faults and ``state``); only
the API differs: ``set_config(DeviceConfig(...))`` and ``get_next_frame`` returning one array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ifxradarsdk.common.exceptions import (  # noqa: F401 -- re-exported like the SDK's
    ErrorFifoOverflow,
    ErrorNoDevice,
    ErrorRfOutOfRange,
    ErrorTimeout,
    GeneralError,
)
from ifxradarsdk.fmcw import DeviceFmcw, state  # noqa: F401 -- state: the tests' handle
from ifxradarsdk.fmcw.types import FmcwSequenceChirp, FmcwSimpleSequenceConfig


def get_version() -> str:
    return '3.3.1+standin'


@dataclass
class DeviceConfig:
    sample_rate_Hz: float = 1e6
    rx_mask: int = 7
    tx_mask: int = 1
    tx_power_level: int = 31
    if_gain_dB: int = 33
    start_frequency_Hz: float = 60e9
    end_frequency_Hz: float = 61.5e9
    num_samples_per_chirp: int = 64
    num_chirps_per_frame: int = 32
    chirp_repetition_time_s: float = 0.0005
    frame_repetition_time_s: float = 0.1
    hp_cutoff_Hz: int = 80_000
    aaf_cutoff_Hz: int = 500_000
    mimo_mode: str = 'off'


class Device:
    def __init__(self, uuid: str | None = None, port: str | None = None) -> None:
        self._device = DeviceFmcw(uuid=uuid, port=port)

    def set_config(self, config: DeviceConfig) -> None:
        if config.mimo_mode != 'off':
            raise ErrorRfOutOfRange('stand-in plays one TX only')
        chirp = FmcwSequenceChirp(
            start_frequency_Hz=config.start_frequency_Hz,
            end_frequency_Hz=config.end_frequency_Hz, sample_rate_Hz=config.sample_rate_Hz,
            num_samples=config.num_samples_per_chirp, rx_mask=config.rx_mask,
            tx_mask=config.tx_mask, tx_power_level=config.tx_power_level,
            lp_cutoff_Hz=config.aaf_cutoff_Hz, hp_cutoff_Hz=config.hp_cutoff_Hz,
            if_gain_dB=config.if_gain_dB)
        sequence = FmcwSimpleSequenceConfig(
            frame_repetition_time_s=config.frame_repetition_time_s,
            chirp_repetition_time_s=config.chirp_repetition_time_s,
            num_chirps=config.num_chirps_per_frame, tdm_mimo=False, chirp=chirp)
        self._device.set_acquisition_sequence(DeviceFmcw.create_simple_sequence(sequence))

    def get_next_frame(self, timeout_ms: int | None = None) -> np.ndarray:
        return self._device.get_next_frame(timeout_ms)[0]

    def stop_acquisition(self) -> None:
        self._device.stop_acquisition()

    def __enter__(self) -> Device:
        return self

    def __exit__(self, *exc: object) -> None:
        self._device.__exit__()
