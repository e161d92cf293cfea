"""Ground truth for frames recorded from a live simulator stream (``fmcw-radar demo``).

driver_node's simulator source streams ``Simulator.frame(0), frame(1), ...`` of a scenario,
stamped with its own clock, and a recorder may miss some. The simulator is deterministic per
frame index, so each recorded frame is identified by comparing its samples with the simulated
frames, and the truth of that index is written with the recorded stamp.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from fmcw_radar.core.config import ConfigError
from fmcw_radar.core.io import BagWriter, read_frames
from fmcw_radar.core.io.truth import write_truth
from fmcw_radar.core.simulation import Simulator, load_scenario

#: Frames of the scenario searched for the first recorded frame (the recorder may start late).
SEARCH_FRAMES = 200
#: Frames searched after the previous match (frames the recorder lost in between).
MAX_LOST = 20


def write_live_truth(recorded: str | os.PathLike[str], scenario: str | os.PathLike[str],
                     out_bag: str | os.PathLike[str], search_frames: int = SEARCH_FRAMES,
                     max_lost: int = MAX_LOST) -> int:
    """Write the ground truth of every recorded frame, stamped like it, into ``out_bag``.

    Each recorded frame must equal (float32, exactly) a simulated frame of ``scenario``: the
    first one among the scenario's first ``search_frames``, each later one among the
    ``max_lost`` frames after its predecessor.

    Parameters
    ----------
    recorded : path
        Bag with the recorded ``/radar/frames`` (and ``/radar/config``).
    scenario : path or name
        The scenario the driver streamed.
    out_bag : path
        Bag to create with the ``/radar/truth/*`` topics.

    Returns
    -------
    int
        Frames described.

    Raises
    ------
    ConfigError
        When a recorded frame is not one of the scenario's.
    """
    simulator = Simulator(load_scenario(scenario))
    previous = -1
    written = 0
    with BagWriter(out_bag) as bag:
        for position, frame in read_frames(recorded):
            window = search_frames if previous < 0 else max_lost
            index = next((i for i in range(previous + 1, previous + 1 + window)
                          if np.array_equal(simulator.frame(i).samples, frame.samples)), None)
            if index is None:
                raise ConfigError(f'{recorded} frame {position}', 'samples',
                                  f'one of the scenario frames {previous + 1} .. '
                                  f'{previous + window}')
            write_truth(bag, dataclasses.replace(simulator.truth(index),
                                                 stamp_ns=frame.stamp_ns))
            previous = index
            written += 1
    return written


__all__ = ['MAX_LOST', 'SEARCH_FRAMES', 'write_live_truth']
