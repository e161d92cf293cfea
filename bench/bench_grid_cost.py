"""Adaptive vs dense grid: where SAMV's time goes, and the ratio any implementation can reach.

Issue 4 asked the adaptive grid to be >= 10x faster than dense-grid SAMV at the same
implementation quality and iteration count; issue 12 withdrew that for this model's reason (a
fixed per-iteration cost both grids pay caps it) and holds the package to equal accuracy
instead ("Adaptive grid at equal accuracy" in bench_imaging: each grid at the iterations it
needs for Table 2, >= 8x asked). This module measures the cost model behind the ratios on the
Table 2 covariance (one range bin, one thread):

- the time of one SAMV-2 iteration against the number of grid points ``G``, for the package's
  numpy implementation and for the same algorithm with the whole iteration compiled
  (:mod:`bench.compiled_samv`, numba; the ``O(F G)`` products through the same BLAS), fitted
  as ``t(G) = f + c G``: ``f`` is what an iteration costs whatever its grid (the 12 x 12
  model covariance, inverse, sandwich and noise update), ``c`` the cost per grid point;
- SAMV-only ratios on the grids the pipeline uses (coarse 114 points x 8 iterations + the
  joint fine window x 20 against the 9234-point lattice x 20), numpy and compiled;
- the bound: with ``n_a`` adaptive and ``n_d`` dense point-iterations and ``I_a``, ``I_d``
  iterations, ``ratio = (I_d f + n_d c) / (I_a f + n_a c) <= n_d / n_a``, and the ``f`` at
  which 10x would be reached with nothing else (no set-up, CFAR, windows or detection) in the
  adaptive time.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bench import compiled_samv
from bench.bench_imaging import bin_covariances, interleaved_medians, table2_frame
from bench.common import BenchContext, Section, markdown_table, median_seconds
from fmcw_radar.core.imaging import ImagingParams, ImagingPipeline
from fmcw_radar.core.imaging.estimators.sparse import _invert

COMMAND = 'OMP_NUM_THREADS=1 .venv/bin/python -m bench.run_all --only grid_cost'
TARGET_RATIO = 10.0


def joint_window(pipeline: ImagingPipeline, covariances: np.ndarray) -> np.ndarray:
    """Lattice indices of bin 0's joint fine window, as ``AdaptiveGridImager.image`` builds it."""
    imager = pipeline.imager
    coarse = imager.coarse_estimator.estimate(
        covariances, imager.coarse_dictionary, (imager.feature_maps, imager.coarse_features))
    power = coarse.power.reshape(len(covariances), *imager.grid.coarse_shape)
    return np.flatnonzero(imager.fine_windows(imager.coarse_cells(power))[0])


def fit_line(points: np.ndarray, seconds: np.ndarray) -> tuple[float, float]:
    """Least-squares ``seconds = f + c points``: returns (f, c)."""
    slope, intercept = np.polyfit(points.astype(float), seconds, 1)
    return float(intercept), float(slope)


def ratio_bound(fixed: float, per_point: float, coarse: tuple[int, int],
                fine: tuple[int, int], dense: tuple[int, int]) -> float:
    """Dense / adaptive SAMV time from the cost model; each argument is (points, iterations)."""
    def cost(points: int, iterations: int) -> float:
        return iterations * (fixed + per_point * points)
    return cost(*dense) / (cost(*coarse) + cost(*fine))


def fixed_for_ratio(target: float, per_point: float, coarse: tuple[int, int],
                    fine: tuple[int, int], dense: tuple[int, int]) -> float:
    """Largest per-iteration fixed cost ``f`` with ``ratio_bound >= target`` (negative: none)."""
    dense_points = dense[0] * dense[1] * per_point
    adaptive_points = (coarse[0] * coarse[1] + fine[0] * fine[1]) * per_point
    return (dense_points - target * adaptive_points) / (target * (coarse[1] + fine[1])
                                                        - dense[1])


def run(context: BenchContext) -> Section:
    start = time.perf_counter()
    config, samples = table2_frame(3)
    pipeline = ImagingPipeline(config, ImagingParams())
    imager = pipeline.imager
    covariances = bin_covariances(pipeline, samples)
    maps, estimator, coarse_estimator = imager.feature_maps, imager.estimator, \
        imager.coarse_estimator
    window = joint_window(pipeline, covariances)
    window_features = np.ascontiguousarray(imager.fine_features[:, window])
    coarse_points, fine_points = imager.coarse_dictionary.shape[0], len(window)
    dense_points = imager.fine_dictionary.shape[0]
    coarse_shape = (coarse_points, coarse_estimator.iterations)
    fine_shape = (fine_points, estimator.iterations)
    dense_shape = (dense_points, estimator.iterations)
    repeat = 7 if context.quick else 25
    figures: dict[str, Any] = {}
    parts = []

    grids = {  # name: (dictionary, features)
        'coarse': (imager.coarse_dictionary, imager.coarse_features),
        'window': (imager.fine_dictionary[window], window_features),
        'dense': (imager.fine_dictionary, imager.fine_features),
    }
    sweep = sorted({coarse_points, fine_points, 2000, 4000, dense_points})
    # The pipeline's own grids at their sizes, the lattice's first G points in between.
    grids[f'G={coarse_points}'], grids[f'G={fine_points}'] = grids['coarse'], grids['window']
    grids[f'G={dense_points}'] = grids['dense']
    for points in sweep:
        grids.setdefault(f'G={points}', (imager.fine_dictionary[:points],
                                        np.ascontiguousarray(imager.fine_features[:, :points])))
    compiled = compiled_samv.CompiledSamv2(estimator, maps) if compiled_samv.AVAILABLE else None
    compiled_coarse = compiled_samv.CompiledSamv2(coarse_estimator, maps) \
        if compiled_samv.AVAILABLE else None

    def numpy_run(dictionary: np.ndarray, features: np.ndarray, iterations: int,
                  samv: Any = estimator) -> Any:
        saved = samv.iterations
        samv.iterations = iterations
        try:
            return samv.estimate(covariances, dictionary, (maps, features)).power
        finally:
            samv.iterations = saved

    # ---- per-iteration cost vs grid size ------------------------------------------------------
    functions: dict[str, Any] = {}
    for points in sweep:
        dictionary, features = grids[f'G={points}']
        for iterations in (0, estimator.iterations):
            functions[f'numpy {points} {iterations}'] = (
                lambda d=dictionary, f=features, i=iterations: numpy_run(d, f, i))
            if compiled is not None:
                functions[f'compiled {points} {iterations}'] = (
                    lambda d=dictionary, f=features, i=iterations: compiled.power(
                        covariances, d, f, i))
    if compiled is not None:
        compiled.power(covariances, *grids['coarse'])  # compile outside the timings
    times = interleaved_medians(functions, repeat=repeat, warmup=2)
    backends = ['numpy'] + (['compiled'] if compiled is not None else [])
    per_iteration = {backend: np.array([
        (times[f'{backend} {points} {estimator.iterations}'] - times[f'{backend} {points} 0'])
        / estimator.iterations for points in sweep]) for backend in backends}
    rows = [[points] + [per_iteration[b][k] * 1e6 for b in backends]
            for k, points in enumerate(sweep)]
    model = {backend: fit_line(np.array(sweep), per_iteration[backend]) for backend in backends}
    rows.append(['fit: f (us) + c (ns) x G']
                + [f'{model[b][0] * 1e6:.1f} + {model[b][1] * 1e9:.2f} G' for b in backends])
    parts.append(
        f'One SAMV-2 iteration against the grid size (Table 2 covariance, one bin; '
        f'(t({estimator.iterations} iterations) - t(set-up only)) / {estimator.iterations}, '
        f'medians of {repeat}, timed in turns; G = {coarse_points}, {fine_points} and '
        f'{dense_points} are the coarse grid, the joint fine window and the lattice, the '
        'others the lattice\'s first G points; a sub-grid far from the sources would be '
        'slower: SAMV-2 drives its powers into float32 subnormals), us:\n\n'
        + markdown_table(['grid points G'] + [f'{b} us / iteration' for b in backends], rows))
    window_index, dense_index = sweep.index(fine_points), sweep.index(dense_points)
    limits = {backend: per_iteration[backend][dense_index] / per_iteration[backend][window_index]
              for backend in backends}
    parts.append(
        'One dense iteration against one fine-window iteration (the ratio\'s limit for any '
        'iteration count, the coarse stage aside): '
        + ', '.join(f'{backend} {limits[backend]:.1f}x' for backend in backends)
        + f' for {dense_points / fine_points:.1f}x the points.')
    for backend in backends:
        figures[f'grid_cost.{backend}_iteration_ratio'] = round(float(limits[backend]), 2)
        figures[f'grid_cost.{backend}_fixed_us'] = round(model[backend][0] * 1e6, 2)
        figures[f'grid_cost.{backend}_per_point_ns'] = round(model[backend][1] * 1e9, 3)

    # ---- the 12 x 12 step alone -----------------------------------------------------------------
    model_covariance = covariances[0].astype(np.complex128) + np.trace(
        covariances[0]).real / covariances.shape[-1] * np.eye(covariances.shape[-1])
    inverse_out = np.empty_like(model_covariance[None])
    step_rows = [['numpy LAPACK inverse (the gufunc Samv uses), one 12 x 12',
                  median_seconds(lambda: _invert(model_covariance[None], inverse_out),
                                 repeat=repeat) * 1e6]]
    if compiled is not None:
        repeats = 2000
        root = compiled_samv.covariance_roots(covariances[:1])[0][0]
        compiled_samv.step_12x12(model_covariance, root, 1)
        seconds = median_seconds(lambda: compiled_samv.step_12x12(
            model_covariance, root, repeats),
            repeat=max(5, repeat // 3)) / repeats
        step_rows.append(['compiled inverse (Cholesky) + sandwich R^-1 R^ R^-1 (via chol(R^))',
                          seconds * 1e6])
        figures['grid_cost.compiled_12x12_us'] = round(seconds * 1e6, 2)
    parts.append('The fixed part alone, us per matrix:\n\n'
                 + markdown_table(['step', 'us'], step_rows))

    # ---- SAMV-only ratios on the pipeline's grids ---------------------------------------------
    run_functions: dict[str, Any] = {
        'numpy coarse': lambda: coarse_estimator.estimate(covariances, *grids['coarse'][:1],
                                                          (maps, grids['coarse'][1])),
        'numpy window': lambda: estimator.estimate(covariances, grids['window'][0],
                                                   (maps, grids['window'][1])),
        'numpy dense': lambda: estimator.estimate(covariances, grids['dense'][0],
                                                  (maps, grids['dense'][1])),
    }
    if compiled is not None:
        run_functions.update({
            'compiled coarse': lambda: compiled_coarse.power(covariances, *grids['coarse']),
            'compiled window': lambda: compiled.power(covariances, *grids['window']),
            'compiled dense': lambda: compiled.power(covariances, *grids['dense']),
        })
    run_times = interleaved_medians(run_functions, repeat=repeat, warmup=2)
    ratio_rows = []
    for backend in backends:
        adaptive = run_times[f'{backend} coarse'] + run_times[f'{backend} window']
        dense = run_times[f'{backend} dense']
        bound = ratio_bound(*model[backend], coarse_shape, fine_shape, dense_shape)
        ratio_rows.append([backend, run_times[f'{backend} coarse'] * 1e3,
                           run_times[f'{backend} window'] * 1e3, dense * 1e3, dense / adaptive,
                           bound])
        figures[f'grid_cost.{backend}_samv_ratio'] = round(dense / adaptive, 2)
    point_ratio = dense_shape[0] * dense_shape[1] / (
        coarse_shape[0] * coarse_shape[1] + fine_shape[0] * fine_shape[1])
    figures['grid_cost.point_iteration_ratio'] = round(point_ratio, 2)
    parts.append(
        f'SAMV-2 alone on the pipeline\'s grids: adaptive = coarse ({coarse_points} points x '
        f'{coarse_shape[1]} iterations) + joint fine window ({fine_points} points x '
        f'{fine_shape[1]}); dense = the whole lattice ({dense_points} points x '
        f'{dense_shape[1]}); ms, and the ratio dense / adaptive measured and predicted by the '
        'fitted model (iterations only, no set-up):\n\n'
        + markdown_table(['implementation', 'coarse ms', 'fine window ms', 'dense ms',
                          'measured ratio', 'model ratio'], ratio_rows))

    # ---- the bound ------------------------------------------------------------------------------
    bound_rows = [['per-iteration fixed cost f = 0 (point-iterations only)', '0', point_ratio]]
    for backend in backends:
        fixed, per_point = model[backend]
        needed = fixed_for_ratio(TARGET_RATIO, per_point, coarse_shape, fine_shape, dense_shape)
        bound_rows.append([f'{backend}: measured f = {fixed * 1e6:.1f} us, c = '
                           f'{per_point * 1e9:.2f} ns', f'{fixed * 1e6:.1f}',
                           ratio_bound(fixed, per_point, coarse_shape, fine_shape, dense_shape)])
        bound_rows.append([f'{backend} c, f for {TARGET_RATIO:.0f}x', f'{needed * 1e6:.2f}',
                           TARGET_RATIO])
        figures[f'grid_cost.{backend}_fixed_needed_us'] = round(needed * 1e6, 2)
    parts.append(
        'What the ratio can reach, from the model (adaptive time = iterations only: no '
        'estimator set-up, CFAR, window gathering or detection, all of which only lower it):'
        '\n\n' + markdown_table(['case', 'f us', 'dense / adaptive'], bound_rows))

    if compiled is not None:
        dense_reference = numpy_run(*grids['dense'], estimator.iterations)
        compiled_power, _ = compiled.power(covariances, *grids['dense'])
        deviation = float(np.max(np.abs(compiled_power - dense_reference))
                          / np.max(dense_reference))
        same_peak = int(np.argmax(compiled_power)) == int(np.argmax(dense_reference))
        parts.append(
            f'Compiled vs numpy on the dense lattice: max |p_compiled - p_numpy| / max p = '
            f'{deviation:.2g} (float32 products in another order and the sandwich through '
            'chol(R^): the same updates in other roundings, which 20 squared-ratio steps '
            'amplify), same strongest cell: '
            f'{same_peak}. At equal accuracy the dense lattice needs no more iterations than '
            'the adaptive grid (the measured sweep in "Adaptive grid at equal accuracy", the same '
            'detection and criterion for both), so the equal-accuracy ratio is at most about '
            'the equal-iteration one above, compiled or not.')
    else:
        parts.append('numba is not installed: the compiled rows are missing '
                     '(`pip install -r requirements-bench.txt`).')
    parts.append(f'_Grid cost benchmark ran in {time.perf_counter() - start:.0f} s._')
    return Section(title='Adaptive vs dense grid: cost model', body='\n\n'.join(parts),
                   command=COMMAND, figures=figures, order=31)
