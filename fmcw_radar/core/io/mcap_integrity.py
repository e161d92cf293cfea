"""Integrity of MCAP files: chunk and summary CRC-32s written, damage found chunk by chunk.

The MCAP format protects each Chunk with the CRC-32 of its uncompressed records, the data
section with a CRC-32 in its DataEnd record, and the summary with one in the Footer; 0 means
"not computed". The rosbags writer leaves all three at 0, so nothing could tell a damaged bag
from a good one. :class:`CrcMcapWriter` (the storage writer of ``BagWriter``'s MCAP bags)
computes each chunk's CRC as the chunk is closed and the summary's on close.

Reading (:class:`McapChunks`) follows the chunk index of the summary: each chunk is read, its
CRC checked when it has one, decompressed and split into messages, merged in log-time order
across chunks. A chunk that fails (CRC mismatch, a header that disagrees with the index, a
record that runs past its end, a compression that does not decode) becomes a
:class:`DamagedChunk` naming the topics and the messages of each that it held (counted from the
summary's message-index lengths), and is skipped: the chunks around it are still read. Files
written by other tools without CRCs stay readable; damage inside a message of such a file can
only be caught by the message decoder. A summary whose own CRC fails raises
:class:`McapIntegrityError`: its chunk offsets and counts cannot be trusted.

Every length read from the file is bounded by the file size and by ``MAX_CHUNK_BYTES``.
"""

from __future__ import annotations

import heapq
import os
import struct
import zlib
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from rosbags.rosbag2.storage_mcap import DECOMPRESSORS, McapWriter

from fmcw_radar.core.io.mcap_salvage import (
    MCAP_MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_FOOTER,
    OP_MESSAGE,
)

OP_CHUNK_INDEX = 0x08

#: Footer record (opcode, length, summary_start, summary_offset_start, summary_crc) + magic.
_FOOTER_BYTES = 1 + 8 + 8 + 8 + 4 + len(MCAP_MAGIC)
#: Chunk body before the compression string: start, end, uncompressed size (u64), CRC (u32).
_CHUNK_CRC_AT = 8 + 8 + 8
#: Largest chunk read (compressed or not): a bound on untrusted files. rosbags closes a chunk
#: after 1 MiB; a single largest frame message is ~33 MiB.
MAX_CHUNK_BYTES = 1 << 28
#: Largest summary section read (bytes).
MAX_SUMMARY_BYTES = 1 << 28

_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_RECORD = struct.Struct('<BQ')
_MESSAGE_HEADER = struct.Struct('<HIQQ')


class McapIntegrityError(ValueError):
    """An MCAP file whose framing or summary cannot be trusted (not one damaged chunk)."""


class DamagedSummaryError(McapIntegrityError):
    """The summary fails its CRC: the chunk index and counts cannot be trusted."""


class _ChunkError(Exception):
    """Why one chunk cannot be used (internal: becomes a :class:`DamagedChunk`)."""


@dataclass(frozen=True)
class ChunkEntry:
    """One chunk as the summary's chunk index describes it.

    Attributes
    ----------
    offset, length : int
        Byte offset and length of the Chunk record in the file.
    start_ns, end_ns : int
        Log times of its first and last message.
    compression : str
        ``''``, ``'zstd'`` or ``'lz4'``.
    compressed_size, uncompressed_size : int
        Sizes of its records (bytes).
    counts : dict
        Messages per channel id (from the lengths of its MessageIndex records).
    first_index : dict
        Per-topic index of its first message of each channel (chunks in log-time order).
    """

    offset: int
    length: int
    start_ns: int
    end_ns: int
    compression: str
    compressed_size: int
    uncompressed_size: int
    counts: dict[int, int]
    first_index: dict[int, int] = field(default_factory=dict)


@dataclass(frozen=True)
class DamagedChunk:
    """A chunk that could not be read, and the messages lost with it.

    Attributes
    ----------
    file : str
        The MCAP file.
    offset : int
        Byte offset of the chunk.
    start_ns, end_ns : int
        Log-time span of its messages (ns), from the index.
    reason : str
        What failed (``CRC mismatch``, ...).
    lost : dict
        Topic -> ``(first per-topic message index, number of messages)`` it held.
    """

    file: str
    offset: int
    start_ns: int
    end_ns: int
    reason: str
    lost: dict[str, tuple[int, int]]

    def describe(self) -> str:
        """One sentence: which chunk, why, and the messages lost per topic."""
        parts = [f'{topic} messages {first}..{first + count - 1} ({count})' if count > 1 else
                 f'{topic} message {first}' for topic, (first, count) in sorted(self.lost.items())]
        return (f'damaged chunk at byte {self.offset} of {Path(self.file).name} '
                f'({self.reason}), log time {self.start_ns * 1e-9:.6f} .. '
                f'{self.end_ns * 1e-9:.6f} s: lost ' + (', '.join(parts) or 'no messages'))


# ---- the CRCs --------------------------------------------------------------------------------
def _read_footer(stream: BinaryIO, size: int) -> tuple[int, int, int]:
    """``(summary_start, summary_offset_start, summary_crc)``; checks both magics."""
    if size < 2 * len(MCAP_MAGIC) + _FOOTER_BYTES - len(MCAP_MAGIC):
        raise McapIntegrityError(f'{size} bytes is too short for an MCAP file')
    stream.seek(0)
    if stream.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        raise McapIntegrityError('not an MCAP file (bad magic)')
    stream.seek(size - _FOOTER_BYTES)
    footer = stream.read(_FOOTER_BYTES)
    opcode, length = _RECORD.unpack_from(footer, 0)
    if footer[-len(MCAP_MAGIC):] != MCAP_MAGIC or opcode != OP_FOOTER or length != 20:
        raise McapIntegrityError('no MCAP footer (truncated or not finished)')
    summary_start, summary_offset_start = struct.unpack_from('<QQ', footer, 9)
    (summary_crc,) = _U32.unpack_from(footer, 25)
    footer_start = size - _FOOTER_BYTES
    if summary_start and not len(MCAP_MAGIC) <= summary_start <= footer_start:
        raise McapIntegrityError(f'summary offset {summary_start} outside the file')
    if summary_offset_start and not summary_start <= summary_offset_start <= footer_start:
        raise McapIntegrityError(f'summary offset section at {summary_offset_start} outside '
                                 'the summary')
    return summary_start, summary_offset_start, summary_crc


def _summary_crc(stream: BinaryIO, summary_start: int, summary_offset_start: int,
                 footer_start: int) -> int:
    """CRC-32 of the summary section and the footer fields before its CRC (MCAP spec)."""
    crc = 0
    if summary_start:
        if footer_start - summary_start > MAX_SUMMARY_BYTES:
            raise McapIntegrityError(f'summary of {footer_start - summary_start} bytes exceeds '
                                     f'{MAX_SUMMARY_BYTES}')
        stream.seek(summary_start)
        crc = zlib.crc32(stream.read(footer_start - summary_start))
    return zlib.crc32(struct.pack('<BQQQ', OP_FOOTER, 20, summary_start, summary_offset_start),
                      crc)


def _chunk_records(body: bytes | bytearray | memoryview) -> tuple[str, int, memoryview]:
    """``(compression, uncompressed size, compressed records)`` of a Chunk record body."""
    view = memoryview(body)
    if len(view) < _CHUNK_CRC_AT + 4 + 4:
        raise _ChunkError('chunk header cut short')
    (uncompressed_size,) = _U64.unpack_from(view, 16)
    (name_length,) = _U32.unpack_from(view, _CHUNK_CRC_AT + 4)
    records_at = _CHUNK_CRC_AT + 4 + 4 + name_length + 8
    if records_at > len(view):
        raise _ChunkError('chunk header cut short')
    try:
        compression = bytes(view[_CHUNK_CRC_AT + 8:_CHUNK_CRC_AT + 8 + name_length]).decode()
    except UnicodeDecodeError:
        raise _ChunkError('compression name is not text') from None
    (records_length,) = _U64.unpack_from(view, records_at - 8)
    if records_at + records_length != len(view):
        raise _ChunkError(f'records of {records_length} bytes do not fill the chunk')
    if uncompressed_size > MAX_CHUNK_BYTES:
        raise _ChunkError(f'{uncompressed_size} uncompressed bytes exceed {MAX_CHUNK_BYTES}')
    return compression, uncompressed_size, view[records_at:]


def _decompress(compression: str, records: memoryview, uncompressed_size: int
                ) -> bytes | memoryview:
    if compression == '':
        if len(records) != uncompressed_size:
            raise _ChunkError(f'{len(records)} bytes of records, the header says '
                          f'{uncompressed_size}')
        return records  # no copy of what is not compressed
    if compression not in DECOMPRESSORS:
        raise _ChunkError(f'unknown compression {compression!r}')
    try:
        raw = DECOMPRESSORS[compression](bytes(records), uncompressed_size)
    except Exception as error:  # each decompressor raises its own types on bad input
        raise _ChunkError(f'{compression} data does not decode ({type(error).__name__})') from None
    if len(raw) != uncompressed_size:
        raise _ChunkError(f'{len(raw)} bytes uncompressed, the header says {uncompressed_size}')
    return raw


class CrcMcapWriter(McapWriter):
    """The rosbags MCAP writer, writing the CRC-32 of every chunk and of the summary.

    rosbags leaves both at 0. The chunk CRC is computed once per chunk (about 1 MiB), over the
    records it holds, as the chunk is closed, and written into the header just written (no
    second pass over the file); :meth:`close` then writes the summary CRC (:func:`seal_summary`).
    The data-section CRC stays 0 (not computed, as the MCAP libraries do by default).
    """

    def close_chunk(self) -> None:
        with self.chunk.bio.getbuffer() as records:
            crc = zlib.crc32(records)
        start = self.bio.tell()
        super().close_chunk()
        end = self.bio.tell()
        self.bio.seek(start + _RECORD.size + _CHUNK_CRC_AT)
        self.bio.write(_U32.pack(crc))
        self.bio.seek(end)

    def close(self, version: int, metadata: str) -> None:
        super().close(version, metadata)
        seal_summary(self.path)


def seal_summary(path: str | os.PathLike[str]) -> None:
    """Write the summary CRC-32 of a complete MCAP file into its footer, in place.

    Raises
    ------
    McapIntegrityError
        Not a complete MCAP file (no footer) or a summary over the size limit.
    """
    with Path(path).open('r+b') as stream:
        size = stream.seek(0, os.SEEK_END)
        summary_start, summary_offset_start, _ = _read_footer(stream, size)
        footer_start = size - _FOOTER_BYTES
        crc = _summary_crc(stream, summary_start, summary_offset_start, footer_start)
        stream.seek(footer_start + 1 + 8 + 8 + 8)
        stream.write(_U32.pack(crc))


# ---- reading chunk by chunk ----------------------------------------------------------------
def _string(view: memoryview, at: int) -> tuple[str, int]:
    (length,) = _U32.unpack_from(view, at)
    end = at + 4 + length
    if end > len(view):
        raise McapIntegrityError('string runs past its record')
    return bytes(view[at + 4:end]).decode('utf-8', 'replace'), end


class McapChunks:
    """The chunks of an indexed MCAP file, read and checked one by one.

    Parameters
    ----------
    path : path
        An MCAP file with a summary (chunk index).

    Attributes
    ----------
    topics : dict
        Channel id -> topic.
    chunks : list of ChunkEntry
        In log-time order (start time, then offset).
    indexed : bool
        Whether the file has a chunk index; without one (no summary, or no chunks) there is
        nothing to read chunk by chunk and the caller reads the file another way.

    Raises
    ------
    McapIntegrityError
        No footer, a summary whose CRC fails, or a summary record that runs past its end.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.topics: dict[int, str] = {}
        self.chunks: list[ChunkEntry] = []
        with self.path.open('rb') as stream:
            self.size = stream.seek(0, os.SEEK_END)
            summary_start, summary_offset_start, summary_crc = _read_footer(stream, self.size)
            footer_start = self.size - _FOOTER_BYTES
            if summary_crc and summary_crc != _summary_crc(stream, summary_start,
                                                           summary_offset_start, footer_start):
                raise DamagedSummaryError('summary CRC mismatch: the chunk index is damaged')
            if summary_start:
                if footer_start - summary_start > MAX_SUMMARY_BYTES:
                    raise McapIntegrityError(f'summary of {footer_start - summary_start} bytes '
                                             f'exceeds {MAX_SUMMARY_BYTES}')
                stream.seek(summary_start)
                self._read_summary(memoryview(stream.read(footer_start - summary_start)))
        self.indexed = bool(self.chunks)
        self._number_messages()

    def _read_summary(self, summary: memoryview) -> None:
        position = 0
        while position < len(summary):
            if position + _RECORD.size > len(summary):
                raise McapIntegrityError('summary record cut short')
            opcode, length = _RECORD.unpack_from(summary, position)
            body_at = position + _RECORD.size
            if body_at + length > len(summary):
                raise McapIntegrityError(f'summary record at {position} runs past the summary')
            body = summary[body_at:body_at + length]
            try:
                if opcode == OP_CHANNEL:
                    (channel,) = _U16.unpack_from(body, 0)
                    self.topics[channel], _ = _string(body, 4)
                elif opcode == OP_CHUNK_INDEX:
                    self.chunks.append(self._chunk_entry(body))
            except struct.error:
                raise McapIntegrityError(f'summary record at {position} cut short') from None
            position = body_at + length
        self.chunks.sort(key=lambda entry: (entry.start_ns, entry.offset))

    def _chunk_entry(self, body: memoryview) -> ChunkEntry:
        start_ns, end_ns, offset, length = struct.unpack_from('<QQQQ', body, 0)
        (map_length,) = _U32.unpack_from(body, 32)
        index_offsets = sorted((index_offset, channel) for channel, index_offset in
                               struct.iter_unpack('<HQ', body[36:36 + map_length]))
        at = 36 + map_length
        (index_length,) = _U64.unpack_from(body, at)
        compression, at = _string(body, at + 8)
        compressed_size, uncompressed_size = struct.unpack_from('<QQ', body, at)
        # A MessageIndex record is opcode, length, channel (u16), entries length (u32) and
        # 16 bytes per message: its size gives the count (as rosbags reads it).
        bounds = [index_offset for index_offset, _ in index_offsets] + \
            [offset + length + index_length]
        counts = {channel: (bounds[i + 1] - bounds[i] - 15) // 16
                  for i, (_, channel) in enumerate(index_offsets)
                  if bounds[i + 1] - bounds[i] > 15}
        return ChunkEntry(offset=offset, length=length, start_ns=start_ns, end_ns=end_ns,
                          compression=compression, compressed_size=compressed_size,
                          uncompressed_size=uncompressed_size, counts=counts)

    def _number_messages(self) -> None:
        """Give each chunk the per-topic index of its first message of each channel."""
        seen: dict[str, int] = {}
        for entry in self.chunks:
            for channel, count in entry.counts.items():
                topic = self.topics.get(channel, f'<channel {channel}>')
                entry.first_index[channel] = seen.get(topic, 0)
                seen[topic] = seen.get(topic, 0) + count

    def _damage(self, entry: ChunkEntry, reason: str,
                channels: Collection[int]) -> DamagedChunk:
        lost = {self.topics.get(channel, f'<channel {channel}>'):
                (entry.first_index.get(channel, 0), count)
                for channel, count in entry.counts.items() if channel in channels and count}
        return DamagedChunk(file=str(self.path), offset=entry.offset, start_ns=entry.start_ns,
                            end_ns=entry.end_ns, reason=reason, lost=lost)

    def _read_chunk(self, stream: BinaryIO, entry: ChunkEntry) -> bytes | memoryview:
        """The uncompressed records of one chunk, checked against the index and its CRC.

        Raises
        ------
        _ChunkError
            Why the chunk cannot be used.
        """
        if entry.length > MAX_CHUNK_BYTES or entry.length < _RECORD.size or \
                entry.offset + entry.length > self.size:
            raise _ChunkError(f'index places {entry.length} bytes at {entry.offset}, outside the '
                          'file or over the limit')
        stream.seek(entry.offset)
        record = stream.read(entry.length)
        opcode, length = _RECORD.unpack_from(record, 0)
        if opcode != OP_CHUNK or length != entry.length - _RECORD.size:
            raise _ChunkError('no chunk record where the index points')
        body = memoryview(record)[_RECORD.size:]
        compression, uncompressed_size, records = _chunk_records(body)
        start_ns, end_ns = struct.unpack_from('<QQ', body, 0)
        if (start_ns, end_ns, compression, uncompressed_size, len(records)) != (
                entry.start_ns, entry.end_ns, entry.compression, entry.uncompressed_size,
                entry.compressed_size):
            raise _ChunkError('chunk header disagrees with the index')
        raw = _decompress(compression, records, uncompressed_size)
        (crc,) = _U32.unpack_from(body, _CHUNK_CRC_AT)
        if crc and zlib.crc32(raw) != crc:
            raise _ChunkError('CRC mismatch')
        return raw

    @staticmethod
    def _split_messages(raw: bytes | memoryview, channels: Collection[int]
                        ) -> list[tuple[int, int, bytes]]:
        """``(log time ns, channel, data)`` of the Message records of ``channels``, by time.

        Raises
        ------
        _ChunkError
            A record that runs past the chunk, or a message record too short for its header.
        """
        view = memoryview(raw)
        found = []
        position = 0
        while position < len(view):
            if position + _RECORD.size > len(view):
                raise _ChunkError(f'record at {position} of the chunk cut short')
            opcode, length = _RECORD.unpack_from(view, position)
            body_at = position + _RECORD.size
            if body_at + length > len(view):
                raise _ChunkError(f'record at {position} runs past the chunk')
            if opcode == OP_MESSAGE:
                if length < _MESSAGE_HEADER.size:
                    raise _ChunkError(f'message record at {position} too short')
                channel, _, log_ns, _ = _MESSAGE_HEADER.unpack_from(view, body_at)
                if channel in channels:
                    found.append((log_ns, channel,
                                  bytes(view[body_at + _MESSAGE_HEADER.size:body_at + length])))
            position = body_at + length
        found.sort(key=lambda item: item[0])
        return found

    def messages(self, channels: Collection[int]
                 ) -> Iterator[tuple[int, int, bytes] | DamagedChunk]:
        """Messages of ``channels`` in log-time order, and a DamagedChunk where one was lost.

        Yields
        ------
        (log time ns, channel id, data) or DamagedChunk
            A damaged chunk comes at its start time, in place of its messages; only chunks that
            hold messages of ``channels`` are read.
        """
        wanted = set(channels)
        with self.path.open('rb') as stream:
            sources = [self._chunk_items(order, entry, wanted, stream)
                       for order, entry in enumerate(self.chunks)
                       if any(entry.counts.get(channel, 0) for channel in wanted)]
            for _, _, kind, _, item in heapq.merge(*sources):
                if kind >= 0 and item is not None:
                    yield item

    def _chunk_items(self, order: int, entry: ChunkEntry, channels: set[int],
                     stream: BinaryIO
                     ) -> Iterator[tuple[int, int, int, int,
                                         tuple[int, int, bytes] | DamagedChunk | None]]:
        # A placeholder first, so that heapq.merge reads a chunk only when its turn comes.
        yield entry.start_ns, order, -1, 0, None
        try:
            found = self._split_messages(self._read_chunk(stream, entry), channels)
        except (_ChunkError, struct.error) as error:
            reason = str(error) if isinstance(error, _ChunkError) else 'record cut short'
            yield entry.start_ns, order, 0, 0, self._damage(entry, reason, channels)
            return
        for position, item in enumerate(found):
            yield item[0], order, 1, position, item


__all__ = ['MAX_CHUNK_BYTES', 'ChunkEntry', 'CrcMcapWriter', 'DamagedChunk',
           'DamagedSummaryError', 'McapChunks', 'McapIntegrityError', 'seal_summary']
