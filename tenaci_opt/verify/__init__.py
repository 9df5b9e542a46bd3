"""Verification of any plan, whoever made it: joint limits, clearance and self-collision
(FCL), the gripper's actions and timing, and whether the task is done."""

from .clearance_check import check_clearance
from .gripper_check import EXECUTOR_PERIOD, FingerSweep, check_gripper
from .limits_check import check_limits
from .task_done import CubeOutcome, check_goals
from .verdict import digests, verify_plan

__all__ = [
    "check_clearance",
    "check_goals",
    "check_gripper",
    "check_limits",
    "CubeOutcome",
    "digests",
    "EXECUTOR_PERIOD",
    "FingerSweep",
    "verify_plan",
]
