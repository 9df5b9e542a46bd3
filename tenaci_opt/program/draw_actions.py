"""Drawing actions: pick the pen holder, turn the pen down, draw strokes, lift off."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plans.waypoint import Role, Waypoint
from ..world.world_state import WorldState
from .action import ProgramContext, pose, pose_at
from .params import DOWN, STRAIGHT
from .strokes import Arc, Stroke, stroke_points, stroke_start

PEN = "pen"


@dataclass(frozen=True)
class PickPen:
    """Grip the pen holder facing down, lift it, and turn the gripper straight so that the
    pen points down, above the sheet's drawing height."""

    def plan(self, ctx: ProgramContext, world: WorldState):
        pen = world.get(PEN)
        p = ctx.params
        x, y = float(pen.position[0]), float(pen.position[1])
        grip_z = float(pen.position[2] + pen.grip_height)
        W, R = ctx.waypoint, ctx.reachable
        waypoints = [
            R(W(pose(x, y, grip_z + 0.055, DOWN), "open", 0.3, "pen above", Role.VIA)),
            R(W(pose(x, y, grip_z, DOWN), "hold_pen", 0.12, "pen grip")),
            R(W(pose(x, y, grip_z + 0.055, DOWN), "hold_pen", 0.12, "pen lift", Role.VIA)),
            # a hint: the gripper may turn on its way to the sheet
            R(W(pose(x, y, p.pen_z + p.pen_lift, STRAIGHT), "hold_pen", 0.5, "pen turn down",
                Role.VIA)),
        ]
        return waypoints, world.holding(PEN)


@dataclass(frozen=True)
class DrawStrokes:
    """Draw strokes with the pen tip on the sheet: lines as direct trajectories (one per
    segment), arcs as grouped waypoints every `arc_step` rad in one spline; the pen is lifted
    between strokes that do not join, and at the end. The reference's pen-up point between
    strokes is a hint: how high the pen must lift is the planner's business."""

    strokes: tuple[Stroke, ...]
    label: str = "draw"

    def plan(self, ctx: ProgramContext, world: WorldState):
        p = ctx.params
        W = ctx.waypoint
        down_z, up_z = p.pen_z, p.pen_z + p.pen_lift
        waypoints: list[Waypoint] = []
        tip: np.ndarray | None = None  # where the pen is on the paper, if it is down
        for k, stroke in enumerate(self.strokes):
            name = f"{self.label} stroke {k + 1}"
            start = stroke_start(stroke)
            if tip is None or np.linalg.norm(tip - start) > 1e-6:
                if tip is not None:
                    waypoints.append(W(pose_at(tip, up_z, STRAIGHT), "hold_pen", p.pen_updown_time,
                                       f"{name} pen up before", Role.VIA))
                waypoints.append(W(pose_at(start, up_z, STRAIGHT), "hold_pen", p.pen_move_time,
                                   f"{name} above start", Role.VIA))
                waypoints.append(W(pose_at(start, down_z, STRAIGHT), "hold_pen", p.pen_updown_time,
                                   f"{name} pen down"))
            points = stroke_points(stroke, p.arc_step)
            if isinstance(stroke, Arc):
                for i, point in enumerate(points[1:], start=1):
                    waypoints.append(W(pose_at(point, down_z, STRAIGHT), "hold_pen", p.arc_time,
                                       f"{name} arc {i}", Role.PASS_THROUGH, group=True))
            else:
                for i, point in enumerate(points[1:], start=1):
                    waypoints.append(W(pose_at(point, down_z, STRAIGHT), "hold_pen", p.line_time,
                                       f"{name} line {i}", Role.PASS_THROUGH))
            tip = points[-1]
        if tip is not None:
            waypoints.append(W(pose_at(tip, up_z, STRAIGHT), "hold_pen", p.pen_updown_time,
                               f"{self.label} lift off"))
        return [ctx.exact(w) for w in waypoints], world

