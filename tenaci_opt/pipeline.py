"""From a task file to a verified plan: program, planner, verification."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from .core.errors import PlanFileError
from .planners import get_planner
from .planners.base import Planner
from .planners.gripper_schedule import (
    narrowed_waypoints,
    schedule_gripper,
    stretches_touching,
)
from .planners.task_problem import TaskProblem, task_problem
from .plans.plan import Plan, Verification
from .program.task_file import Task, load_task
from .program.tasks import Program, task_scene
from .robot.arm import Arm
from .verify import verify_plan
from .world.scene import Scene


@dataclass(frozen=True, eq=False)
class PlannedTask:
    program: Program
    plan: Plan
    scene: Scene


def plan_task(task_path: str | Path, planner: str | Planner, arm: Arm,
              period: float | None = None, margin: float | None = None,
              verify: bool = True) -> PlannedTask:
    """Plan a task file with the named planner (or this planner) and verify the result (the
    set-point period and the clearance margin default to the planner's; `verify=False` leaves
    the plan unverified, for studies of its timing). The problem is the task's
    (`planners.task_problem`): a task no candidate can do is refused there
    (`TaskInfeasibleError`)."""
    planner_impl = get_planner(planner) if isinstance(planner, str) else planner
    period = planner_impl.default_period if period is None else period
    margin = planner_impl.default_margin if margin is None else margin
    posed = task_problem(load_task(task_path), planner_impl, arm, period, margin)
    task, program, scene = posed.task, posed.program, posed.scene
    planned = planner_impl.plan(posed.problem)
    style = getattr(planner_impl, "gripper_style", "fast")
    plan = schedule_gripper(planned, arm, scene, style)
    if not verify:
        return PlannedTask(program, replace(plan, verification=Verification.unverified()),
                           scene)
    verdict = verify_plan(plan, arm, scene, margin=margin, task=task)
    touching = stretches_touching(plan, arm, scene, verdict) if style == "fast" else frozenset()
    if touching:
        plan, verdict = _fingers_cleared(posed, planner_impl, planned, plan, touching, margin)
    plan = replace(plan, verification=verdict)
    return PlannedTask(program, plan, scene)


def _fingers_cleared(posed: TaskProblem, planner: Planner, planned: Plan, narrow: Plan,
                     touching: frozenset[int], margin: float) -> tuple[Plan, Verification]:
    """Where the narrow fingers of the "fast" schedule touch something (in the stretches
    `touching`): the task planned again with the fingers at those openings, so that the
    optimiser keeps them clear, when that verifies and takes less time; otherwise the plan
    with the program's opening in those stretches."""
    arm, scene, task = posed.problem.arm, posed.scene, posed.task
    wide = schedule_gripper(planned, arm, scene, "fast", wide=touching)
    waypoints = narrowed_waypoints(posed.problem.waypoints, narrow, arm, scene, touching)
    again = schedule_gripper(planner.plan(replace(posed.problem, waypoints=waypoints)), arm,
                             scene, "fast")
    if again.whole_time < wide.whole_time:
        verdict = verify_plan(again, arm, scene, margin=margin, task=task)
        if verdict.passed:
            gripper = {**again.settings["gripper"], "planned_narrow": sorted(touching)}
            return replace(again, settings={**again.settings, "gripper": gripper}), verdict
    return wide, verify_plan(wide, arm, scene, margin=margin, task=task)


def scene_of_plan(plan: Plan, plan_path: Path, task_override: str | None = None) -> Scene:
    """The scene (with the task's cubes) a plan was made for, from its `task` setting."""
    return task_of_plan(plan, plan_path, task_override)[1]


def task_of_plan(plan: Plan, plan_path: Path, task_override: str | None = None
                 ) -> tuple[Task, Scene]:
    """The task a plan was made for (its `task` setting, or `task_override`) and its scene."""
    task_path = task_override or plan.settings.get("task")
    if not task_path:
        raise PlanFileError(plan_path, "settings.task",
                            "the plan does not name its task file; pass --task")
    if not Path(task_path).is_file():
        raise PlanFileError(plan_path, "settings.task",
                            f"the task file {task_path} is not there; pass --task")
    task = load_task(task_path)
    return task, task_scene(task)
