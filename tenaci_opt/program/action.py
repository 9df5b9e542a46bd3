"""The action interface: an action turns into waypoints and changes the world state."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..core.errors import UnreachableError
from ..plans.waypoint import Role, Waypoint
from ..robot.arm import Arm
from ..world.world_state import WorldState
from .params import BaselineParams
from .reach import explain, orientation_search


@dataclass(frozen=True)
class ProgramContext:
    arm: Arm
    params: BaselineParams

    def gripper(self, state: str) -> float:
        return self.arm.gripper.opening(state)

    def waypoint(self, pose, gripper: str, time: float, name: str, role: Role = Role.STOP,
                 group: bool = False) -> Waypoint:
        return Waypoint.at(pose, self.gripper(gripper), time=time, name=name, role=role,
                           group_to_previous=group)

    def reachable(self, waypoint: Waypoint) -> Waypoint:
        """The waypoint after the orientation search; UnreachableError if none works."""
        found = orientation_search(self.arm, waypoint.pose, self.params)
        if found is None:
            reason, detail = explain(self.arm, waypoint.pose)
            raise UnreachableError(waypoint.pose, reason, detail, name=waypoint.name)
        return waypoint.with_pose(found)


    def exact(self, waypoint: Waypoint) -> Waypoint:
        """The waypoint as it is (a drawing point: tilting the pen would move its tip), or
        UnreachableError."""
        if not self.arm.ik_first_valid(waypoint.pose).valid:
            reason, detail = explain(self.arm, waypoint.pose)
            raise UnreachableError(waypoint.pose, reason, detail, name=waypoint.name)
        return waypoint


class Action(Protocol):
    """One step of a task program."""

    def plan(self, ctx: ProgramContext, world: WorldState) -> tuple[list[Waypoint], WorldState]:
        """The waypoints that carry the action out from `world`, and the world after it."""
        ...


def pose(x: float, y: float, z: float, pitch: float) -> np.ndarray:
    return np.array([x, y, z, pitch], dtype=float)


def pose_at(xy, z: float, pitch: float) -> np.ndarray:
    """The tool pose at height `z` over the point `xy` (x, y), pitched `pitch`."""
    return pose(float(xy[0]), float(xy[1]), z, pitch)
