import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError, UnreachableError
from tenaci_opt.planners.staging import trajectory_groups, waypoints_to_stages
from tenaci_opt.plans.interpolation import evenly_timed_spline, rest_to_rest_cubic
from tenaci_opt.plans.waypoint import Waypoint
from tenaci_opt.robot.arm import HOME_POSE

OPEN, HOLD = 0.007, -0.009
DOWN = -np.pi / 2


def hand_checked_list():
    """Start pose; a direct move; a grouped pair (one natural spline); a move straight
    across the base that has no task-space solution at some sample (joint-space fallback)."""
    return [
        Waypoint.at(HOME_POSE, OPEN, name="start"),
        Waypoint.at((0.2, 0.0, 0.05, -1.0), OPEN, time=0.3, name="right"),
        Waypoint.at((0.15, 0.1, 0.1, -1.0), OPEN, time=0.0, group_to_previous=True, name="via"),
        Waypoint.at((0.2, 0.0, 0.03, -1.0), HOLD, time=0.5, group_to_previous=True, name="low"),
        Waypoint.at((-0.2, 0.0, 0.03, -1.0), OPEN, time=1.0, name="across"),
    ]


def test_grouping():
    assert trajectory_groups(hand_checked_list()) == [(0, 1), (1, 3), (3, 4)]


def test_hand_checked_list(arm):
    waypoints = hand_checked_list()
    stages = waypoints_to_stages(arm, waypoints, period=0.05)
    assert [s.interpolation for s in stages] == ["task", "task", "joint"]
    assert [s.name for s in stages] == ["right", "low", "across"]
    assert [s.gripper for s in stages] == [OPEN, HOLD, OPEN]
    assert [len(s.t) for s in stages] == [7, 11, 21]

    # Stage 1: the rest-to-rest task-space cubic, through IK.
    cubic = rest_to_rest_cubic(waypoints[0].pose, waypoints[1].pose, 0.3)
    np.testing.assert_allclose(arm.pose(stages[0].q), cubic(stages[0].t), atol=1e-9)

    # Stage 2: one natural spline through three knots spaced 0.25 s apart.
    knots = np.stack([w.pose for w in waypoints[1:4]])
    curve = evenly_timed_spline(knots, 0.5, "natural")
    np.testing.assert_allclose(arm.pose(stages[1].q), curve(stages[1].t), atol=1e-9)
    np.testing.assert_allclose(arm.pose(stages[1].q[5]), waypoints[2].pose, atol=1e-9)

    # Stage 3: the task-space line passes through the base column, so it is redone as a
    # joint-space cubic between the end configurations (first valid branches).
    assert not arm.ik_first_valid(
        rest_to_rest_cubic(waypoints[3].pose, waypoints[4].pose, 1.0)(stages[2].t)
    ).valid.all()
    q_start = arm.ik_one(waypoints[3].pose)
    q_end = arm.ik_one(waypoints[4].pose)
    np.testing.assert_allclose(stages[2].q[0], q_start, atol=1e-12)
    np.testing.assert_allclose(stages[2].q[-1], q_end, atol=1e-12)
    joint_cubic = rest_to_rest_cubic(q_start, q_end, 1.0)
    np.testing.assert_allclose(stages[2].q, joint_cubic(stages[2].t), atol=1e-12)


def test_stages_never_leave_the_joint_limits(arm):
    for stage in waypoints_to_stages(arm, hand_checked_list()):
        assert arm.within_limits(stage.q).all()


def test_unreachable_end_names_the_waypoint(arm):
    waypoints = [
        Waypoint.at(HOME_POSE, OPEN, name="start"),
        Waypoint.at((0.0, 0.5, 0.05, 0.0), OPEN, time=0.5, name="too far"),
    ]
    with pytest.raises(UnreachableError, match="waypoint 'too far'.*out of reach"):
        waypoints_to_stages(arm, waypoints)


def test_zero_time_trajectory_is_refused(arm):
    waypoints = [
        Waypoint.at(HOME_POSE, OPEN),
        Waypoint.at((0.0, 0.2, 0.1, 0.0), OPEN, time=0.0, name="instant"),
    ]
    with pytest.raises(InvalidInputError, match="waypoint 'instant'.*time > 0"):
        waypoints_to_stages(arm, waypoints)


def test_a_single_waypoint_is_not_a_plan(arm):
    with pytest.raises(InvalidInputError, match="at least two waypoints"):
        waypoints_to_stages(arm, [Waypoint.at(HOME_POSE, OPEN)])
