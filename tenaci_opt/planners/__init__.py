"""Planners: strategies that turn waypoints into a Plan, behind one interface, listed by name
in `planners.registry`.

The gripper's timing (FCL, ruckig) loads on first use, so that naming the planners stays
cheap."""

from typing import TYPE_CHECKING

from ..core.lazy_exports import lazy_exports
from .base import Planner, PlanningProblem
from .registry import get_planner, planner_names
from .summary import plan_summary

if TYPE_CHECKING:
    from .gripper_schedule import GripperTimingError, schedule_gripper

_LAZY = {"GripperTimingError": "gripper_schedule", "schedule_gripper": "gripper_schedule"}

__all__ = ["get_planner", "GripperTimingError", "Planner", "plan_summary", "planner_names",
           "PlanningProblem", "schedule_gripper"]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)
