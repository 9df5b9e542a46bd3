"""The reference's reachability tricks: the joint-limit orientation search, the radial
offset, and the top -> side approach (docs/baseline.md)."""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import UnreachableError
from ..robot.arm import Arm
from .params import BaselineParams


def is_valid(arm: Arm, pose) -> bool:
    return bool(arm.ik_first_valid(np.asarray(pose, float)).valid)


def orientation_search(arm: Arm, pose, params: BaselineParams) -> np.ndarray | None:
    """The pose itself if reachable; else its pitch moved in `search_step` steps, at most
    `search_limit`: raised for a gripper facing down, lowered for one facing straight (or
    nearly). None if no step works."""
    pose = np.asarray(pose, float)
    steps = np.arange(0, int(round(params.search_limit / params.search_step)) + 1)
    direction = 1.0 if pose[3] < -math.pi / 4 else -1.0
    candidates = np.repeat(pose[None], steps.size, axis=0)
    candidates[:, 3] += direction * params.search_step * steps
    valid = arm.ik_first_valid(candidates).valid
    return candidates[int(np.argmax(valid))] if valid.any() else None


def radial_q1(arm: Arm, x: float, y: float) -> float | None:
    """q1 of the first valid IK met scanning z = 0, 0.01, ... 0.5 (outer) and pitch = -pi/2,
    -pi/2 + 0.15, ... <= pi/2 (inner) at this x, y."""
    zs = np.arange(51) * 0.01
    pitches = -math.pi / 2 + 0.15 * np.arange(int((math.pi) / 0.15) + 1)
    grid = np.array([[x, y, z, p] for z in zs for p in pitches])
    choice = arm.ik_first_valid(grid)
    if not choice.valid.any():
        return None
    return float(choice.q[int(np.argmax(choice.valid)), 0])


def radial_offset(arm: Arm, x: float, y: float, d: float, away: bool = False):
    """(x, y) moved by d along the arm's direction: towards the base (or away), with the
    reference's quirk: the y change is always -|d cos q1| (+ for away)."""
    q1 = radial_q1(arm, x, y)
    if q1 is None:
        raise UnreachableError((x, y, 0.0, 0.0), "out of reach",
                               "no configuration reaches this x, y at any height")
    if away:
        return x - d * math.sin(q1), y + abs(d * math.cos(q1))
    return x + d * math.sin(q1), y - abs(d * math.cos(q1))


def explain(arm: Arm, pose) -> tuple[str, str]:
    """(reason, detail) of an unreachable pose."""
    from ..robot.branches import explain_unreachable

    return explain_unreachable(arm.ik(np.asarray(pose, float)), arm.limits)
