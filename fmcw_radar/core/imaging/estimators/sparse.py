"""Iterative sparse estimators: IAA and SAMV-0/1/2, vectorised over bins and grid points.

With ``a_g`` the steering vectors, ``R^`` the sample covariance and ``R`` the model
covariance, each iteration needs, for every bin and grid point,

    num_g = a_g^H R^-1 R^ R^-1 a_g,     den_g = a_g^H R^-1 a_g.

REFERENCE C computes them as ``G = R^-1 A``, ``num = sum conj(G) (R^ G)``,
``den = sum conj(A) G``. Here the same numbers come from the Hermitian feature maps of
:mod:`.features`: ``[den; num] = features([R^-1; R^-1 R^ R^-1]) @ H`` and
``A diag(p) A^H`` from ``H p``, with ``H`` the dictionary's real features computed once: one
batched 12 x 12 inverse per bin and three real float32 GEMMs per iteration.

SAMV (Abeida et al., IEEE TSP 61(4), 2013), ``R = A diag(p) A^H + sigma^2 I``:

- SAMV-0: ``p <- p^2 num + p - p^2 den`` (the AMV fixed point; the last two terms cancel at
  convergence, where ``num = den``);
- SAMV-1: ``p <- num / den^2`` (IAA-like);
- SAMV-2: ``p <- p (num / den)^omega`` (the imaging paper's eq 22-25 for ``omega = 1``;
  "SAM3" in the authors' code). ``omega > 1`` over-relaxes the multiplicative fixed-point
  step (as for EM, Salakhutdinov and Roweis 2003): the fixed points are the same, each
  iteration moves further; ``omega = 2`` halves the iterations needed to split two sources
  2.5 deg apart, ``omega >= 3`` diverges;
- noise for all: ``sigma^2 <- tr(R^-2 R^) / tr(R^-2) = tr(R^-1 R^ R^-1) / ||R^-1||_F^2``,
  floored at ``noise_floor tr(R^)/L``.

Powers are clipped to [0, 2 tr(R^)/L] (no source holds more than the channel power; the
bound keeps over-relaxed steps finite in float32). Initialisation: the periodogram
``p = a^H R^ a / ||a||^4`` and ``sigma^2 = tr(R^) / L`` (the mean snapshot power per
channel, paper step 7). A fixed iteration count is used: relative-change stopping does not
work for SAMV-2, whose peaks keep sharpening. float32 / complex64 everywhere except the 12 x
12 inverses, which are computed in double precision (see ``_invert``).

IAA (Yardibi et al. 2010): ``R = A diag(p) A^H`` plus a diagonal loading (the noise
floor, see :class:`Iaa`), ``p <- num / den^2``.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

try:  # the gufunc behind np.linalg.inv, without its per-call Python checks (12 x 12 matrices)
    from numpy.linalg import _umath_linalg

    _linalg_gufuncs: ModuleType | None = _umath_linalg
except ImportError:  # pragma: no cover - numpy without the private module
    _linalg_gufuncs = None

from fmcw_radar.core.imaging.estimators.base import (
    Estimator,
    SpectrumEstimate,
    check_inputs,
    mean_channel_power,
)
from fmcw_radar.core.imaging.estimators.features import (
    GridFeatures,
    HermitianFeatures,
    hermitian_features,
)


def _invert(matrices: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Batched inverse into ``out`` (complex64), computed in complex128 as np.linalg.inv does.

    Double precision matters here: at high SNR the model covariance has a condition number
    near 1 / noise_floor, and a single-precision LU loses the small eigenvalues that SAMV's
    sharpening relies on (two sources 2.5 deg apart then split less often).
    """
    if _linalg_gufuncs is None:
        out[...] = np.linalg.inv(matrices)
        return out
    with np.errstate(invalid='raise', divide='raise', over='ignore'):
        try:
            if matrices.dtype == np.complex128 and out.dtype == np.complex128:
                _linalg_gufuncs.inv(matrices, signature='D->D', out=out)
            else:
                out[...] = _linalg_gufuncs.inv(matrices.astype(np.complex128),
                                               signature='D->D')
        except FloatingPointError:
            raise np.linalg.LinAlgError('singular model covariance') from None
    return out


def _invert_unchecked(matrices: np.ndarray, out: np.ndarray) -> None:
    """Batched complex128 inverse into ``out``, inside the caller's ``np.errstate``.

    The caller raises on invalid / divide (a singular matrix) for its whole loop: one
    ``errstate`` per SAMV run instead of one per inverse.
    """
    try:
        if _linalg_gufuncs is None:
            out[...] = np.linalg.inv(matrices)
        else:
            _linalg_gufuncs.inv(matrices, signature='D->D', out=out)
    except FloatingPointError:
        raise np.linalg.LinAlgError('singular model covariance') from None


def _eigenvalues(matrices: np.ndarray) -> np.ndarray:
    """Ascending eigenvalues of Hermitian (B, L, L), as ``np.linalg.eigvalsh`` gives them.

    The gufunc directly (double precision, then the input's precision, as numpy does): the
    wrapper's checks cost more than a 12 x 12 decomposition.
    """
    if _linalg_gufuncs is None or matrices.dtype not in (np.complex64, np.complex128):
        return np.linalg.eigvalsh(matrices)
    with np.errstate(invalid='raise', over='ignore', divide='ignore', under='ignore'):
        try:
            values = _linalg_gufuncs.eigvalsh_lo(matrices, signature='D->d')
        except FloatingPointError:
            raise np.linalg.LinAlgError('eigenvalues did not converge') from None
    return values.astype(np.float32 if matrices.dtype == np.complex64 else np.float64,
                         copy=False)


class _FeatureProblem:
    """Shared set-up of the feature-based iterations for one call."""

    def __init__(self, covariances: np.ndarray, dictionary: np.ndarray,
                 features: GridFeatures | None) -> None:
        check_inputs(covariances, dictionary)
        size = covariances.shape[-1]
        self.covariances = covariances.astype(np.complex64, copy=False)
        if features is None:
            self.maps: HermitianFeatures = hermitian_features(covariances.shape[-1])
            grid = self.maps.grid(dictionary)
        else:
            self.maps, grid = features
        self.grid = grid.astype(np.float32, copy=False)  # (F, G) or (B, F, G)
        # ||a_g||^2 from the diagonal features (|a_l|^2 each; with the co-array maps one
        # representative |a_0|^2 of unit-modulus steering vectors): no pass over the
        # dictionary.
        diagonal = self.maps.diagonal_features
        self.norms2 = self.grid[..., :diagonal, :].sum(axis=-2) * (size / diagonal)
        self.valid = self.norms2 > 0  # real directions, (G,) or (B, G): broadcasts over bins
        self.channel_power = mean_channel_power(self.covariances).astype(np.float32)

    def forms(self, matrices: np.ndarray) -> np.ndarray:
        """``a_g^H X_k a_g`` for stacked Hermitian ``X``: (B, K, L, L) -> (B, K, G)."""
        return self.maps.of(matrices) @ self.grid  # (B, K, F) @ (F, G) or (B, F, G)

    def periodogram(self) -> np.ndarray:
        """``a^H R^ a / ||a||^4`` (0 at padded directions), (B, G)."""
        quadratic = self.forms(self.covariances[:, None])[:, 0]
        safe = np.where(self.norms2 > 0, self.norms2, 1.0)
        return np.where(self.valid, np.maximum(quadratic, 0.0) / safe**2, 0.0).astype(
            np.float32)

    def model(self, power: np.ndarray) -> np.ndarray:
        """``A diag(p) A^H``, (B, L, L)."""
        sums = (self.grid @ power[..., None])[..., 0] if self.grid.ndim == 3 else \
            power @ self.grid.T
        return self.maps.hermitian(sums)

    def num_den(self, inverse: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(num, den, R^-1 R^ R^-1) for the current inverse model covariances."""
        sandwich = inverse @ self.covariances @ inverse
        both = self.forms(np.stack([inverse, sandwich], axis=1))
        return both[:, 1], both[:, 0], sandwich


class Samv(Estimator):
    """SAMV-0, -1 or -2 with a fixed iteration count.

    Parameters
    ----------
    variant : {0, 1, 2}
    iterations : int
    noise_floor : float
        Floor of ``sigma^2`` relative to ``tr(R^) / L``: keeps ``R`` invertible when the
        sparse model explains nearly all the power.
    relaxation : float
        SAMV-2 exponent ``omega`` (1: the paper's update).
    """

    def __init__(self, variant: int = 2, iterations: int = 15, noise_floor: float = 1e-4,
                 relaxation: float = 1.0) -> None:
        if variant not in (0, 1, 2):
            raise ValueError(f'SAMV variant {variant!r}: allowed 0, 1, 2')
        self.variant = variant
        self.iterations = int(iterations)
        self.noise_floor = float(noise_floor)
        self.relaxation = float(relaxation)
        self.name = f'samv{variant}'

    def _relaxation(self, covariances: np.ndarray) -> np.ndarray:
        """Per-bin SAMV-2 exponent: ``relaxation`` up to 25 dB snapshot SNR, 1 from 35 dB.

        Over-relaxation buys iterations where SAMV-2 converges slowly (moderate SNR); at high
        SNR the plain update converges within the budget and an over-relaxed one overshoots
        into grid-mismatch artefacts. SNR from the eigenvalues: (tr/L - min) / min.
        """
        if self.relaxation == 1.0:
            return np.ones(len(covariances), dtype=np.float32)
        # A rank-deficient covariance (fewer chirps than channels) has a smallest eigenvalue
        # near zero and the ratio would overflow: a difference of logarithms instead.
        eigenvalues = _eigenvalues(covariances).astype(np.float64)
        smallest = np.maximum(eigenvalues[:, 0], 1e-300)
        mean = eigenvalues.sum(axis=1) / eigenvalues.shape[1]  # np.mean's numbers, no wrapper
        snr_db = 10 * (np.log10(np.maximum(mean - smallest, 1e-300)) - np.log10(smallest))
        weight = np.minimum(np.maximum((35.0 - snr_db) / 10.0, 0.0), 1.0)
        return (1.0 + (self.relaxation - 1.0) * weight).astype(np.float32)

    def estimate(self, covariances: np.ndarray, dictionary: np.ndarray,
                 features: GridFeatures | None = None) -> SpectrumEstimate:
        problem = _FeatureProblem(covariances, dictionary, features)
        maps = problem.maps
        size = covariances.shape[-1]
        batch = len(covariances)
        # At 12 x 12 and a few hundred grid points numpy's per-call overhead, not arithmetic,
        # dominates: each iteration is a fixed sequence of ~15 calls on buffers allocated
        # here (``out=``), whatever B and G. The 12 x 12 algebra (model, inverse, sandwich,
        # their features) runs in double precision, where it is no dearer than in single;
        # the O(G) products run in float32.
        grid = problem.grid  # (F, G) shared or (B, F, G) per bin
        shared = grid.ndim == 2
        if not np.all(problem.valid):
            # Padded directions: p = 0 there from the start and p * ratio keeps it 0; a unit
            # diagonal feature makes their den = tr(R^-1) > 0, so no mask is needed per
            # iteration.
            grid = grid.copy()
            grid[..., 0, :][~problem.valid] = 1.0
        # (G, F): sums as one GEMM when the grid is shared (unused otherwise)
        grid_t = np.ascontiguousarray(grid.T) if shared else np.empty((0, 0), np.float32)
        count = grid.shape[-1]
        to_features = maps.interleaved_to_features_f64  # (2 L^2, F)
        from_features = maps.interleaved_from_features_f64  # (F, 2 L^2)
        covariances = problem.covariances.astype(np.complex128)
        power = problem.periodogram()  # 0 at padded directions, so p * ratio stays 0 there
        noise = problem.channel_power.astype(np.float32)
        floor = self.noise_floor * noise
        ceiling = 2.0 * noise[:, None]  # (B, 1): broadcasts in np.minimum
        relaxation = self._relaxation(problem.covariances)
        uniform = batch <= 1 or bool(np.all(relaxation == relaxation[0]))
        exponent = (float(relaxation[0]) if batch else 1.0) if uniform else relaxation[:, None]
        square, plain = uniform and exponent == 2.0, uniform and exponent == 1.0
        diagonal = slice(0, maps.diagonal_features)  # features of the diagonal (identity)
        trace_feature = maps.diagonal_features
        # tr(R^-1 R^ R^-1): the diagonal feature itself with the co-array maps (one diagonal
        # feature), else the sum of the diagonal features.
        sandwich_trace = None
        # Every product is a plain 2D GEMM where the operand is shared (a broadcast batched
        # matmul would run B matrix-vector products instead).
        sums = np.empty((batch, maps.count), dtype=np.float64)
        model = np.empty((batch, size, size), dtype=np.complex128)
        model_flat = model.reshape(batch, size * size).view(np.float64)
        stacked = np.empty((batch, 2, size, size), dtype=np.complex128)  # [R^-1, R^-1 R^ R^-1]
        inverse, sandwich = stacked[:, 0], stacked[:, 1]
        stacked_flat = stacked.reshape(2 * batch, size * size).view(np.float64)
        inverse_flat = stacked.reshape(batch, 2, size * size).view(np.float64)[:, 0]
        left = np.empty((batch, size, size), dtype=np.complex128)
        both_features = np.empty((batch, 2, maps.count), dtype=np.float32)
        both_flat = both_features.reshape(2 * batch, maps.count)
        forms = np.empty((batch, 2, count), dtype=np.float32)
        denominator, numerator = forms[:, 0], forms[:, 1]
        ratio = np.empty((batch, count), dtype=np.float32)
        frobenius = np.empty(batch, dtype=np.float64)
        if trace_feature == 1:
            sandwich_trace = both_features[:, 1, 0]
        # Views made once (every buffer is updated in place, so they stay valid).
        power_column, sums_column = power[:, :, None], sums[:, :, None]
        sums_diagonal, noise_column = sums[:, diagonal], noise[:, None]
        forms_flat = forms.reshape(2 * batch, count)
        with np.errstate(invalid='raise', divide='raise', over='ignore'):
            for _ in range(self.iterations):
                # R = A diag(p) A^H + sigma^2 I in feature space, then read back as L x L.
                if shared:
                    np.matmul(power, grid_t, out=sums)
                else:
                    np.matmul(grid, power_column, out=sums_column)
                np.add(sums_diagonal, noise_column, out=sums_diagonal)
                np.matmul(sums, from_features, out=model_flat)
                _invert_unchecked(model, inverse)
                np.matmul(inverse, covariances, out=left)
                np.matmul(left, inverse, out=sandwich)
                np.matmul(stacked_flat, to_features, out=both_flat)  # (B, 2, F)
                if shared:
                    np.matmul(both_flat, grid, out=forms_flat)
                else:
                    np.matmul(both_features, grid, out=forms)
                np.divide(numerator, denominator, out=ratio)
                if self.variant == 2:
                    if square:  # >= 0 whatever float32 rounding did to num
                        np.square(ratio, out=ratio)
                    else:  # float32 rounding can make num slightly < 0
                        np.maximum(ratio, 0.0, out=ratio)
                        if not plain:
                            np.power(ratio, exponent, out=ratio)
                    np.multiply(power, ratio, out=power)
                elif self.variant == 1:
                    np.maximum(ratio, 0.0, out=ratio)
                    np.divide(ratio, denominator, out=power)
                else:
                    np.maximum(power**2 * (numerator - denominator) + power, 0.0, out=power)
                # No source carries more than the whole channel power: the bound keeps an
                # over-relaxed step from overflowing float32 where den is tiny.
                np.minimum(power, ceiling, out=power)
                # sigma^2 = tr(R^-1 R^ R^-1) / ||R^-1||_F^2 (the trace is a feature).
                np.vecdot(inverse_flat, inverse_flat, out=frobenius)
                trace = sandwich_trace if sandwich_trace is not None else \
                    both_features[:, 1, :trace_feature].sum(axis=-1)
                np.divide(trace, frobenius, out=noise, casting='same_kind')
                np.maximum(noise, floor, out=noise)
        return SpectrumEstimate(power, noise)


class Iaa(Estimator):
    """Iterative adaptive approach (IAA-APES, covariance form), fixed iterations.

    The diagonal term that keeps ``A diag(p) A^H`` invertible is the larger of ``loading x
    tr(R^)/L`` and the smallest eigenvalue of ``R^`` (the noise floor): on a local grid (a
    refinement window) the steering vectors do not span the noise subspace, and a tiny loading
    alone lets ``num / den^2`` diverge there.
    """

    name = 'iaa'

    def __init__(self, iterations: int = 15, loading: float = 1e-6,
                 noise_loading: bool = True) -> None:
        self.iterations = int(iterations)
        self.loading = float(loading)
        self.noise_loading = bool(noise_loading)

    def estimate(self, covariances: np.ndarray, dictionary: np.ndarray,
                 features: GridFeatures | None = None) -> SpectrumEstimate:
        problem = _FeatureProblem(covariances, dictionary, features)
        power = problem.periodogram()
        smallest = np.linalg.eigvalsh(problem.covariances)[:, 0]
        level = self.loading * problem.channel_power
        if self.noise_loading:
            level = np.maximum(level, smallest)
        level = level.astype(np.float32)[:, None, None] * np.eye(
            covariances.shape[-1], dtype=np.complex64)
        ceiling = 2.0 * problem.channel_power[:, None]
        valid = problem.valid
        for _ in range(self.iterations):
            inverse = np.linalg.inv(problem.model(power) + level)
            numerator, denominator, _ = problem.num_den(inverse)
            safe = np.where(valid & (denominator > 0), denominator, 1.0)
            power = np.where(valid, numerator / safe / safe, 0.0)
            power = np.clip(power, 0.0, ceiling, dtype=np.float32)
        return SpectrumEstimate(power, smallest.astype(np.float32))
