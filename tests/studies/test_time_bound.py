"""The lower bound of a motion's time: each term one that no trajectory within the limits
can beat."""

import numpy as np
import pytest

from tenaci_opt.studies import (
    motion_bound,
    reach_speed,
    toppra_duration,
)
from tenaci_opt.task_planner import rest_to_rest

from ..conftest import TASKS

ACCELERATION, JERK = 30.0, 600.0


def _run(jerks: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Distance and speed after each step of a piecewise-constant jerk from rest."""
    a = v = x = 0.0
    distances, speeds = [], []
    for j in jerks:
        x += v * step + a * step ** 2 / 2 + j * step ** 3 / 6
        v += a * step + j * step ** 2 / 2
        a += j * step
        distances.append(x)
        speeds.append(v)
    return np.array(distances), np.array(speeds)


def test_the_most_jerk_then_the_most_acceleration_reaches_the_speed_reach_speed_gives():
    step = 1e-4
    ramp = int(round(ACCELERATION / JERK / step))
    jerks = np.concatenate([np.full(ramp, JERK), np.zeros(2000)])
    distances, speeds = _run(jerks, step)
    assert speeds == pytest.approx(reach_speed(distances, ACCELERATION, JERK), rel=1e-9)


def test_no_jerk_profile_within_the_bounds_moves_faster_than_reach_speed():
    rng = np.random.default_rng(0)
    step = 1e-3
    checked = 0
    for _ in range(200):
        jerks = rng.uniform(-JERK, JERK, 300)
        a, kept = 0.0, []
        for j in jerks:  # held to the acceleration bound, and to moving one way
            j = float(np.clip(j, (-ACCELERATION - a) / step, (ACCELERATION - a) / step))
            kept.append(j)
            a += j * step
        distances, speeds = _run(np.array(kept), step)
        moving_on = np.minimum.accumulate(speeds >= 0)
        checked += moving_on.sum()
        assert np.all(speeds[moving_on] <= reach_speed(distances[moving_on], ACCELERATION,
                                                       JERK) + 1e-12)
    assert checked > 5000  # profiles moving one way long enough to say something


def test_on_a_straight_joint_path_the_ramped_bound_lies_between_toppra_and_ruckig(arm):
    limits = arm.limits
    for distance in (0.01, 0.1, 0.5, 2.0):
        q = np.zeros((40, 4))
        q[:, 0] = np.linspace(0.0, distance, 40)
        q[:, 2] = np.linspace(0.0, -distance / 3, 40)
        ramped = toppra_duration(q, limits, jerk_ramps=True)
        # on a straight path ruckig's optimum is a trajectory along it: no bound exceeds it
        assert ramped <= rest_to_rest(limits, q[0], q[-1]) * (1 + 1e-3)
        assert ramped > toppra_duration(q, limits)


def test_the_ramps_count_for_less_the_longer_the_motion(arm):
    def share(distance):
        q = np.zeros((40, 4))
        q[:, 1] = np.linspace(0.0, distance, 40)
        return toppra_duration(q, arm.limits, jerk_ramps=True) / toppra_duration(q,
                                                                                  arm.limits)
    assert share(0.02) > share(0.2) > share(2.0) > 1.0


def test_no_optimised_motion_is_faster_than_its_bound(planned, arm):
    plan = planned(next(p for p in TASKS if p.stem == "2a-demo-day"), "optimised").plan
    motions = [s for s in plan.stages if s.interpolation == "optimised"
               and np.ptp(s.q, axis=0).max() > 1e-6]
    assert motions
    for stage in motions:
        bound = motion_bound(stage.q, arm.limits)
        assert stage.duration >= bound.seconds
        assert bound.toppra_ramps >= bound.toppra
