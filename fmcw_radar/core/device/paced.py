"""Frames produced on a clock: the simulator and bag-replay sources of the driver.

:class:`PacedFrameSource` calls a frame generator once per period on its own thread, stamps
each frame with the host clock at generation (the acquisition time of its first chirp: the
simulated front end "acquires" it now) and hands it to a callback. Late generation is not
caught up: a tick that falls more than one period behind is skipped and counted.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING

import numpy as np

from fmcw_radar.core.frame import RadarFrame

if TYPE_CHECKING:  # the simulator is only passed in, not needed to import this module
    from fmcw_radar.core.simulation import Simulator

_LOG = logging.getLogger(__name__)


class PacedFrameSource:
    """Emit ``next_samples()`` every ``period_s`` seconds on a thread.

    Parameters
    ----------
    next_samples : callable
        Returns the next frame's samples, shape (chirps, channels, samples), or None when the
        source is exhausted (the thread then ends).
    period_s : float
        Frame period, seconds.
    on_frame : callable
        ``on_frame(frame)``; ``frame.stamp_ns = clock_ns()`` at generation, ``sequence`` counts
        from 0.
    clock_ns : callable
        Host clock, ns (the node passes its ROS clock).
    """

    def __init__(self, next_samples: Callable[[], np.ndarray | None], period_s: float,
                 on_frame: Callable[[RadarFrame], None], *,
                 clock_ns: Callable[[], int] = time.time_ns) -> None:
        if not period_s > 0:
            raise ValueError(f'period must be > 0, got {period_s}')
        self.next_samples = next_samples
        self.period_s = period_s
        self.on_frame = on_frame
        self.clock_ns = clock_ns
        self.frames = 0
        self.skipped_ticks = 0
        self.errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name='paced-source', daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def _run(self) -> None:
        start = time.monotonic()
        tick = 0
        while not self._stop.wait(max(0.0, start + tick * self.period_s - time.monotonic())):
            stamp_ns = self.clock_ns()
            try:
                samples = self.next_samples()
            except Exception as error:  # a broken generator is reported, not fatal to the node
                self.errors += 1
                _LOG.error('frame generation failed: %r', error)
                samples = None
            if samples is None:
                break
            try:
                self.on_frame(RadarFrame(samples=samples, stamp_ns=stamp_ns,
                                         sequence=self.frames))
            except Exception as error:  # a consumer bug must not stop the source
                self.errors += 1
                _LOG.error('frame callback failed: %r', error)
            self.frames += 1
            tick += 1
            behind = int((time.monotonic() - start) / self.period_s) - tick
            if behind > 0:
                self.skipped_ticks += behind
                tick += behind


def simulator_samples(simulator: Simulator) -> Callable[[], np.ndarray]:
    """Successive frames of a :class:`~fmcw_radar.core.simulation.Simulator`, without end."""
    counter = iter(range(1 << 62))
    return lambda: simulator.frame(next(counter)).samples


def bag_samples(open_frames: Callable[[], Iterator[tuple[int, RadarFrame]]], loop: bool
                ) -> Callable[[], np.ndarray | None]:
    """Successive frames of a bag (``open_frames()`` -> ``read_frames(...)``), looping if asked."""
    frames = open_frames()
    yielded = False

    def next_samples() -> np.ndarray | None:
        nonlocal frames, yielded
        for _ in range(2):
            item = next(frames, None)
            if item is not None:
                yielded = True
                return item[1].samples
            if not loop or not yielded:
                return None
            frames = open_frames()
        return None

    return next_samples


__all__ = ['PacedFrameSource', 'bag_samples', 'simulator_samples']
