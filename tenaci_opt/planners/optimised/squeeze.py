"""A solved motion retimed, uniformly and faster, up to the limits as the verification measures
them on its set-points.

The NLP keeps headroom below the acceleration and jerk bounds, for what the set-points and
the spline through them read above the exact motion (`OptimiserSettings`); most motions read
well below the bounds even so, and one factor on every duration (the path itself unchanged,
and with it every clearance) brings the tightest of them up to its share. The set-points of
the retimed motion fall elsewhere on its path, so the factor is measured again on them.
"""

from __future__ import annotations

from collections.abc import Callable

from ...plans.derivatives import limit_excess
from ...plans.plan import Stage
from ...robot.limits import JointLimits
from .solve import MotionSolution

ROUNDS = 12  # most stop after 2 or 3; a few ring about the shares for longer


def squeezed(solution: MotionSolution, set_points: Callable[[MotionSolution], Stage],
             limits: JointLimits, shares: tuple[float, float, float]
             ) -> tuple[MotionSolution, float]:
    """The fastest uniform retiming of `solution` found whose set-points (`set_points`) keep
    `shares` of the velocity, acceleration and jerk bounds, and its factor (1: as solved)."""
    best, best_scale, scale = solution, 1.0, 1.0
    for _ in range(ROUNDS):
        candidate = solution.retimed(scale)
        excess = limit_excess(set_points(candidate), limits, shares)
        if excess <= 1.0:
            if scale < best_scale:
                best, best_scale = candidate, scale
            if excess > 1.0 - 1e-4:
                break  # as close to the shares as it gets
        # a hair short of them; past them, back twice as far (the set-points fall elsewhere
        # on the path at each factor, and the spline's ringing between them with them)
        scale *= excess * (1.0 + 1e-5) if excess < 1.0 else excess**2
    return best, best_scale

