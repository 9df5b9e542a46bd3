"""What a planner returns: stages of time-stamped joint set-points with gripper commands."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from ..core.errors import InvalidInputError
from ..robot.limits import JointLimits
from .verification import Verification
from .waypoint import Waypoint

Interpolation = Literal["task", "joint", "optimised"]


@dataclass(frozen=True)
class SetPoint:
    """One joint target: servo angles q (4,) to reach t seconds after the stage starts."""

    t: float
    q: tuple[float, ...]  # (4,)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=np.float64)
    array.flags.writeable = False
    return array


@dataclass(frozen=True)
class GripperAction:
    """The gripper command at a stage's end, as planned: a grasp, a release or another move;
    the opening (m per finger) at which the arm may go on (`done`); the width of what the
    fingers close on or let go (m; None: nothing); the profile the gripper servo is sent
    (span and acceleration, ms); the modelled time from the command to done (`gripper_s`);
    and how long the arm holds on the stop for it (`hold_s`, s), the stream's lag included."""

    kind: str
    done: float
    width: float | None
    span_ms: int
    acceleration_ms: int
    gripper_s: float
    hold_s: float

    def __post_init__(self):
        if self.kind not in ("grasp", "release", "move"):
            raise InvalidInputError(f"gripper action kind {self.kind!r}: allowed grasp, "
                                    "release, move")
        for name in ("done", "gripper_s", "hold_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value):
                raise InvalidInputError(f"gripper action {name} = {value!r}: must be a number")
        if self.width is not None and not (isinstance(self.width, (int, float))
                                           and 0 < self.width < 0.1):
            raise InvalidInputError(f"gripper action width = {self.width!r}: a width in m "
                                    "(0 to 0.1) or null")
        for name in ("span_ms", "acceleration_ms"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InvalidInputError(f"gripper action {name} = {value!r}: whole ms >= 0")
        if not 0 <= self.gripper_s <= 10 or not 0 <= self.hold_s <= 10:
            raise InvalidInputError(f"gripper action times {self.gripper_s!r}, "
                                    f"{self.hold_s!r} s: allowed 0 to 10 s")

    def to_dict(self) -> dict:
        return {"kind": self.kind, "done_m": self.done, "width_m": self.width,
                "profile_ms": [self.span_ms, self.acceleration_ms],
                "gripper_s": self.gripper_s, "hold_s": self.hold_s}

    @classmethod
    def from_dict(cls, data: dict) -> GripperAction:
        if not isinstance(data, dict):
            raise InvalidInputError("must be an object")
        allowed = {"kind", "done_m", "width_m", "profile_ms", "gripper_s", "hold_s"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise InvalidInputError(f"unknown key {unknown[0]!r}; allowed: {sorted(allowed)}")
        missing = sorted(allowed - set(data))
        if missing:
            raise InvalidInputError(f"missing {missing[0]!r}")
        profile = data["profile_ms"]
        if not isinstance(profile, list) or len(profile) != 2:
            raise InvalidInputError(f"profile_ms = {profile!r}: [span, acceleration] in ms")
        return cls(data["kind"], data["done_m"], data["width_m"], profile[0], profile[1],
                   data["gripper_s"], data["hold_s"])


@dataclass(frozen=True, eq=False)
class Stage:
    """One trajectory: set-point times t (n,) from the stage's start, servo angles q (n, 4),
    and the gripper opening (m) to command after the last set-point."""

    t: np.ndarray
    q: np.ndarray
    gripper: float
    interpolation: Interpolation = "task"
    name: str = ""
    waypoint: int = -1  # index of the waypoint the stage ends at, in Plan.waypoints
    gripper_action: GripperAction | None = None  # the timing of the command at its end

    def __post_init__(self):
        t = _readonly(self.t)
        q = _readonly(self.q)
        if t.ndim != 1 or t.size == 0:
            raise InvalidInputError(f"stage {self.name!r}: t must be a non-empty 1-D array")
        if q.shape != (t.size, 4):
            raise InvalidInputError(
                f"stage {self.name!r}: q must have shape ({t.size}, 4), got {q.shape}"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
            raise InvalidInputError(f"stage {self.name!r}: t and q must be finite")
        if t[0] < 0 or np.any(np.diff(t) <= 0):
            raise InvalidInputError(
                f"stage {self.name!r}: t must start at >= 0 s and increase strictly"
            )
        if not np.isfinite(self.gripper):
            raise InvalidInputError(f"stage {self.name!r}: gripper must be finite")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "gripper", float(self.gripper))

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def retimed(self, scale: float) -> Stage:
        """The same set-points with every time multiplied by `scale`."""
        return replace(self, t=self.t * scale)

    @property
    def setpoints(self) -> tuple[SetPoint, ...]:
        return tuple(
            SetPoint(float(t), tuple(map(float, q))) for t, q in zip(self.t, self.q, strict=False)
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """A planner's output: the waypoints it was given, its stages, the limits it kept, the
    settings that made it, and its verification."""

    planner: str
    limits: JointLimits
    waypoints: tuple[Waypoint, ...]
    stages: tuple[Stage, ...]
    verification: Verification = field(default_factory=Verification.unverified)
    settings: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        object.__setattr__(self, "waypoints", tuple(self.waypoints))
        object.__setattr__(self, "stages", tuple(self.stages))

    @property
    def duration(self) -> float:
        """Motion time: the sum of the stages' durations (s), gripper actions excluded."""
        return float(sum(stage.duration for stage in self.stages))

    @property
    def gripper_time(self) -> float:
        """The arm's holds for its gripper actions (s), as planned."""
        return float(sum(stage.gripper_action.hold_s for stage in self.stages
                         if stage.gripper_action is not None))

    @property
    def whole_time(self) -> float:
        """The whole task's time (s): the motions and the holds for the gripper."""
        return self.duration + self.gripper_time

    @property
    def stage_ends(self) -> np.ndarray:
        """(stages,) plan time (s) at which each stage ends; it starts where the last ended."""
        return np.cumsum([stage.duration for stage in self.stages])

    @property
    def stage_starts(self) -> np.ndarray:
        return np.concatenate([[0.0], self.stage_ends[:-1]])
