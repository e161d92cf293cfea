""""Papers vs this package" shows one figure per motion-paper row: the tracking section's.

The Table 2 and five-phase rows used to be measured twice (bench_tracking and bench_report,
on different scenes with different metrics) and printed side by side. Now bench_report quotes
``bench_tracking.paper_runs``; checked here on the quick runs (the three 500 mm moves), so
no timing is asserted.
"""

from __future__ import annotations

import pytest

from bench import bench_report, bench_tracking

TRACKING_ROWS = ('Table 2: max displacement error', 'Table 2: mean error',
                 'Table 2: standard deviation', 'Linearity over 500 mm')


@pytest.fixture(scope='module')
def quick_figures() -> tuple[dict[str, float], dict[str, float]]:
    _, tracking, _, _ = bench_tracking.table2(quick=True)
    report = bench_report.measure_tracking(quick=True)
    return tracking, report


def test_report_and_tracking_section_give_the_same_table2_figures(quick_figures) -> None:
    tracking, report = quick_figures
    for name in ('table2_runs', 'table2_max_error_mm', 'table2_mean_error_mm', 'table2_std_mm',
                 'linearity_percent'):
        assert report[name] == tracking[f'tracking.{name}'], name
    assert report['table2_runs'] == 3


def test_each_tracking_row_shows_one_figure(quick_figures) -> None:
    tracking, report = quick_figures
    section = bench_report.PapersSection(
        title='Papers vs this package', body='', command='',
        figures={f'report.tracking.{k}': v for k, v in report.items()})
    other = bench_report.Section('Tracking (ETBF)', '', '', figures=tracking)
    section.finish([other, section])
    rows = {line.split(' | ')[0].lstrip('| '): line for line in section.body.splitlines()
            if line.startswith('| ')}
    for claim in TRACKING_ROWS:
        assert 'not measured' not in rows[claim], rows[claim]
        assert 'Tracking (ETBF)' not in rows[claim], rows[claim]    # no second figure beside
