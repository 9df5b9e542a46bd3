"""What planners hand on: waypoints, plans of time-stamped set-points, plan files, and a
plan read as one trajectory, with its derivatives.

The interpolation, the trajectory and the derivatives (scipy) load on first use."""

from typing import TYPE_CHECKING

from ..core.lazy_exports import lazy_exports
from .plan import GripperAction, Plan, SetPoint, Stage, Verification
from .plan_file import PLAN_SCHEMA, load_plan, plan_from_dict, plan_to_dict, save_plan
from .waypoint import Role, Waypoint

if TYPE_CHECKING:
    from .derivatives import StageDerivatives, stage_derivatives
    from .interpolation import evenly_timed_spline, rest_to_rest_cubic, sample_times, spline
    from .trajectory import GripperCommand, PlanTrajectory

_LAZY = {
    **dict.fromkeys(("StageDerivatives", "stage_derivatives"), "derivatives"),
    **dict.fromkeys(("evenly_timed_spline", "rest_to_rest_cubic", "sample_times", "spline"),
                    "interpolation"),
    **dict.fromkeys(("GripperCommand", "PlanTrajectory"), "trajectory"),
}

__all__ = [
    "GripperAction",
    "load_plan",
    "Plan",
    "plan_from_dict",
    "PLAN_SCHEMA",
    "plan_to_dict",
    "Role",
    "save_plan",
    "SetPoint",
    "Stage",
    "Verification",
    "Waypoint",
    # on first use
    "evenly_timed_spline",
    "GripperCommand",
    "PlanTrajectory",
    "rest_to_rest_cubic",
    "sample_times",
    "spline",
    "stage_derivatives",
    "StageDerivatives",
]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)
