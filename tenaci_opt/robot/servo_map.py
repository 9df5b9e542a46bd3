"""Servo ids, tick conversion and per-robot calibration offsets of the four arm joints."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import InvalidInputError
from ..core.validation import finite_array

TICKS_PER_TURN = 4096
CENTER_TICK = 2048  # the servo angle 0
MAX_POSITION_TICK = 4095  # position mode (Operating Mode 3) covers one turn


@dataclass(frozen=True)
class ServoMap:
    """How joint angles become Goal Position ticks on a particular robot.

    ``tick = 2048 + (q + offset) * 4096 / (2*pi)``: `offsets` (rad) are the calibration of one
    robot, what its servo reads when the link is at the model's angle q (the reference team
    measured up to 0.06 rad on lab robots).
    """

    joint_ids: tuple[int, ...] = (11, 12, 13, 14)
    offsets: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        ids = tuple(self.joint_ids)
        if len(ids) != 4 or any(not isinstance(i, int) or not 0 <= i <= 252 for i in ids):
            raise InvalidInputError(
                f"servo ids must be 4 integers in 0..252, got {list(self.joint_ids)}"
            )
        if len(set(ids)) != 4:
            raise InvalidInputError(f"servo ids must be distinct, got {list(ids)}")
        offsets = tuple(float(v) for v in finite_array(self.offsets, "servo offsets", 4))
        if any(abs(v) > 0.5 for v in offsets):
            raise InvalidInputError(
                f"servo offsets must be calibration corrections within +-0.5 rad, got "
                f"{list(offsets)}"
            )
        object.__setattr__(self, "joint_ids", ids)
        object.__setattr__(self, "offsets", offsets)

    def to_ticks(self, q) -> np.ndarray:
        """(..., 4) servo angles -> (..., 4) integer Goal Position ticks."""
        q = finite_array(q, "q", last_dim=4)
        ticks = np.rint(CENTER_TICK + (q + np.array(self.offsets)) * TICKS_PER_TURN / (2 * math.pi))
        if np.any((ticks < 0) | (ticks > MAX_POSITION_TICK)):
            raise InvalidInputError(
                f"joint angles map outside the servo's position range 0..{MAX_POSITION_TICK} ticks"
            )
        return ticks.astype(np.int64)

    def from_ticks(self, ticks) -> np.ndarray:
        """(..., 4) Present Position ticks -> (..., 4) servo angles (rad)."""
        ticks = finite_array(ticks, "ticks", last_dim=4)
        return (ticks - CENTER_TICK) * (2 * math.pi / TICKS_PER_TURN) - np.array(self.offsets)
