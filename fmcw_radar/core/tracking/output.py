"""What the tracker reports per track, channel and frame: :class:`TrackOutput`."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fmcw_radar.core.tracking.ellipse import Ellipse
from fmcw_radar.core.tracking.quality import TrackQuality
from fmcw_radar.core.tracking.reasons import InvalidReason


@dataclass(frozen=True)
class TrackOutput:
    """One track on one channel over one frame's chirps.

    Attributes
    ----------
    track_id : int
        0, 1, ... in order of selection (or of ``initial_ranges_m``).
    channel : int
        Virtual channel.
    times_s : ndarray, shape (chirps,)
        Time each value describes: the chirp start, or the centroid of its sampling window
        (``timestamp_at``), on the frame stamps' clock (s).
    displacement_m : ndarray, shape (chirps,)
        Line-of-sight displacement since the track started, positive away from the radar (m).
    velocity_mps : ndarray, shape (chirps,)
        Mean radial velocity over the ``velocity_window_s`` ending at each chirp (m/s).
    velocity_times_s : ndarray, shape (chirps,)
        Time that mean velocity describes: the window's centre (s).
    range_m : ndarray, shape (chirps,)
        Absolute range along the line of sight, ``R0 + displacement`` (m).
    valid : bool
        False when the quality is insufficient; the arrays are then NaN.
    reason : str
        Why the track is invalid ('' when valid): ``str(failure)``.
    quality : TrackQuality
    iq : ndarray of complex, shape (chirps,)
        The DFT trajectory points of this frame at the tracked bin.
    ellipse : Ellipse or None
        The ellipse the phases were read from.
    failure : InvalidReason or None
        The test that failed, its measured value and limit (None when valid).
    segment : int
        Continuity segment (0, 1, ...): within one the displacement is continuous; a new one
        starts after a gap too long to unwrap through, and its displacement restarts at 0.
    """

    track_id: int
    channel: int
    times_s: np.ndarray
    displacement_m: np.ndarray
    velocity_mps: np.ndarray
    velocity_times_s: np.ndarray
    range_m: np.ndarray
    valid: bool
    reason: str
    quality: TrackQuality
    iq: np.ndarray
    ellipse: Ellipse | None = None
    failure: InvalidReason | None = None
    segment: int = 0


def invalid_output(track_id: int, channel: int, times: np.ndarray, reason: InvalidReason,
                   quality: TrackQuality, iq: np.ndarray,
                   ellipse: Ellipse | None = None) -> TrackOutput:
    """An invalid output: NaN in every array (REP 117), with the reason."""
    nan = np.full(times.size, np.nan)
    return TrackOutput(track_id, channel, times, nan, nan.copy(), nan.copy(), nan.copy(),
                       False, str(reason), quality, iq, ellipse, reason)


def shift_range(output: TrackOutput, delta_m: float) -> TrackOutput:
    """The output with its absolute range shifted by ``delta_m``."""
    return replace(output, range_m=output.range_m + delta_m)


__all__ = ['TrackOutput', 'invalid_output', 'shift_range']
