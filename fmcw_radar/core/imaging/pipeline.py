"""The imaging pipeline: raw frame -> range CFAR -> adaptive-grid SAMV -> 3D point cloud.

    pipeline = ImagingPipeline(config, ImagingParams())
    result = pipeline.process(frame.samples)     # (M, L, N) -> ImagingResult
    result.points                                # POINT_DTYPE structured array

Everything that depends only on the configuration (windows, dictionaries, CFAR thresholds,
slot offsets) is computed once in the constructor; ``process`` is batched over the detected
range bins.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fmcw_radar.core.config import ConfigError, RadarConfig
from fmcw_radar.core.imaging.adaptive_grid import AdaptiveGridImager, AngleDetections
from fmcw_radar.core.imaging.cfar import (
    Cfar,
    calibrate_integrated_square_law,
    calibrate_log_offsets,
)
from fmcw_radar.core.imaging.motion_compensation import (
    compensate_tdm_components,
    doppler_components,
    doppler_fft_size,
    doppler_power,
    slot_offsets_s,
    velocity_from_phase_rate,
)
from fmcw_radar.core.imaging.params import ImagingParams
from fmcw_radar.core.imaging.point_cloud import make_points, point_velocities
from fmcw_radar.core.imaging.range_processing import (
    bin_ranges_m,
    integrate_noncoherent,
    parabolic_offset,
    range_fft,
    range_window,
    remove_static_clutter,
)


class ImagingError(ValueError):
    """A frame the pipeline cannot process (wrong shape or type, non-finite samples)."""


@dataclass
class ImagingResult:
    """What one frame produced.

    Attributes
    ----------
    points : ndarray of POINT_DTYPE, shape (P,)
    range_profile : ndarray, shape (K,)
        Non-coherent range profile (dB for the log detector, linear power for square-law).
    threshold : ndarray, shape (K,)
        Range CFAR threshold, same unit (inf where no detection is possible).
    detected_bins : ndarray of int, shape (B,)
        Range bins that went through angle estimation.
    bin_velocity : ndarray, shape (B,)
        Doppler of the strongest mover in each bin (m/s).
    doppler_components : ndarray of int, shape (B,)
        Doppler components found in each bin, each TDM-compensated with its own speed.
    noise_power : ndarray, shape (B,)
        Noise power per channel per chirp estimated in each bin.
    angles : AngleDetections
        Per-point lattice indices and, when asked for, the spectra.
    timings_s : dict
        Wall time of each stage.
    """

    points: np.ndarray
    range_profile: np.ndarray
    threshold: np.ndarray
    detected_bins: np.ndarray
    bin_velocity: np.ndarray
    doppler_components: np.ndarray
    noise_power: np.ndarray
    angles: AngleDetections
    timings_s: dict[str, float] = field(default_factory=dict)


@dataclass
class AngleInputs:
    """What the angle stage of one frame is given (:meth:`ImagingPipeline.angle_inputs`).

    Attributes
    ----------
    range_profile, threshold : ndarray, shape (K,)
        As in :class:`ImagingResult`.
    detected_bins : ndarray of int, shape (B,)
    snapshots : ndarray, shape (B, L, M), complex
        Range-FFT snapshots of the detected bins over chirps, TDM-compensated when enabled.
    phase_rate : ndarray, shape (B,)
        Doppler phase rate of the strongest component of each bin, rad/s.
    doppler_components : ndarray of int, shape (B,)
        Doppler components of each bin, each TDM-compensated with its own phase rate.
    covariances : ndarray, shape (B, L, L), complex64
        Sample covariances ``Y Y^H / M`` (paper eq 19).
    timings_s : dict
        Wall time of the ``range`` and ``doppler`` stages.
    """

    range_profile: np.ndarray
    threshold: np.ndarray
    detected_bins: np.ndarray
    snapshots: np.ndarray
    phase_rate: np.ndarray
    doppler_components: np.ndarray
    covariances: np.ndarray
    timings_s: dict[str, float] = field(default_factory=dict)


class ImagingPipeline:
    """Raw TDM-MIMO frames to point clouds.

    Parameters
    ----------
    config : RadarConfig
    params : ImagingParams, optional

    Attributes
    ----------
    counters : dict
        ``frames``, ``rejected_frames`` (bad input), ``points``.
    """

    def __init__(self, config: RadarConfig, params: ImagingParams | None = None) -> None:
        params = params if params is not None else ImagingParams()
        self.config = config
        self.params = params
        if config.num_virtual < 2:
            raise ConfigError('radar.antenna', config.num_virtual,
                              'imaging needs at least 2 virtual channels')
        samples = config.samples_per_chirp
        self.fft_size = params.range_fft_size or samples
        if self.fft_size < samples:
            raise ConfigError('imaging.range_fft_size', params.range_fft_size,
                              f'0 or >= samples_per_chirp ({samples})')
        self.window = range_window(params.range_window, samples)
        num_bins = self.fft_size if config.complex_samples else self.fft_size // 2
        self.bin_ranges_m = bin_ranges_m(config, self.fft_size, num_bins)
        self.bin_spacing_m = float(self.bin_ranges_m[1] - self.bin_ranges_m[0])
        max_range = params.max_range_m or np.inf
        self.range_gate = (self.bin_ranges_m >= params.min_range_m) & (
            self.bin_ranges_m <= max_range)
        self.range_cfar = self._range_cfar()
        self.imager = AdaptiveGridImager(config, params)
        #: The angles this virtual array measures (a linear array: azimuth only, elevation 0).
        self.angle_support = self.imager.angle_support
        self.slot_offsets_s = slot_offsets_s(config)
        self.doppler_fft_size = doppler_fft_size(config.chirps_per_frame,
                                                 params.doppler_fft_size)
        self.counters = {'frames': 0, 'rejected_frames': 0, 'points': 0}

    def _range_cfar(self) -> Cfar:
        """Range CFAR with its Pfa calibrated for the integrated statistic of this radar."""
        params = self.params
        looks = self.config.num_virtual * self.config.chirps_per_frame
        kind, guard = params.range_cfar_kind, params.range_cfar_guard
        train = params.range_cfar_train
        if params.range_detector == 'log':
            two, one = calibrate_log_offsets(kind, train, params.range_cfar_pfa, looks,
                                             os_rank=params.range_cfar_os_rank)
            floor = params.range_cfar_min_offset_db
            return Cfar.log_offset(kind, guard, train, max(two, floor), max(one, floor),
                                   params.range_cfar_os_rank)
        two, one = calibrate_integrated_square_law(kind, train, params.range_cfar_pfa, looks,
                                                   os_rank=params.range_cfar_os_rank)
        floor = 10 ** (params.range_cfar_min_offset_db / 10)
        return Cfar(kind, guard, train, 'linear', max(two, floor), max(one, floor),
                    params.range_cfar_os_rank)

    # ---- stages -------------------------------------------------------------------------
    def check_samples(self, samples: np.ndarray) -> np.ndarray:
        """Validate a frame's samples; raise ImagingError naming what is wrong."""
        if not isinstance(samples, np.ndarray):
            raise ImagingError(f'samples must be a numpy array, got {type(samples).__name__}')
        if samples.shape != self.config.frame_shape:
            raise ImagingError(f'samples have shape {samples.shape}, the configuration needs '
                               f'{self.config.frame_shape} (chirps, channels, samples)')
        if self.config.complex_samples != np.iscomplexobj(samples):
            raise ImagingError(f'samples are {samples.dtype}, the configuration has '
                               f'complex_samples={self.config.complex_samples}')
        if not np.issubdtype(samples.dtype, np.number):
            raise ImagingError(f'samples have non-numeric dtype {samples.dtype}')
        samples = samples.astype(np.complex64 if self.config.complex_samples else np.float32,
                                 copy=False)
        # After the cast (a value beyond float32 becomes inf, and is rejected); on the float32
        # view of complex64 the test is 4x faster than on complex numbers.
        values = samples.view(np.float32) if samples.flags.c_contiguous and \
            samples.dtype == np.complex64 else samples
        if not np.isfinite(values).all():
            raise ImagingError('samples contain NaN or infinite values')
        return samples

    def range_stage(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
        """Range FFT, clutter removal, profile, CFAR: (spectrum, profile, threshold, bins)."""
        spectrum = range_fft(samples, self.window, self.fft_size, self.config.complex_samples)
        if self.params.remove_static_clutter:
            spectrum = remove_static_clutter(spectrum)
        profile = integrate_noncoherent(spectrum, self.params.range_detector)
        detected, threshold = self.range_cfar.detect(profile)
        detected &= self.range_gate
        if self.params.range_peaks_only:
            left = np.concatenate([[-np.inf], profile[:-1]])
            right = np.concatenate([profile[1:], [-np.inf]])
            detected &= (profile > left) & (profile >= right)
        bins = np.flatnonzero(detected)
        if len(bins) > self.params.max_range_bins:
            strongest = np.argsort(profile[bins] - threshold[bins])[::-1]
            bins = np.sort(bins[strongest[: self.params.max_range_bins]])
        return spectrum, profile, threshold, bins

    def process(self, samples: np.ndarray) -> ImagingResult:
        """Point cloud of one frame.

        Parameters
        ----------
        samples : ndarray, shape (M, L, N)
            complex64 (or float32 for real front ends), in the configuration's channel order.

        Raises
        ------
        ImagingError
            For a frame of the wrong shape or type or with non-finite samples (counted in
            ``counters['rejected_frames']``).
        """
        try:
            samples = self.check_samples(samples)
        except ImagingError:
            self.counters['rejected_frames'] += 1
            raise
        start = time.perf_counter()
        inputs = self._angle_inputs(samples)
        tick = time.perf_counter()
        angles = self.imager.image(inputs.covariances, keep_spectra=self.params.return_spectra,
                                   dense=self.params.angle_grid == 'dense')
        timings = dict(inputs.timings_s)
        timings['angles'] = time.perf_counter() - tick
        tick = time.perf_counter()
        points = self._points(inputs.snapshots, inputs.range_profile, inputs.detected_bins,
                              angles)
        timings['points'] = time.perf_counter() - tick
        timings['total'] = time.perf_counter() - start
        self.counters['frames'] += 1
        self.counters['points'] += len(points)
        return ImagingResult(
            points=points, range_profile=inputs.range_profile, threshold=inputs.threshold,
            detected_bins=inputs.detected_bins,
            bin_velocity=velocity_from_phase_rate(inputs.phase_rate, self.config.wavelength_m),
            doppler_components=inputs.doppler_components,
            noise_power=angles.noise_power, angles=angles, timings_s=timings)

    def angle_inputs(self, samples: np.ndarray) -> AngleInputs:
        """Everything before angle estimation: range stage, Doppler, TDM compensation.

        The covariances are exactly what :meth:`process` hands its angle stage
        (``self.imager.image``), for timing or replacing that stage.

        Raises
        ------
        ImagingError
            As :meth:`process` (not counted).
        """
        return self._angle_inputs(self.check_samples(samples))

    def _angle_inputs(self, samples: np.ndarray) -> AngleInputs:
        """:meth:`angle_inputs` on validated samples."""
        timings: dict[str, float] = {}
        start = time.perf_counter()
        spectrum, profile, threshold, bins = self.range_stage(samples)
        snapshots = np.ascontiguousarray(np.transpose(spectrum[:, :, bins], (2, 1, 0)))
        timings['range'] = time.perf_counter() - start
        tick = time.perf_counter()
        components = np.zeros(len(bins), dtype=int)
        if len(bins):
            params, loop_s = self.params, self.config.chirp_loop_s
            rates, valid = doppler_components(
                doppler_power(snapshots, self.doppler_fft_size), self.config.chirps_per_frame,
                loop_s, params.doppler_components if params.tdm_compensation else 1,
                params.doppler_dynamic_range_db)
            phase_rate, components = rates[:, 0], valid.sum(axis=-1)
            if params.tdm_compensation:
                snapshots = compensate_tdm_components(snapshots, rates, valid,
                                                      self.slot_offsets_s, loop_s)
        else:
            phase_rate = np.zeros(0)
        chirps = snapshots.shape[-1]
        covariances = (snapshots @ np.swapaxes(snapshots.conj(), -1, -2)) / chirps
        timings['doppler'] = time.perf_counter() - tick
        return AngleInputs(range_profile=profile, threshold=threshold, detected_bins=bins,
                           snapshots=snapshots, phase_rate=phase_rate,
                           doppler_components=components,
                           covariances=covariances.astype(np.complex64), timings_s=timings)

    def _points(self, snapshots: np.ndarray, profile: np.ndarray, bins: np.ndarray,
                angles: AngleDetections) -> np.ndarray:
        """Ranges, velocities, intensities and SNRs of the detected points."""
        count = len(angles.bin_index)
        if count == 0:
            return make_points(*(np.zeros(0),) * 6)
        range_bin = bins[angles.bin_index]
        range_m = self.bin_ranges_m[range_bin]
        if self.params.range_interpolation:
            inner = (range_bin > 0) & (range_bin < len(profile) - 1)
            safe = np.clip(range_bin, 1, len(profile) - 2)
            offset = parabolic_offset(profile[safe - 1], profile[safe], profile[safe + 1])
            range_m = range_m + np.where(inner, offset, 0.0) * self.bin_spacing_m
        # Points of each bin padded to a common count for one batched separation.
        slot = np.zeros(count, dtype=int)
        order = np.argsort(angles.bin_index, kind='stable')
        sorted_bins = angles.bin_index[order]
        slot[order] = np.arange(count) - np.searchsorted(sorted_bins, sorted_bins)
        steering = np.zeros((len(bins), int(slot.max()) + 1, self.config.num_virtual),
                            dtype=np.complex64)
        flat_index = angles.elevation_index * self.imager.grid.fine_shape[1] \
            + angles.azimuth_index
        steering[angles.bin_index, slot] = self.imager.fine_dictionary[flat_index]
        velocity = point_velocities(snapshots, steering, self.config.chirp_loop_s,
                                    self.config.wavelength_m, self.doppler_fft_size)
        velocity = velocity[angles.bin_index, slot]
        power = np.maximum(angles.power, np.finfo(np.float32).tiny)
        noise = np.maximum(angles.noise_power[angles.bin_index], np.finfo(np.float32).tiny)
        return make_points(range_m, angles.azimuth_rad, angles.elevation_rad,
                           10 * np.log10(power), velocity, 10 * np.log10(power / noise))
