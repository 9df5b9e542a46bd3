"""What a cube task asks of each cube at the end: where it stands (on which level of a
stack), and where its red face points. The task planner plans towards it; the verification
checks that a plan gets there."""

from __future__ import annotations

from dataclasses import dataclass

from .task_file import CubeTask, Task

# The red face each kind asks for where a cube names no goal (else: the face it starts with).
GOAL_FACE = {"rotate": "up", "stack": "front"}


@dataclass(frozen=True)
class CubeGoal:
    """One cube's end: at `finish` (x, y), `level` cubes up a stack, red face `face`."""

    cube: CubeTask
    finish: tuple[float, float]
    level: int
    face: str
    action: str  # "move", "rotate" or "stack"


def task_goals(task: Task) -> tuple[CubeGoal, ...]:
    """The goals of a cube task's cubes, in the task's order; none for other kinds."""
    if task.kind not in ("move", "rotate", "stack"):
        return ()
    goals = []
    for level, cube in enumerate(task.cubes):
        if task.kind == "stack":
            finish, height = task.cubes[0].finish, level
        else:
            finish, height = cube.finish or cube.start, 0
        assert finish is not None  # a stack's first cube has its finish, checked on loading
        goals.append(CubeGoal(cube, finish, height, cube.goal or GOAL_FACE.get(task.kind,
                                                                                cube.red),
                              task.kind))
    return tuple(goals)
