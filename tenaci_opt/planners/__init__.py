"""Planners: strategies that turn waypoints into a Plan, behind one interface, listed by name
in `planners.registry`."""

from .base import Planner, PlanningProblem
from .gripper_schedule import GripperTimingError, schedule_gripper
from .registry import get_planner, planner_names
from .summary import plan_summary

__all__ = [
    "get_planner",
    "GripperTimingError",
    "Planner",
    "plan_summary",
    "planner_names",
    "PlanningProblem",
    "schedule_gripper",
]
