"""What planners hand on: waypoints, plans of time-stamped set-points, plan files, and a
plan read as one trajectory, with its derivatives."""

from .derivatives import StageDerivatives, stage_derivatives
from .interpolation import evenly_timed_spline, rest_to_rest_cubic, sample_times, spline
from .plan import GripperAction, Plan, SetPoint, Stage, Verification
from .plan_file import PLAN_SCHEMA, load_plan, plan_from_dict, plan_to_dict, save_plan
from .trajectory import GripperCommand, PlanTrajectory
from .waypoint import Role, Waypoint

__all__ = [
    "evenly_timed_spline",
    "GripperAction",
    "GripperCommand",
    "load_plan",
    "Plan",
    "plan_from_dict",
    "PLAN_SCHEMA",
    "plan_to_dict",
    "PlanTrajectory",
    "rest_to_rest_cubic",
    "Role",
    "sample_times",
    "save_plan",
    "SetPoint",
    "spline",
    "Stage",
    "stage_derivatives",
    "StageDerivatives",
    "Verification",
    "Waypoint",
]
