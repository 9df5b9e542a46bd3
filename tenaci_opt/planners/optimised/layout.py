"""Where each quantity sits in a motion NLP's decision vector, in stage order.

Knot k holds the state x_k = (q, v, a, s): joint positions, velocities, accelerations (4 each)
and s, the duration of the interval before it; interval k holds the control u_k = (j, h): the
jerk (4) and its duration. The vector runs x_0, u_0, x_1, u_1, ..., x_N: the order an optimal
control solver (fatrop) needs to see the stages, and a banded one for IPOPT's linear solver.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

STATE, CONTROL = 13, 5
STRIDE = STATE + CONTROL


@dataclass(frozen=True)
class Layout:
    intervals: int

    @property
    def knots(self) -> int:
        return self.intervals + 1

    @property
    def size(self) -> int:
        return STRIDE * self.intervals + STATE

    @cached_property
    def q(self) -> np.ndarray:
        """(4, knots) indices of the joint positions; `v` and `a` likewise."""
        return STRIDE * np.arange(self.knots)[None] + np.arange(4)[:, None]

    @cached_property
    def v(self) -> np.ndarray:
        return self.q + 4

    @cached_property
    def a(self) -> np.ndarray:
        return self.q + 8

    @cached_property
    def s(self) -> np.ndarray:
        """(knots,) the previous interval's duration, carried as a state."""
        return STRIDE * np.arange(self.knots) + 12

    @cached_property
    def j(self) -> np.ndarray:
        """(4, intervals) indices of the jerks."""
        return STRIDE * np.arange(self.intervals)[None] + STATE + np.arange(4)[:, None]

    @cached_property
    def h(self) -> np.ndarray:
        """(intervals,) indices of the interval durations."""
        return STRIDE * np.arange(self.intervals) + STATE + 4

    def pack(self, q, v, a, j, h, s) -> np.ndarray:
        """The vector from q, v, a (4, knots), j (4, intervals), h (intervals,), s (knots,)."""
        x = np.empty(self.size)
        for index, value in ((self.q, q), (self.v, v), (self.a, a), (self.j, j), (self.h, h),
                             (self.s, s)):
            x[index] = value
        return x

    def unpack(self, x: np.ndarray):
        """(q, v, a, j, h) of a vector, shaped as `pack` takes them."""
        x = np.asarray(x).ravel()
        return x[self.q], x[self.v], x[self.a], x[self.j], x[self.h]
