""""Papers vs this package" shows one figure per imaging-paper row: the imaging section's.

The Table 2, Table 3, dense-vs-adaptive and latency rows used to be timed a second time in
bench_report and printed beside the imaging section's figure. Now both sections read
``bench_imaging.measure`` (once per process); checked here with stub imaging figures (distinct
values that only the stub has), so no timing is asserted and the heavy section is not run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from bench import bench_imaging, bench_report
from bench.common import BenchContext

#: The imaging section's figures, as ``bench_imaging.measure`` returns them.
STUB: dict[str, Any] = {
    'imaging.table2_seeds': 20, 'imaging.table2_resolved_seeds': 17,
    'imaging.table2_capon_merged_seeds': 20, 'imaging.table2_music_merged_seeds': 9,
    'imaging.latency_ms': 4.321,
    'imaging.dense_vs_adaptive_ratio': 1.87, 'imaging.dense_samv_ms': 6.543,
    'imaging.adaptive_samv_ms': 3.499,
    'imaging.equal_accuracy_ratio': 3.14, 'imaging.equal_accuracy_adaptive_iterations': '2+6',
    'imaging.equal_accuracy_dense_iterations': 11,
    **{f'imaging.{name}_coarse_s': coarse for name, coarse in
       (('capon', 0.000183), ('music', 0.000138), ('iaa', 0.001697), ('samv2', 0.000995))},
    **{f'imaging.{name}_fine_s': fine for name, fine in
       (('capon', 0.000714), ('music', 0.001226), ('iaa', 0.002023), ('samv2', 0.002351))},
}

EXPECTED = {
    'Table 2 pair (2.457 deg apart) resolved, SAMV-2': '85 % of 20 seeds',
    'Table 2 pair resolved, 2D Capon (dense spectrum)': '0 %',
    'Table 2 pair resolved, 2D MUSIC (dense spectrum)': '55 %',
    'Table 3 coarse / fine power estimation, capon': '0.18 / 0.71 ms',
    'Table 3 coarse / fine power estimation, music': '0.14 / 1.23 ms',
    'Table 3 coarse / fine power estimation, iaa': '1.70 / 2.02 ms',
    'Table 3 coarse / fine power estimation, samv2': '0.99 / 2.35 ms',
    'Adaptive grid vs dense-grid SAMV':
        'equal accuracy: 3.14x (adaptive 2+6 iterations vs dense 11); equal iterations, SAMV only: '
        '1.87x (dense 6.5 ms, adaptive 3.50 ms)',
    'Whole imaging pipeline per frame': '4.32 ms',
}


def table_rows(section: bench_report.PapersSection) -> dict[str, list[str]]:
    """The rendered table's cells by claim."""
    cells = [line.strip('| ').split(' | ') for line in section.body.splitlines()
             if line.startswith('| ')]
    return {row[0]: row for row in cells}


def render(figures: dict[str, Any]) -> dict[str, list[str]]:
    section = bench_report.PapersSection(
        title='Papers vs this package', body='', command='',
        figures={f'report.imaging.{k}': v for k, v in figures.items()})
    imaging = bench_report.Section(bench_imaging.TITLE, '', '', figures=STUB)
    section.finish([imaging, section])
    return table_rows(section)


def test_each_imaging_row_shows_the_imaging_sections_one_figure() -> None:
    rows = render(bench_report.imaging_figures(STUB))
    for claim, ours in EXPECTED.items():
        assert rows[claim][2] == ours, rows[claim]
        assert 'Imaging:' not in rows[claim][2], rows[claim]     # no second figure beside


def test_equal_accuracy_not_reached_is_said() -> None:
    figures = {k: v for k, v in STUB.items() if not k.startswith('imaging.equal_accuracy')}
    rows = render(bench_report.imaging_figures(figures))
    assert rows['Adaptive grid vs dense-grid SAMV'][2].startswith(
        'equal accuracy: not reached in the sweep; equal iterations, SAMV only: 1.87x')


def test_report_and_imaging_section_read_one_measurement(monkeypatch, tmp_path: Path
                                                         ) -> None:
    calls: list[bool] = []

    def measure(quick: bool) -> tuple[tuple[str, ...], dict[str, Any]]:
        calls.append(quick)
        return ('### stub',), dict(STUB)

    monkeypatch.setattr(bench_imaging, 'measure', measure)
    section = bench_imaging.run(BenchContext(figures_dir=tmp_path, quick=True))
    assert section.figures == STUB
    figures = bench_report.measure_imaging(quick=True)
    assert calls == [True, True]
    assert figures['imaging_latency_ms'] == STUB['imaging.latency_ms']
    assert figures['samv2.coarse_ms'] == pytest.approx(0.995)
    # Only this table's own scenes are measured here: IAA in the pipeline, Tables 4-5.
    assert 0.0 <= figures['iaa.table2_resolved'] <= 1.0
    assert figures['people_resolved'] >= 0.8
    assert figures['people_coarse_ms'] > 0.0
