"""Radial motion profiles: constant velocity, piecewise constant acceleration, vibration.

A target moves along its line of sight. Its range is

    R(t) = R0 + x(t) + sum_j A_j sin(2 pi f_j t + phi_j),

with ``x`` the piecewise-quadratic displacement of the segments: segment ``i`` starts at
``t_i = sum of the earlier durations`` with velocity ``v_i`` (continuous, or set by the
segment) and constant acceleration ``a_i``. Before the first segment and after the last one the
velocity is constant. Every function here is evaluated for whole arrays of times at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from fmcw_radar.core.simulation.scenario import MotionSegment, Target


@dataclass(frozen=True)
class MotionProfile:
    """Closed-form radial motion of one target.

    Attributes
    ----------
    initial_range_m : float
        Base range R0 at t = 0, the centre of the vibration (m).
    starts_s : ndarray, shape (S + 1,)
        Segment start times; the last entry is the end of the last segment (s).
    start_velocities_mps, start_displacements_m, accelerations_mps2 : ndarray, shape (S + 1,)
        State at each segment start and the acceleration during it; the last entry describes
        the constant-velocity motion after the last segment (acceleration 0).
    initial_velocity_mps : float
        Velocity before the first segment (and for t < 0).
    vibration_amplitude_m, vibration_frequency_hz, vibration_phase_rad : float
        Sinusoidal vibration added to the range.
    extra_vibrations : tuple of (amplitude_m, frequency_hz, phase_rad)
        More sinusoids added to the range (a heartbeat on top of breathing).
    """

    initial_range_m: float
    initial_velocity_mps: float
    starts_s: np.ndarray
    start_velocities_mps: np.ndarray
    start_displacements_m: np.ndarray
    accelerations_mps2: np.ndarray
    vibration_amplitude_m: float = 0.0
    vibration_frequency_hz: float = 0.0
    vibration_phase_rad: float = 0.0
    extra_vibrations: tuple[tuple[float, float, float], ...] = ()

    @classmethod
    def from_segments(cls, initial_range_m: float, initial_velocity_mps: float,
                      segments: tuple[MotionSegment, ...] = (),
                      vibration_amplitude_m: float = 0.0, vibration_frequency_hz: float = 0.0,
                      vibration_phase_rad: float = 0.0,
                      extra_vibrations: tuple[tuple[float, float, float], ...] = ()
                      ) -> MotionProfile:
        """Integrate the segments once (a handful) into per-segment start states."""
        starts = [0.0]
        velocities = [initial_velocity_mps]
        displacements = [0.0]
        accelerations = []
        velocity = initial_velocity_mps
        displacement = 0.0
        for segment in segments:
            if segment.velocity_mps is not None:
                velocity = segment.velocity_mps
                velocities[-1] = velocity
            duration = segment.duration_s
            accelerations.append(segment.acceleration_mps2)
            displacement += velocity * duration + 0.5 * segment.acceleration_mps2 * duration ** 2
            velocity += segment.acceleration_mps2 * duration
            starts.append(starts[-1] + duration)
            velocities.append(velocity)
            displacements.append(displacement)
        accelerations.append(0.0)
        return cls(initial_range_m=initial_range_m, initial_velocity_mps=initial_velocity_mps,
                   starts_s=np.asarray(starts), start_velocities_mps=np.asarray(velocities),
                   start_displacements_m=np.asarray(displacements),
                   accelerations_mps2=np.asarray(accelerations),
                   vibration_amplitude_m=vibration_amplitude_m,
                   vibration_frequency_hz=vibration_frequency_hz,
                   vibration_phase_rad=vibration_phase_rad,
                   extra_vibrations=tuple(extra_vibrations))

    @classmethod
    def from_target(cls, target: Target) -> MotionProfile:
        """The motion described by a scenario target."""
        vibration = target.vibration
        extra = tuple((v.amplitude_m, v.frequency_hz, v.phase_rad)
                      for v in target.extra_vibrations)
        return cls.from_segments(target.range_m, target.velocity_mps, target.segments,
                                 vibration.amplitude_m, vibration.frequency_hz,
                                 vibration.phase_rad, extra)

    def _segment_state(self, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment index holding each time, time since its start, and whether t < 0."""
        index = np.searchsorted(self.starts_s, times_s, side='right') - 1
        before = index < 0
        index = np.clip(index, 0, len(self.starts_s) - 1)
        elapsed = np.where(before, 0.0, times_s - self.starts_s[index])
        return index, elapsed, before

    def range_m(self, times_s: ArrayLike) -> np.ndarray:
        """Range ``R0 + x(t) + vibration(t)`` at each time (m), same shape as ``times_s``."""
        times = np.asarray(times_s, dtype=float)
        index, elapsed, before = self._segment_state(times)
        moved = (self.start_displacements_m[index] + self.start_velocities_mps[index] * elapsed
                 + 0.5 * self.accelerations_mps2[index] * elapsed ** 2)
        moved = np.where(before, self.initial_velocity_mps * times, moved)
        return self.initial_range_m + moved + self._vibration(times)

    def displacement_m(self, times_s: ArrayLike) -> np.ndarray:
        """Range change since t = 0, ``R(t) - R(0)`` (m)."""
        return self.range_m(times_s) - self.range_m(0.0)

    def velocity_mps(self, times_s: ArrayLike) -> np.ndarray:
        """Radial velocity dR/dt at each time, vibration included (m/s)."""
        times = np.asarray(times_s, dtype=float)
        index, elapsed, before = self._segment_state(times)
        velocity = self.start_velocities_mps[index] + self.accelerations_mps2[index] * elapsed
        velocity = np.where(before, self.initial_velocity_mps, velocity)
        for amplitude, frequency, phase in self._sinusoids():
            omega = 2 * np.pi * frequency
            velocity = velocity + amplitude * omega * np.cos(omega * times + phase)
        return velocity

    def _sinusoids(self) -> tuple[tuple[float, float, float], ...]:
        """Every vibration as (amplitude m, frequency Hz, phase rad); a handful at most."""
        return ((self.vibration_amplitude_m, self.vibration_frequency_hz,
                 self.vibration_phase_rad),) + self.extra_vibrations

    def _vibration(self, times: np.ndarray) -> np.ndarray:
        total = np.zeros_like(times, dtype=float)
        for amplitude, frequency, phase in self._sinusoids():
            total = total + amplitude * np.sin(2 * np.pi * frequency * times + phase)
        return total
