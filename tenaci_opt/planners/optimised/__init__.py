"""The optimised planner: each motion between stops refined by a CasADi NLP, solved with
fatrop or IPOPT."""

from .planner import OptimisedPlanner
from .report import MotionReport, OptimiserReport
from .solve import (
    VELOCITY_SHARE,
    MotionSolution,
    OptimiserSettings,
    kept_bounds,
    solve_motion,
    solve_unobstructed,
)

__all__ = [
    "MotionReport",
    "OptimiserReport",
    "kept_bounds",
    "MotionSolution",
    "OptimisedPlanner",
    "OptimiserSettings",
    "solve_motion",
    "solve_unobstructed",
    "VELOCITY_SHARE",
]
