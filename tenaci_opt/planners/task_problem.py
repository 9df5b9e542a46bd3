"""The problem a task file sets a planner: the reference's program, or, for a planner that
searches its stops, the task planner's, with the settings that go into the plan."""

from __future__ import annotations

from dataclasses import dataclass

from ..program.task_file import Task
from ..program.tasks import Program, build_program, task_scene
from ..robot.arm import Arm
from ..task_planner.search import choose_stops
from ..task_planner.waypoints import stops_waypoints
from ..world.scene import Scene
from .base import Planner, PlanningProblem


@dataclass(frozen=True, eq=False)
class TaskProblem:
    task: Task
    program: Program
    scene: Scene
    problem: PlanningProblem


def task_problem(task: Task, planner: Planner, arm: Arm, period: float, margin: float
                 ) -> TaskProblem:
    """The planning problem of `task` for `planner`. A planner that `searches_stops` gets the
    cube tasks' stops from the task planner instead of the reference's program, which
    refuses a task no candidate can do (`TaskInfeasibleError`)."""
    program = build_program(task, arm)
    scene = task_scene(task)
    settings = {"task": str(task.path.resolve()), "scene": str(task.scene_path),
                "robot": arm.name, "servo_offsets": list(arm.servos.offsets), "margin_m": margin}
    waypoints, stops = program.waypoints, None
    if getattr(planner, "searches_stops", False):
        stops = choose_stops(task, arm, scene, program)  # TaskInfeasibleError: none can
    if stops is not None:
        waypoints = stops_waypoints(arm, stops, task.avoidance_bounce)
        settings["task_planner"] = stops.to_dict()
    problem = PlanningProblem(arm, waypoints, period, settings=settings, scene=scene,
                              stops_searched=stops is not None)
    return TaskProblem(task, program, scene, problem)
