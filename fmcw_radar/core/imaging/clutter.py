"""Static clutter removal: none, the mean over a frame's chirps, or a slow background over frames.

Modes (``clutter_removal`` in :class:`~fmcw_radar.core.imaging.params.ImagingParams`):

- ``chirp_mean`` (paper A eq 8): subtract each frame's mean over its chirps from every chirp.
  Stateless, but it also takes everything whose phase hardly turns within the frame: a mover at
  radial speed ``v`` keeps ``1 - |D_M(4 pi v T / lambda)|^2`` of its power (``D_M`` the
  Dirichlet kernel of the M chirps ``T`` apart). :func:`chirp_mean_cutoff_mps` is the speed of
  half power: 0.064 m/s for 96 chirps of 180 us at 60 GHz, 11 m/s for 2 chirps 57 us apart,
  infinite for one chirp per TX slot (the result is exactly zero). Breathing or seated people
  (mm/s) are removed with any practical frame.
- ``background``: subtract a slow moving average, over frames, of the complex range profile
  (mean over chirps, per channel and range bin), :class:`BackgroundRemoval`. Walls, furniture
  and antenna coupling keep their phase from frame to frame and are removed; a breathing person
  (phase swinging by radians over a breath) and movers (which change bins) are kept.
- ``none``: nothing removed (walls and DC leakage stay: see the range guards).
- ``auto`` (the default): ``chirp_mean`` where its cut-off speed is at most
  ``clutter_min_speed_mps``, else ``background`` (:func:`resolve_clutter_mode`).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from fmcw_radar.core.config import RadarConfig
from fmcw_radar.core.imaging.range_processing import remove_static_clutter

#: Share of a mover's power that chirp-mean removal may take at the cut-off speed (-3 dB).
CUTOFF_POWER_LOSS = 0.5
#: A background this many times the largest magnitude a normalised frame's spectrum can have
#: per sample (about 2^30, 90 dB) means the input changed its units or gain: the background
#: restarts rather than overflow the frame's float32 numbers.
RESTART_RATIO = 2.0**30


def chirp_mean_kept_power(phase_step_rad: np.ndarray | float, chirps: int) -> np.ndarray:
    """Share of a mover's power that chirp-mean removal keeps, ``1 - |D_M(x)|^2``.

    Parameters
    ----------
    phase_step_rad : float or ndarray
        Doppler phase advance ``x = 4 pi v T_loop / lambda`` from one chirp (of a TX) to the
        next, rad.
    chirps : int
        Chirps per TX in the frame, M >= 1.

    Returns
    -------
    ndarray
        In [0, 1]: 0 for a static target (and for M = 1, whatever the speed).
    """
    x = np.asarray(phase_step_rad, dtype=float)
    half = np.sin(x / 2)
    with np.errstate(divide='ignore', invalid='ignore'):
        dirichlet = np.where(np.abs(half) > 1e-12, np.sin(chirps * x / 2) / (chirps * half),
                             1.0)
    return np.clip(1.0 - dirichlet**2, 0.0, 1.0)


def chirp_mean_cutoff_mps(config: RadarConfig) -> float:
    """Radial speed below which chirp-mean removal takes over half a mover's power, m/s.

    ``inf`` for one chirp per TX slot. For M >= 2 it is the first zero of
    ``|D_M(x)|^2 - 1/2`` on ``(0, 2 pi / M]``, ``v = x lambda / (4 pi T_loop)``.
    """
    chirps = config.chirps_per_frame
    if chirps < 2:
        return math.inf
    step = brentq(lambda x: float(chirp_mean_kept_power(x, chirps)) - CUTOFF_POWER_LOSS,
                  1e-9, 2 * np.pi / chirps, xtol=1e-12)
    return float(step * config.wavelength_m / (4 * np.pi * config.chirp_loop_s))


def resolve_clutter_mode(mode: str, config: RadarConfig, min_speed_mps: float) -> str:
    """The removal used for ``mode``: ``auto`` becomes ``chirp_mean`` or ``background``."""
    if mode != 'auto':
        return mode
    return 'chirp_mean' if chirp_mean_cutoff_mps(config) <= min_speed_mps else 'background'


def clutter_warning(mode: str, config: RadarConfig, min_speed_mps: float) -> str | None:
    """Why the resolved ``mode`` removes what it should keep, or None.

    Only ``chirp_mean`` warns: when its cut-off speed exceeds ``min_speed_mps``.
    """
    if mode != 'chirp_mean':
        return None
    cutoff = chirp_mean_cutoff_mps(config)
    if cutoff <= min_speed_mps:
        return None
    chirps = config.chirps_per_frame
    if math.isinf(cutoff):
        what = 'with one chirp per TX slot it removes everything (the result is exactly zero)'
    else:
        what = (f'with {chirps} chirps {config.chirp_loop_s * 1e6:.4g} us apart it removes '
                f'more than half the power of anything slower than {cutoff:.3g} m/s')
    return (f'clutter_removal chirp_mean: {what}, above clutter_min_speed_mps = '
            f'{min_speed_mps:g} m/s; use clutter_removal background (or auto) to keep slow '
            'and static-but-breathing targets')


class BackgroundRemoval:
    """A slow moving average of the complex range profile over frames, subtracted per frame.

    The profile of a frame is its mean over chirps, per channel and range bin, ``(L, K)``.
    Frame ``n`` has ``B_{n-1}`` subtracted from every chirp, then the background is updated,
    ``B_n = B_{n-1} + a_n (P_n - B_{n-1})``:

    - start-up: the first frame has no background yet and gets its own mean (the same as
      ``chirp_mean``); then ``a_n = 1 / (n + 1)`` (the plain mean of the frames so far) until
      that falls to ``a = 1 - exp(-T_frame / tau)``, from where on it is an exponential
      average of time constant ``tau``. Walls are thus removed from the second frame on; a
      target present from the start leaves a fading negative copy (1/n of it) while the
      average fills.
    - state: kept here in complex128 and in absolute units (each frame may come with its own
      power-of-two scale, see :meth:`remove`); :meth:`reset` forgets it. The pipeline owns one
      and builds a new one with every configuration or parameter change.
    - time: one frame counts ``frame_period_s`` whatever its stamp (a dropped frame makes the
      average a little slower, nothing else).
    - a frame whose largest sample is over 90 dB below the background (``RESTART_RATIO``:
      the source changed gain or units) restarts it, as a first frame.

    Parameters
    ----------
    time_constant_s : float
        ``tau``, s.
    frame_period_s : float
        Time between frames, s.
    """

    def __init__(self, time_constant_s: float, frame_period_s: float) -> None:
        self.time_constant_s = float(time_constant_s)
        self.rate = -math.expm1(-frame_period_s / self.time_constant_s)
        self.background: np.ndarray | None = None
        self.frames = 0

    def copy(self) -> BackgroundRemoval:
        """An independent copy of this state."""
        twin = BackgroundRemoval.__new__(BackgroundRemoval)
        twin.time_constant_s, twin.rate, twin.frames = \
            self.time_constant_s, self.rate, self.frames
        twin.background = None if self.background is None else self.background.copy()
        return twin

    def reset(self) -> None:
        """Forget the background (the next frame starts again)."""
        self.background, self.frames = None, 0

    def remove(self, spectrum: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """Subtract the background from one frame's range spectrum and update it.

        Parameters
        ----------
        spectrum : ndarray, shape (M, L, K), complex64
            Range spectrum of the frame, in units of ``scale`` times the absolute ones.
        scale : float
            Factor the frame's samples were multiplied by (a power of two).

        Returns
        -------
        ndarray, shape (M, L, K), complex64
        """
        profile = spectrum.mean(axis=0, dtype=np.complex128) / scale  # absolute units
        if self.background is not None and \
                float(np.max(np.abs(self.background))) * scale > RESTART_RATIO:
            self.reset()  # the frames fell > 90 dB below the background: start afresh
        if self.background is None:
            self.background = profile
            self.frames = 1
            return remove_static_clutter(spectrum)
        residual = spectrum - (self.background * scale).astype(np.complex64)
        self.frames += 1
        self.background += max(1.0 / self.frames, self.rate) * (profile - self.background)
        return residual
