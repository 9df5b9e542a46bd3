"""A calibrate task's one action: the tool poses visited in turn, resting at each, so that a run
of it shows every joint moving both ways and holding under gravity (`tenaci-opt calibrate`)."""

from __future__ import annotations

from dataclasses import dataclass

from ..world.world_state import WorldState
from .action import ProgramContext, pose

MOVE_TIME = 1.5  # s the reference's program gives each move; the optimiser plans its own


@dataclass(frozen=True)
class VisitPoses:
    poses: tuple[tuple[float, ...], ...]  # (x, y, z, pitch) each

    def plan(self, ctx: ProgramContext, world: WorldState):
        waypoints = [ctx.exact(ctx.waypoint(pose(*p), "open", MOVE_TIME, f"pose {k + 1}"))
                     for k, p in enumerate(self.poses)]
        return waypoints, world
