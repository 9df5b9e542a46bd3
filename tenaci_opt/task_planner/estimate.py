"""The cheap time estimates that rank candidates.

`rest_to_rest` ranks clear candidates: ruckig's time-optimal rest-to-rest motion between two
stops under the arm's velocity, acceleration and jerk limits. The optimiser's motions, legs
and all, come within a few tenths of it (benchmarks/RESULTS.md). `travel_bound` orders
candidates before they are checked: a per-joint bound of the same motion, for whole arrays
at once.
"""

from __future__ import annotations

import numpy as np
from ruckig import InputParameter, Ruckig, Trajectory

from ..robot.limits import JointLimits


def rest_to_rest(limits: JointLimits, q0, q1) -> float:
    """Seconds of ruckig's fastest rest-to-rest motion from q0 to q1 (each (4,))."""
    given = InputParameter(4)
    given.current_position = [float(v) for v in q0]
    given.target_position = [float(v) for v in q1]
    given.max_velocity = list(limits.velocity)
    given.max_acceleration = list(limits.acceleration)
    given.max_jerk = list(limits.jerk)
    trajectory = Trajectory(4)
    Ruckig(4).calculate(given, trajectory)
    return float(trajectory.duration)


def travel_bound(limits: JointLimits, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """(...,) the slowest joint's time-optimal rest-to-rest time from q0 to q1 (..., 4),
    each joint taken alone with its velocity, acceleration and jerk limit: a lower bound of
    ruckig's time (0.78-1.0 of it on random motions), for ordering only."""
    distance = np.abs(np.asarray(q1) - np.asarray(q0))
    v, a, j = (np.asarray(x, float) for x in (limits.velocity, limits.acceleration,
                                              limits.jerk))
    per_joint = np.maximum.reduce([distance / v, 2 * np.sqrt(distance / a),
                                   np.cbrt(32 * distance / j)])
    return per_joint.max(axis=-1)
