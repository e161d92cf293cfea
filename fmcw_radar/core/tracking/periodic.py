"""Periodic motion of a track over a sliding window: dominant frequency, peak-to-peak and RMS
amplitude, and for a person the breathing and heart rates with a confidence each.

Method (per estimate, vectorised; the window holds ``window_s`` of one segment):

1. The valid displacement samples are averaged into cells of ``1 / sample_rate_hz`` as they
   arrive (bounded memory whatever the chirp rate); empty cells (frame gaps) are filled by
   linear interpolation. A least-squares line is removed (drift, slow posture changes).
2. Peak-to-peak (between the 0.5th and 99.5th percentiles: noise spikes do not widen it) and
   RMS of that detrended displacement (the line is fitted jointly with a sinusoid at the
   dominant frequency, so a window holding a fraction of a cycle does not tilt it).
3. Hann-windowed spectrum zero-padded 4 times; the dominant frequency is the largest peak above
   ``2 / window`` (slower than two cycles per window is trend), refined by a parabola through
   the log-magnitude of the peak and its neighbours (Gaussian interpolation; the bias with
   Hann and 4x padding is far below 1 % of a bin).
4. Breathing: the largest local peak in 0.1-0.6 Hz (a spectrum falling through the band, as
   a step's or a drift's, has its largest value at the band's edge, which is no peak). Its
   confidence is the share of the detrended signal's power in that peak's main lobe (0..1):
   near 1 for a breathing person, near 0 for a plate vibrating at 1 Hz or for noise.
5. Heart: the breathing fundamental and its harmonics (``HARMONICS``, least-squares sinusoids at
   exactly ``k f_b``, k = 1..4) are subtracted in the time domain (harmonic rejection: a
   breathing waveform that is not a pure sine puts power at 2 f_b, 3 f_b, ... inside the heart
   band), then the largest peak in 0.8-3 Hz of the residual's spectrum is taken. Its confidence
   is the share of the residual's heart-band power in that peak's main lobe. A heart rate is
   only given when breathing is confident (the "for a person" test). A heartbeat within one
   frequency resolution (``1 / window``) of a breathing harmonic cannot be told from it.

An estimate is made at most every ``update_s`` and only once the window holds at least
``MIN_FILL`` of ``window_s``; a new segment (an unmeasured jump) restarts the window.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fmcw_radar.core.tracking.output import TrackOutput
from fmcw_radar.core.tracking.params import TrackingParams

#: Breathing and heart-rate bands (Hz).
BREATHING_BAND_HZ = (0.1, 0.6)
HEART_BAND_HZ = (0.8, 3.0)

#: Breathing harmonics removed before the heart rate is looked for (1 = the fundamental).
HARMONICS = 4

#: Zero padding of the spectrum (FFT length over the window's samples).
PADDING = 4

#: Share of the window that must hold data before a first estimate.
MIN_FILL = 0.5

#: Percentiles whose difference is the peak-to-peak: the extreme 0.5 % of samples at each
#: end are left out, so that noise spikes do not widen it (a sine loses 0.01 %).
PEAK_PERCENTILES = (0.5, 99.5)

#: Most cells kept (bounds memory for any window and rate).
MAX_CELLS = 1 << 16


@dataclass(frozen=True)
class PeriodicEstimate:
    """The periodic motion of one track over one window.

    Attributes
    ----------
    time_s : float
        End of the window (the latest sample), on the tracker's clock (s).
    window_s : float
        Time the estimate covers (s).
    dominant_frequency_hz : float
        Strongest spectral peak above two cycles per window (Hz).
    peak_to_peak_m, rms_m : float
        Of the detrended displacement over the window (m); the peak-to-peak between its 0.5th
        and 99.5th percentiles.
    breathing_rate_hz, breathing_confidence : float
        Largest peak in 0.1-0.6 Hz and the share of the power in it (0..1).
    heart_rate_hz, heart_confidence : float
        Largest peak in 0.8-3 Hz once breathing and its harmonics are removed, and the share
        of that band's remaining power in it (0..1); NaN and 0 without a confident breathing.
    frequencies_hz, spectrum_m : ndarray, shape (F,)
        The amplitude spectrum of the detrended displacement (m, sinusoid amplitude scale),
        for plots.
    stamp_ns : int or None
        ``time_s`` exactly, in integer nanoseconds: the latest sample's stamp, when the
        samples came with stamps (:meth:`PeriodicMotion.add`); None otherwise.
    """

    time_s: float
    window_s: float
    dominant_frequency_hz: float
    peak_to_peak_m: float
    rms_m: float
    breathing_rate_hz: float
    breathing_confidence: float
    heart_rate_hz: float
    heart_confidence: float
    frequencies_hz: np.ndarray
    spectrum_m: np.ndarray
    stamp_ns: int | None = None


class PeriodicMotion:
    """Sliding-window periodic-motion estimator of one track.

    Parameters
    ----------
    window_s : float
        Length of the sliding window (s).
    update_s : float
        Time between estimates (s).
    sample_rate_hz : float
        Rate the displacement is resampled to; frequencies up to half of it are seen.
    min_confidence : float
        Confidence (0..1) a rate needs to be published (:meth:`breathing_rate`,
        :meth:`heart_rate`).
    """

    def __init__(self, window_s: float = 20.0, update_s: float = 1.0,
                 sample_rate_hz: float = 200.0, min_confidence: float = 0.5) -> None:
        if not (window_s > 0 and update_s > 0 and sample_rate_hz > 0):
            raise ValueError('window_s, update_s and sample_rate_hz must be > 0')
        self.window_s, self.update_s = float(window_s), float(update_s)
        self.sample_rate_hz = float(sample_rate_hz)
        self.min_confidence = float(min_confidence)
        self._cells = min(int(np.ceil(window_s * sample_rate_hz)), MAX_CELLS)
        self._index = np.zeros(0, dtype=np.int64)     # cell number (time * rate, floor)
        self._sum = np.zeros(0)
        self._time_sum = np.zeros(0)
        self._count = np.zeros(0)
        self._segment: int | None = None
        self._origin: int | None = None
        self._next_s = -np.inf

    def reset(self) -> None:
        """Forget the window (a new segment: the displacement restarted)."""
        self._index = np.zeros(0, dtype=np.int64)
        self._sum = np.zeros(0)
        self._time_sum = np.zeros(0)
        self._count = np.zeros(0)
        self._next_s = -np.inf

    def add(self, times_s: np.ndarray, displacement_m: np.ndarray, segment: int = 0,
            stamps_ns: np.ndarray | None = None) -> PeriodicEstimate | None:
        """Add a frame's samples; a new estimate when one is due.

        Parameters
        ----------
        times_s, displacement_m : ndarray, shape (n,)
            Sample times (s, increasing) and displacements (m); NaN samples are skipped.
        segment : int
            Segment index of the samples; a change restarts the window.
        stamps_ns : ndarray of int, shape (n,), optional
            The samples' exact stamps (ns); the estimate's ``stamp_ns`` is the latest one's.

        Returns
        -------
        PeriodicEstimate or None
            None while the window is too short or the next update is not due.
        """
        times = np.asarray(times_s, dtype=float)
        values = np.asarray(displacement_m, dtype=float)
        keep = np.isfinite(times) & np.isfinite(values)
        if self._segment is not None and segment != self._segment:
            self.reset()
        self._segment = segment
        if not np.any(keep):
            return None
        latest_stamp = None if stamps_ns is None else int(np.asarray(stamps_ns)[keep][-1])
        times, values = times[keep], values[keep]
        cells = np.floor(times * self.sample_rate_hz).astype(np.int64)
        # Average the frame's samples per cell (one bincount, no loop over samples).
        first = int(cells.min())
        if self._origin is None:
            self._origin = first
        local = cells - first
        sums = np.bincount(local, weights=values)
        time_sums = np.bincount(local, weights=times - first / self.sample_rate_hz)
        counts = np.bincount(local).astype(float)
        filled = np.flatnonzero(counts)
        new_index = filled + first
        if self._index.size and new_index[0] <= self._index[-1]:
            # A cell shared with the previous frame: merge it.
            overlap = np.isin(new_index, self._index)
            where = np.searchsorted(self._index, new_index[overlap])
            self._sum[where] += sums[filled[overlap]]
            self._time_sum[where] += time_sums[filled[overlap]] + counts[filled[overlap]] * (
                first - self._origin) / self.sample_rate_hz
            self._count[where] += counts[filled[overlap]]
            filled, new_index = filled[~overlap], new_index[~overlap]
        self._index = np.concatenate([self._index, new_index])
        self._sum = np.concatenate([self._sum, sums[filled]])
        # Times are kept relative to the first cell ever seen (small numbers, no rounding).
        self._time_sum = np.concatenate([self._time_sum, time_sums[filled] + counts[filled] * (
            first - self._origin) / self.sample_rate_hz])
        self._count = np.concatenate([self._count, counts[filled]])
        start = self._index[-1] - self._cells + 1
        cut = int(np.searchsorted(self._index, start))
        if cut:
            self._index, self._sum = self._index[cut:], self._sum[cut:]
            self._time_sum, self._count = self._time_sum[cut:], self._count[cut:]
        latest = float(times[-1])
        span = (self._index[-1] - self._index[0] + 1) / self.sample_rate_hz
        if latest < self._next_s or span < MIN_FILL * self.window_s:
            return None
        self._next_s = latest + self.update_s
        estimate = self._estimate(latest)
        if estimate is None or latest_stamp is None:
            return estimate
        return replace(estimate, stamp_ns=latest_stamp)

    def _estimate(self, latest: float) -> PeriodicEstimate | None:
        rate = self.sample_rate_hz
        origin = self._origin if self._origin is not None else int(self._index[0])
        # Each cell's mean value at its mean time, interpolated onto a uniform grid: no time
        # jitter from the uneven number of samples per cell.
        grid = (np.arange(self._index[0], self._index[-1] + 1) - origin) / rate
        if grid.size < 16:
            return None
        values = np.interp(grid, self._time_sum / self._count, self._sum / self._count)
        return estimate_periodic(values, rate, latest, self.min_confidence)

    def breathing_rate(self, estimate: PeriodicEstimate) -> float | None:
        """The breathing rate (Hz) when confident, else None."""
        if estimate.breathing_confidence >= self.min_confidence:
            return estimate.breathing_rate_hz
        return None

    def heart_rate(self, estimate: PeriodicEstimate) -> float | None:
        """The heart rate (Hz) when confident (and breathing is), else None."""
        if self.breathing_rate(estimate) is not None and \
                estimate.heart_confidence >= self.min_confidence:
            return estimate.heart_rate_hz
        return None


class PeriodicTracks:
    """One :class:`PeriodicMotion` per track, fed with the tracker's outputs.

    Parameters
    ----------
    params : TrackingParams
        ``periodic_*`` and ``vital_min_confidence`` set the estimators.
    channel : int
        The tracked channel whose outputs describe each track (the first one).
    """

    def __init__(self, params: TrackingParams, channel: int) -> None:
        self.params, self.channel = params, channel
        self._estimators: dict[int, PeriodicMotion] = {}

    def estimator(self, track_id: int) -> PeriodicMotion:
        """The estimator of one track (made on first use)."""
        if track_id not in self._estimators:
            p = self.params
            self._estimators[track_id] = PeriodicMotion(
                p.periodic_window_s, p.periodic_update_s, p.periodic_sample_rate_hz,
                p.vital_min_confidence)
        return self._estimators[track_id]

    def add(self, outputs: list[TrackOutput]) -> dict[int, PeriodicEstimate]:
        """Feed one frame's outputs; the estimates made now, by track id."""
        estimates = {}
        for output in outputs:
            if output.channel != self.channel or not output.valid:
                continue
            estimate = self.estimator(output.track_id).add(
                output.times_s, output.displacement_m, output.segment,
                output.stamps_ns if output.stamps_ns.size else None)
            if estimate is not None:
                estimates[output.track_id] = estimate
        return estimates


def estimate_stamp_ns(estimate: PeriodicEstimate) -> int:
    """Stamp of an estimate (ns): its ``stamp_ns`` (exact) when its samples had stamps, else
    ``time_s`` rounded to the ns (float64 resolution: about 0.24 us at wall-clock times)."""
    if estimate.stamp_ns is not None:
        return int(estimate.stamp_ns)
    return round(estimate.time_s * 1e9)


def vital_signs(estimate: PeriodicEstimate, min_confidence: float
                ) -> tuple[float, float, float, float] | None:
    """The ``vital_signs`` message fields of an estimate.

    Returns
    -------
    (breathing_rate_hz, breathing_confidence, heart_rate_hz, heart_confidence) or None
        None when the breathing rate is not confident (not a person, or not breathing
        steadily); the heart rate is NaN when it is not confident.
    """
    if not estimate.breathing_confidence >= min_confidence:
        return None
    heart = estimate.heart_rate_hz if estimate.heart_confidence >= min_confidence \
        else float('nan')
    return (float(estimate.breathing_rate_hz), float(estimate.breathing_confidence),
            float(heart), float(estimate.heart_confidence))


def _least_squares(basis: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Coefficients of ``basis @ c ~ values`` by the normal equations (a handful of
    well-conditioned columns: centred time, sinusoids over many cycles)."""
    gram = basis.T @ basis
    return np.linalg.solve(gram + 1e-12 * np.trace(gram) * np.eye(gram.shape[0]),
                           basis.T @ values)


def _detrend(values: np.ndarray, rate_hz: float, frequency_hz: float | None = None
             ) -> np.ndarray:
    """``values`` less their least-squares line, fitted jointly with a sinusoid at
    ``frequency_hz`` when given (a window holding a fraction of a cycle more or less would
    otherwise tilt the line and inflate the peak-to-peak)."""
    t = (np.arange(values.size) - (values.size - 1) / 2) / rate_hz
    columns = [np.ones_like(t), t]
    if frequency_hz is not None and np.isfinite(frequency_hz):
        phase = 2 * np.pi * frequency_hz * t
        columns += [np.cos(phase), np.sin(phase)]
    basis = np.stack(columns, axis=1)
    coefficients = _least_squares(basis, values)
    return values - basis[:, :2] @ coefficients[:2]


def _spectrum(values: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Hann-windowed, zero-padded amplitude spectrum (sinusoid amplitude scale), its
    frequencies and the frequency step."""
    window = np.hanning(values.size)
    size = 1 << int(np.ceil(np.log2(PADDING * values.size)))
    spectrum = np.abs(np.fft.rfft(values * window, size)) * 2 / window.sum()
    return np.fft.rfftfreq(size, 1 / rate_hz), spectrum, rate_hz / size


def _peak(frequencies: np.ndarray, spectrum: np.ndarray, step: float, low: float,
          high: float, allowed: np.ndarray | None = None) -> tuple[float, int]:
    """Interpolated frequency and index of the largest local peak in ``[low, high]``."""
    band = (frequencies >= low) & (frequencies <= high)
    if allowed is not None:
        band &= allowed
    # Local maxima only: on a spectrum falling through the band (trend, a step) the band's
    # edge is its largest value but no peak.
    inner = spectrum[1:-1]
    local = (inner >= spectrum[:-2]) & (inner > spectrum[2:])
    candidates = np.flatnonzero(band[1:-1] & local) + 1
    if candidates.size == 0:
        return float('nan'), -1
    index = int(candidates[np.argmax(spectrum[candidates])])
    left, centre, right = np.log(np.maximum(spectrum[index - 1:index + 2], 1e-300))
    curvature = left - 2 * centre + right
    shift = 0.5 * (left - right) / curvature if curvature < 0 else 0.0
    return float(frequencies[index] + np.clip(shift, -0.5, 0.5) * step), index


def _lobe_power(spectrum: np.ndarray, index: int, half_width: int) -> float:
    low, high = max(index - half_width, 0), min(index + half_width + 1, spectrum.size)
    return float(np.sum(spectrum[low:high] ** 2))


def _remove_harmonics(values: np.ndarray, rate_hz: float, fundamental_hz: float) -> np.ndarray:
    """``values`` less least-squares sinusoids at ``k fundamental`` for k = 1..HARMONICS."""
    t = np.arange(values.size) / rate_hz
    nyquist = rate_hz / 2
    orders = np.arange(1, HARMONICS + 1)
    orders = orders[orders * fundamental_hz < nyquist]
    phase = 2 * np.pi * fundamental_hz * np.outer(t, orders)
    basis = np.concatenate([np.cos(phase), np.sin(phase)], axis=1)
    coefficients = _least_squares(basis, values)
    return values - basis @ coefficients


def estimate_periodic(values: np.ndarray, rate_hz: float, time_s: float = 0.0,
                      min_confidence: float = 0.5) -> PeriodicEstimate:
    """Periodic-motion figures of a uniformly sampled displacement (see the module).

    Parameters
    ----------
    values : ndarray, shape (n,)
        Displacement samples (m), uniform at ``rate_hz``, n >= 16.
    rate_hz : float
    time_s : float
        Time of the last sample (stamped on the estimate).
    min_confidence : float
        Breathing confidence below which no heart rate is looked for.

    Returns
    -------
    PeriodicEstimate
    """
    raw = np.asarray(values, dtype=float)
    window_s = raw.size / rate_hz
    # The Hann window tapers the ends, so the spectrum needs only the plain line removed; the
    # amplitudes use the line fitted jointly with the dominant sinusoid.
    frequencies, spectrum, step = _spectrum(_detrend(raw, rate_hz), rate_hz)
    dominant, _ = _peak(frequencies, spectrum, step, 2 / window_s, rate_hz / 2)
    values = _detrend(raw, rate_hz, dominant)
    # Hann main lobe: +-2 resolution bins of the unpadded spectrum.
    half_width = int(round(2 * (1 / window_s) / step))
    total_power = float(np.sum(spectrum ** 2))
    breathing, b_index = _peak(frequencies, spectrum, step, *BREATHING_BAND_HZ)
    breathing_confidence = _lobe_power(spectrum, b_index, half_width) / total_power \
        if b_index >= 0 and total_power > 0 else 0.0
    heart, heart_confidence = float('nan'), 0.0
    if breathing_confidence >= min_confidence:
        residual = _remove_harmonics(values, rate_hz, breathing)
        _, residual_spectrum, _ = _spectrum(residual, rate_hz)
        # What is left within one resolution of the harmonics is breathing, not heart.
        orders = np.arange(2, HARMONICS + 1)[:, None]
        near_harmonic = np.any(np.abs(frequencies[None, :] - orders * breathing)
                               <= 1 / window_s, axis=0)
        heart, h_index = _peak(frequencies, residual_spectrum, step, *HEART_BAND_HZ,
                               allowed=~near_harmonic)
        band = (frequencies >= HEART_BAND_HZ[0]) & (frequencies <= HEART_BAND_HZ[1])
        band_power = float(np.sum(residual_spectrum[band] ** 2))
        if h_index >= 0 and band_power > 0:
            heart_confidence = min(_lobe_power(residual_spectrum, h_index, half_width)
                                   / band_power, 1.0)
    return PeriodicEstimate(
        time_s=float(time_s), window_s=window_s, dominant_frequency_hz=dominant,
        peak_to_peak_m=float(np.diff(np.percentile(values, PEAK_PERCENTILES))[0]),
        rms_m=float(np.sqrt(np.mean(values ** 2))),
        breathing_rate_hz=breathing, breathing_confidence=float(min(breathing_confidence, 1.0)),
        heart_rate_hz=heart, heart_confidence=float(heart_confidence),
        frequencies_hz=frequencies, spectrum_m=spectrum)


__all__ = ['BREATHING_BAND_HZ', 'HEART_BAND_HZ', 'PeriodicEstimate', 'PeriodicMotion',
           'PeriodicTracks', 'estimate_periodic', 'vital_signs']
