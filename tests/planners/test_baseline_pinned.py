"""The baseline pinned to docs/baseline.md on the reference team's demo-day layout."""

import math

import numpy as np
import pytest

from tenaci_opt.planners.staging import trajectory_groups
from tenaci_opt.plans.interpolation import evenly_timed_spline, rest_to_rest_cubic
from tenaci_opt.plans.waypoint import Role
from tenaci_opt.program.reach import is_valid, radial_offset
from tenaci_opt.robot.arm import HOME_POSE

from ..conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
TASK_2B = REPO / "tasks" / "2b-demo-day.toml"
TASK_2C = REPO / "tasks" / "2c-demo-day.toml"
MOVE = ["above_start", "grip", "lift", "above_finish", "place", "retreat"]


def by_name(waypoints, name, nth=0):
    return [w for w in waypoints if w.name == name][nth]


def test_2a_waypoints_in_order(planned, arm):
    waypoints = planned(TASK_2A).program.waypoints
    expected = ["start"]
    for cube in (1, 2, 3):
        for step in MOVE:
            if step in ("above_finish",) or (step == "above_start" and cube > 1):
                expected.append(f"bounce before cube {cube} {step}")
            expected.append(f"cube {cube} {step}")
    assert [w.name for w in waypoints] == expected
    start = waypoints[0]
    assert start.pose.tolist() == list(HOME_POSE) and start.gripper == arm.gripper.opening("open")
    cube2 = [w for w in waypoints if w.name.startswith("cube 2")]
    assert [w.time for w in cube2] == [0.75, 0.12, 0.12, 0.75, 0.12, 0.12]
    assert [w.z for w in cube2] == pytest.approx([0.070, 0.037, 0.070, 0.070, 0.037, 0.070])
    hold, open_ = arm.gripper.opening("hold_cube"), arm.gripper.opening("open")
    assert [w.gripper for w in cube2] == [open_, hold, hold, hold, open_, open_]
    assert [w.role for w in cube2] == [Role.VIA, Role.STOP, Role.VIA, Role.VIA, Role.STOP,
                                       Role.VIA]


def test_2a_first_move_times_are_the_references(planned):
    cube1 = [w for w in planned(TASK_2A).program.waypoints if w.name.startswith("cube 1")]
    # above start 0.3 s (no bounce from home: the bounce pass runs before the start is added)
    assert [w.time for w in cube1] == [0.3, 0.12, 0.12, 0.75, 0.12, 0.12]


def test_orientation_search_raises_pitch_in_hundredths(planned, arm):
    waypoints = planned(TASK_2A).program.waypoints
    for name in ("cube 1 above_start", "cube 1 grip", "cube 1 lift"):
        w = by_name(waypoints, name)
        steps = (w.pitch + math.pi / 2) / 0.01
        assert steps > 1 and steps == pytest.approx(round(steps), abs=1e-9)
        assert is_valid(arm, w.pose)
        assert not is_valid(arm, w.pose - [0, 0, 0, 0.01])
    # a cube that can be reached facing down keeps -pi/2
    assert by_name(waypoints, "cube 2 grip").pitch == pytest.approx(-math.pi / 2)


def test_avoidance_bounce(planned, arm):
    waypoints = planned(TASK_2A).program.waypoints
    lift = by_name(waypoints, "cube 1 lift")
    bounce = by_name(waypoints, "bounce before cube 1 above_finish")
    after = by_name(waypoints, "cube 1 above_finish")
    q = arm.ik_first_valid((lift.pose + after.pose) / 2).q
    q[1] -= math.pi / 6
    np.testing.assert_allclose(bounce.pose[:3], arm.pose(q)[:3], atol=1e-12)
    assert bounce.group_to_previous and bounce.time == 0.0 and bounce.role is Role.VIA
    assert after.group_to_previous and after.time == 0.75
    # consecutive waypoints closer than 0.15 m get none
    grip = by_name(waypoints, "cube 1 grip")
    assert waypoints[waypoints.index(grip) + 1].name == "cube 1 lift"


def test_natural_spline_stage_through_the_bounce(planned, arm):
    plan = planned(TASK_2A).plan
    waypoints = plan.waypoints
    first, last = next((a, b) for a, b in trajectory_groups(waypoints) if b - a == 2)
    stage = next(s for s in plan.stages if s.waypoint == last)
    assert stage.interpolation == "task"
    knots = np.stack([w.pose for w in waypoints[first:last + 1]])
    curve = evenly_timed_spline(knots, waypoints[last].time, "natural")
    np.testing.assert_allclose(arm.pose(stage.q), curve(stage.t), atol=1e-9)
    np.testing.assert_allclose(stage.t, np.arange(16) * 0.05)  # 0.75 s at 0.05 s


def test_direct_stage_is_a_rest_to_rest_cubic(planned, arm):
    plan = planned(TASK_2A).plan
    grip_index = [w.name for w in plan.waypoints].index("cube 2 grip")
    stage = next(s for s in plan.stages if s.waypoint == grip_index)
    cubic = rest_to_rest_cubic(plan.waypoints[grip_index - 1].pose,
                               plan.waypoints[grip_index].pose, 0.12)
    np.testing.assert_allclose(arm.pose(stage.q), cubic(stage.t), atol=1e-9)
    np.testing.assert_allclose(stage.t, [0.0, 0.05, 0.10])  # the end is not a sample


def test_rotations_and_their_offsets(planned, arm):
    waypoints = planned(TASK_2B).program.waypoints
    # cube 1, red back: one pick-straight/place-down
    names = [w.name for w in waypoints if w.name.startswith("cube 1")]
    assert names == [f"cube 1 rotate {s}" for s in ("above_start", "grip", "lift", "bounce",
                                                    "above_finish", "place", "retreat")]
    grip, lift = by_name(waypoints, "cube 1 rotate grip"), by_name(waypoints, "cube 1 rotate lift")
    assert grip.pitch == 0.0 and grip.z == pytest.approx(0.029)
    towards_base = np.array([grip.x, grip.y]) - [lift.x, lift.y]
    assert np.linalg.norm(towards_base) == pytest.approx(0.018)
    assert np.dot(towards_base, [grip.x, grip.y]) > 0  # the lift moved towards the base
    place = by_name(waypoints, "cube 1 rotate place")
    away = np.array([place.x, place.y]) - [0.175, 0.175]
    assert np.linalg.norm(away) == pytest.approx(0.007) and np.dot(away, [1, 1]) > 0
    # cube 2, red down: two pick-down/place-straight in place; cube 3, red front: one
    assert sum(w.name == "cube 2 rotate bounce" for w in waypoints) == 2
    assert sum(w.name == "cube 3 rotate bounce" for w in waypoints) == 1
    place3 = by_name(waypoints, "cube 3 rotate place")
    assert (place3.x, place3.y) == pytest.approx((-0.175 + 0.018, 0.0), abs=1e-12)


def test_rotation_bounce_is_q2_lowered_from_the_above_finish(planned, arm):
    waypoints = planned(TASK_2B).program.waypoints
    for cube, lift in ((1, math.pi / 3), (3, math.pi / 6)):
        bounce = by_name(waypoints, f"cube {cube} rotate bounce")
        target = by_name(waypoints, f"cube {cube} rotate above_finish")
        q = arm.ik_one(target.pose)
        q[1] = max(q[1] - lift, arm.limits.lower[1])
        np.testing.assert_allclose(bounce.pose[:3], arm.pose(q)[:3], atol=1e-12)
        assert bounce.group_to_previous and target.group_to_previous
        assert target.time == 0.62


def test_radial_offset_keeps_the_references_quirk(arm):
    # forward reach: towards the base; with y < 0 the y change is still -|d cos q1|
    x, y = radial_offset(arm, 0.1, 0.1, 0.02)
    assert math.hypot(x, y) == pytest.approx(math.hypot(0.1, 0.1) - 0.02)
    x, y = radial_offset(arm, 0.1, -0.1, 0.02)
    assert y < -0.1 and x < 0.1


def test_stack_rises_by_0024_per_cube(planned):
    waypoints = planned(TASK_2C).program.waypoints
    place3 = by_name(waypoints, "cube 3 place")
    assert place3.z == pytest.approx(0.037 + 2 * 0.024)
    assert (place3.x, place3.y) == pytest.approx((0.15, 0.0))
    # cube 1 (red back) rotates in place, then onto the stack; cube 2 (down) once, onto it
    assert sum(w.name == "cube 1 rotate place" for w in waypoints) == 2
    assert sum(w.name == "cube 2 rotate place" for w in waypoints) == 1


def test_joint_space_fallback_in_the_stack_plan(planned, arm):
    plan = planned(TASK_2C).plan
    joint = [s for s in plan.stages if s.interpolation == "joint"]
    assert joint, "the demo-day stack has a trajectory with no task-space solution"
    stage = joint[0]
    first, last = next((a, b) for a, b in trajectory_groups(plan.waypoints) if b == stage.waypoint)
    knots = plan.waypoints[first:last + 1]
    q_knots = np.stack([arm.ik_one(k.pose) for k in knots])
    ends = "natural" if knots[-1].group_to_previous else "clamped"
    curve = evenly_timed_spline(q_knots, knots[-1].time, ends)
    np.testing.assert_allclose(stage.q, curve(stage.t), atol=1e-12)


def test_bounce_option_off_removes_the_avoidance_bounces(planned):
    waypoints = planned(REPO / "tasks" / "2c-demo-day-no-bounce.toml").program.waypoints
    assert not any(w.name.startswith("bounce before") for w in waypoints)

