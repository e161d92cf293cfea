"""Bags that can tell they are damaged: MCAP CRCs written, checked chunk by chunk on read.

Also the staging rule of ``process``: an aborted run leaves no half output, and an overwrite
keeps the old output until the new one is complete.
"""

from __future__ import annotations

import io
import shutil
import struct
import zlib
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import CRCValidationError, StreamReader
from rosbags.rosbag2 import Reader

from fmcw_radar.cli.main import main
from fmcw_radar.core.config import load_radar_config
from fmcw_radar.core.io import (
    TOPIC_FRAMES,
    BagDamageError,
    BagError,
    BagReader,
    BagWriter,
    read_frames,
    remove_bag,
    staging_path,
)
from fmcw_radar.core.io import messages as msgs
from fmcw_radar.core.io.mcap_integrity import McapChunks, McapIntegrityError, seal_summary
from fmcw_radar.core.offline.process import DamagedInputError, ProcessOptions, process_bag

FRAMES = 12  # table2_two_targets frames are 885 kB: two per 1 MiB chunk, six frame chunks


@pytest.fixture(scope='module')
def simulated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp('sim') / 'sim'
    assert main(['simulate', 'table2_two_targets', '--out', str(bag), '--frames',
                 str(FRAMES)]) == 0
    return bag


def mcap_file(bag: Path) -> Path:
    (file,) = bag.glob('*.mcap')
    return file


def copy_bag(bag: Path, folder: Path, name: str) -> Path:
    copy = folder / name
    shutil.copytree(bag, copy)
    return copy


def frame_chunks(bag: Path) -> list:
    chunks = McapChunks(mcap_file(bag))
    frames = next(channel for channel, topic in chunks.topics.items() if topic == TOPIC_FRAMES)
    return [(entry, frames) for entry in chunks.chunks if entry.counts.get(frames)]


def flip(file: Path, positions: list[int]) -> None:
    data = bytearray(file.read_bytes())
    for position in positions:
        data[position] ^= 0x5A
    file.write_bytes(bytes(data))


def clear_chunk_crcs(file: Path) -> None:
    """Make the file look like one from a writer that computes no CRCs (all 0)."""
    data = bytearray(file.read_bytes())
    for entry in McapChunks(file).chunks:
        data[entry.offset + 9 + 24:entry.offset + 9 + 28] = bytes(4)
    file.write_bytes(bytes(data))


# ---- writing ---------------------------------------------------------------------------------
def test_written_chunks_and_summary_carry_their_crcs(simulated: Path) -> None:
    file = mcap_file(simulated)
    data = file.read_bytes()
    chunks = McapChunks(file).chunks
    assert len(chunks) >= 6
    for entry in chunks:
        body = data[entry.offset + 9:entry.offset + entry.length]
        (crc,) = struct.unpack_from('<I', body, 24)
        (name_length,) = struct.unpack_from('<I', body, 28)
        records = body[32 + name_length + 8:]
        assert entry.compression == '' and crc == zlib.crc32(records) != 0
    # Footer: summary_start, summary_offset_start, summary_crc over summary + footer prefix.
    footer = data[-37:]
    summary_start, summary_offset_start, summary_crc = struct.unpack_from('<QQI', footer, 9)
    assert summary_crc == zlib.crc32(footer[:25], zlib.crc32(data[summary_start:-37])) != 0
    assert summary_offset_start > summary_start


def test_official_mcap_reader_validates_our_crcs(simulated: Path, tmp_path: Path) -> None:
    with mcap_file(simulated).open('rb') as stream:
        records = list(StreamReader(stream, validate_crcs=True).records)  # every chunk checked
    assert sum(type(record).__name__ == 'Message' for record in records) == 1 + 4 * FRAMES
    # The data-section CRC is left at 0 (not computed), as the MCAP libraries do by default.
    assert [record.data_section_crc for record in records
            if type(record).__name__ == 'DataEnd'] == [0]
    # The same reader refuses a damaged chunk of ours: the CRC it checks is the real one.
    bag = copy_bag(simulated, tmp_path, 'damaged')
    entry, _ = frame_chunks(bag)[1]
    flip(mcap_file(bag), [entry.offset + entry.length // 2])
    with mcap_file(bag).open('rb') as stream, pytest.raises(CRCValidationError):
        list(StreamReader(stream, validate_crcs=True).records)
    with mcap_file(simulated).open('rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        topics = [channel.topic for _, channel, _ in reader.iter_messages()]
    assert topics.count(TOPIC_FRAMES) == FRAMES


def test_rosbags_still_reads_our_bags(simulated: Path) -> None:
    with Reader(simulated) as reader:
        frames = [data for connection, _, data in reader.messages()
                  if connection.topic == TOPIC_FRAMES]
    ours = [frame for _, frame in read_frames(simulated)]
    assert len(frames) == len(ours) == FRAMES
    image = msgs.deserialize(frames[5], msgs.IMAGE)
    assert msgs.stamp_ns(image.header.stamp) == ours[5].stamp_ns


def test_chunk_reader_yields_what_rosbags_yields(simulated: Path, tmp_path: Path) -> None:
    """Reading chunk by chunk gives the same messages in the same order as rosbags: three
    topics, log times out of order across chunks (merged by time), ties included."""
    out = tmp_path / 'shuffled'
    rng = np.random.default_rng(3)
    with BagWriter(out) as bag:
        for index in range(8000):
            stamp = int(rng.integers(0, 400)) * 1_000_000 + (index // 1000) * 50_000_000
            bag.write_message(f'/topic_{index % 3}', msgs.STRING, stamp,
                              msgs.string_message(f'{index:05d}' * 80))
    assert len(McapChunks(mcap_file(out)).chunks) >= 3
    with Reader(out) as reader:
        theirs = [(connection.topic, stamp, bytes(data))
                  for connection, stamp, data in reader.messages()]
    with BagReader(out) as reader:
        ours = [(topic, stamp, bytes(data)) for topic, _, stamp, data in reader.raw_messages()]
    assert len(ours) == 8000 and ours == theirs


def test_sealing_refuses_an_unfinished_file(tmp_path: Path, simulated: Path) -> None:
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(mcap_file(simulated).read_bytes()[:100_000])
    with pytest.raises(McapIntegrityError, match='footer'):
        seal_summary(cut)


# ---- reading damaged bags ----------------------------------------------------------------
def test_flipped_bytes_in_a_frame_chunk_are_reported_and_the_intact_chunks_processed(
        simulated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The acceptance test of issue 14: process reports the chunk, exits 1, keeps the rest."""
    bag = copy_bag(simulated, tmp_path, 'damaged')
    entry, frames = frame_chunks(bag)[2]
    first, count = entry.first_index[frames], entry.counts[frames]
    assert count == 2
    rng = np.random.default_rng(14)
    # Inside the chunk's records, well past its header: message payload bytes.
    flip(mcap_file(bag), sorted(rng.integers(entry.offset + 4096, entry.offset + entry.length,
                                             size=8).tolist()))
    out = tmp_path / 'out'
    status = main(['process', str(bag), '--out', str(out)])
    captured = capsys.readouterr()
    assert status == 1
    assert f'{TOPIC_FRAMES} messages {first}..{first + 1} (2)' in captured.err
    assert 'CRC mismatch' in captured.err and f'byte {entry.offset}' in captured.err
    assert f'holds the {FRAMES - 2} frames' in captured.err
    assert 'damaged input' in captured.out  # the summary is printed too
    # The output is complete and holds one cloud per intact frame, at the frames' stamps.
    assert (out / 'metadata.yaml').is_file() and not staging_path(out).exists()
    with BagReader(simulated) as reader:
        stamps = [frame.stamp_ns for _, frame in reader.frames()]
    with BagReader(out) as reader:
        clouds = [stamp for _, _, stamp, _ in reader.messages(['/radar/points'])]
    assert clouds == stamps[:first] + stamps[first + 2:]


def test_reader_raises_on_damage_unless_told_to_go_on(simulated: Path, tmp_path: Path) -> None:
    bag = copy_bag(simulated, tmp_path, 'damaged')
    entry, frames = frame_chunks(bag)[1]
    flip(mcap_file(bag), [entry.offset + entry.length // 2])
    with BagReader(bag) as reader, pytest.raises(BagDamageError) as raised:
        list(reader.frames())
    assert raised.value.topic == TOPIC_FRAMES and raised.value.index == entry.first_index[frames]
    assert raised.value.damaged.lost == {TOPIC_FRAMES: (entry.first_index[frames], 2)}
    reports: list[BagDamageError] = []
    with BagReader(bag, on_damage=reports.append) as reader:
        indices = [index for index, _ in reader.frames()]
    lost = set(range(entry.first_index[frames], entry.first_index[frames] + 2))
    # The frames after the damaged chunk keep their own indices.
    assert indices == [i for i in range(FRAMES) if i not in lost]
    assert len(reports) == 1 and reports[0].damaged.reason == 'CRC mismatch'


def test_damage_to_the_chunk_header_or_index_is_caught(simulated: Path, tmp_path: Path) -> None:
    bag = copy_bag(simulated, tmp_path, 'header')
    entry, _ = frame_chunks(bag)[3]
    flip(mcap_file(bag), [entry.offset + 9 + 3])  # the chunk's message_start_time
    reports: list[BagDamageError] = []
    with BagReader(bag, on_damage=reports.append) as reader:
        assert len(list(reader.frames())) == FRAMES - 2
    assert 'disagrees with the index' in reports[0].damaged.reason
    summary = copy_bag(simulated, tmp_path, 'summary')
    data = mcap_file(summary).read_bytes()
    position = struct.unpack_from('<Q', data, len(data) - 37 + 9)[0]  # summary start
    while data[position] != 0x08:  # the first ChunkIndex record
        position += 9 + struct.unpack_from('<Q', data, position + 1)[0]
    # A byte of its message_end_time: rosbags opens the bag all the same.
    flip(mcap_file(summary), [position + 9 + 8])
    with pytest.raises(BagError, match='summary CRC mismatch'):
        BagReader(summary)
    # A schema name length in the summary: rosbags refuses the file, the error says why.
    schema = copy_bag(simulated, tmp_path, 'schema')
    start = struct.unpack_from('<Q', data, len(data) - 37 + 9)[0]
    assert data[start] == 0x03  # the summary starts with the Schema record
    flip(mcap_file(schema), [start + 9 + 2 + 3])
    with pytest.raises(BagError, match='summary CRC mismatch.*ReaderError'):
        BagReader(schema)


def test_eighty_random_flipped_bytes_never_go_unnoticed(simulated: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    for seed in range(3):
        bag = copy_bag(simulated, tmp_path, f'random{seed}')
        file = mcap_file(bag)
        rng = np.random.default_rng(seed)
        flip(file, rng.choice(file.stat().st_size, size=80, replace=False).tolist())
        status = main(['process', str(bag), '--out', str(tmp_path / f'out{seed}'),
                       '--no-image'])
        err = capsys.readouterr().err
        assert status != 0, f'seed {seed}: damage unnoticed'
        assert 'damaged chunk' in err or 'CRC mismatch' in err, err


def test_bags_without_crcs_stay_readable(simulated: Path, tmp_path: Path) -> None:
    bag = copy_bag(simulated, tmp_path, 'no_crcs')
    clear_chunk_crcs(mcap_file(bag))
    with BagReader(bag) as reader:
        assert len(list(reader.frames())) == FRAMES


def test_a_lost_configuration_is_named_and_can_be_given(simulated: Path,
                                                        tmp_path: Path) -> None:
    bag = copy_bag(simulated, tmp_path, 'api')
    entry, frames = frame_chunks(bag)[0]  # the first chunk: the configuration is in it
    flip(mcap_file(bag), [entry.offset + entry.length - 10])
    with pytest.raises(BagError, match='the configuration was lost: .*give --config'):
        process_bag(bag, tmp_path / 'out', options=ProcessOptions(image=False))
    assert not (tmp_path / 'out').exists()
    with pytest.raises(DamagedInputError) as raised:
        process_bag(bag, tmp_path / 'out', options=ProcessOptions(image=False, track=True),
                    config=load_radar_config('iwr6843_60ghz'))
    assert raised.value.summary.frames == FRAMES - entry.counts[frames]
    assert (tmp_path / 'out' / 'metadata.yaml').is_file()


# ---- the staging rule ------------------------------------------------------------------------
class _InterruptingStream(io.StringIO):
    """A progress stream whose first write raises KeyboardInterrupt, as Ctrl-C would: the
    progress bar first draws after the first frame, inside the writing."""

    def __init__(self) -> None:
        super().__init__()
        self.writes = 0

    def write(self, text: str) -> int:
        self.writes += 1
        if self.writes == 1:
            raise KeyboardInterrupt
        return super().write(text)


def test_an_interrupted_process_leaves_no_half_output(simulated: Path, tmp_path: Path) -> None:
    out = tmp_path / 'out'
    with pytest.raises(KeyboardInterrupt):
        process_bag(simulated, out, options=ProcessOptions(image=False, progress=True),
                    progress_stream=_InterruptingStream())
    assert sorted(path.name for path in tmp_path.iterdir()) == []


def test_overwrite_keeps_the_old_output_until_the_new_one_is_complete(
        simulated: Path, tmp_path: Path) -> None:
    out = tmp_path / 'out'
    process_bag(simulated, out, options=ProcessOptions(image=False))
    before = sorted(path.name for path in out.iterdir())
    with pytest.raises(KeyboardInterrupt):
        process_bag(simulated, out, options=ProcessOptions(image=False, overwrite=True,
                                                          progress=True),
                    progress_stream=_InterruptingStream())
    assert sorted(path.name for path in out.iterdir()) == before
    assert not staging_path(out).exists()
    summary = process_bag(simulated, out, options=ProcessOptions(image=False, overwrite=True))
    assert summary.frames == FRAMES and not staging_path(out).exists()


def test_remove_bag_removes_a_bag_and_its_staging_folder_only(simulated: Path,
                                                              tmp_path: Path) -> None:
    bag = copy_bag(simulated, tmp_path, 'run')
    staging_path(bag).mkdir()
    (tmp_path / 'run.txt').write_text('a neighbour')
    remove_bag(bag)
    assert sorted(path.name for path in tmp_path.iterdir()) == ['run.txt']
    remove_bag(bag)  # nothing there: nothing to do


def test_overwrite_never_replaces_what_is_not_a_bag(tmp_path: Path) -> None:
    precious = tmp_path / 'precious'
    precious.mkdir()
    (precious / 'notes.txt').write_text('keep me')
    with pytest.raises(Exception, match='not a finished bag'):
        BagWriter(precious, overwrite=True)
    assert (precious / 'notes.txt').read_text() == 'keep me'
