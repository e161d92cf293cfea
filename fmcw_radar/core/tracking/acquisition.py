"""Automatic selection of the tracked bins: collect ``acquisition_s`` of range spectra, then
pick the moving objects (:func:`~fmcw_radar.core.tracking.bin_selection.select_candidates`).

The acquisition window becomes the selected tracks' history (their first chirp is the track's
start). While no moving object is found the window slides on, and every frame gets a reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcw_radar.core.config.radar import RadarConfig
from fmcw_radar.core.tracking.bin_selection import Candidate, motion_snr, select_candidates
from fmcw_radar.core.tracking.params import TrackingParams
from fmcw_radar.core.tracking.reasons import InvalidReason
from fmcw_radar.core.tracking.single_bin_dft import window_weights


@dataclass(frozen=True)
class AcquisitionResult:
    """The end of one acquisition window.

    Attributes
    ----------
    candidates : list of Candidate
        Selected objects, strongest first; empty when none was found.
    reason : InvalidReason or None
        Why none was found (None when candidates were).
    times : ndarray, shape (M, C)
        Chirp times of the window per tracked channel (s).
    spectra : ndarray of complex, shape (M, C, K)
        Windowed, DFT-normalised range spectra of the window.
    """

    candidates: list[Candidate]
    reason: InvalidReason | None
    times: np.ndarray
    spectra: np.ndarray

    def columns(self, channel_index: int, bin_index: int) -> np.ndarray:
        """History of bins ``bin_index - 1 .. + 1`` on one channel, (M, 3) complex (NaN out
        of range)."""
        spectra = self.spectra
        return np.stack([spectra[:, channel_index, j] if 0 <= j < spectra.shape[2] else
                         np.full(spectra.shape[0], np.nan)
                         for j in (bin_index - 1, bin_index, bin_index + 1)],
                        axis=1).astype(complex)


class Acquisition:
    """The sliding acquisition window of automatic bin selection.

    Parameters
    ----------
    config : RadarConfig
    params : TrackingParams
    channels : tuple of int
        Tracked virtual channels.
    """

    def __init__(self, config: RadarConfig, params: TrackingParams,
                 channels: tuple[int, ...]) -> None:
        self.config, self.params, self.channels = config, params, channels
        self._times: list[np.ndarray] = []      # per frame (chirps, channels)
        self._spectra: list[np.ndarray] = []    # per frame (chirps, channels, bins)
        self.frames_seen = 0

    def spectra(self, samples: np.ndarray) -> np.ndarray:
        """Windowed range spectra of the tracked channels, (M, C, K), DFT-normalised."""
        values = samples[:, list(self.channels), :]
        weights = window_weights(self.params.window, self.config.samples_per_chirp)
        if self.config.complex_samples:
            return np.fft.fft(values * weights, axis=-1) / values.shape[-1]
        return np.fft.rfft(values * weights, axis=-1) / values.shape[-1]

    def add(self, samples: np.ndarray, times: np.ndarray,
            saturation: np.ndarray) -> AcquisitionResult | None:
        """Add one frame; the selection once the window is full (None before).

        Parameters
        ----------
        samples : ndarray, shape config.frame_shape
        times : ndarray, shape (M, C)
            Chirp times per tracked channel (s).
        saturation : ndarray, shape (C,)
            Share of each tracked channel's samples at the ADC rails.
        """
        p = self.params
        self.frames_seen += 1
        self._times.append(times)
        self._spectra.append(self.spectra(samples).astype(np.complex64))
        span = self._times[-1][-1, 0] - self._times[0][0, 0]
        if span < p.acquisition_s - 0.5 * self.config.frame_period_s:
            if self.frames_seen * self.config.frame_period_s < p.acquisition_s:
                return None
        spectra = np.concatenate(self._spectra, axis=0)
        all_times = np.concatenate(self._times, axis=0)
        clean = saturation <= p.max_saturation_share
        candidates = select_candidates(
            spectra, self.config, max_tracks=p.max_tracks, min_snr_db=p.min_snr_db,
            min_separation_bins=p.min_separation_bins, min_range_m=p.min_range_m,
            max_range_m=p.max_range_m or None, window=p.window) if np.all(clean) else []
        if candidates:
            self._times, self._spectra = [], []
            return AcquisitionResult(candidates, None, all_times, spectra)
        # Slide the acquisition window and say why there is nothing to report.
        while len(self._times) > 1 and (
                self._times[-1][-1, 0] - self._times[1][0, 0] >= p.acquisition_s):
            self._times.pop(0)
            self._spectra.pop(0)
        if not np.all(clean):
            reason = InvalidReason('ADC saturation', 100 * float(saturation.max()),
                                   100 * p.max_saturation_share, 'above', '%',
                                   'share of samples at the rails')
        else:
            motion = motion_snr(spectra, self.config, p.min_range_m, p.max_range_m or None)
            best = float('nan') if motion is None else \
                float(np.max(motion[2][motion[0].start:motion[0].stop]))
            reason = InvalidReason('motion SNR', best, p.min_snr_db, 'below', 'dB',
                                   'no moving object found; the best range bin\'s trajectory')
        return AcquisitionResult([], reason, all_times, spectra)


__all__ = ['Acquisition', 'AcquisitionResult']
