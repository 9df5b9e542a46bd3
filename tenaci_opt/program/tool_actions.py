"""Actions with tools and props (task 4): pick an object by its adaptor as the gripper picks
a cube, pour from it by tilting the gripper, and put it down."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.shapes import transform
from ..plans.waypoint import Role
from ..world.scene import radial_yaw
from ..world.world_state import WorldState, support_height
from .action import ProgramContext, pose
from .params import DOWN

APPROACH_RISE = 0.04  # above the grip height, for the vertical approach and retreat


@dataclass(frozen=True)
class PickObject:
    """Grip an object facing down at its grip height and lift it `lift` m straight up."""

    name: str
    lift: float = 0.06

    def plan(self, ctx: ProgramContext, world: WorldState):
        obj = world.get(self.name)
        x, y = float(obj.position[0]), float(obj.position[1])
        grip_z = float(obj.position[2] + obj.grip_height)
        W, R = ctx.waypoint, ctx.reachable
        waypoints = [
            R(W(pose(x, y, grip_z + APPROACH_RISE, DOWN), "open", 0.4, f"{self.name} above",
                Role.VIA)),
            R(W(pose(x, y, grip_z, DOWN), "hold_cube", 0.2, f"{self.name} grip")),
            R(W(pose(x, y, grip_z + self.lift, DOWN), "hold_cube", 0.3, f"{self.name} lift",
                Role.VIA)),
        ]
        return waypoints, world.holding(self.name)


@dataclass(frozen=True)
class PlaceObject:
    """Carry the held object to (x, y) at `carry_z` of TCP height, lower it onto whatever is
    there, let go and retreat straight up."""

    name: str
    x: float
    y: float
    carry_z: float

    def plan(self, ctx: ProgramContext, world: WorldState):
        obj = world.get(self.name)
        others = [o for o in world.objects.values() if o.name != self.name]
        support = support_height(others, self.x, self.y, world.scene.holder.floor,
                                 world.scene.holder.inner)
        grip_z = support + obj.grip_height
        W, R = ctx.waypoint, ctx.reachable
        waypoints = [
            R(W(pose(self.x, self.y, self.carry_z, DOWN), "hold_cube", 1.0,
                f"{self.name} carry", Role.VIA)),
            R(W(pose(self.x, self.y, grip_z, DOWN), "open", 0.4, f"{self.name} put down")),
            R(W(pose(self.x, self.y, grip_z + APPROACH_RISE, DOWN), "open", 0.3,
                f"{self.name} retreat", Role.VIA)),
        ]
        start_yaw = radial_yaw(*obj.position[:2])
        yaw = np.arctan2(obj.pose[1, 0], obj.pose[0, 0]) + radial_yaw(self.x, self.y) - start_yaw
        moved = replace(obj, pose=transform((self.x, self.y, support), float(yaw)))
        return waypoints, world.with_object(moved).holding(None)


@dataclass(frozen=True)
class Pour:
    """Hold the object over (x, y) at TCP height z, tilt the gripper by `tilt` rad (the
    spout dips away from the base), wait, and tilt back."""

    name: str
    x: float
    y: float
    z: float
    tilt: float = 0.9
    hold_time: float = 1.5

    def plan(self, ctx: ProgramContext, world: WorldState):
        W, R = ctx.waypoint, ctx.reachable
        waypoints = [
            R(W(pose(self.x, self.y, self.z, DOWN), "hold_cube", 1.0, f"{self.name} over cup")),
            R(W(pose(self.x, self.y, self.z, DOWN + self.tilt), "hold_cube", 1.0,
                f"{self.name} pour")),
            R(W(pose(self.x, self.y, self.z, DOWN + self.tilt), "hold_cube", self.hold_time,
                f"{self.name} pouring")),
            R(W(pose(self.x, self.y, self.z, DOWN), "hold_cube", 1.0, f"{self.name} upright")),
        ]
        return waypoints, world
