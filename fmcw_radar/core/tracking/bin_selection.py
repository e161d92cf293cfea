"""Range-bin selection: known initial range, or automatic by the largest ETBF trajectory.

Automatic selection (motion paper section 4, generalised): over an acquisition window every
bin's DFT trajectory is formed (one range FFT per chirp gives them all at once); static objects
and DC stay at a point, a moving object traces an ellipse or an arc. Candidates are the local
maxima of the trajectory extent whose motion SNR passes the threshold; the largest wins (the
next largest, at least ``min_separation_bins`` away, make further tracks). The initial range is
then refined below one bin from how the trajectory extent spreads over the neighbouring bins,
matched to the window's response (:func:`refine_fractional_bin`).

Bin update (eq 22): ``k = round(2 (R0 + R') B / c)``, applied with a little hysteresis by the
tracker, which keeps the displacement continuous across the change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcw_radar.core.config.radar import SPEED_OF_LIGHT, RadarConfig
from fmcw_radar.core.tracking.single_bin_dft import WindowName, dirichlet_response


@dataclass(frozen=True)
class Candidate:
    """A range bin holding a moving object.

    Attributes
    ----------
    bin : int
        Integer bin tracked: the one with the largest trajectory, or a neighbour of it (which
        sees the same motion) whose trajectory is clearly closer to an ellipse.
    fractional_bin : float
        Refined bin of the object (``2 R B / c``), within half a bin of the largest
        trajectory.
    extent : float
        RMS distance of the trajectory from its mean (DFT units, averaged over channels).
    snr_db : float
        Extent squared over the noise power per bin.
    """

    bin: int
    fractional_bin: float
    extent: float
    snr_db: float


def bins_per_metre(config: RadarConfig) -> float:
    """Bins per metre of range, ``2 B / c`` (bin ``k`` is at ``k c / (2 B)``)."""
    return 2 * config.bandwidth_hz / SPEED_OF_LIGHT


def range_to_bin(range_m: float | np.ndarray, config: RadarConfig) -> float | np.ndarray:
    """Fractional bin ``2 R B / c`` of a range (m)."""
    return np.asarray(range_m) * bins_per_metre(config)


def nearest_bin(fractional_bin: float) -> int:
    """Eq 22: the integer bin nearest a fractional one (halves away from zero)."""
    return int(np.floor(fractional_bin + 0.5))


def usable_bins(config: RadarConfig, min_range_m: float, max_range_m: float | None) -> range:
    """Bins automatic selection may use: above DC, below the unambiguous maximum."""
    per_m = bins_per_metre(config)
    top = config.samples_per_chirp // 2 - 2 if not config.complex_samples \
        else config.samples_per_chirp - 2
    if max_range_m is not None:
        top = min(top, int(np.floor(max_range_m * per_m)))
    bottom = max(1, int(np.ceil(min_range_m * per_m)))
    return range(bottom, max(bottom, top + 1))


def refine_fractional_bin(extents: np.ndarray, peak: int, noise_power: float,
                          num_samples: int, window: WindowName, complex_samples: bool) -> float:
    """Sub-bin position of a moving object from its trajectory extents around ``peak``.

    Every bin sees the same motion ``Theta(t)``, scaled by the window response at ``k - f``
    (and at ``k + f`` for real samples), so extent ratios between bins ``peak - 1 .. peak + 1``
    pin ``f`` down. Solved on a 1e-3-bin grid over ``[peak - 0.5, peak + 0.5]``.

    Parameters
    ----------
    extents : ndarray, shape (K,)
        Trajectory extent of every bin (index = bin).
    peak : int
        The bin with the largest extent.
    noise_power : float
        Noise power per bin (subtracted from squared extents).
    """
    neighbours = np.arange(peak - 1, peak + 2)
    inside = (neighbours >= 0) & (neighbours < extents.size)
    neighbours = neighbours[inside]
    measured = np.sqrt(np.maximum(extents[neighbours] ** 2 - noise_power, 0.0))
    if measured.max() <= 0:
        return float(peak)
    grid = peak + np.linspace(-0.5, 0.5, 1001)
    response = np.abs(dirichlet_response(neighbours[None, :] - grid[:, None], num_samples,
                                         window)) ** 2
    if not complex_samples:
        response = response + np.abs(dirichlet_response(neighbours[None, :] + grid[:, None],
                                                        num_samples, window)) ** 2
    model = np.sqrt(response)
    # Best scale per grid point in closed form, then the least residual.
    scale = (model @ measured) / np.maximum(np.sum(model**2, axis=1), 1e-30)
    residual = np.sum((model * scale[:, None] - measured[None, :]) ** 2, axis=1)
    return float(grid[int(np.argmin(residual))])


def motion_snr(spectra: np.ndarray, config: RadarConfig, min_range_m: float,
               max_range_m: float | None
               ) -> tuple[range, np.ndarray, np.ndarray, float] | None:
    """Trajectory extent and motion SNR of every bin over a window of spectra.

    Parameters
    ----------
    spectra : ndarray of complex, shape (T, C, K)
    config : RadarConfig
    min_range_m, max_range_m : float
        The bins considered (``max_range_m`` None: up to the maximum range).

    Returns
    -------
    (bins, extents, snr_db, noise_power) or None
        The usable bins, the RMS distance of each bin's trajectory from its mean (K,), its
        SNR over the noise in dB (K,), and the noise power; None with fewer than 4 chirps or
        no usable bin.
    """
    if spectra.shape[0] < 4:
        return None
    centred = spectra - spectra.mean(axis=0, keepdims=True)
    extent_sq = np.mean(np.abs(centred) ** 2, axis=(0, 1))                  # (K,)
    step_power = np.mean(np.abs(np.diff(spectra, axis=0)) ** 2, axis=(0, 1)) / 2
    bins = usable_bins(config, min_range_m, max_range_m)
    if len(bins) == 0:
        return None
    # Most bins hold no moving object: the median chirp-to-chirp change is the noise power.
    noise_power = max(float(np.median(step_power[bins.start:bins.stop])), 1e-30)
    snr_db = 10 * np.log10(np.maximum(extent_sq / noise_power - 1.0, 1e-12))
    return bins, np.sqrt(extent_sq), snr_db, noise_power


def select_candidates(spectra: np.ndarray, config: RadarConfig, *, max_tracks: int,
                      min_snr_db: float, min_separation_bins: int, min_range_m: float,
                      max_range_m: float | None, window: WindowName) -> list[Candidate]:
    """Pick the bins of the moving objects from the trajectories of all bins.

    Parameters
    ----------
    spectra : ndarray of complex, shape (T, C, K)
        Windowed range spectra (single-bin DFT at every integer bin) of ``T`` chirps on ``C``
        channels.
    config : RadarConfig
    max_tracks, min_snr_db, min_separation_bins, min_range_m, max_range_m, window
        As in :class:`TrackingParams`.

    Returns
    -------
    list of Candidate
        Largest trajectory first; empty when nothing moves above the SNR threshold.
    """
    motion = motion_snr(spectra, config, min_range_m, max_range_m)
    if motion is None:
        return []
    bins, extents, snr_db, noise_power = motion
    index = np.arange(bins.start, bins.stop)
    local_max = (extents[index] >= extents[index - 1]) & \
        (extents[index] >= extents[np.minimum(index + 1, extents.size - 1)])
    order = index[local_max][np.argsort(-extents[index[local_max]])]
    chosen: list[Candidate] = []
    num_samples = config.samples_per_chirp
    for peak in order:
        if snr_db[peak] < min_snr_db or len(chosen) >= max_tracks:
            break
        if any(abs(int(peak) - c.bin) < min_separation_bins for c in chosen):
            continue
        fractional = refine_fractional_bin(extents, int(peak), noise_power, num_samples, window,
                                           config.complex_samples)
        tracked = most_elliptic_bin(spectra, int(peak), extents)
        chosen.append(Candidate(tracked, fractional, float(extents[peak]),
                                float(snr_db[peak])))
    return chosen


def most_elliptic_bin(spectra: np.ndarray, peak: int, extents: np.ndarray,
                      min_extent_share: float = 0.5, min_gain: float = 0.8) -> int:
    """The bin among ``peak - 1 .. peak + 1`` whose trajectory is most nearly an ellipse.

    All three see the object's motion; an extended object (a person) mixes several scatterers
    into a bin, which bends its trajectory away from an ellipse, and a neighbouring bin may
    see one scatterer more cleanly. A neighbour replaces the peak only when its trajectory
    holds at least ``min_extent_share`` of the peak's extent and its mean ellipse residual
    (over channels) is below ``min_gain`` times the peak's. For a point target the peak, with
    the largest trajectory SNR, has the smallest residual and stays.
    """
    from fmcw_radar.core.tracking.ellipse import EllipseFitError, fit_ellipse

    def residual(b: int) -> float:
        values = []
        for channel in range(spectra.shape[1]):
            z = spectra[:, channel, b].astype(complex)
            try:
                ellipse = fit_ellipse(z, min_points=16)
            except EllipseFitError:
                return float('inf')
            values.append(float(np.sqrt(np.mean(ellipse.radial_residual(z) ** 2))))
        return float(np.mean(values))

    peak_residual = residual(peak)
    best, best_residual = peak, peak_residual
    for b in (peak - 1, peak + 1):
        if not 1 <= b < spectra.shape[2] or extents[b] < min_extent_share * extents[peak]:
            continue
        value = residual(b)
        if value < min_gain * peak_residual and value < best_residual:
            best, best_residual = b, value
    return best
