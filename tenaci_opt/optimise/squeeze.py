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

import numpy as np

from ..derivatives import stage_derivatives
from ..limits import JointLimits
from ..plan import Stage
from .solve import MotionSolution

ROUNDS = 6  # measured: mostly 2 or 3 (the second lands within 1e-3 of the shares, either side)


def squeezed(solution: MotionSolution, set_points: Callable[[MotionSolution], Stage],
             limits: JointLimits, shares: tuple[float, float, float]
             ) -> tuple[MotionSolution, float]:
    """The fastest uniform retiming of `solution` found whose set-points (`set_points`) keep
    `shares` of the velocity, acceleration and jerk bounds, and its factor (1: as solved)."""
    best, best_scale, scale = solution, 1.0, 1.0
    for _ in range(ROUNDS):
        candidate = solution.retimed(scale)
        excess = _excess(set_points(candidate), limits, shares)
        if excess <= 1.0:
            if scale < best_scale:
                best, best_scale = candidate, scale
            if excess > 1.0 - 1e-4:
                break  # as close to the shares as it gets
        # a hair short of them; past them, back twice as far (the set-points fall elsewhere
        # on the path at each factor, and the spline's ringing between them with them)
        scale *= excess * (1.0 + 1e-5) if excess < 1.0 else excess**2
    return best, best_scale


def _excess(stage: Stage, limits: JointLimits, shares) -> float:
    """The factor on the stage's durations that brings its tightest measure to its share: a
    velocity scales as 1 / s, an acceleration as 1 / s^2, a jerk as 1 / s^3. Velocity and
    acceleration as the verification judges them (set-points and dense resample), jerk on the
    set-points."""
    d = stage_derivatives(stage)
    peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
    peaks[2] = d.setpoint_peaks[2]
    bounds = (limits.velocity, limits.acceleration, limits.jerk)
    return max(float(np.max(peaks[order] / (np.array(bound) * share))) ** (1 / (order + 1))
               for order, (bound, share) in enumerate(zip(bounds, shares, strict=True)))
