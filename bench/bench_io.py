"""Raw-frame and point-cloud conversion throughput, and bag write / read rates.

Measured side by side in the same run, one thread:

- ``sensor_msgs/Image``: frame -> CDR bytes (``image_message`` + ``serialize``) and back
  (``deserialize`` + ``frame_from_image``, with validation), against a per-chirp Python loop
  (``struct`` per row, the usual first implementation) and against a bare ``tobytes`` copy
  (the floor any encoder pays).
- ``sensor_msgs/PointCloud2``: structured array <-> CDR bytes, against per-point ``struct``
  packing / unpacking (what drivers that build clouds point by point do).
- Bags: frames -> MCAP / sqlite3 bag with ``BagWriter`` and back with ``read_frames``, against
  writing and reading the same CDR bytes to a plain file (the disk floor).
- MCAP integrity: what the CRCs cost. Writing the same CDR bytes with the rosbags writer (CRCs
  0, as before) and with the package's (chunk and summary CRCs). Reading the raw messages with
  the rosbags reader (before), and with ``BagReader`` on a copy whose chunk CRCs are cleared
  (nothing to check) and on the bag with them (checked).
"""

from __future__ import annotations

import shutil
import struct
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import BenchContext, Section, markdown_table, median_seconds
from fmcw_radar.core.config import load_radar_config
from fmcw_radar.core.frame import RadarFrame
from fmcw_radar.core.io import BagReader, BagWriter, messages, read_frames
from fmcw_radar.core.io.mcap_integrity import McapChunks

POINT_DTYPE = np.dtype([(name, '<f4') for name in (
    'x', 'y', 'z', 'range', 'azimuth', 'elevation', 'intensity', 'velocity', 'snr')])


def random_frame(preset: str, seed: int = 0) -> tuple[RadarFrame, object]:
    config = load_radar_config(preset)
    rng = np.random.default_rng(seed)
    shape = config.frame_shape
    if config.complex_samples:
        samples = (rng.standard_normal(shape) + 1j * rng.standard_normal(shape)).astype(
            np.complex64)
    else:
        samples = rng.standard_normal(shape).astype(np.float32)
    return RadarFrame(samples, stamp_ns=1_000_000_000), config


def encode_image(frame: RadarFrame) -> bytes:
    return messages.serialize(messages.image_message(frame))


def decode_image(data: bytes, config: object) -> np.ndarray:
    return messages.frame_from_image(messages.deserialize(data, messages.IMAGE), config).samples


def loop_encode_rows(samples: np.ndarray) -> bytes:
    """Baseline: one struct.pack per chirp row of interleaved I/Q (or real) values."""
    rows = samples.reshape(-1, samples.shape[-1])
    parts = []
    for row in rows:
        values = [v for z in row.tolist() for v in (z.real, z.imag)] if np.iscomplexobj(row) \
            else row.tolist()
        parts.append(struct.pack(f'<{len(values)}f', *values))
    return b''.join(parts)


def loop_decode_rows(data: bytes, shape: tuple[int, int, int], is_complex: bool) -> np.ndarray:
    """Baseline: one struct.unpack per row into a preallocated array."""
    chirps, channels, width = shape
    per_row = width * (2 if is_complex else 1)
    out = np.empty(shape, np.complex64 if is_complex else np.float32).reshape(-1, width)
    for row in range(chirps * channels):
        values = struct.unpack_from(f'<{per_row}f', data, row * per_row * 4)
        out[row] = np.array(values[0::2]) + 1j * np.array(values[1::2]) if is_complex \
            else values
    return out.reshape(shape)


def loop_encode_points(points: np.ndarray) -> bytes:
    """Baseline: struct.pack point by point."""
    packer = struct.Struct('<' + 'f' * len(points.dtype.names))
    return b''.join(packer.pack(*record) for record in points.tolist())


def loop_decode_points(data: bytes, count: int) -> list[tuple[float, ...]]:
    unpacker = struct.Struct('<' + 'f' * len(POINT_DTYPE.names))
    return [unpacker.unpack_from(data, i * unpacker.size) for i in range(count)]


def image_rows(context: BenchContext, figures: dict[str, float]) -> list[list[object]]:
    repeat = 5 if context.quick else 41
    rows = []
    for preset in ('iwr6843_60ghz', 'bgt24_24ghz'):
        frame, config = random_frame(preset)
        data = encode_image(frame)
        assert np.array_equal(decode_image(data, config), frame.samples)
        megabytes = frame.samples.nbytes / 1e6
        encode = median_seconds(lambda f=frame: encode_image(f), repeat=repeat)
        decode = median_seconds(lambda d=data, c=config: decode_image(d, c), repeat=repeat)
        floor = median_seconds(lambda s=frame.samples: s.tobytes(), repeat=repeat)
        raw = frame.samples.tobytes()
        loop_repeat = 1 if context.quick else 3
        loop_encode = median_seconds(lambda s=frame.samples: loop_encode_rows(s),
                                     repeat=loop_repeat, warmup=0)
        loop_decode = median_seconds(
            lambda r=raw, c=config: loop_decode_rows(r, c.frame_shape, c.complex_samples),
            repeat=loop_repeat, warmup=0)
        shape = 'x'.join(str(v) for v in config.frame_shape)
        kind = '32FC2' if config.complex_samples else '32FC1'
        rows.append([preset, f'{shape} {kind}', f'{megabytes:.3f}', encode * 1e3,
                     megabytes / encode, megabytes / decode, megabytes / floor,
                     loop_encode / encode, loop_decode / decode])
        key = preset.split('_')[0]
        figures[f'io.image_encode_mb_s.{key}'] = megabytes / encode
        figures[f'io.image_decode_mb_s.{key}'] = megabytes / decode
        figures[f'io.image_encode_ms.{key}'] = encode * 1e3
        figures[f'io.image_decode_ms.{key}'] = decode * 1e3
    return rows


def cloud_rows(context: BenchContext, figures: dict[str, float]) -> list[list[object]]:
    repeat = 5 if context.quick else 41
    rng = np.random.default_rng(1)
    rows = []
    for count in (1_000, 100_000):
        points = np.zeros(count, POINT_DTYPE)
        for name in POINT_DTYPE.names:
            points[name] = rng.standard_normal(count)
        message = messages.pointcloud_message(points, 0)
        data = messages.serialize(message)

        def decode(d: bytes = data) -> np.ndarray:
            return messages.points_from_cloud(messages.deserialize(d, messages.POINTCLOUD2))

        assert np.array_equal(decode(), points)
        encode_s = median_seconds(lambda p=points: messages.serialize(
            messages.pointcloud_message(p, 0)), repeat=repeat)
        decode_s = median_seconds(decode, repeat=repeat)
        loop_repeat = 1 if context.quick else 3
        loop_encode = median_seconds(lambda p=points: loop_encode_points(p),
                                     repeat=loop_repeat, warmup=0)
        payload = bytes(message.data)
        loop_decode = median_seconds(lambda d=payload, n=count: loop_decode_points(d, n),
                                     repeat=loop_repeat, warmup=0)
        rows.append([count, encode_s * 1e3, decode_s * 1e3, count / encode_s / 1e6,
                     count / decode_s / 1e6, loop_encode / encode_s, loop_decode / decode_s])
        figures[f'io.pointcloud_encode_mpoints_s.n{count}'] = count / encode_s / 1e6
        figures[f'io.pointcloud_decode_mpoints_s.n{count}'] = count / decode_s / 1e6
    return rows


def bag_rows(context: BenchContext, figures: dict[str, float]) -> list[list[object]]:
    frame, config = random_frame('iwr6843_60ghz', seed=2)
    count = 20 if context.quick else 200
    period = round(config.frame_period_s * 1e9)
    frames = [RadarFrame(frame.samples, stamp_ns=frame.stamp_ns + k * period)
              for k in range(count)]
    cdr = encode_image(frame)
    megabytes = len(cdr) * count / 1e6
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_io_') as folder:
        root = Path(folder)
        start = time.perf_counter()
        with (root / 'plain.bin').open('wb') as stream:
            for _ in range(count):
                stream.write(cdr)
        plain_write = time.perf_counter() - start
        start = time.perf_counter()
        with (root / 'plain.bin').open('rb') as stream:
            while stream.read(len(cdr)):
                pass
        plain_read = time.perf_counter() - start
        for storage in ('mcap', 'sqlite3'):
            path = root / storage
            start = time.perf_counter()
            with BagWriter(path, storage=storage) as bag:
                bag.write_config(config, frames[0].stamp_ns)
                for item in frames:
                    bag.write_frame(item)
            write_s = time.perf_counter() - start
            start = time.perf_counter()
            read = sum(1 for _ in read_frames(path))
            read_s = time.perf_counter() - start
            assert read == count
            rows.append([storage, count, f'{megabytes:.1f}', megabytes / write_s,
                         megabytes / read_s, count / read_s, megabytes / plain_write,
                         megabytes / plain_read])
            figures[f'io.bag_write_mb_s.{storage}'] = megabytes / write_s
            figures[f'io.bag_read_mb_s.{storage}'] = megabytes / read_s
            figures[f'io.bag_read_frames_s.{storage}'] = count / read_s
            shutil.rmtree(path)
    return rows


def _clear_chunk_crcs(file: Path) -> None:
    """Zero every chunk CRC in place (as a writer that computes none leaves them)."""
    with file.open('r+b') as stream:
        for entry in McapChunks(file).chunks:
            stream.seek(entry.offset + 9 + 24)
            stream.write(bytes(4))


def crc_rows(context: BenchContext, figures: dict[str, float]) -> list[list[object]]:
    """Write and read throughput with the MCAP CRCs, against the same without them.

    The variants are timed in turns (round robin) and the fastest round of each is kept: on a
    busy machine that is the least disturbed one, and every variant saw the same conditions.
    """
    from rosbags.rosbag2 import Reader, Writer
    from rosbags.rosbag2.enums import StoragePlugin

    from fmcw_radar.core.io.bag import BAG_VERSION, _CrcWriter

    frame, config = random_frame('iwr6843_60ghz', seed=3)
    count = 20 if context.quick else 200
    period = round(config.frame_period_s * 1e9)
    cdr = encode_image(frame)
    rounds = 2 if context.quick else 5
    with tempfile.TemporaryDirectory(prefix='bench_crc_') as folder:
        root = Path(folder)

        def write(writer_class: type[Writer], name: str) -> None:
            path = root / name
            shutil.rmtree(path, ignore_errors=True)
            with writer_class(path, version=BAG_VERSION,
                              storage_plugin=StoragePlugin.MCAP) as writer:
                connection = writer.add_connection('/radar/frames', messages.IMAGE,
                                                   typestore=messages.typestore)
                for k in range(count):
                    writer.write(connection, frame.stamp_ns + k * period, cdr)

        sealed, plain = root / 'sealed', root / 'plain'
        with BagWriter(sealed) as bag:
            bag.write_config(config, frame.stamp_ns)
            for k in range(count):
                bag.write_frame(RadarFrame(frame.samples, stamp_ns=frame.stamp_ns + k * period))
        shutil.copytree(sealed, plain)
        _clear_chunk_crcs(next(plain.glob('*.mcap')))
        megabytes = next(sealed.glob('*.mcap')).stat().st_size / 1e6

        def read_rosbags() -> int:
            with Reader(plain) as reader:
                return sum(len(data) for _, _, data in reader.messages())

        def read_ours(path: Path) -> int:
            with BagReader(path) as reader:
                return sum(len(data) for _, _, _, data in reader.raw_messages())

        variants = {
            'write_before': lambda: write(Writer, 'before'),
            'write_crc': lambda: write(_CrcWriter, 'after'),
            'read_before': read_rosbags,
            'read_unchecked': lambda: read_ours(plain),
            'read_checked': lambda: read_ours(sealed),
        }
        assert read_rosbags() == read_ours(plain) == read_ours(sealed)
        best = {name: float('inf') for name in variants}
        for _ in range(rounds):
            for name, function in variants.items():
                start = time.perf_counter()
                function()
                best[name] = min(best[name], time.perf_counter() - start)
    rates = {name: megabytes / seconds for name, seconds in best.items()}
    for name, rate in rates.items():
        figures[f'io.crc_{name}_mb_s'] = rate
    return [[count, f'{megabytes:.1f}', rates['write_before'], rates['write_crc'],
             rates['read_before'], rates['read_unchecked'], rates['read_checked']]]


def run(context: BenchContext) -> Section:
    figures: dict[str, float] = {}
    images = image_rows(context, figures)
    clouds = cloud_rows(context, figures)
    bags = bag_rows(context, figures)
    crcs = crc_rows(context, figures)
    body = '\n'.join([
        'Frame <-> `sensor_msgs/Image` CDR bytes (`core.io.messages`, `core.frame`), decode '
        'includes the checks against the configuration. MB = frame samples (complex64 / '
        'float32).', '',
        markdown_table(['preset', 'frame', 'MB', 'encode ms', 'encode MB/s', 'decode MB/s',
                        'tobytes floor MB/s', 'x vs row loop (encode)',
                        'x vs row loop (decode)'], images), '',
        'Structured float32 points (`POINT_DTYPE`, 36 bytes) <-> `sensor_msgs/PointCloud2` CDR '
        'bytes (`core.pointcloud`), against per-point `struct` packing / unpacking.', '',
        markdown_table(['points', 'encode ms', 'decode ms', 'encode Mpoints/s',
                        'decode Mpoints/s', 'x vs point loop (encode)',
                        'x vs point loop (decode)'], clouds), '',
        '60 GHz frames (884 kB CDR each) written with `BagWriter` (atomic: staging folder, '
        'rename) and read back with `read_frames` (deserialize + validate), beside plain-file '
        'write / read of the same bytes (page cache, so the floor is memory speed).', '',
        markdown_table(['storage', 'frames', 'MB', 'write MB/s', 'read MB/s', 'read frames/s',
                        'plain write MB/s', 'plain read MB/s'], bags), '',
        'What the MCAP CRCs cost (`core.io.mcap_integrity`): 60 GHz frame CDR bytes written '
        'with the rosbags writer (CRCs 0, before) and with the package\'s (chunk CRC as each '
        'chunk closes, summary CRC on close); the raw messages read back with the rosbags '
        'reader (before), with `BagReader.raw_messages` on a copy whose chunk CRCs are '
        'cleared, and with it checking them (no decoding: that cost is the same for all); '
        'fastest of the rounds taken in turns (5; 2 with --quick).', '',
        markdown_table(['frames', 'MB', 'write MB/s (before)', 'write MB/s (CRCs)',
                        'read MB/s (rosbags, before)', 'read MB/s (no CRCs)',
                        'read MB/s (CRCs checked)'], crcs),
    ])
    return Section(title='Raw frames, point clouds and bags (I/O)', body=body,
                   command='python -m bench.run_all --only io', figures=figures, order=40)
