"""Seeds for the motion NLP: a joint path on the IK branch that stays continuous along the
motion (each sample's branch nearest the previous sample), timed like `baseline-scaled`."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ...plans.interpolation import evenly_timed_spline
from ...robot.arm import Arm
from .motions import Motion
from .transcription import H_MIN, interval_bound

# rad a joint may turn between two samples of a phase's IK path: more is a branch flipping
# (the TCP passing over the base turns joint 1 by pi in one sample), which the solver spends
# its first iterations undoing; the straight joint line seeds such a phase instead (measured
# on the tasks: 5630 -> 5038 iterations, the same plans)
JUMP = 1.0


def _continuous_ik(arm: Arm, poses: np.ndarray, q_from: np.ndarray, q_to: np.ndarray):
    """IK along poses (n, 4), each sample nearest the one before; a straight joint-space line
    between q_from and q_to where some sample has no valid branch, or jumps to another."""
    path = []
    previous = q_from
    for pose in poses:
        choice = arm.ik_nearest(pose, previous)
        if not bool(choice.valid) or np.abs(choice.q - previous).max() > JUMP:
            return np.linspace(q_from, q_to, len(poses))
        path.append(choice.q)
        previous = choice.q
    return np.array(path)


def seed_path(arm: Arm, motion: Motion, waypoints, q_start: np.ndarray,
              q_end: np.ndarray) -> np.ndarray:
    """(knots, 4) seed configurations, phase by phase, from q_start to q_end."""
    vias = [w.pose for w in waypoints[motion.start + 1:motion.end]]
    pieces = []
    q_phase_start = q_start
    for index, phase in enumerate(motion.phases):
        last = index == len(motion.phases) - 1
        if phase.kind == "free":
            knots = np.stack([phase.start_pose, *vias, phase.end_pose])
            poses = evenly_timed_spline(knots, 1.0, "clamped")(np.linspace(0, 1,
                                                                           phase.intervals + 1))
        else:
            poses = np.linspace(phase.start_pose, phase.end_pose, phase.intervals + 1)
        q_target = q_end if last else arm.ik_nearest(phase.end_pose, q_phase_start).q
        if not np.all(np.isfinite(q_target)):
            q_target = q_end
        q = _continuous_ik(arm, poses, q_phase_start, q_target)
        q[0] = q_phase_start
        if last:
            q[-1] = q_end
        pieces.append(q if index == 0 else q[1:])
        q_phase_start = q[-1]
    return np.concatenate(pieces)


def seed_durations(motion: Motion, path: np.ndarray, total: float) -> np.ndarray:
    """Interval duration per phase: the total split by each phase's share of joint travel."""
    lengths, knot = [], 0
    for phase in motion.phases:
        segment = path[knot:knot + phase.intervals + 1]
        lengths.append(float(np.abs(np.diff(segment, axis=0)).sum()) + 1e-3)
        knot += phase.intervals
    shares = np.array(lengths) / sum(lengths)
    counts = np.array([p.intervals for p in motion.phases])
    return np.clip(total * shares / counts, H_MIN,
                   [interval_bound(p.kind) for p in motion.phases])


def seed_derivatives(path: np.ndarray, h_per_interval: np.ndarray):
    """Velocity and acceleration at the knots and jerk per interval of the clamped cubic
    spline through the path: a spline is piecewise-constant jerk, so the seed meets the NLP's
    integration exactly everywhere but in the accelerations at the two ends (set to rest)."""
    times = np.concatenate([[0.0], np.cumsum(h_per_interval)])
    spline = CubicSpline(times, path, bc_type="clamped", axis=0)
    v, a = spline(times, 1), spline(times, 2)
    j = spline(times[:-1] + h_per_interval / 2, 3)
    v[0] = v[-1] = 0
    a[0] = a[-1] = 0
    return v, a, j


def within_limits(path: np.ndarray, h_per_interval: np.ndarray, velocity: np.ndarray,
                  acceleration: np.ndarray, jerk: np.ndarray) -> np.ndarray:
    """The interval durations stretched, all by one factor, until the seed's spline keeps the
    velocity, acceleration and jerk bounds (per joint): a seed whose jerk the bounds clip
    no longer meets its own dynamics, and the solver spends its first iterations mending that."""
    v, a, j = seed_derivatives(path, h_per_interval)
    # a spline slowed by a factor c has velocity / c, acceleration / c^2, jerk / c^3
    factor = max(1.0, float(np.max(np.abs(v) / velocity)),
                 float(np.max(np.abs(a) / acceleration)) ** 0.5,
                 float(np.max(np.abs(j) / jerk)) ** (1 / 3))
    return h_per_interval * factor
