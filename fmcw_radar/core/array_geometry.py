"""Directions and steering vectors: the one angle convention shared by simulator and estimators.

REP 103 axes: x forward (boresight), y left, z up. Azimuth is measured from x towards +y
(positive to the left), elevation from the x-y plane towards +z (positive up). The unit vector
towards (azimuth, elevation) is ``k = [cos(el) cos(az), cos(el) sin(az), sin(el)]``.

A far-field source in direction ``k`` reaches the virtual element at position ``p`` (TX position
plus RX position) with round-trip delay ``tau = 2 R / c - k . p / c``. With TI's sample
convention ``x(t) = exp(+j (2 pi f_b t + 2 pi f_c tau))`` the element's phase is therefore
``-2 pi k . p / lambda`` plus a common term, so the steering vector is
``a(az, el) = exp(-j 2 pi (P k) / lambda)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike


def direction_vectors(azimuth_rad: ArrayLike, elevation_rad: ArrayLike) -> np.ndarray:
    """Unit vectors towards the given directions.

    Parameters
    ----------
    azimuth_rad, elevation_rad : array_like
        Angles in radians, broadcast against each other.

    Returns
    -------
    ndarray, shape (..., 3)
        ``[cos(el) cos(az), cos(el) sin(az), sin(el)]`` in REP 103 axes.
    """
    azimuth = np.asarray(azimuth_rad, dtype=float)
    elevation = np.asarray(elevation_rad, dtype=float)
    azimuth, elevation = np.broadcast_arrays(azimuth, elevation)
    cos_el = np.cos(elevation)
    return np.stack([cos_el * np.cos(azimuth), cos_el * np.sin(azimuth), np.sin(elevation)],
                    axis=-1)


def path_difference_m(virtual_positions_m: ArrayLike, azimuth_rad: ArrayLike,
                      elevation_rad: ArrayLike) -> np.ndarray:
    """Path shortening ``k . p`` of each element towards each direction.

    Returns
    -------
    ndarray, shape (..., L)
        Metres; the round-trip delay of element ``l`` is ``2 R / c - out[..., l] / c``.
    """
    positions = np.asarray(virtual_positions_m, dtype=float)
    return direction_vectors(azimuth_rad, elevation_rad) @ positions.T


def steering_vectors(virtual_positions_m: ArrayLike, wavelength_m: float,
                     azimuth_rad: ArrayLike, elevation_rad: ArrayLike,
                     dtype: type = np.complex128) -> np.ndarray:
    """Array response ``exp(-j 2 pi (k . p) / lambda)`` for each direction.

    Parameters
    ----------
    virtual_positions_m : array_like, shape (L, 3)
        Virtual element positions in channel order (``RadarConfig.virtual_positions_m``).
    wavelength_m : float
        Carrier wavelength (``RadarConfig.wavelength_m``).
    azimuth_rad, elevation_rad : array_like
        Directions, broadcast against each other; radians.
    dtype : numpy complex dtype
        ``np.complex64`` halves memory and time for the estimators.

    Returns
    -------
    ndarray, shape (..., L)
        Unit-modulus steering vectors (not normalised to unit norm).
    """
    phase = (-2 * np.pi / wavelength_m) * path_difference_m(virtual_positions_m, azimuth_rad,
                                                             elevation_rad)
    return np.exp(1j * phase).astype(dtype, copy=False)


#: Position spreads below this fraction of a wavelength count as no aperture.
APERTURE_TOLERANCE_WAVELENGTHS = 1e-3


@dataclass(frozen=True)
class AngleSupport:
    """Which angles a virtual array can measure (:func:`angle_support`).

    Attributes
    ----------
    azimuth, elevation : bool
        Whether the array has aperture for the angle (positions spread along y, along z).
    azimuth_aperture_m, elevation_aperture_m : float
        Extent of the virtual positions along y and along z, m.
    kind : str
        ``'planar'`` (both angles), ``'linear'`` (one angle: azimuth for a row along y,
        elevation for a column along z) or ``'point'`` (no angle).
    """

    azimuth: bool
    elevation: bool
    azimuth_aperture_m: float
    elevation_aperture_m: float
    kind: str

    @property
    def angles(self) -> str:
        """What a point's direction carries: 'azimuth, elevation', 'azimuth', ... or 'none'."""
        names = [name for name, on in (('azimuth', self.azimuth),
                                       ('elevation', self.elevation)) if on]
        return ', '.join(names) or 'none'


def angle_support(virtual_positions_m: ArrayLike, wavelength_m: float) -> AngleSupport:
    """Derive the angle problem a virtual array poses from its element positions.

    The phase of element ``p`` towards ``(az, el)`` is ``-2 pi/lambda (p_x cos el cos az +
    p_y cos el sin az + p_z sin el)``: azimuth is measured through the spread of ``p_y``,
    elevation through the spread of ``p_z`` (``p_x``, along boresight, adds only a slowly
    varying common term). The rank of the centred ``(p_y, p_z)`` positions decides:

    - rank 2 (an L, a plane): both angles, a 2D grid;
    - rank 1 (a line): one angle, along the line's dominant axis (y: azimuth, z:
      elevation); a line tilted in the y-z plane measures the cone angle about its axis, which
      is reported along that dominant axis;
    - rank 0 (one element, or all co-located): no angle.

    Parameters
    ----------
    virtual_positions_m : array_like, shape (L, 3)
    wavelength_m : float

    Returns
    -------
    AngleSupport
    """
    positions = np.asarray(virtual_positions_m, dtype=float).reshape(-1, 3)
    transverse = positions[:, 1:] - positions[:, 1:].mean(axis=0)
    tolerance = APERTURE_TOLERANCE_WAVELENGTHS * wavelength_m
    extent_y, extent_z = (float(np.ptp(transverse[:, axis])) for axis in (0, 1))
    _, singular, right = np.linalg.svd(transverse, full_matrices=False)
    rank = int(np.sum(singular > tolerance))
    if rank >= 2:
        azimuth = elevation = True
    elif rank == 1:
        azimuth = bool(abs(right[0, 0]) >= abs(right[0, 1]))
        elevation = not azimuth
    else:
        azimuth = elevation = False
    kind = {0: 'point', 1: 'linear'}.get(rank, 'planar')
    return AngleSupport(azimuth=azimuth, elevation=elevation, azimuth_aperture_m=extent_y,
                        elevation_aperture_m=extent_z, kind=kind)
