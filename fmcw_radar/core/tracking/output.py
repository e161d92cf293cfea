"""What the tracker reports per track, channel and frame: :class:`TrackOutput`."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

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
        (``timestamp_at``), on the frame stamps' clock (s). Float64 seconds: at wall-clock
        stamps they resolve only about 0.24 us; stamp messages with ``stamps_ns``.
    displacement_m : ndarray, shape (chirps,)
        Line-of-sight displacement since the track started, positive away from the radar (m).
    velocity_mps : ndarray, shape (chirps,)
        Mean radial velocity over the ``velocity_window_s`` ending at each chirp (m/s).
    velocity_times_s : ndarray, shape (chirps,)
        Time that mean velocity describes: the window's centre (s; float64, as ``times_s``).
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
    stamps_ns : ndarray of int64, shape (chirps,)
        ``times_s`` exactly, in integer nanoseconds: the frame stamp plus the chirp's offset
        (and the centroid delay) rounded to the ns. Set by :meth:`Tracker.update`; empty in
        the outputs of a bare :class:`ChannelTrack`.
    velocity_stamps_ns : ndarray of int64, shape (chirps,)
        ``velocity_times_s`` in integer nanoseconds: ``stamps_ns`` plus the window centre's
        offset from the chirp (rounded to the ns); equal to ``stamps_ns`` where
        ``velocity_times_s`` is NaN. Set by :meth:`Tracker.update`, as ``stamps_ns``.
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
    stamps_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    velocity_stamps_ns: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


def invalid_output(track_id: int, channel: int, times: np.ndarray, reason: InvalidReason,
                   quality: TrackQuality, iq: np.ndarray,
                   ellipse: Ellipse | None = None) -> TrackOutput:
    """An invalid output: NaN in every array (REP 117), with the reason."""
    nan = np.full(times.size, np.nan)
    return TrackOutput(track_id, channel, times, nan, nan.copy(), nan.copy(), nan.copy(),
                       False, str(reason), quality, iq, ellipse, reason)


def stamped(output: TrackOutput, epoch_ns: int, stamps_ns: np.ndarray) -> TrackOutput:
    """The output of a track whose times are seconds since ``epoch_ns``, on the frame clock.

    Parameters
    ----------
    output : TrackOutput
        Times relative to ``epoch_ns`` (s): small numbers, exact to well below 1 ns.
    epoch_ns : int
        The tracker's epoch (ns).
    stamps_ns : ndarray of int64, shape (chirps,)
        Exact stamps of the output's chirps (ns).

    Returns
    -------
    TrackOutput
        ``times_s`` and ``velocity_times_s`` absolute (float64 s), ``stamps_ns`` and
        ``velocity_stamps_ns`` set (the velocity's from its offset to the chirp, in ns).
    """
    stamps = np.asarray(stamps_ns, dtype=np.int64)
    if stamps.shape != output.times_s.shape:
        raise ValueError(f'{stamps.size} stamps for {output.times_s.size} samples')
    lead_s = np.nan_to_num(np.asarray(output.velocity_times_s, dtype=np.float64)
                           - output.times_s, nan=0.0, posinf=0.0, neginf=0.0)
    velocity_stamps = stamps + np.rint(lead_s * 1e9).astype(np.int64)
    epoch_s = epoch_ns * 1e-9
    return replace(output, times_s=output.times_s + epoch_s,
                   velocity_times_s=output.velocity_times_s + epoch_s,
                   stamps_ns=stamps, velocity_stamps_ns=velocity_stamps)


def shift_range(output: TrackOutput, delta_m: float) -> TrackOutput:
    """The output with its absolute range shifted by ``delta_m``."""
    return replace(output, range_m=output.range_m + delta_m)


__all__ = ['TrackOutput', 'invalid_output', 'shift_range', 'stamped']
