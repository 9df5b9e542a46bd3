"""The XM430-W350's time-based profile (Drive Mode bit 2), as the e-Manual describes it.

With the time-based profile the two profile registers are times, in ms:
- Profile Velocity (112) is the whole move's span T;
- Profile Acceleration (108) is the acceleration time t_a, capped at T/2 (then the velocity
  profile is a triangle); 0 makes it rectangular (one constant velocity for the whole span);
- Profile Velocity 0 is a step to the goal, with no profile.

A goal written while a profile is in progress re-plans from the present (profile) velocity,
so the velocity stays continuous: the new profile ramps from that velocity v0 to a cruise
velocity v_c in t_a, holds it, and ramps down to rest at the goal at T. Its distance
D = v0 t_a / 2 + v_c (T - t_a) fixes v_c. Everything is vectorised over joints.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core.errors import InvalidInputError

MAX_REGISTER = 32737  # ms, both registers (e-Manual range)
ProfileShape = Literal["step", "rectangular", "triangular", "trapezoidal"]


@dataclass(frozen=True)
class ProfileRegisters:
    """The values written to Profile Velocity (the span) and Profile Acceleration."""

    span_ms: int
    acceleration_ms: int

    def __post_init__(self):
        for name in ("span_ms", "acceleration_ms"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or not 0 <= value <= MAX_REGISTER:
                raise InvalidInputError(
                    f"profile register {name} = {value!r}: must be a whole number of ms in "
                    f"0..{MAX_REGISTER}")

    @property
    def span(self) -> float:
        return self.span_ms / 1000.0

    @property
    def acceleration_time(self) -> float:
        """The effective acceleration time (s): the register, capped at half the span."""
        return min(self.acceleration_ms, self.span_ms / 2) / 1000.0

    @property
    def shape(self) -> ProfileShape:
        if self.span_ms == 0:
            return "step"
        if self.acceleration_ms == 0:
            return "rectangular"
        return "triangular" if 2 * self.acceleration_ms >= self.span_ms else "trapezoidal"

    @property
    def lag(self) -> float:
        """How far (s) the profile trails a goal stream moving at constant velocity: a
        profile that keeps the velocity must aim v (T - t_a / 2) ahead."""
        return self.span - self.acceleration_time / 2


@dataclass(frozen=True)
class Profile:
    """One profile in progress: from (x0, v0) at t0 to rest at `goal` at t0 + span."""

    t0: float | np.ndarray  # (n,) when joints started their profiles at times of their own
    x0: np.ndarray  # (n,)
    v0: np.ndarray
    goal: np.ndarray
    span: float
    ta: float
    cruise: np.ndarray  # v_c

    @classmethod
    def start(cls, t0: float, x0, v0, goal, registers: ProfileRegisters) -> Profile:
        x0, v0, goal = (np.array(a, float) for a in (x0, v0, goal))  # its own copies
        span, ta = registers.span, registers.acceleration_time
        if span == 0:
            return cls(t0, x0, np.zeros_like(v0), goal, 0.0, 0.0, np.zeros_like(v0))
        cruise = (goal - x0 - v0 * ta / 2) / (span - ta)
        return cls(t0, x0, v0, goal, span, ta, cruise)

    @classmethod
    def at_rest(cls, t0: float, x0, registers: ProfileRegisters) -> Profile:
        x0 = np.asarray(x0, float)
        return cls.start(t0, x0, np.zeros_like(x0), x0, registers)

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity) of the profile at time t (n,)."""
        if np.ndim(self.t0):
            return self._state_each(t)
        tau = t - self.t0
        T, ta, v0, vc = self.span, self.ta, self.v0, self.cruise
        if tau >= T:
            return self.goal.copy(), np.zeros_like(self.goal)
        if ta == 0:  # rectangular
            return self.x0 + vc * tau, vc.copy()
        if tau < ta:
            return (self.x0 + v0 * tau + (vc - v0) * tau**2 / (2 * ta),
                    v0 + (vc - v0) * tau / ta)
        if tau < T - ta:
            return self.x0 + (v0 + vc) * ta / 2 + vc * (tau - ta), vc.copy()
        remaining = T - tau
        return self.goal - vc * remaining**2 / (2 * ta), vc * remaining / ta

    def _state_each(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The same, for joints whose profiles started at times of their own (t0 (n,))."""
        tau = t - self.t0
        T, ta, x0, v0, vc = self.span, self.ta, self.x0, self.v0, self.cruise
        done = tau >= T
        if ta == 0:
            x, v = x0 + vc * tau, vc.copy()
        else:
            remaining = T - tau
            accelerating, cruising = tau < ta, tau < T - ta
            x = np.where(accelerating, x0 + v0 * tau + (vc - v0) * tau**2 / (2 * ta),
                         np.where(cruising, x0 + (v0 + vc) * ta / 2 + vc * (tau - ta),
                                  self.goal - vc * remaining**2 / (2 * ta)))
            v = np.where(accelerating, v0 + (vc - v0) * tau / ta,
                         np.where(cruising, vc, vc * remaining / ta))
        return np.where(done, self.goal, x), np.where(done, 0.0, v)

    def retarget(self, t: float, goal, registers: ProfileRegisters,
                 joints: np.ndarray | None = None) -> Profile:
        """The profile after a new goal arrives at t (velocity override); with `joints` (a
        mask), only those joints' goals arrived, and the others go on as they were."""
        x, v = self.state(t)
        new = Profile.start(t, x, v, goal, registers)
        if joints is None:
            return new
        if new.span != self.span or new.ta != self.ta:
            raise InvalidInputError("goals to some joints only must keep the profile registers")
        t0 = np.where(joints, t, np.broadcast_to(self.t0, x.shape))
        return Profile(t0, np.where(joints, new.x0, self.x0), np.where(joints, new.v0, self.v0),
                       np.where(joints, new.goal, self.goal), self.span, self.ta,
                       np.where(joints, new.cruise, self.cruise))
