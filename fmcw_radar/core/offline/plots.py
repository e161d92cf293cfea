"""Headless pictures of the imaging and tracking results (matplotlib, Agg backend).

Every function takes plain arrays (SI units, radians) and writes one PNG; none needs a display
or a ROS graph. The figures follow the two papers:

- :func:`plot_point_cloud`: top (x-y) and side (x-z) views of the point cloud, REP 103 axes;
- :func:`plot_range_profile`: the non-coherently integrated range profile with the CFAR
  threshold and the detected bins (imaging paper eq 9-10);
- :func:`plot_range_doppler`: the range-Doppler map after clutter removal (the imaging node's
  ``range_doppler`` topic);
- :func:`plot_angle_spectra`: coarse and fine 2D angle spectra with the detections (imaging paper
  Fig 6-7);
- :func:`plot_etbf_trajectory`: the I/Q trajectory of the tracked bin with its fitted ellipse
  (motion paper Fig 6-7);
- :func:`plot_motion`: displacement and velocity over time, with the truth and the error when
  known (motion paper Fig 8-10); invalid stretches and lost frames are gaps (no line is drawn
  across them) and each continuity segment has its own line style;
- :func:`plot_periodic`: the periodic-motion spectrum of a track's last window with its
  dominant frequency, breathing and heart rates, and the rates over time.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

# Headless before pyplot is imported anywhere: offline runs, tests and the demo have no display.
matplotlib.use('Agg')

import matplotlib.pyplot as plt
import numpy as np

#: Resolution of the written PNGs (dots per inch).
DPI = 110


@dataclass(frozen=True)
class AngleSpectrum:
    """A 2D angle power spectrum sampled on grid points (coarse grid or fine windows).

    Attributes
    ----------
    azimuth_rad, elevation_rad : ndarray, shape (P,)
        Grid points (REP 103: azimuth positive to the left, elevation positive up).
    power : ndarray, shape (P,)
        Linear power at each grid point.
    azimuth_step_rad, elevation_step_rad : float
        Grid steps (the size of one cell when drawn).
    """

    azimuth_rad: np.ndarray
    elevation_rad: np.ndarray
    power: np.ndarray
    azimuth_step_rad: float
    elevation_step_rad: float


@dataclass(frozen=True)
class MotionSeries:
    """A displacement and velocity time series of one track.

    Attributes
    ----------
    times_s : ndarray, shape (T,)
        Acquisition times (s), any origin.
    displacement_m : ndarray, shape (T,)
        Line-of-sight displacement since the track started (m).
    velocity_mps : ndarray, shape (T,)
        Radial velocity (m/s); NaN where not yet defined (first window).
    label : str
        Legend label (``track 0``).
    velocity_times_s : ndarray, shape (T,), optional
        Times the velocities describe when they differ from ``times_s`` (a window mean
        describes the window's centre); ``None``: ``times_s``.
    segment : ndarray of int, shape (T,), optional
        Continuity segment of each sample (each restarts its displacement); ``None``: one.
    """

    times_s: np.ndarray
    displacement_m: np.ndarray
    velocity_mps: np.ndarray
    label: str = 'measured'
    velocity_times_s: np.ndarray | None = None
    segment: np.ndarray | None = None

    @property
    def segments(self) -> np.ndarray:
        return np.zeros(self.times_s.size, dtype=int) if self.segment is None else \
            np.asarray(self.segment, dtype=int)

    @property
    def velocity_times(self) -> np.ndarray:
        return self.times_s if self.velocity_times_s is None else self.velocity_times_s


def _save(figure: plt.Figure, path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=DPI)
    plt.close(figure)
    return path


def _decibels(power: np.ndarray) -> np.ndarray:
    """10 log10 of a linear power, floored so that zeros draw as the floor, not -inf."""
    power = np.asarray(power, dtype=float)
    peak = float(np.max(power)) if power.size else 1.0
    floor = max(peak, np.finfo(float).tiny) * 1e-12
    return 10.0 * np.log10(np.maximum(power, floor))


def plot_point_cloud(points: np.ndarray, path: str | os.PathLike[str], *,
                     truth_xyz: np.ndarray | None = None, title: str = 'Point cloud') -> Path:
    """Top view (x-y) and side view (x-z) of a point cloud, coloured by radial velocity.

    Parameters
    ----------
    points : structured ndarray, shape (P,)
        Fields ``x, y, z`` (m) and ``velocity`` (m/s) at least (``POINT_DTYPE``); the points of
        one frame or of many frames stacked.
    path : path
        PNG to write.
    truth_xyz : ndarray, shape (T, 3), optional
        True target positions (m), drawn as open circles.
    title : str
        Figure title.

    Returns
    -------
    Path
        The written file.
    """
    figure, (top, side) = plt.subplots(1, 2, figsize=(11, 4.8), layout='constrained')
    x, y, z = (np.asarray(points[name], dtype=float) for name in ('x', 'y', 'z'))
    velocity = np.asarray(points['velocity'], dtype=float)
    limit = float(np.max(np.abs(velocity))) if velocity.size else 1.0
    style = dict(c=velocity, cmap='coolwarm', vmin=-max(limit, 1e-3), vmax=max(limit, 1e-3),
                 s=14, edgecolors='none')
    # Top view seen from above with x (forward) up the page and y (left) to the left.
    scatter = top.scatter(y, x, **style)
    side.scatter(x, z, **style)
    if truth_xyz is not None and len(truth_xyz):
        truth = np.asarray(truth_xyz, dtype=float).reshape(-1, 3)
        ring = dict(s=90, facecolors='none', edgecolors='k', linewidths=1.0, label='truth')
        top.scatter(truth[:, 1], truth[:, 0], **ring)
        side.scatter(truth[:, 0], truth[:, 2], **ring)
        top.legend(loc='upper right')
    top.invert_xaxis()
    top.set_xlabel('y (m, left +)')
    top.set_ylabel('x (m, forward)')
    top.set_title('top view (x-y)')
    top.set_aspect('equal', adjustable='datalim')
    side.set_xlabel('x (m, forward)')
    side.set_ylabel('z (m, up)')
    # A flat scene (all points at one height) must not zoom into float32 rounding.
    heights = np.concatenate([z, truth[:, 2]]) if truth_xyz is not None and len(truth_xyz) \
        else z
    if heights.size:
        middle = 0.5 * (float(np.max(heights)) + float(np.min(heights)))
        half = max(0.5 * float(np.ptp(heights)) * 1.2, 0.5)
        side.set_ylim(middle - half, middle + half)
    side.set_title('side view (x-z)')
    for axis in (top, side):
        axis.grid(True, alpha=0.3)
    figure.colorbar(scatter, ax=[top, side], label='radial velocity (m/s)', shrink=0.9)
    figure.suptitle(f'{title}: {len(x)} points')
    return _save(figure, path)


def plot_range_profile(range_m: np.ndarray, profile_db: np.ndarray, threshold_db: np.ndarray,
                       detected_bins: np.ndarray, path: str | os.PathLike[str], *,
                       truth_range_m: Sequence[float] = (), title: str = 'Range profile'
                       ) -> Path:
    """The integrated range profile with the CFAR threshold and the detections.

    Parameters
    ----------
    range_m : ndarray, shape (K,)
        Range of each bin (m).
    profile_db, threshold_db : ndarray, shape (K,)
        Detector output and CFAR threshold, in the same dB scale.
    detected_bins : ndarray of int, shape (D,)
        Indices of the detected bins.
    truth_range_m : sequence of float
        True target ranges (m), drawn as vertical dotted lines.
    """
    range_m = np.asarray(range_m, dtype=float)
    profile_db = np.asarray(profile_db, dtype=float)
    detected = np.asarray(detected_bins, dtype=int)
    figure, axis = plt.subplots(figsize=(9, 4.2))
    axis.plot(range_m, profile_db, lw=1.2, label='range profile')
    axis.plot(range_m, np.asarray(threshold_db, dtype=float), lw=1.0, ls='--',
              label='CFAR threshold')
    if detected.size:
        axis.plot(range_m[detected], profile_db[detected], 'rv', ms=7,
                  label=f'detections ({detected.size})')
    for index, value in enumerate(truth_range_m):
        axis.axvline(value, color='k', ls=':', lw=0.9, label='truth' if index == 0 else None)
    axis.set_xlabel('range (m)')
    axis.set_ylabel('power (dB)')
    axis.set_title(title)
    axis.grid(True, alpha=0.3)
    axis.legend(loc='upper right')
    figure.tight_layout()
    return _save(figure, path)


def plot_range_doppler(map_db: np.ndarray, range_m: np.ndarray, velocity_step_mps: float,
                       path: str | os.PathLike[str], *, dynamic_range_db: float = 60.0,
                       title: str = 'Range-Doppler map') -> Path:
    """The range-Doppler map of one frame (the imaging node's ``range_doppler`` image).

    Parameters
    ----------
    map_db : ndarray, shape (K, F)
        ``ImagingResult.range_doppler``: rows range bins, columns Doppler bins with zero
        velocity at column F / 2.
    range_m : ndarray, shape (K,)
        Range of each row (m).
    velocity_step_mps : float
        Velocity of one Doppler column, ``lambda / (2 F T_loop)`` (m/s).
    dynamic_range_db : float
        Colour scale from the peak down to this far below it.
    """
    map_db = np.asarray(map_db, dtype=float)
    range_m = np.asarray(range_m, dtype=float)
    columns = map_db.shape[1]
    velocity = (np.arange(columns) - columns // 2) * velocity_step_mps
    half_bin = 0.5 * (range_m[1] - range_m[0]) if range_m.size > 1 else 0.5
    extent = (velocity[0] - velocity_step_mps / 2, velocity[-1] + velocity_step_mps / 2,
              range_m[0] - half_bin, range_m[-1] + half_bin)
    peak = float(np.max(map_db)) if map_db.size else 0.0
    figure, axis = plt.subplots(figsize=(7, 5.6))
    image = axis.imshow(map_db, origin='lower', aspect='auto', extent=extent, cmap='viridis',
                        vmin=peak - dynamic_range_db, vmax=peak, interpolation='nearest')
    axis.set_xlabel('radial velocity (m/s, receding +)')
    axis.set_ylabel('range (m)')
    axis.set_title(title)
    figure.colorbar(image, ax=axis, label='power (dB)')
    figure.tight_layout()
    return _save(figure, path)


#: Drawn extent of an angle axis the array does not measure (a 1D grid), deg.
ONE_POINT_AXIS_DEG = 10.0


def _draw_spectrum(axis: plt.Axes, spectrum: AngleSpectrum, reference_db: float,
                   dynamic_range_db: float) -> matplotlib.cm.ScalarMappable:
    """Draw grid cells as rectangles coloured by power relative to ``reference_db``."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    az = np.degrees(np.asarray(spectrum.azimuth_rad, dtype=float))
    el = np.degrees(np.asarray(spectrum.elevation_rad, dtype=float))
    # An axis the array does not measure has one point and step 0: draw it as a band.
    width = np.degrees(spectrum.azimuth_step_rad) or ONE_POINT_AXIS_DEG
    height = np.degrees(spectrum.elevation_step_rad) or ONE_POINT_AXIS_DEG
    level = _decibels(spectrum.power) - reference_db
    # One rectangle per grid point works for a full coarse grid and for scattered fine windows.
    cells = [Rectangle((a - width / 2, e - height / 2), width, height) for a, e in zip(az, el,
                                                                                       strict=True)]
    collection = PatchCollection(cells, cmap='viridis', edgecolors='none')
    collection.set_array(np.clip(level, -dynamic_range_db, 0.0))
    collection.set_clim(-dynamic_range_db, 0.0)
    axis.add_collection(collection)
    axis.set_xlim(az.max() + width / 2, az.min() - width / 2)  # azimuth + to the left
    axis.set_ylim(el.min() - height / 2, el.max() + height / 2)
    return collection


def plot_angle_spectra(coarse: AngleSpectrum, fine: AngleSpectrum | None,
                       path: str | os.PathLike[str], *,
                       detections_rad: np.ndarray | None = None,
                       truth_rad: np.ndarray | None = None,
                       dynamic_range_db: float = 30.0,
                       title: str = 'Angle spectra') -> Path:
    """Coarse and fine 2D angle spectra of one range bin (imaging paper Fig 6-7).

    Parameters
    ----------
    coarse : AngleSpectrum
        Spectrum on the coarse grid.
    fine : AngleSpectrum or None
        Spectrum on the refined windows (None when nothing was refined).
    detections_rad : ndarray, shape (D, 2), optional
        Detected (azimuth, elevation), drawn as red crosses on both panels.
    truth_rad : ndarray, shape (T, 2), optional
        True (azimuth, elevation), drawn as white circles.
    dynamic_range_db : float
        Colour scale below each panel's peak (dB).
    """
    panels = [('coarse grid', coarse)] + ([('fine grid', fine)] if fine is not None else [])
    figure, axes = plt.subplots(1, len(panels), figsize=(6.2 * len(panels), 4.6),
                                squeeze=False, layout='constrained')
    mappables = []
    for axis, (name, spectrum) in zip(axes[0], panels, strict=True):
        reference = float(np.max(_decibels(spectrum.power)))
        mappables.append(_draw_spectrum(axis, spectrum, reference, dynamic_range_db))
        for marks, style in ((truth_rad, dict(marker='o', s=80, facecolors='none',
                                                  edgecolors='w', linewidths=1.2,
                                                  label='truth')),
                             (detections_rad, dict(marker='x', s=60, c='r', linewidths=1.5,
                                                   label='detections'))):
            if marks is not None and len(marks):
                degrees = np.degrees(np.asarray(marks, dtype=float).reshape(-1, 2))
                axis.scatter(degrees[:, 0], degrees[:, 1], **style)
        axis.set_xlabel('azimuth (deg, left +)')
        axis.set_ylabel('elevation (deg, up +)')
        axis.set_title(f'{name}: {len(spectrum.power)} cells')
        if (detections_rad is not None and len(detections_rad)) or \
                (truth_rad is not None and len(truth_rad)):
            axis.legend(loc='upper right', fontsize=8)
    figure.colorbar(mappables[-1], ax=list(axes[0]), label='power below peak (dB)', shrink=0.9)
    figure.suptitle(title)
    return _save(figure, path)


def conic_values(coefficients: np.ndarray, re: np.ndarray, im: np.ndarray) -> np.ndarray:
    """Evaluate the conic ``a x^2 + b x y + c y^2 + d x + e y + f`` at ``(re, im)``."""
    a, b, c, d, e, f = np.asarray(coefficients, dtype=float)
    return a * re * re + b * re * im + c * im * im + d * re + e * im + f


def plot_etbf_trajectory(iq: np.ndarray, path: str | os.PathLike[str], *,
                         conic: np.ndarray | None = None,
                         center: tuple[float, float] | None = None,
                         title: str = 'ETBF trajectory') -> Path:
    """The I/Q trajectory of the tracked range bin and its fitted ellipse (motion paper Fig 6-7).

    Parameters
    ----------
    iq : ndarray of complex, shape (T,)
        Single-bin DFT value of each chirp.
    conic : ndarray, shape (6,), optional
        Fitted ellipse as conic coefficients ``(a, b, c, d, e, f)`` of
        ``a x^2 + b x y + c y^2 + d x + e y + f = 0`` with x = Re, y = Im (Halir-Flusser form).
    center : (float, float), optional
        Fitted centre (Re_0, Im_0): the static clutter term.
    """
    iq = np.asarray(iq)
    figure, axis = plt.subplots(figsize=(5.8, 5.6))
    order = np.linspace(0.0, 1.0, iq.size) if iq.size else np.zeros(0)
    scatter = axis.scatter(iq.real, iq.imag, c=order, cmap='plasma', s=5, edgecolors='none',
                           label='chirps')
    if conic is not None:
        span_re = np.ptp(iq.real) if iq.size else 1.0
        span_im = np.ptp(iq.imag) if iq.size else 1.0
        margin = 0.6 * max(span_re, span_im, np.finfo(float).eps)
        grid_re, grid_im = np.meshgrid(
            np.linspace(iq.real.min() - margin, iq.real.max() + margin, 400),
            np.linspace(iq.imag.min() - margin, iq.imag.max() + margin, 400))
        axis.contour(grid_re, grid_im, conic_values(conic, grid_re, grid_im), levels=[0.0],
                     colors='g', linewidths=1.6)
        axis.plot([], [], 'g-', label='fitted ellipse')
    if center is not None:
        axis.plot(center[0], center[1], 'g+', ms=12, mew=2, label='centre (static term)')
    axis.set_xlabel('Re F(k)')
    axis.set_ylabel('Im F(k)')
    axis.set_aspect('equal', adjustable='datalim')
    axis.grid(True, alpha=0.3)
    axis.legend(loc='upper right', fontsize=8)
    figure.colorbar(scatter, ax=axis, label='time (fraction of the record)', shrink=0.8)
    axis.set_title(title)
    figure.tight_layout()
    return _save(figure, path)


def broken_at_gaps(times: np.ndarray, values: np.ndarray, factor: float = 3.0
                   ) -> tuple[np.ndarray, np.ndarray]:
    """``times, values`` with a NaN inserted wherever consecutive samples are more than
    ``factor`` times the typical frame gap apart (lost frames), so no line is drawn across.

    The typical gap is the median of the gaps longer than the median chirp spacing (the gaps
    between frames), or the median spacing when the sampling is uniform.
    """
    times = np.asarray(times, dtype=float)
    values = np.asarray(values, dtype=float)
    if times.size < 3:
        return times, values
    steps = np.diff(times)
    typical = float(np.median(steps))
    between = steps[steps > 1.5 * typical]
    frame_gap = float(np.median(between)) if between.size else typical
    cut = np.flatnonzero(steps > factor * max(frame_gap, typical)) + 1
    return np.insert(times, cut, np.nan), np.insert(values, cut, np.nan)


_SEGMENT_STYLES = ('-', '--', '-.', ':')


def _plot_segments(axis: plt.Axes, times: np.ndarray, values: np.ndarray,
                   segments: np.ndarray, label: str, color: str | None = None) -> None:
    """One line per segment (its own style, the track's colour), broken at gaps."""
    unique = np.unique(segments)
    if color is None:
        color = plt.rcParams['axes.prop_cycle'].by_key()['color'][0]
    for number, segment in enumerate(unique):
        mine = segments == segment
        t, v = broken_at_gaps(times[mine], values[mine])
        name = label if unique.size == 1 else f'{label}, segment {int(segment)}'
        axis.plot(t, v, lw=1.2, ls=_SEGMENT_STYLES[number % len(_SEGMENT_STYLES)],
                  color=color, label=name)


def _segment_error(first: MotionSeries, truth: MotionSeries) -> np.ndarray:
    """Displacement error against the truth, each segment compared from its own first sample
    (a new segment restarts at 0; the first is aligned as the truth was)."""
    true = np.interp(first.times_s, truth.times_s, truth.displacement_m)
    error = first.displacement_m - true
    segments = first.segments
    for segment in np.unique(segments)[1:]:
        mine = np.flatnonzero(segments == segment)
        start = mine[np.isfinite(error[mine])]
        if start.size:
            error[mine] -= error[start[0]]
    return error


def plot_motion(series: Sequence[MotionSeries], path: str | os.PathLike[str], *,
                truth: MotionSeries | None = None, title: str = 'Displacement and velocity'
                ) -> Path:
    """Displacement and velocity over time, with the truth and the errors when given.

    Invalid stretches (NaN samples) and lost frames are drawn as gaps, never bridged by a
    line; each continuity segment of a track is a separate line (own style, same colour).

    Parameters
    ----------
    series : sequence of MotionSeries
        Measured tracks (times on a common origin).
    truth : MotionSeries, optional
        The true motion of the first track; its times need not match (interpolated).
    """
    rows = 3 if truth is not None and series else 2
    figure, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows + 0.6), sharex=True)
    if truth is not None:
        axes[0].plot(truth.times_s, truth.displacement_m * 1e3, 'k--', lw=1.0, label='truth')
        axes[1].plot(truth.times_s, truth.velocity_mps * 1e3, 'k--', lw=1.0, label='truth')
    colors = plt.rcParams['axes.prop_cycle'].by_key()['color']
    for number, track in enumerate(series):
        color = colors[number % len(colors)]
        _plot_segments(axes[0], track.times_s, track.displacement_m * 1e3, track.segments,
                       track.label, color)
        _plot_segments(axes[1], track.velocity_times, track.velocity_mps * 1e3,
                       track.segments, track.label, color)
    axes[0].set_ylabel('displacement (mm)')
    axes[1].set_ylabel('velocity (mm/s)')
    if truth is not None and series:  # the third row
        first = series[0]
        true_velocity = np.interp(first.velocity_times, truth.times_s, truth.velocity_mps)
        displacement_error = _segment_error(first, truth) * 1e3
        velocity_error = (first.velocity_mps - true_velocity) * 1e3
        axes[2].plot(*broken_at_gaps(first.times_s, displacement_error), lw=1.0,
                     label='displacement (mm)')
        axes[2].plot(*broken_at_gaps(first.velocity_times, velocity_error), lw=1.0,
                     alpha=0.8, label='velocity (mm/s)')
        worst_d = np.nanmax(np.abs(displacement_error)) \
            if np.any(np.isfinite(displacement_error)) else np.nan
        worst_v = np.nanmax(np.abs(velocity_error)) if np.any(np.isfinite(velocity_error)) \
            else np.nan
        axes[2].set_ylabel('error')
        axes[2].set_title(f'{first.label} error: max |displacement| {worst_d:.3f} mm, '
                          f'max |velocity| {worst_v:.3f} mm/s', fontsize=9)
    axes[-1].set_xlabel('time (s)')
    for axis in axes:
        axis.grid(True, alpha=0.3)
        if axis.get_legend_handles_labels()[0]:
            axis.legend(loc='best', fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    return _save(figure, path)


def plot_periodic(frequencies_hz: np.ndarray, spectrum_m: np.ndarray,
                  path: str | os.PathLike[str], *, dominant_hz: float,
                  breathing_hz: float | None = None, heart_hz: float | None = None,
                  history: np.ndarray | None = None, window_s: float | None = None,
                  title: str = 'Periodic motion') -> Path:
    """Spectrum of the last periodic-motion window and, when given, the rates over time.

    Parameters
    ----------
    frequencies_hz, spectrum_m : ndarray, shape (F,)
        Amplitude spectrum of the detrended displacement (m).
    dominant_hz : float
        Dominant frequency, marked.
    breathing_hz, heart_hz : float, optional
        Confident breathing and heart rates (Hz), marked; their bands are shaded.
    history : ndarray, shape (E, 4), optional
        Per estimate: time (s), dominant frequency, breathing rate, heart rate (Hz; NaN when
        not confident).
    window_s : float, optional
        Length of the window (for the title).
    """
    from fmcw_radar.core.tracking.periodic import BREATHING_BAND_HZ, HEART_BAND_HZ

    rows = 2 if history is not None and len(history) else 1
    figure, axes = plt.subplots(rows, 1, figsize=(9, 3.4 * rows + 0.4), squeeze=False)
    axis = axes[0, 0]
    frequencies = np.asarray(frequencies_hz, dtype=float)
    spectrum = np.asarray(spectrum_m, dtype=float)
    shown = frequencies <= max(5.0, 1.5 * dominant_hz) if np.isfinite(dominant_hz) else \
        frequencies <= 5.0
    axis.semilogy(frequencies[shown], np.maximum(spectrum[shown], 1e-12) * 1e3, lw=1.0,
                  label='amplitude spectrum')
    axis.axvspan(*BREATHING_BAND_HZ, color='tab:blue', alpha=0.08, label='breathing band')
    axis.axvspan(*HEART_BAND_HZ, color='tab:red', alpha=0.06, label='heart band')
    marks = [('dominant', dominant_hz, 'k'), ('breathing', breathing_hz, 'tab:blue'),
             ('heart', heart_hz, 'tab:red')]
    for name, value, color in marks:
        if value is not None and np.isfinite(value):
            axis.axvline(value, color=color, ls='--', lw=1.0,
                         label=f'{name} {value:.3f} Hz ({value * 60:.1f} /min)')
    axis.set_xlabel('frequency (Hz)')
    axis.set_ylabel('amplitude (mm)')
    axis.grid(True, which='both', alpha=0.3)
    axis.legend(loc='upper right', fontsize=8)
    window = f', last {window_s:.1f} s' if window_s else ''
    axis.set_title(f'spectrum of the detrended displacement{window}', fontsize=9)
    if rows == 2:
        rates = np.asarray(history, dtype=float)
        lower = axes[1, 0]
        for column, name in ((1, 'dominant'), (2, 'breathing'), (3, 'heart')):
            lower.plot(rates[:, 0], rates[:, column] * 60, marker='.', lw=1.0, label=name)
        lower.set_xlabel('time (s)')
        lower.set_ylabel('rate (per minute)')
        lower.grid(True, alpha=0.3)
        lower.legend(loc='best', fontsize=8)
    figure.suptitle(title)
    figure.tight_layout()
    return _save(figure, path)
