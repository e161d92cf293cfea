"""SAMV-2 with the whole iteration compiled (numba): the benchmark's answer to "compile it".

The package's :class:`~fmcw_radar.core.imaging.estimators.Samv` runs each iteration as ~15
numpy calls. This module runs the same algorithm (same co-array features, periodogram start,
over-relaxation exponent, power ceiling, noise update and floor) with no Python in the loop:
one compiled call per SAMV run, the ``O(F G)`` products through BLAS (``np.dot`` inside
numba calls the same sgemv / sgemm as numpy) and the 12 x 12 algebra (model covariance, its
inverse by Cholesky, the sandwich ``R^-1 R^ R^-1`` through a square root of ``R^``, their
features) in compiled complex128 loops. It exists to measure what the adaptive-vs-dense ratio
becomes once the per-call overhead is gone (``bench_grid_cost``); the pipeline does not use it
(numba is a benchmark-only dependency).
"""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - benchmark-only dependency
    numba = None

from fmcw_radar.core.imaging.estimators import Samv
from fmcw_radar.core.imaging.estimators.features import HermitianFeatures
from fmcw_radar.core.imaging.estimators.sparse import _FeatureProblem

AVAILABLE = numba is not None


def coarray_pairs(maps: HermitianFeatures) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every upper-triangle pair ``(i, j)`` and its lag group, read off ``maps.to_features``.

    Requires co-array maps (one diagonal feature): feature ``1 + k`` is ``2 sum Re X_ij`` and
    feature ``1 + groups + k`` is ``-2 sum Im X_ij`` over the pairs of group ``k``.
    """
    if maps.diagonal_features != 1:
        raise ValueError('compiled SAMV needs co-array feature maps (one diagonal feature)')
    size = maps.size
    upper_i, upper_j = np.triu_indices(size, k=1)
    real_part = maps.to_features.real[upper_i * size + upper_j]  # (pairs, F)
    group = np.argmax(real_part[:, 1:], axis=1)
    return upper_i.astype(np.int64), upper_j.astype(np.int64), group.astype(np.int64)


if AVAILABLE:
    @numba.njit(cache=True, fastmath=True, boundscheck=False)
    def _hermitian_inverse(model, inverse, work):  # pragma: no cover - compiled
        """Inverse of a Hermitian positive-definite matrix by Cholesky: ``model = C C^H``,
        ``U = C^-1`` (in ``work``), ``inverse = U^H U``.

        Returns False where a pivot is not positive (a singular model covariance).
        """
        size = model.shape[0]
        for j in range(size):
            pivot = model[j, j].real
            for k in range(j):
                pivot -= work[j, k].real ** 2 + work[j, k].imag ** 2
            if not pivot > 0.0:
                return False
            diagonal = np.sqrt(pivot)
            work[j, j] = diagonal
            for i in range(j + 1, size):
                value = model[i, j]
                for k in range(j):
                    value -= work[i, k] * work[j, k].conjugate()
                work[i, j] = value / diagonal
        for i in range(size):  # U = C^-1 in place, row by row (rows above are already U)
            scale = 1.0 / work[i, i].real
            for j in range(i):
                value = 0j
                for k in range(j, i):
                    value -= work[i, k] * work[k, j]
                work[i, j] = value * scale
            work[i, i] = scale
        for i in range(size):
            for j in range(i, size):
                value = 0j
                for k in range(j, size):
                    value += work[k, i].conjugate() * work[k, j]
                inverse[i, j] = value
                inverse[j, i] = value.conjugate()
        return True

    @numba.njit(cache=True, fastmath=True, boundscheck=False)
    def _sandwich(inverse, root, lower, work, sandwich):  # pragma: no cover - compiled
        """Upper triangle of ``R^-1 R^ R^-1 = W W^H`` with ``W = R^-1 S``, ``R^ = S S^H``
        (``S`` lower triangular when ``lower``: half the products)."""
        size = inverse.shape[0]
        for i in range(size):
            for j in range(size):
                value = 0j
                for k in range(j if lower else 0, size):
                    value += inverse[i, k] * root[k, j]
                work[i, j] = value
        for i in range(size):
            for j in range(i, size):
                value = 0j
                for k in range(size):
                    value += work[i, k] * work[j, k].conjugate()
                sandwich[i, j] = value

    @numba.njit(cache=True, fastmath=True, boundscheck=False)
    def _samv2_bins(roots, lower, grids, power, noise, iterations, exponents, floors,
                    ceilings, pair_i, pair_j, pair_group, groups):  # pragma: no cover
        """SAMV-2 for every bin in place; returns the first singular bin + 1, else 0."""
        batch, size = roots.shape[0], roots.shape[1]
        features, count = grids.shape[1], grids.shape[2]
        sums = np.empty(features, np.float32)
        both_features = np.empty((2, features), np.float32)  # [features(R^-1); features(M)]
        forms = np.empty((2, count), np.float32)  # [den; num]
        model = np.empty((size, size), np.complex128)
        inverse = np.empty((size, size), np.complex128)
        work = np.empty((size, size), np.complex128)
        sandwich = np.empty((size, size), np.complex128)
        pairs = pair_i.shape[0]
        for b in range(batch):
            grid = grids[b if grids.shape[0] > 1 else 0]
            bin_power = power[b]
            exponent = exponents[b]
            sigma2 = noise[b]
            for _ in range(iterations):
                np.dot(grid, bin_power, sums)  # H p
                for i in range(size):
                    model[i, i] = sums[0] + sigma2
                for q in range(pairs):
                    value = complex(sums[1 + pair_group[q]], -sums[1 + groups + pair_group[q]])
                    model[pair_i[q], pair_j[q]] = value
                    model[pair_j[q], pair_i[q]] = value.conjugate()
                if not _hermitian_inverse(model, inverse, work):
                    return b + 1
                _sandwich(inverse, roots[b], lower, work, sandwich)
                both_features[:] = 0.0
                frobenius = 0.0
                for i in range(size):
                    both_features[0, 0] += inverse[i, i].real
                    both_features[1, 0] += sandwich[i, i].real
                    for j in range(size):
                        frobenius += inverse[i, j].real ** 2 + inverse[i, j].imag ** 2
                for q in range(pairs):
                    i, j, k = pair_i[q], pair_j[q], pair_group[q]
                    both_features[0, 1 + k] += 2.0 * inverse[i, j].real
                    both_features[0, 1 + groups + k] -= 2.0 * inverse[i, j].imag
                    both_features[1, 1 + k] += 2.0 * sandwich[i, j].real
                    both_features[1, 1 + groups + k] -= 2.0 * sandwich[i, j].imag
                np.dot(both_features, grid, forms)  # [den; num] for every grid point
                ceiling = ceilings[b]
                for g in range(count):
                    ratio = max(forms[1, g] / forms[0, g], 0.0)
                    if exponent == 2.0:
                        ratio = ratio * ratio
                    elif exponent != 1.0:
                        ratio = ratio ** exponent
                    bin_power[g] = min(bin_power[g] * ratio, ceiling)
                sigma2 = max(both_features[1, 0] / frobenius, floors[b])
            noise[b] = sigma2
        return 0

    @numba.njit(cache=True, fastmath=True, boundscheck=False)
    def step_12x12(model, root, repeats):  # pragma: no cover - compiled
        """``repeats`` x (inverse + sandwich) of one Hermitian matrix, ``root`` the lower
        Cholesky factor of the sample covariance: the fixed cost per iteration and bin,
        without the features or the grid."""
        size = model.shape[0]
        inverse = np.empty((size, size), np.complex128)
        work = np.empty((size, size), np.complex128)
        sandwich = np.empty((size, size), np.complex128)
        total = 0.0
        for _ in range(repeats):
            _hermitian_inverse(model, inverse, work)
            _sandwich(inverse, root, True, work, sandwich)
            total += sandwich[0, 0].real
        return total


def covariance_roots(covariances: np.ndarray) -> tuple[np.ndarray, bool]:
    """``S`` with ``S S^H = R^`` per bin, complex128: lower Cholesky factors (True), or, for a
    singular covariance, ``V sqrt(max(lambda, 0))`` from the eigendecomposition (False)."""
    covariances = covariances.astype(np.complex128)
    try:
        return np.linalg.cholesky(covariances), True
    except np.linalg.LinAlgError:
        eigenvalues, vectors = np.linalg.eigh(covariances)
        return vectors * np.sqrt(np.maximum(eigenvalues, 0.0))[:, None, :], False


class CompiledSamv2:
    """SAMV-2 of ``estimator`` (a :class:`Samv` with variant 2) with the loop compiled.

    Parameters
    ----------
    estimator : Samv
        Supplies the iteration count, noise floor and relaxation.
    maps : HermitianFeatures
        Co-array feature maps of the virtual array.
    """

    def __init__(self, estimator: Samv, maps: HermitianFeatures) -> None:
        if not AVAILABLE:
            raise RuntimeError('numba is not installed (pip install -r requirements-bench.txt)')
        if estimator.variant != 2:
            raise ValueError('CompiledSamv2 implements SAMV-2 only')
        self.estimator = estimator
        self.maps = maps
        self.pair_i, self.pair_j, self.pair_group = coarray_pairs(maps)
        self.groups = (maps.count - 1) // 2

    def power(self, covariances: np.ndarray, dictionary: np.ndarray, grid: np.ndarray,
              iterations: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Powers ``(B, G)`` float32 and noise ``(B,)`` on a shared ``(F, G)`` or per-bin
        ``(B, F, G)`` grid, as :meth:`Samv.estimate` computes them."""
        estimator = self.estimator
        problem = _FeatureProblem(covariances, dictionary, (self.maps, grid))
        power = problem.periodogram()
        grids = problem.grid if problem.grid.ndim == 3 else problem.grid[None]
        if not np.all(problem.valid):  # padded directions, as in Samv.estimate
            grids = grids.copy()
            grids[:, 0, :][np.broadcast_to(~problem.valid, (len(grids), grids.shape[-1]))] = 1.0
        channel_power = problem.channel_power.astype(np.float64)
        noise = channel_power.copy()
        roots, lower = covariance_roots(covariances)
        status = _samv2_bins(
            roots, lower, np.ascontiguousarray(grids, np.float32), power,
            noise, int(estimator.iterations if iterations is None else iterations),
            estimator._relaxation(problem.covariances).astype(np.float32),
            estimator.noise_floor * channel_power, (2.0 * channel_power).astype(np.float32),
            self.pair_i, self.pair_j, self.pair_group, self.groups)
        if status:
            raise np.linalg.LinAlgError(f'singular model covariance in bin {status - 1}')
        return power, noise.astype(np.float32)
