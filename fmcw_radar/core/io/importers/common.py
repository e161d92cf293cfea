"""What every importer returns, its error type, and the writer of an imported bag."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from fmcw_radar.core.config import RadarConfig
from fmcw_radar.core.frame import RadarFrame
from fmcw_radar.core.io import messages
from fmcw_radar.core.io.bag import TOPIC_CONFIG, TOPIC_FRAMES, BagWriter


class RecordingError(ValueError):
    """A vendor recording that cannot be read: missing, malformed, oversized or inconsistent."""


@dataclass
class Recording:
    """An imported recording.

    Attributes
    ----------
    config : RadarConfig
        Configuration derived from the vendor's configuration file.
    frames : list of RadarFrame
        Complete frames, in capture order; ``sequence`` is the frame index in the file.
    encoding : str
        Image encoding that keeps the samples lossless (``16SC2`` or ``16SC1``: whole counts).
    source : str
        Where the samples came from (file and format), for the bag's metadata.
    truncated : str or None
        Why the file ended inside a frame (the partial frame is dropped), None when complete.
    notes : list of str
        Decisions taken while importing (layout assumptions, ignored settings).
    stream : callable or None
        For a recording opened without loading (``frames`` empty): returns a fresh iterator
        over its ``num_frames`` frames, read from the file in batches.
    num_frames : int
        Number of complete frames (``len(frames)`` when loaded).
    warnings : list of str
        Inconsistencies between the file and its configuration that did not stop the import
        (e.g. another frame count than the configuration says); ``strict`` makes them errors.
    """

    config: RadarConfig
    frames: list[RadarFrame]
    encoding: str
    source: str
    truncated: str | None = None
    notes: list[str] = field(default_factory=list)
    stream: Callable[[], Iterator[RadarFrame]] | None = None
    num_frames: int = -1
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.num_frames < 0:
            self.num_frames = len(self.frames)

    def __iter__(self) -> Iterator[RadarFrame]:
        """The frames, from memory or streamed from the file."""
        if self.stream is not None and not self.frames:
            return self.stream()
        return iter(self.frames)

    def __len__(self) -> int:
        return self.num_frames


def write_recording_bag(recording: Recording, out: str | os.PathLike[str], *,
                        storage: str = 'mcap',
                        frame_id: str = messages.DEFAULT_FRAME_ID) -> Path:
    """Write an imported recording as a raw-frame bag (``/radar/config``, ``/radar/frames``).

    The frames keep their counts (``recording.encoding``); the bag's metadata ``custom_data``
    names the source (``fmcw_radar.source``) and any truncation (``fmcw_radar.truncated``).
    """
    if len(recording) == 0:
        raise RecordingError(f'{recording.source}: no complete frame to write')
    with BagWriter(out, storage=storage) as bag:
        bag.set_custom_data('fmcw_radar.source', recording.source)
        if recording.truncated:
            bag.set_custom_data('fmcw_radar.truncated', recording.truncated)
        for index, frame in enumerate(recording):
            if index == 0:
                bag.write_config(recording.config, frame.stamp_ns, topic=TOPIC_CONFIG)
            bag.write_frame(frame, frame_id, topic=TOPIC_FRAMES, encoding=recording.encoding)
    return Path(out)
