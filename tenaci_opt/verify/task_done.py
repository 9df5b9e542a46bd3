"""Whether a plan does its task: at the end of the replay, every cube stands where the task
says (within `PLACE_TOLERANCE`, on its holder, the board or the cube below it in a stack),
upright, with its red face as asked."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..program.goals import CubeGoal
from ..world.replay import Replay, red_face, supports

PLACE_TOLERANCE = 0.002  # m from the finish, in x and y
UPRIGHT = math.radians(1.0)  # rad from upright


@dataclass(frozen=True)
class CubeOutcome:
    """Where one cube ends up, and what is wrong with that (empty: as the task asks)."""

    name: str
    field: str
    position: tuple[float, ...]  # (3,) m
    face: str
    on: str
    problems: tuple[str, ...]

    def to_dict(self) -> dict:
        return {"cube": self.name, "field": self.field,
                "position": [round(v, 5) for v in self.position], "red_face": self.face,
                "on": self.on, "done": not self.problems, "problems": list(self.problems)}


def check_goals(replayed: Replay, goals: tuple[CubeGoal, ...]) -> list[CubeOutcome]:
    """One outcome per goal, in the task's order."""
    final = {o.name: o for o in replayed.final}
    below = {goal.level: goal.cube.name for goal in goals if goal.action == "stack"}
    out = []
    for goal in goals:
        name = goal.cube.name
        cube = final.get(name)
        if cube is None:  # still in the gripper at the end
            out.append(CubeOutcome(name, goal.cube.field, (math.nan,) * 3, "", "the gripper",
                                   ("it is never put down",)))
            continue
        position = cube.position
        face = red_face(position, replayed.red[name])
        resting_on = supports(cube, replayed.final)
        problems = []
        off = float(np.linalg.norm(position[:2] - np.array(goal.finish)))
        if off > PLACE_TOLERANCE:
            problems.append(f"it ends {off * 1000:.1f} mm from its finish "
                            f"({goal.finish[0]:.3f}, {goal.finish[1]:.3f})")
        wanted = below.get(goal.level - 1) if goal.level > 0 else None
        if wanted is not None and wanted not in resting_on:
            problems.append(f"it does not stand on {wanted}")
        if not resting_on:
            problems.append("it rests on nothing")
        tilt = math.acos(min(1.0, float(np.abs(cube.pose[2, :3]).max())))
        if tilt > UPRIGHT:
            problems.append(f"it leans {math.degrees(tilt):.1f} degrees")
        if face != goal.face:
            problems.append(f"its red face is {face}, the task asks {goal.face}")
        out.append(CubeOutcome(name, goal.cube.field, tuple(float(v) for v in position), face,
                               ", ".join(sorted(resting_on)) or "nothing", tuple(problems)))
    return out
