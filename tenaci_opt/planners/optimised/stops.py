"""Stops clear of the scene: where the task program's stop pose puts the arm into something
(the reference's straight place next to the base folds link4 onto it), the optimiser turns the
gripper about the TCP instead, the smallest pitch change that clears.

The TCP stays where the program put it, so the cube is gripped or let go at the same place:
the held cube is centred between the jaws, on the TCP, and only its tilt at the release
changes (it settles upright; the reference's own orientation search and side approach change
the pitch by up to 0.5 rad in the same way). No path can fix a stop that is itself in contact,
so without this such motions could only fall back to `baseline-scaled`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...plans.waypoint import Waypoint
from ...robot.arm import Arm
from ...world.collision import CollisionWorld

PITCH_STEP = 0.01  # rad between the pitches tried
PITCH_REACH = 0.5  # rad at most, as the reference's orientation search
TOUCHING = 1e-9  # m of penetration that is rounding: surfaces meant to touch
BARELY = 0.001  # m: below the margin, a stop this clear is still taken when none is better


@dataclass(frozen=True)
class MovedStop:
    """A stop whose pitch the optimiser changed, and why."""

    index: int  # in the waypoint list
    name: str
    pitch_change: float  # rad
    was: str  # what the program's pose touched: "link4 with base, -0.9 mm"
    clearance: float  # m, at the new pose

    def to_dict(self) -> dict:
        return {"waypoint": self.index, "stop": self.name,
                "pitch_change_rad": round(self.pitch_change, 4),
                "reference_contact": self.was, "clearance_m": round(self.clearance, 5)}


def _pitch_offsets() -> np.ndarray:
    """0, then -step, +step, -2 step, ...: the smallest change first."""
    n = int(round(PITCH_REACH / PITCH_STEP))
    steps = np.arange(1, n + 1) * PITCH_STEP
    return np.concatenate([[0.0], np.column_stack([-steps, steps]).ravel()])


def _clearance(arm: Arm, q: np.ndarray, contexts) -> tuple[np.ndarray, list[str]]:
    """(n,) the smallest clearance of configurations q (n, 4) over the stage contexts a stop
    belongs to (the motion that reaches it and the one that leaves), and what it is between."""
    worst = np.full(len(q), np.inf)
    where = [""] * len(q)
    for ctx in contexts:
        result = CollisionWorld(arm, ctx.objects).clearance(q, ctx.opening, ctx.attachment,
                                                            touching=ctx.touching)
        for i in np.nonzero(result.distance < worst)[0]:
            worst[i] = result.distance[i]
            where[i] = f"{result.body[i]} with {result.obj[i]}"
    return worst, where


def clear_stop(arm: Arm, waypoint: Waypoint, contexts, margin: float) -> tuple[Waypoint, float]:
    """The stop at its smallest pitch change (within PITCH_REACH) that keeps the margin, or
    failing that the smallest that touches nothing; the waypoint itself when none does.
    Returns the waypoint and its clearance (m)."""
    offsets = _pitch_offsets()
    candidates = np.repeat(waypoint.pose[None], offsets.size, axis=0)
    candidates[:, 3] += offsets
    choice = arm.ik_first_valid(candidates)
    valid = np.nonzero(choice.valid)[0]
    if valid.size == 0:
        return waypoint, -np.inf
    clearance, _ = _clearance(arm, choice.q[valid], contexts)
    for wanted in (margin, BARELY):
        good = np.nonzero(clearance >= wanted)[0]
        if good.size:
            k = good[0]  # candidates are in order of pitch change
            return waypoint.with_pose(candidates[valid[k]]), float(clearance[k])
    return waypoint, float(clearance[0]) if valid[0] == 0 else -np.inf


def stops_in_contact(arm: Arm, stop_q: dict[int, np.ndarray], contexts_of: dict[int, list]
                     ) -> dict[int, str]:
    """{stop index: "body with object, -x.x mm"} for the stops whose configuration touches
    something it may not."""
    touching = {}
    for index, q in stop_q.items():
        if index == 0 or index not in contexts_of:
            continue  # the start is where the arm is
        distance, where = _clearance(arm, q[None], contexts_of[index])
        if distance[0] < -TOUCHING:
            touching[index] = f"{where[0]}, {distance[0] * 1000:.1f} mm"
    return touching
