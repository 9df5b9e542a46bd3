"""The reference's "waypoints to stages" procedure (docs/baseline.md), step by step.

Walk the waypoints from the second. An ungrouped waypoint gets a direct trajectory from the
one before (a rest-to-rest cubic in task space); a run of grouped waypoints gets one natural
spline through the waypoint before them and the run, knots evenly spaced in time. Samples go
through IK, first valid branch in the reference order; if any sample has none, the trajectory
is redone in joint space between (or through) the knots' IK solutions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..core.errors import InvalidInputError
from ..plans.interpolation import SplineEnds, evenly_timed_spline, sample_times
from ..plans.plan import Stage
from ..plans.waypoint import Waypoint
from ..robot.arm import Arm

DEFAULT_PERIOD = 0.05


def trajectory_groups(waypoints: Sequence[Waypoint]) -> list[tuple[int, int]]:
    """Index ranges [first, last] of knots per trajectory: the waypoint before, then either
    one ungrouped waypoint or a run of grouped ones."""
    groups = []
    i = 1
    while i < len(waypoints):
        j = i + 1
        if waypoints[i].group_to_previous:
            while j < len(waypoints) and waypoints[j].group_to_previous:
                j += 1
        groups.append((i - 1, j - 1))
        i = j
    return groups


def stage_through(
    arm: Arm,
    knots: Sequence[Waypoint],
    duration: float,
    ends: SplineEnds,
    period: float = DEFAULT_PERIOD,
    waypoint_index: int = -1,
) -> Stage:
    """One stage through `knots` in `duration` s: task space if every sample has a valid IK
    branch, otherwise joint space through the knots' IK solutions."""
    last = knots[-1]
    if duration <= 0:
        raise InvalidInputError(
            f"waypoint {last.name!r}: the trajectory ending here needs a time > 0 s, got {duration}"
        )
    t = sample_times(duration, period)
    poses = np.stack([k.pose for k in knots])
    samples = evenly_timed_spline(poses, duration, ends)(t)
    choice = arm.ik_first_valid(samples)
    if bool(np.all(choice.valid)):
        return Stage(t=t, q=choice.q, gripper=last.gripper, interpolation="task", name=last.name,
                     waypoint=waypoint_index)
    q_knots = np.stack([arm.ik_one(k.pose, name=k.name) for k in knots])
    q = evenly_timed_spline(q_knots, duration, ends)(t)
    return Stage(t=t, q=q, gripper=last.gripper, interpolation="joint", name=last.name,
                 waypoint=waypoint_index)


def waypoints_to_stages(
    arm: Arm, waypoints: Sequence[Waypoint], period: float = DEFAULT_PERIOD
) -> list[Stage]:
    """The reference's stages for a waypoint list that starts with the start pose."""
    if len(waypoints) < 2:
        raise InvalidInputError("a plan needs at least two waypoints (the start pose first)")
    stages = []
    for first, last in trajectory_groups(waypoints):
        knots = waypoints[first : last + 1]
        ends: SplineEnds = "natural" if knots[-1].group_to_previous else "clamped"
        stages.append(stage_through(arm, knots, knots[-1].time, ends, period, last))
    return stages
