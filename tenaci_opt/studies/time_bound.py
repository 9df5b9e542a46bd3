"""A lower bound on the time of a rest-to-rest motion along its own joint path, for comparing
planners (`benchmarks/planners.py`, docs/optimiser.md).

The bound is the larger of two terms, each a time that no trajectory within the arm's limits
can beat:

- `rest_to_rest`: ruckig's jerk-limited optimum between the motion's two ends, on any path
  (the task planner's estimate);
- `toppra_duration` with `jerk_ramps`: TOPP-RA's time-optimal timing of the path itself, with
  the velocity and acceleration bounds and the jerk's ramps at the ends. A joint that starts
  at rest with no acceleration cannot reach any speed at once: after moving a distance `d`
  one way, its speed is at most `reach_speed(d)`. The same holds towards the end, where it
  comes to rest. So each joint's speed bound grows from zero along its first and last
  stretch without a turn.

Without the ramps, TOPP-RA's term is the bound as it was before them, kept to compare.
TOPP-RA knows no jerk bound, so the ramps are the part of the jerk it can be told. The bound
still lets the acceleration flip at once between speeding up and slowing down.

TOPP-RA comes from the `bench` and `test` extras.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot.limits import JointLimits
from ..task_planner.estimate import rest_to_rest

RAMP_GRID = np.geomspace(1e-7, 0.1, 40)  # path positions near each end where the speed bound
# grows fastest: on an even grid alone, TOPP-RA undercounts the time of the first and last steps


def reach_speed(distance, acceleration, jerk):
    """The highest speed a joint that starts at rest, with no acceleration, can reach after
    moving `distance` one way (any shape; broadcast): the most jerk until the acceleration
    bound, then the most acceleration."""
    distance = np.abs(np.asarray(distance, float))
    ramp = acceleration ** 3 / (6 * jerk ** 2)  # distance covered while the jerk ramps
    speed_at_ramp = acceleration ** 2 / (2 * jerk)
    ramping = 0.5 * jerk * np.cbrt(6 * distance / jerk) ** 2
    accelerating = np.sqrt(speed_at_ramp ** 2
                           + 2 * acceleration * np.maximum(distance - ramp, 0.0))
    return np.where(distance <= ramp, ramping, accelerating)


def _path(q: np.ndarray):
    """TOPP-RA's spline through the set-points `q` (n, 4), by joint-space arc length (0 to 1);
    None when the set-points do not move."""
    import toppra

    keep = np.concatenate([[True], np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-9])
    q = q[keep]
    if len(q) < 2:
        return None
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    return toppra.SplineInterpolator(s / s[-1], q)


def _ramp_limits(path, limits: JointLimits):
    """Each joint's speed bound along `path` as TOPP-RA takes it (path position -> (4, 2)):
    the velocity bound, lowered to `reach_speed` of the distance from each end along the
    joint's first and last stretches without a turn."""
    v, a, j = (np.array(x) for x in (limits.velocity, limits.acceleration, limits.jerk))
    turns = []
    for roots in path.cspl.derivative().roots(extrapolate=False):
        roots = roots[np.isfinite(roots) & (roots > 0.0) & (roots < 1.0)]
        turns.append((roots.min(), roots.max()) if roots.size else (1.0, 0.0))
    first_turn, last_turn = (np.array(t) for t in zip(*turns, strict=True))
    start, end = path(0.0), path(1.0)

    def bound(s: float) -> np.ndarray:
        here = path(s)
        from_start = np.where(s <= first_turn, reach_speed(here - start, a, j), np.inf)
        from_end = np.where(s >= last_turn, reach_speed(end - here, a, j), np.inf)
        # TOPP-RA needs an interval with room in it; a zero bound is met by the start alone
        speed = np.maximum(np.minimum(v, np.minimum(from_start, from_end)), 1e-9)
        return np.column_stack([-speed, speed])

    return bound


def toppra_duration(q: np.ndarray, limits: JointLimits, jerk_ramps: bool = False) -> float:
    """TOPP-RA's least time along the set-points' path `q` (n, 4), at rest at both ends;
    with `jerk_ramps`, each joint's speed also held to what it can reach from rest (module
    docstring). NaN where TOPP-RA finds no timing (some very short strokes)."""
    import toppra.algorithm as algorithm
    import toppra.constraint as constraint

    path = _path(np.asarray(q, float))
    if path is None:
        return 0.0
    a = np.array(limits.acceleration)
    acceleration = constraint.JointAccelerationConstraint(np.column_stack([-a, a]))
    if jerk_ramps:
        velocity = constraint.JointVelocityConstraintVarying(_ramp_limits(path, limits))
        grid = np.unique(np.concatenate([np.linspace(0.0, 1.0, 200), RAMP_GRID,
                                         1.0 - RAMP_GRID]))
    else:
        v = np.array(limits.velocity)
        velocity = constraint.JointVelocityConstraint(np.column_stack([-v, v]))
        grid = None
    instance = algorithm.TOPPRA([velocity, acceleration], path, gridpoints=grid,
                                parametrizer="ParametrizeConstAccel")
    trajectory = instance.compute_trajectory()
    return float(trajectory.duration) if trajectory is not None else float("nan")


@dataclass(frozen=True)
class MotionBound:
    """A motion's lower bound (s) and its terms; NaN where TOPP-RA found no timing. TOPP-RA
    without the ramps never binds where it has the ramps: it is kept to compare."""

    ruckig: float
    toppra: float
    toppra_ramps: float

    @property
    def seconds(self) -> float:
        return float(np.nanmax([self.ruckig, self.toppra, self.toppra_ramps]))

    @property
    def binding(self) -> str:
        """Which term is the bound."""
        terms = {"ruckig": self.ruckig, "toppra": self.toppra, "toppra_ramps": self.toppra_ramps}
        return max(terms, key=lambda name: -np.inf if np.isnan(terms[name]) else terms[name])


def motion_bound(q: np.ndarray, limits: JointLimits) -> MotionBound:
    """The lower bound of a rest-to-rest motion through the set-points `q` (n, 4)."""
    q = np.asarray(q, float)
    return MotionBound(rest_to_rest(limits, q[0], q[-1]), toppra_duration(q, limits),
                       toppra_duration(q, limits, jerk_ramps=True))
