"""Angle grids and steering dictionaries built from the configuration's virtual array.

Every dictionary comes from :func:`fmcw_radar.core.array_geometry.steering_vectors`, the one
angle-to-phase convention that the simulator also uses, so a source at azimuth +20 deg,
elevation +10 deg is estimated at (+20, +10), not mirrored.

Grids
-----
The coarse grid has ``Q_a x Q_e`` cells over the azimuth x elevation field of view, centred on
boresight; its points are the cell centres ``-FOV/2 + step (i + 1/2)``. The fine lattice has
step ``coarse step / k_zoom`` and contains every coarse centre; for odd ``k_zoom`` it is the
centres of ``Q k_zoom`` fine cells, for even ``k_zoom`` the ``Q k_zoom + 1`` cell edges. The
refinement window of coarse cell ``i`` spans lattice points within ``k_zoom`` steps of its
centre (paper step 9: ``[theta_d - FOV/Q, theta_d + FOV/Q]`` in ``2 k_zoom`` steps), so the
windows of neighbouring cells share lattice points and their union is one joint dictionary.
Dictionaries are flattened elevation-major: index ``e * num_azimuth + a``.

An angle the virtual array cannot measure (:func:`~fmcw_radar.core.array_geometry.angle_support`:
no aperture along y for azimuth, along z for elevation) gets a single-point axis at 0 rad
(:meth:`AxisGrid.fixed`): a linear array along y is imaged on a 1D azimuth grid, its points at
elevation 0, with no 2D work.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fmcw_radar.core.array_geometry import AngleSupport, steering_vectors
from fmcw_radar.core.config import RadarConfig
from fmcw_radar.core.imaging.params import ImagingParams


@dataclass(frozen=True)
class AxisGrid:
    """One angle axis: coarse cell centres and the fine lattice (radians)."""

    fov_rad: float
    coarse_cells: int
    k_zoom: int

    @classmethod
    def fixed(cls) -> AxisGrid:
        """An axis the array cannot measure: one point at 0 rad (coarse and fine)."""
        return cls(0.0, 1, 1)

    @property
    def measured(self) -> bool:
        """False for a :meth:`fixed` axis."""
        return self.fov_rad > 0

    @property
    def coarse_step(self) -> float:
        return self.fov_rad / self.coarse_cells

    @property
    def fine_step(self) -> float:
        return self.coarse_step / self.k_zoom

    @cached_property
    def coarse(self) -> np.ndarray:
        """Coarse cell centres, shape (coarse_cells,), rad."""
        return -self.fov_rad / 2 + self.coarse_step * (np.arange(self.coarse_cells) + 0.5)

    @property
    def fine_count(self) -> int:
        return self.coarse_cells * self.k_zoom + (1 - self.k_zoom % 2)

    @cached_property
    def fine(self) -> np.ndarray:
        """Fine lattice, shape (fine_count,), rad."""
        return self.coarse[0] + (np.arange(self.fine_count) - self.k_zoom // 2) * self.fine_step

    @cached_property
    def coarse_on_fine(self) -> np.ndarray:
        """Lattice index of every coarse centre, shape (coarse_cells,)."""
        return np.arange(self.coarse_cells) * self.k_zoom + self.k_zoom // 2

    @cached_property
    def window_cover(self) -> np.ndarray:
        """``cover[i, j]``: lattice point ``j`` lies in the refinement window of coarse cell ``i``.

        Shape (coarse_cells, fine_count), bool.
        """
        distance = np.abs(np.arange(self.fine_count)[None, :] - self.coarse_on_fine[:, None])
        return distance <= self.k_zoom

    def nearest_fine(self, angle_rad: np.ndarray) -> np.ndarray:
        """Lattice index nearest to each angle (clipped to the lattice)."""
        if not self.measured:
            return np.zeros(np.shape(angle_rad), dtype=int)
        index = np.rint((np.asarray(angle_rad) - self.fine[0]) / self.fine_step).astype(int)
        return np.clip(index, 0, self.fine_count - 1)


@dataclass(frozen=True)
class AngleGrid:
    """Coarse grid and fine lattice over azimuth and elevation."""

    azimuth: AxisGrid
    elevation: AxisGrid

    @classmethod
    def from_params(cls, params: ImagingParams,
                    support: AngleSupport | None = None) -> AngleGrid:
        """Grid of an :class:`~fmcw_radar.core.imaging.params.ImagingParams`.

        With ``support`` (the array's :class:`AngleSupport`), an angle it cannot measure
        gets a fixed single-point axis at 0 rad; without, both axes are gridded.
        """
        azimuth = AxisGrid(params.azimuth_fov_rad, params.coarse_azimuth_cells, params.k_zoom)
        elevation = AxisGrid(params.elevation_fov_rad, params.coarse_elevation_cells,
                             params.k_zoom)
        if support is not None:
            azimuth = azimuth if support.azimuth else AxisGrid.fixed()
            elevation = elevation if support.elevation else AxisGrid.fixed()
        return cls(azimuth, elevation)

    @property
    def coarse_shape(self) -> tuple[int, int]:
        """(elevation cells, azimuth cells)."""
        return (self.elevation.coarse_cells, self.azimuth.coarse_cells)

    @property
    def fine_shape(self) -> tuple[int, int]:
        """(elevation lattice points, azimuth lattice points)."""
        return (self.elevation.fine_count, self.azimuth.fine_count)

    def coarse_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Azimuth and elevation of every coarse point, each shape (E * A,), rad."""
        elevation, azimuth = np.meshgrid(self.elevation.coarse, self.azimuth.coarse,
                                         indexing='ij')
        return azimuth.ravel(), elevation.ravel()

    def fine_angles(self) -> tuple[np.ndarray, np.ndarray]:
        """Azimuth and elevation of every lattice point, each shape (E_f * A_f,), rad."""
        elevation, azimuth = np.meshgrid(self.elevation.fine, self.azimuth.fine, indexing='ij')
        return azimuth.ravel(), elevation.ravel()


def dictionary(config: RadarConfig, azimuth_rad: np.ndarray, elevation_rad: np.ndarray,
               dtype: type = np.complex64) -> np.ndarray:
    """Steering dictionary, rows ``a(az_g, el_g)``; shape (G, L) for G directions."""
    return np.ascontiguousarray(steering_vectors(config.virtual_positions_m, config.wavelength_m,
                                                 azimuth_rad, elevation_rad, dtype=dtype))
