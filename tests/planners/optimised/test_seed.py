"""The motion NLP's seed: a spline through the seed path, timed so that it keeps the bounds."""

import numpy as np

from tenaci_opt import Arm
from tenaci_opt.planners.optimised.seed import _continuous_ik, seed_derivatives, within_limits


def _bounds():
    limits = Arm.default().limits
    return (np.array(limits.velocity), np.array(limits.acceleration), np.array(limits.jerk))


def test_a_seed_too_fast_for_the_jerk_bound_is_slowed_until_it_keeps_every_bound():
    path = np.linspace([0.0, -0.5, 0.3, 0.2], [1.2, 0.4, -0.6, 1.0], 17)
    path[5:12] += np.array([0.1, -0.2, 0.15, 0.05])  # a bend in the middle
    h = np.full(16, 0.02)  # 0.32 s for 1.2 rad: far beyond the jerk bound
    velocity, acceleration, jerk = _bounds()
    slower = within_limits(path, h, velocity, acceleration, jerk)
    assert slower[0] > h[0] and np.allclose(slower / h, slower[0] / h[0])  # one factor
    v, a, j = seed_derivatives(path, slower)
    ratios = [np.max(np.abs(v) / velocity), np.max(np.abs(a) / acceleration),
              np.max(np.abs(j) / jerk)]
    assert max(ratios) <= 1 + 1e-9
    assert max(ratios) > 0.999  # no slower than the tightest bound needs


def test_a_seed_within_the_bounds_keeps_its_timing():
    path = np.linspace([0.0, 0.0, 0.0, 0.0], [0.1, -0.1, 0.05, 0.0], 9)
    h = np.full(8, 0.5)
    np.testing.assert_array_equal(within_limits(path, h, *_bounds()), h)


def test_an_ik_path_that_flips_its_branch_is_seeded_by_the_straight_joint_line():
    arm = Arm.default()

    def line(y):  # the TCP along x, 0.2 m up and pitched slightly up, y off the base's axis
        return np.column_stack([np.linspace(0.1, -0.1, 9), np.full(9, y), np.full(9, 0.2),
                                np.full(9, -0.2)])

    def ends(poses):
        q_from = arm.ik_first_valid(poses[0]).q
        return q_from, arm.ik_nearest(poses[-1], q_from).q

    over = line(0.0)  # straight over the base: joint 1 turns by pi where it passes the axis
    assert all(bool(arm.ik_first_valid(pose).valid) for pose in over)
    q_from, q_to = ends(over)
    np.testing.assert_allclose(_continuous_ik(arm, over, q_from, q_to),
                               np.linspace(q_from, q_to, 9))
    beside = line(0.15)  # 15 cm to the side: the same branch all along, the IK's own path
    q_from, q_to = ends(beside)
    along = _continuous_ik(arm, beside, q_from, q_to)
    assert np.abs(np.diff(along, axis=0)).max() <= 1.0
    np.testing.assert_allclose(along[4], arm.ik_nearest(beside[4], along[3]).q)
    assert not np.allclose(along, np.linspace(q_from, q_to, 9))
