"""The searched stops as the waypoint list a planner takes: per transfer a hint above the
grasp, the grasp (a stop), the lift, a hint above the release, the release (a stop) and the
retreat, with the reference's cube-avoidance bounces between far-apart waypoints."""

from __future__ import annotations

from ..plans.waypoint import Role, Waypoint
from ..program.action import ProgramContext
from ..program.cube_actions import avoidance_bounces
from ..program.params import MOVE_TIMES, BaselineParams
from ..robot.arm import HOME_POSE, Arm
from .candidates import LEG_HEIGHTS
from .search import TaskStops

RISE = LEG_HEIGHTS[-1]  # m: the hints above each stop, where its checked leg ends


def stops_waypoints(arm: Arm, stops: TaskStops, avoidance_bounce: bool) -> tuple[Waypoint, ...]:
    """Start pose first, then six waypoints per transfer."""
    opened, held = arm.gripper.opening("open"), arm.gripper.opening("hold_cube")
    up = [0.0, 0.0, RISE, 0.0]
    out: list[Waypoint] = []
    for step, taken in zip(stops.steps, stops.chosen, strict=True):
        label = f"{step.transfer.cube} {step.transfer.action}"
        rows = [("above_start", taken.pose_pick + up, opened, Role.VIA),
                ("grip", taken.pose_pick, held, Role.STOP),
                ("lift", taken.pose_pick + up, held, Role.VIA),
                ("above_finish", taken.pose_place + up, held, Role.VIA),
                ("place", taken.pose_place, opened, Role.STOP),
                ("retreat", taken.pose_place + up, opened, Role.VIA)]
        tight = not step.checked.roomy  # the optimiser's legs keep straight up
        out += [Waypoint.at(pose, gripper, time=MOVE_TIMES[key], name=f"{label} {key}",
                            role=role, tight=tight and role is Role.STOP)
                for key, pose, gripper, role in rows]
    if avoidance_bounce:
        out = avoidance_bounces(ProgramContext(arm, BaselineParams()), out)
    start = Waypoint.at(HOME_POSE, opened, name="start")
    return (start, *out)
