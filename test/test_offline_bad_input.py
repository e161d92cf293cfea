"""Bad input to ``fmcw-radar process``: each case exits non-zero with a message naming the topic
and message index, and leaves no output (nor a staging folder) behind."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from fmcw_radar.cli.main import main
from fmcw_radar.core.config import RadarConfig, load_radar_config
from fmcw_radar.core.frame import RadarFrame
from fmcw_radar.core.io import TOPIC_FRAMES, BagWriter
from fmcw_radar.core.io import messages as msgs
from fmcw_radar.core.io.mcap_integrity import McapChunks

FRAMES = 5
STAMP0 = 1_700_000_000_000_000_000


@pytest.fixture(scope='module')
def config() -> RadarConfig:
    return load_radar_config('iwr6843_60ghz')


def noise_frames(config: RadarConfig, count: int, shape: tuple[int, int, int] | None = None,
                 first: int = 0) -> list[RadarFrame]:
    rng = np.random.default_rng(7)
    shape = shape or config.frame_shape
    return [RadarFrame((rng.normal(size=shape) + 1j * rng.normal(size=shape))
                       .astype(np.complex64), STAMP0 + i * 50_000_000)
            for i in range(first, first + count)]


def write_bag(path: Path, config: RadarConfig | None, frames: list[RadarFrame],
              storage: str = 'mcap') -> Path:
    with BagWriter(path, storage=storage) as bag:
        if config is not None:
            bag.write_config(config, STAMP0)
        for frame in frames:
            bag.write_frame(frame)
    return path


@pytest.fixture(scope='module')
def good_bag(tmp_path_factory: pytest.TempPathFactory, config: RadarConfig) -> Path:
    return write_bag(tmp_path_factory.mktemp('good') / 'frames', config,
                     noise_frames(config, FRAMES))


def run_process(in_bag: Path, out: Path, capsys: pytest.CaptureFixture[str],
                *extra: str) -> tuple[int, str]:
    status = main(['process', str(in_bag), '--out', str(out), '--no-image', *extra])
    return status, capsys.readouterr().err


def assert_no_output(out: Path) -> None:
    siblings = sorted(p.name for p in out.parent.iterdir() if p.name.startswith(out.name))
    assert siblings == [], f'output left behind: {siblings}'


def test_good_bag_processes(good_bag: Path, tmp_path: Path,
                            capsys: pytest.CaptureFixture[str]) -> None:
    status, err = run_process(good_bag, tmp_path / 'out', capsys)
    assert status == 0, err
    assert (tmp_path / 'out' / 'metadata.yaml').is_file()


def test_truncated_mcap_names_topic_and_index(good_bag: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    cut = tmp_path / 'cut'
    shutil.copytree(good_bag, cut)
    storage = next(cut.glob('*.mcap'))
    frame_bytes = 96 * 12 * 96 * 8
    # Cut inside the third frame (index 2): config and two frames stay complete.
    with storage.open('r+b') as stream:
        stream.truncate(int(2.5 * frame_bytes))
    status, err = run_process(cut, tmp_path / 'out', capsys)
    assert status == 1
    assert 'truncated' in err
    assert 'topic /radar/frames message 2 is cut short' in err
    assert_no_output(tmp_path / 'out')


def test_truncated_sqlite_fails_cleanly(config: RadarConfig, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / 'db', config, noise_frames(config, FRAMES), storage='sqlite3')
    storage = next(bag.glob('*.db3'))
    with storage.open('r+b') as stream:
        stream.truncate(storage.stat().st_size // 2)
    status, err = run_process(bag, tmp_path / 'out', capsys)
    assert status == 1
    assert 'error:' in err and str(bag) in err
    assert_no_output(tmp_path / 'out')


def test_corrupt_frame_message_names_its_index(good_bag: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    corrupt = tmp_path / 'corrupt'
    shutil.copytree(good_bag, corrupt)
    storage = next(corrupt.glob('*.mcap'))
    data = bytearray(storage.read_bytes())
    # As a bag from a writer without chunk CRCs (0: not computed), where only the message
    # decoder can notice (with CRCs the chunk is reported damaged: test_bag_integrity.py).
    for entry in McapChunks(storage).chunks:
        data[entry.offset + 9 + 24:entry.offset + 9 + 28] = bytes(4)
    # The Image encoding string of every frame message; spoil the fourth (index 3).
    positions = [i for i in range(len(data)) if data.startswith(b'32FC2', i)]
    assert len(positions) == FRAMES
    data[positions[3]:positions[3] + 5] = b'XXXXX'
    storage.write_bytes(bytes(data))
    status, err = run_process(corrupt, tmp_path / 'out', capsys)
    assert status == 1
    assert 'topic /radar/frames, message 3' in err
    assert "encoding 'XXXXX'" in err
    assert_no_output(tmp_path / 'out')


def test_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fake = tmp_path / 'fake'
    fake.mkdir()
    (fake / 'metadata.yaml').write_text('rosbag2_bagfile_information: [not, a, bag\n')
    status, err = run_process(fake, tmp_path / 'out', capsys)
    assert status == 1
    assert 'cannot open bag' in err
    assert_no_output(tmp_path / 'out')


def test_bag_without_frame_topic(config: RadarConfig, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / 'config_only', config, [])
    status, err = run_process(bag, tmp_path / 'out', capsys)
    assert status == 1
    assert f'bag holds no frames (no {TOPIC_FRAMES} topic)' in err
    assert_no_output(tmp_path / 'out')


def test_frame_topic_without_messages(config: RadarConfig, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    with BagWriter(tmp_path / 'empty', storage='mcap') as bag:
        bag.write_config(config, STAMP0)
        bag.add_topic(TOPIC_FRAMES, msgs.IMAGE)
    status, err = run_process(tmp_path / 'empty', tmp_path / 'out', capsys)
    assert status == 1
    assert 'bag holds no frames (0 messages)' in err and TOPIC_FRAMES in err
    assert_no_output(tmp_path / 'out')


def test_frames_disagree_with_configuration(config: RadarConfig, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    chirps, channels, samples = config.frame_shape
    frames = noise_frames(config, 2) + noise_frames(config, 2, (chirps // 2, channels, samples),
                                                first=2)
    bag = write_bag(tmp_path / 'mixed', config, frames)
    status, err = run_process(bag, tmp_path / 'out', capsys)
    assert status == 1
    assert 'frame disagrees with the configuration' in err
    assert 'topic /radar/frames, message 2' in err
    assert_no_output(tmp_path / 'out')


def test_given_configuration_disagrees(config: RadarConfig, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / 'no_config', None, noise_frames(config, 2))
    status, err = run_process(bag, tmp_path / 'out', capsys, '--config', 'bgt24_24ghz')
    assert status == 1
    assert 'topic /radar/frames, message 0' in err
    assert_no_output(tmp_path / 'out')


def test_bag_without_configuration_needs_one(config: RadarConfig, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_bag(tmp_path / 'no_config', None, noise_frames(config, 2))
    status, err = run_process(bag, tmp_path / 'out', capsys)
    assert status == 2
    assert '/radar/config' in err and '--config' in err
    assert_no_output(tmp_path / 'out')


def test_existing_output_is_kept(good_bag: Path, tmp_path: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'keep').write_text('mine')
    status, err = run_process(good_bag, out, capsys)
    assert status == 2 and '--overwrite' in err
    assert (out / 'keep').read_text() == 'mine'
