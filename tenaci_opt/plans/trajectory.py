"""A plan as one joint trajectory in time: its stages end to end, each interpolated the way
verification reads it (a clamped cubic spline through the set-points, at rest at both ends),
and the gripper commands at the stage ends."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .interpolation import spline
from .plan import GripperAction, Plan


@dataclass(frozen=True)
class GripperCommand:
    t: float  # s from the plan's start
    opening: float  # m
    action: GripperAction | None = None  # its planned timing
    hold_end: float | None = None  # in a stream: the time of the hold's last cycle


@dataclass(frozen=True, eq=False)
class PlanTrajectory:
    plan: Plan
    starts: np.ndarray  # (stages,) start time of each stage
    splines: tuple  # per stage: CubicSpline of q over the stage's own time
    gripper: tuple[GripperCommand, ...]

    @classmethod
    def of(cls, plan: Plan) -> PlanTrajectory:
        starts = plan.stage_starts
        splines: list[Any] = []
        for stage in plan.stages:
            t, q = stage.t, stage.q
            if t[0] > 0 and len(splines):  # a stage starts where the previous one ended
                t = np.concatenate([[0.0], t])
                q = np.vstack([splines[-1](splines[-1].x[-1]), q])
            splines.append(spline(t, q, "clamped") if t.size > 1 else _Constant(q[0]))
        commands, opening = [], plan.waypoints[0].gripper if plan.waypoints else None
        for start, stage in zip(starts, plan.stages, strict=True):
            if opening is None or abs(stage.gripper - opening) > 1e-9:
                commands.append(GripperCommand(float(start + stage.duration), stage.gripper,
                                               stage.gripper_action))
                opening = stage.gripper
        return cls(plan, starts, tuple(splines), tuple(commands))

    @property
    def duration(self) -> float:
        return float(self.starts[-1] + self.plan.stages[-1].duration)

    def _stage(self, t: np.ndarray) -> np.ndarray:
        return np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0,
                       len(self.starts) - 1)

    def state(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations (n, 4) at times t (n,) (clamped to the
        plan's span)."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.duration)
        k = self._stage(t)
        out = np.zeros((3, t.size, 4))
        for stage in np.unique(k):
            mask = k == stage
            local = np.minimum(t[mask] - self.starts[stage], self.splines[stage].x[-1])
            for order in range(3):
                out[order, mask] = self.splines[stage](local, order)
        return out[0], out[1], out[2]


class _Constant:
    """A one-sample stage: the arm stays put."""

    def __init__(self, q: np.ndarray):
        self.q = np.asarray(q, float)
        self.x = np.array([0.0, 0.0])

    def __call__(self, t, order: int = 0):
        t = np.atleast_1d(t)
        value = self.q if order == 0 else np.zeros_like(self.q)
        return np.tile(value, (t.size, 1))
