"""Waypoints: tool poses with a role, produced by task programs and consumed by planners."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from ..core.errors import InvalidInputError


class Role(StrEnum):
    """What a planner must do at a waypoint.

    STOP: reach exactly and at rest (grasp, release, pen down).
    PASS_THROUGH: follow within a tolerance without stopping (a drawing point).
    VIA: a free hint, such as a bounce; an optimiser may move or drop it.
    """

    STOP = "stop"
    PASS_THROUGH = "pass-through"
    VIA = "via"


@dataclass(frozen=True)
class Waypoint:
    """A tool pose (world frame, metres and radians) and how to get there.

    gripper: finger opening (m, see `tenaci_opt.robot.gripper`) to command once this waypoint is
    reached. group_to_previous / time: the reference's fields: grouped waypoints form one
    spline; `time` (s) is the duration of the trajectory that ends here. tight: a stop with
    little room about it, whose legs an optimiser keeps straight up, the gripper not turning.
    """

    x: float
    y: float
    z: float
    pitch: float
    gripper: float
    role: Role = Role.STOP
    group_to_previous: bool = False
    time: float = 0.0
    name: str = ""
    tight: bool = False

    def __post_init__(self):
        for key in ("x", "y", "z", "pitch", "gripper", "time"):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
                raise InvalidInputError(
                    f"waypoint {self.name!r}: {key} must be a number, got {value!r}"
                )
            if not math.isfinite(value):
                raise InvalidInputError(
                    f"waypoint {self.name!r}: {key} must be finite, got {value!r}"
                )
            object.__setattr__(self, key, float(value))
        if self.time < 0:
            raise InvalidInputError(f"waypoint {self.name!r}: time must be >= 0 s, got {self.time}")
        try:
            object.__setattr__(self, "role", Role(self.role))
        except ValueError:
            allowed = [r.value for r in Role]
            raise InvalidInputError(
                f"waypoint {self.name!r}: unknown role {self.role!r}; allowed: {allowed}"
            ) from None
        object.__setattr__(self, "group_to_previous", bool(self.group_to_previous))
        if not isinstance(self.tight, bool | np.bool_):
            raise InvalidInputError(
                f"waypoint {self.name!r}: tight must be true or false, got {self.tight!r}")
        object.__setattr__(self, "tight", bool(self.tight))

    @classmethod
    def at(cls, pose, gripper: float, **fields) -> Waypoint:
        """A waypoint at pose (x, y, z, pitch)."""
        x, y, z, pitch = (float(v) for v in pose)
        return cls(x=x, y=y, z=z, pitch=pitch, gripper=gripper, **fields)

    @property
    def pose(self) -> np.ndarray:
        """(4,) x, y, z, pitch."""
        return np.array([self.x, self.y, self.z, self.pitch])

    def with_pose(self, pose) -> Waypoint:
        x, y, z, pitch = (float(v) for v in pose)
        return replace(self, x=x, y=y, z=z, pitch=pitch)

    def to_dict(self) -> dict:
        return {
            "x": self.x,
            "y": self.y,
            "z": self.z,
            "pitch": self.pitch,
            "gripper": self.gripper,
            "group_to_previous": self.group_to_previous,
            "time": self.time,
            "name": self.name,
            "role": self.role.value,
            **({"tight": True} if self.tight else {}),
        }
