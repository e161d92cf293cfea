# ruff: noqa: N815 -- the field names are the SDK's (its ctypes structures), not ours
"""Stand-in of ``ifxradarsdk.fmcw.types`` (the real ones are ctypes structures with these
fields, built with keyword arguments)."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class FmcwSequenceChirp:
    start_frequency_Hz: float = 58.5e9
    end_frequency_Hz: float = 62.5e9
    sample_rate_Hz: float = 2e6
    num_samples: int = 128
    rx_mask: int = 7
    tx_mask: int = 1
    tx_power_level: int = 31
    lp_cutoff_Hz: int = 500_000
    hp_cutoff_Hz: int = 80_000
    if_gain_dB: int = 33


@dataclass
class FmcwSimpleSequenceConfig:
    frame_repetition_time_s: float = 0.1
    chirp_repetition_time_s: float = 0.0005
    num_chirps: int = 32
    tdm_mimo: bool = False
    chirp: FmcwSequenceChirp = field(default_factory=FmcwSequenceChirp)


@dataclass
class FmcwSequenceElement:
    """The first element of a sequence (the real one is a linked list of loops and chirps)."""

    config: FmcwSimpleSequenceConfig
