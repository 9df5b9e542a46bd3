"""The cheap time estimate that ranks candidates: ruckig's time-optimal rest-to-rest motion
between two configurations under the arm's velocity, acceleration and jerk limits (what the
optimiser approaches when nothing is in the way)."""

from __future__ import annotations

from ruckig import InputParameter, Ruckig, Trajectory

from ..limits import JointLimits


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
