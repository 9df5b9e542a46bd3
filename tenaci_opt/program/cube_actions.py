"""Cube actions: move (facing down, or straight), and the two rotations (docs/baseline.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import UnreachableError
from ..plans.waypoint import Role, Waypoint
from ..world.world_state import WorldState
from .action import ProgramContext, pose, pose_at
from .faces import FACE_AFTER, Rotation
from .params import (
    FACING_DOWN,
    FACING_STRAIGHT,
    MOVE_TIMES,
    PICK_DOWN_PLACE_STRAIGHT_TIMES,
    PICK_STRAIGHT_PLACE_DOWN_TIMES,
    Approach,
)
from .reach import orientation_search, radial_offset


@dataclass(frozen=True)
class Site:
    """Where a cube is picked or placed: x, y and the height offset of its bottom above a
    standard holder floor (0 in a holder; the stack's rise when placing on a stack)."""

    x: float
    y: float
    rise: float = 0.0


def _above(ctx: ProgramContext, wp: Waypoint, approach: Approach, rise: float) -> Waypoint:
    """An above-cube waypoint, reachable: orientation search, then the top -> side approach
    (radial offset, lower, pitch -0.15 if it was straight), then the search again."""
    found = orientation_search(ctx.arm, wp.pose, ctx.params)
    if found is not None:
        return wp.with_pose(found)
    p = ctx.params
    x, y = radial_offset(ctx.arm, wp.x, wp.y, p.side_approach_offset)
    pitch = p.side_approach_pitch if wp.pitch == 0.0 else wp.pitch
    side = wp.with_pose((x, y, approach.grip_z + rise + p.side_approach_rise, pitch))
    return ctx.reachable(side)


def _move_waypoints(ctx: ProgramContext, label: str, start: Site, finish: Site,
                    approach: Approach) -> list[Waypoint]:
    a, t = approach, MOVE_TIMES
    raw = [
        ("above_start", start, a.safe_z, "open", Role.VIA),
        ("grip", start, a.grip_z, "hold_cube", Role.STOP),
        ("lift", start, a.safe_z, "hold_cube", Role.VIA),
        ("above_finish", finish, a.safe_z, "hold_cube", Role.VIA),
        ("place", finish, a.grip_z, "open", Role.STOP),
        ("retreat", finish, a.safe_z, "open", Role.VIA),
    ]
    out = []
    for key, site, z, grip, role in raw:
        wp = ctx.waypoint(pose(site.x, site.y, z + site.rise, a.pitch), grip, t[key],
                          f"{label} {key}", role)
        out.append(_above(ctx, wp, a, site.rise) if role is Role.VIA else ctx.reachable(wp))
    return out


@dataclass(frozen=True)
class MoveCube:
    """Pick a cube and put it down elsewhere, facing down, or facing straight where facing
    down cannot reach; the red face keeps its direction relative to the base."""

    cube: str
    finish: Site

    def plan(self, ctx: ProgramContext, world: WorldState):
        cube = world.get(self.cube)
        start = Site(float(cube.position[0]), float(cube.position[1]),
                     world.cube_bottom(self.cube) - ctx.params.holder_floor)
        reasons = []
        for approach, label in ((FACING_DOWN, "facing down"), (FACING_STRAIGHT, "facing straight")):
            try:
                waypoints = _move_waypoints(ctx, self.cube, start, self.finish, approach)
                break
            except UnreachableError as exc:
                at = f"waypoint {exc.name!r} " if exc.name else ""
                reasons.append(f"{label}: {at}{exc.reason}")
        else:
            x, y = start.x, start.y
            raise UnreachableError((x, y, 0.0, 0.0), "unreachable with every approach",
                                   "; ".join(reasons), name=self.cube, what="cube")
        assert cube.red is not None  # every cube has a red face
        return waypoints, world.cube_put_down(self.cube, self.finish.x, self.finish.y, cube.red)


def rotation_bounce(ctx: ProgramContext, target: Waypoint, lift: float, name: str) -> Waypoint:
    """The reference's bounce: IK of the target, q2 lowered by `lift` (the arm leans back,
    the gripper rises), back through FK."""
    q = ctx.arm.ik_one(target.pose, name=target.name)
    # Kept inside joint 2's range: past it the bounce would have no IK for the planner to use.
    q[1] = max(q[1] - lift, ctx.arm.limits.lower[1])
    bounce_pose = ctx.arm.pose(q)
    return Waypoint.at(bounce_pose, target.gripper, time=0.5, name=name, role=Role.VIA,
                       group_to_previous=True)


@dataclass(frozen=True)
class RotateCube:
    """Turn a cube 90 degrees about the tangential axis while moving it to `finish` (which
    may be where it stands): pick facing down and place straight, or the inverse."""

    cube: str
    rotation: Rotation
    finish: Site

    def plan(self, ctx: ProgramContext, world: WorldState):
        cube = world.get(self.cube)
        p = ctx.params
        start = Site(float(cube.position[0]), float(cube.position[1]),
                     world.cube_bottom(self.cube) - p.holder_floor)
        f = self.finish
        label = f"{self.cube} rotate"
        if self.rotation == "pick_down_place_straight":
            pick, put, t = FACING_DOWN, FACING_STRAIGHT, PICK_DOWN_PLACE_STRAIGHT_TIMES
            lift_xy = (start.x, start.y)
            place_xy = radial_offset(ctx.arm, f.x, f.y, p.pick_down_offset)
            lift_angle = p.rotation_lift_down_to_straight
        else:
            pick, put, t = FACING_STRAIGHT, FACING_DOWN, PICK_STRAIGHT_PLACE_DOWN_TIMES
            lift_xy = radial_offset(ctx.arm, start.x, start.y, p.pick_down_offset)
            place_xy = radial_offset(ctx.arm, f.x, f.y, p.place_down_offset, away=True)
            lift_angle = p.rotation_lift_straight_to_down
        W = ctx.waypoint
        above_start = _above(ctx, W(pose(start.x, start.y, pick.safe_z + start.rise, pick.pitch),
                                    "open", t["above_start"], f"{label} above_start", Role.VIA),
                             pick, start.rise)
        # docs/baseline.md: in rotations the search and the side approach apply to every waypoint
        # (the demo-day stack needs it: its straight place at 0.13 m has no IK otherwise).
        grip = _above(ctx, W(pose(start.x, start.y, pick.grip_z + start.rise, pick.pitch),
                             "hold_cube", t["grip"], f"{label} grip"), pick, start.rise)
        lift = _above(ctx, W(pose_at(lift_xy, pick.safe_z + start.rise, pick.pitch), "hold_cube",
                             t["lift"], f"{label} lift", Role.VIA), pick, start.rise)
        above_finish = _above(ctx, W(pose(f.x, f.y, put.safe_z + f.rise, put.pitch), "hold_cube",
                                     t["above_finish"], f"{label} above_finish", Role.VIA,
                                     group=True), put, f.rise)
        bounce = rotation_bounce(ctx, above_finish, lift_angle, f"{label} bounce")
        place = _above(ctx, W(pose_at(place_xy, put.grip_z + f.rise, put.pitch), "open",
                              t["place"], f"{label} place"), put, f.rise)
        retreat = _above(ctx, W(pose(f.x, f.y, put.safe_z + f.rise, put.pitch), "open",
                                t["retreat"], f"{label} retreat", Role.VIA), put, f.rise)
        waypoints = [above_start, grip, lift, bounce, above_finish, place, retreat]
        assert cube.red is not None  # every cube has a red face
        red = FACE_AFTER[self.rotation][cube.red]
        return waypoints, world.cube_put_down(self.cube, f.x, f.y, red)


def avoidance_bounces(ctx: ProgramContext, waypoints: list[Waypoint]) -> list[Waypoint]:
    """The report's cube-avoidance bounce: between consecutive waypoints more than
    `avoidance_distance` apart in x-y, a bounce above their mid-point (q2 lowered), grouped
    with the next waypoint into one spline of `avoidance_time` s."""
    p = ctx.params
    out = [waypoints[0]] if waypoints else []
    for before, after in zip(waypoints, waypoints[1:], strict=False):
        if math.hypot(after.x - before.x, after.y - before.y) > p.avoidance_distance:
            middle = (before.pose + after.pose) / 2
            choice = ctx.arm.ik_first_valid(middle)
            q = choice.q.copy()
            q[1] -= p.avoidance_lift
            # No mid-point IK: insert nothing (docs/baseline.md). Nor where lowering q2 leaves its
            # range: the bounce would have no IK for the joint-space fallback.
            if bool(choice.valid) and bool(np.all(q >= ctx.arm.limits.lower_array)):
                out.append(Waypoint.at(ctx.arm.pose(q), before.gripper, time=0.0,
                                       name=f"bounce before {after.name}", role=Role.VIA,
                                       group_to_previous=True))
                after = replace(after, group_to_previous=True, time=p.avoidance_time)
        out.append(after)
    return out

