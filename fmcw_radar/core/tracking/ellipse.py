"""Ellipse fits of the ETBF trajectory (motion paper eq 21): free fit and known-shape arc fit.

The DFT of a moving target at one bin traces ``z = c + a e^{i Theta} + b e^{-i Theta}`` in the
complex plane, ``Theta = 4 pi R / lambda + const``: an ellipse whose centre ``c`` holds the
static clutter and DC, and whose shape comes from the window response at ``k - f`` (``a``) and,
for real samples, at ``k + f`` (``b``, the negative-frequency half). The eccentric anomaly of
the ellipse is ``Theta`` plus a constant, so the phase of a point is measured in the ellipse's
principal frame after scaling both semi-axes to one (eq 23-24 generalised to a tilted ellipse).

Two fits:

- :func:`fit_ellipse`: Halir-Flusser direct least squares (a numerically stable form of
  Fitzgibbon's fit) on centred and scaled coordinates, with conditioning checks. Needs the
  trajectory to cover a good part of the ellipse (about a revolution).
- :func:`fit_known_shape`: the arc mode, for motions shorter than lambda / 2. The shape (axis
  ratio and tilt, eq 12-13) follows from the window response at the target's fractional bin, so
  only the centre and the size are unknown: in coordinates whitened by the known shape the arc
  lies on a circle, fitted linearly (Kasa fit on centred coordinates).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmcw_radar.core.tracking.single_bin_dft import WindowName

#: Smallest ratio of minor to major semi-axis accepted from a free fit (a flatter conic is a
#: line-like degenerate fit, not a trajectory).
MIN_AXIS_RATIO = 0.02

#: Largest condition number of the scatter blocks of the Halir-Flusser fit.
MAX_CONDITION = 1e12


class EllipseFitError(ValueError):
    """A fit that failed or is ill-conditioned; the message says why."""


@dataclass(frozen=True)
class Ellipse:
    """An ellipse in the complex plane, by its centre, principal axes and semi-axes.

    Attributes
    ----------
    center : tuple of float
        ``(re, im)`` of the centre.
    rotation : ndarray, shape (2, 2)
        Proper rotation (determinant +1) whose columns are the principal axes.
    semi_axes : tuple of float
        Semi-axis lengths along the two columns of ``rotation`` (both > 0).
    """

    center: tuple[float, float]
    rotation: np.ndarray
    semi_axes: tuple[float, float]

    @property
    def center_complex(self) -> complex:
        return complex(self.center[0], self.center[1])

    @property
    def size(self) -> float:
        """Geometric mean of the semi-axes (the radius of the equal-area circle)."""
        return float(np.sqrt(self.semi_axes[0] * self.semi_axes[1]))

    @property
    def axis_ratio(self) -> float:
        """Minor over major semi-axis, in (0, 1]."""
        return float(min(self.semi_axes) / max(self.semi_axes))

    @property
    def conic(self) -> np.ndarray:
        """Conic coefficients ``(a, b, c, d, e, f)`` of ``a x^2 + b xy + c y^2 + d x + e y + f``."""
        inverse = self.rotation @ np.diag(1 / np.square(self.semi_axes)) @ self.rotation.T
        x0, y0 = self.center
        a, b, c = inverse[0, 0], 2 * inverse[0, 1], inverse[1, 1]
        d = -2 * a * x0 - b * y0
        e = -2 * c * y0 - b * x0
        f = a * x0 * x0 + b * x0 * y0 + c * y0 * y0 - 1.0
        return np.array([a, b, c, d, e, f])

    def normalized(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points in the ellipse's frame with both semi-axes scaled to one.

        Parameters
        ----------
        points : ndarray of complex, shape (n,)

        Returns
        -------
        u, v : ndarray of float, shape (n,)
            Coordinates along the first and second principal axis over the semi-axes; points
            on the ellipse have ``u^2 + v^2 = 1``.
        """
        dx = points.real - self.center[0]
        dy = points.imag - self.center[1]
        r = self.rotation
        u = (r[0, 0] * dx + r[1, 0] * dy) / self.semi_axes[0]
        v = (r[0, 1] * dx + r[1, 1] * dy) / self.semi_axes[1]
        return u, v

    def phase(self, points: np.ndarray) -> np.ndarray:
        """Wrapped eccentric anomaly of each point (rad, in (-pi, pi]).

        The rotation is proper, so the anomaly grows counter-clockwise, as ``Theta`` does for
        a target moving away (``|a| > |b|``).
        """
        u, v = self.normalized(points)
        return np.arctan2(v, u)

    def radial_residual(self, points: np.ndarray) -> np.ndarray:
        """Normalised radius minus one of each point (0 on the ellipse)."""
        u, v = self.normalized(points)
        return np.hypot(u, v) - 1.0


def ellipse_from_matrix(center: complex, shape: np.ndarray) -> Ellipse:
    """The ellipse ``center + shape @ (cos t, sin t)`` for a real 2 x 2 ``shape``."""
    left, sigma, _ = np.linalg.svd(shape)
    if np.linalg.det(left) < 0:
        left = left * np.array([1.0, -1.0])
    if not np.all(sigma > 0) or not np.all(np.isfinite(sigma)):
        raise EllipseFitError(f'degenerate shape matrix (singular values {sigma})')
    return Ellipse((float(center.real), float(center.imag)), left,
                   (float(sigma[0]), float(sigma[1])))


def ellipse_from_conic(conic: np.ndarray) -> Ellipse:
    """Centre, principal axes and semi-axes of the conic ``(a, b, c, d, e, f)``.

    Raises
    ------
    EllipseFitError
        If the conic is not a real, non-degenerate ellipse.
    """
    a, b, c, d, e, f = (float(v) for v in conic)
    discriminant = 4 * a * c - b * b
    if not discriminant > 0:
        raise EllipseFitError(f'conic is not an ellipse (4ac - b^2 = {discriminant:.3g})')
    x0 = (b * e - 2 * c * d) / discriminant
    y0 = (b * d - 2 * a * e) / discriminant
    value_at_center = f + (d * x0 + e * y0) / 2
    quadratic = np.array([[a, b / 2], [b / 2, c]])
    eigenvalues, vectors = np.linalg.eigh(quadratic)
    squared = -value_at_center / eigenvalues
    if not np.all(squared > 0) or not np.all(np.isfinite(squared)):
        raise EllipseFitError('conic is an imaginary or degenerate ellipse')
    if np.linalg.det(vectors) < 0:
        vectors = vectors * np.array([1.0, -1.0])
    semi = np.sqrt(squared)
    return Ellipse((x0, y0), vectors, (float(semi[0]), float(semi[1])))


def _conditioning(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """Centred, scaled coordinates (x, y) and the centre and scale used."""
    if points.ndim != 1:
        raise EllipseFitError(f'points must be a 1-D complex array, got shape {points.shape}')
    finite = points[np.isfinite(points)]
    mean = finite.mean()
    scale = float(np.sqrt(np.mean(np.abs(finite - mean) ** 2)))
    if not scale > 0 or not np.isfinite(scale):
        raise EllipseFitError('all points coincide')
    x = (finite.real - mean.real) / scale
    y = (finite.imag - mean.imag) / scale
    return x, y, float(mean.real), float(mean.imag), scale


def fit_ellipse(points: np.ndarray, min_points: int = 6) -> Ellipse:
    """Direct least-squares ellipse fit (Halir and Flusser 1998) with conditioning checks.

    Parameters
    ----------
    points : ndarray of complex, shape (n,)
        Trajectory points (``re + i im``); non-finite points are ignored.
    min_points : int
        Fewest finite points accepted (at least 6).

    Returns
    -------
    Ellipse

    Raises
    ------
    EllipseFitError
        Too few points, coincident or collinear points, an ill-conditioned scatter matrix, no
        elliptic solution, or a near-degenerate (line-like) ellipse.
    """
    points = np.asarray(points)
    count = int(np.count_nonzero(np.isfinite(points)))
    if count < max(6, min_points):
        raise EllipseFitError(f'{count} points, at least {max(6, min_points)} needed')
    x, y, x_mean, y_mean, scale = _conditioning(points)
    quadratic = np.stack([x * x, x * y, y * y], axis=1)
    linear = np.stack([x, y, np.ones_like(x)], axis=1)
    s1 = quadratic.T @ quadratic
    s2 = quadratic.T @ linear
    s3 = linear.T @ linear
    if np.linalg.cond(s3) > MAX_CONDITION:
        raise EllipseFitError('points are collinear (linear scatter matrix ill-conditioned)')
    t = -np.linalg.solve(s3, s2.T)
    reduced = s1 + s2 @ t
    # Premultiply by the inverse of the constraint matrix C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]].
    m = np.stack([reduced[2] / 2, -reduced[1], reduced[0] / 2])
    if not np.all(np.isfinite(m)):
        raise EllipseFitError('non-finite scatter matrix')
    eigenvalues, vectors = np.linalg.eig(m)
    vectors = np.real(vectors)
    constraint = 4 * vectors[0] * vectors[2] - vectors[1] ** 2
    elliptic = np.flatnonzero(constraint > 0)
    if elliptic.size == 0:
        raise EllipseFitError('no elliptic solution (points do not outline an ellipse)')
    # With noise more than one vector can pass; the smallest |eigenvalue| fits best.
    best = elliptic[np.argmin(np.abs(eigenvalues[elliptic]))]
    a1 = vectors[:, best]
    a2 = t @ a1
    conic_scaled = np.concatenate([a1, a2])
    conic = _unscale_conic(conic_scaled, x_mean, y_mean, scale)
    ellipse = ellipse_from_conic(conic)
    if ellipse.axis_ratio < MIN_AXIS_RATIO:
        raise EllipseFitError(f'near-degenerate ellipse (axis ratio {ellipse.axis_ratio:.3g})')
    return ellipse


def _unscale_conic(conic: np.ndarray, x0: float, y0: float, scale: float) -> np.ndarray:
    """Conic in original coordinates from one in ``((x - x0) / s, (y - y0) / s)``."""
    a, b, c, d, e, f = conic
    s = scale
    a2, b2, c2 = a / s**2, b / s**2, c / s**2
    d2 = d / s - 2 * a2 * x0 - b2 * y0
    e2 = e / s - 2 * c2 * y0 - b2 * x0
    f2 = f - d * x0 / s - e * y0 / s + a2 * x0 * x0 + b2 * x0 * y0 + c2 * y0 * y0
    return np.array([a2, b2, c2, d2, e2, f2])


def model_shape(fractional_bin: float, bin_index: float, num_samples: int, window: WindowName,
                complex_samples: bool) -> np.ndarray:
    """Shape matrix of the trajectory of a unit target at ``fractional_bin`` seen at ``bin_index``.

    The trajectory is ``M @ (cos Theta, sin Theta)`` with ``M`` from ``a = W(k - f)`` and, for
    real samples, ``b = W(k + f)`` (eq 12-13 generalised to any window and to the tilt).

    Returns
    -------
    ndarray, shape (2, 2)
    """
    from fmcw_radar.core.tracking.single_bin_dft import dirichlet_response

    a = complex(dirichlet_response(np.array(bin_index - fractional_bin), num_samples, window))
    b = 0j
    if not complex_samples:
        a /= 2
        b = complex(dirichlet_response(np.array(bin_index + fractional_bin), num_samples,
                                       window)) / 2
    # a e^{it} + b e^{-it} = (a + b) cos t + i (a - b) sin t, split into re / im rows.
    return np.array([[(a + b).real, -(a - b).imag], [(a + b).imag, (a - b).real]])


def fit_known_shape(points: np.ndarray, shape: np.ndarray, min_points: int = 6) -> Ellipse:
    """Arc-mode fit: an ellipse of known shape (up to size), free centre (eq 12-13 constraint).

    Parameters
    ----------
    points : ndarray of complex, shape (n,)
        Trajectory points along an arc (any span); non-finite points are ignored.
    shape : ndarray, shape (2, 2)
        The model trajectory matrix (:func:`model_shape`); only its axis ratio and tilt matter.
    min_points : int

    Returns
    -------
    Ellipse

    Raises
    ------
    EllipseFitError
        Too few points, a singular shape, or points that do not outline an arc.
    """
    points = np.asarray(points)
    points = points[np.isfinite(points)]
    if points.size < max(3, min_points):
        raise EllipseFitError(f'{points.size} points, at least {max(3, min_points)} needed')
    try:
        whitening = np.linalg.inv(shape)
    except np.linalg.LinAlgError:
        raise EllipseFitError('singular model shape') from None
    wx = whitening[0, 0] * points.real + whitening[0, 1] * points.imag
    wy = whitening[1, 0] * points.real + whitening[1, 1] * points.imag
    # Kasa circle fit x^2 + y^2 = 2 cx x + 2 cy y + d on centred, scaled coordinates.
    mx, my = wx.mean(), wy.mean()
    scale = float(np.sqrt(np.mean((wx - mx) ** 2 + (wy - my) ** 2)))
    if not scale > 0:
        raise EllipseFitError('all points coincide')
    x = (wx - mx) / scale
    y = (wy - my) / scale
    design = np.stack([2 * x, 2 * y, np.ones_like(x)], axis=1)
    if np.linalg.cond(design) > 1e8:
        raise EllipseFitError('points are collinear (no arc curvature)')
    solution, *_ = np.linalg.lstsq(design, x * x + y * y, rcond=None)
    cx, cy, d = solution
    radius_sq = d + cx * cx + cy * cy
    if not radius_sq > 0:
        raise EllipseFitError('no circle through the whitened points')
    radius = float(np.sqrt(radius_sq)) * scale
    center_w = np.array([cx * scale + mx, cy * scale + my])
    center = shape @ center_w
    return ellipse_from_matrix(complex(center[0], center[1]), shape * radius)
