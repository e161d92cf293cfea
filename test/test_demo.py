"""``fmcw-radar demo``: the live ROS pipeline (or its offline fallback) leaves a bag, pictures
and a summary, and no process behind."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fmcw_radar.cli.commands import demo
from fmcw_radar.cli.main import main
from fmcw_radar.core.io import BagReader

PICTURES = ('point_cloud.png', 'range_profile.png', 'angle_spectra.png', 'etbf_trajectory.png',
            'motion.png')


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def check_outputs(out: Path, source: str) -> str:
    summary = (out / 'summary.txt').read_text()
    with BagReader(out / source) as reader:
        assert reader.message_counts['/radar/frames'] > 0
    with BagReader(out / 'processed') as reader:
        counts = reader.message_counts
    assert counts.get('/radar/points', 0) > 0, summary
    assert counts.get('/radar/truth/targets', 0) > 0, summary
    for name in PICTURES:
        assert (out / 'plots' / name).stat().st_size > 10_000, name
    for name in ('walker_left', 'walker_right', 'seated_breathing'):
        assert name in summary
    return summary


def test_demo_offline_fallback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(['demo', '--out', str(tmp_path), '--duration', '4', '--offline']) == 0
    printed = capsys.readouterr().out
    summary = check_outputs(tmp_path, 'simulated')
    assert 'offline fallback' in summary and 'because offline mode requested' in summary
    assert printed.strip() == summary.strip()


@pytest.mark.skipif(demo.ros_unavailable_reason() is not None,
                    reason=f'ROS pipeline unavailable: {demo.ros_unavailable_reason()}')
def test_demo_live_pipeline(tmp_path: Path) -> None:
    assert main(['demo', '--out', str(tmp_path), '--duration', '5']) == 0
    summary = (tmp_path / 'summary.txt').read_text()
    pids = [int(line.split()[0]) for line in
            (tmp_path / 'logs' / 'pids.txt').read_text().splitlines()]
    assert len(pids) == 4 and not any(alive(pid) for pid in pids)
    if 'fallback' in summary:
        pytest.fail('live run fell back:\n' + summary)
    check_outputs(tmp_path, 'recorded')
    assert 'live imaging_node' in summary and 'latency median' in summary
    with BagReader(tmp_path / 'recorded') as reader:
        assert {'/radar/frames', '/radar/config', '/radar/points'} <= set(reader.topics)


def test_installed_demo_finds_its_scene_in_the_share_folder(colcon_install: Path,
                                                            installed_env: dict[str, str],
                                                            tmp_path: Path) -> None:
    """The colcon-installed command, run away from the source tree, finds the default scene
    in ``share/fmcw_radar/config/scenarios`` (installed code never looks for a repository)."""
    import subprocess

    shipped = colcon_install / 'share' / 'fmcw_radar' / 'config' / 'scenarios' / \
        f'{demo.SCENARIO}.yaml'
    assert shipped.is_file()
    result = subprocess.run(
        [str(colcon_install / 'lib' / 'fmcw_radar' / 'fmcw-radar'), 'demo', '--out',
         str(tmp_path), '--duration', '1', '--offline'], env=installed_env, cwd='/',
        capture_output=True, text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / 'scenario.yaml').read_text() == shipped.read_text()
    assert f'scenario {demo.SCENARIO}' in (tmp_path / 'summary.txt').read_text()
