"""The ruckig stream: within every limit at every cycle, from anywhere, and braking."""

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.plans.trajectory import PlanTrajectory
from tenaci_opt.servo import ProfileRegisters
from tenaci_opt.servo.streaming import StreamSettings, braking_stream, reference_stream, stream_plan

from ..conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"


def within_limits(streamed, limits, slack=1e-9):
    for values, bound in ((streamed.velocity, limits.velocity),
                          (streamed.acceleration, limits.acceleration),
                          (streamed.jerk, limits.jerk)):
        assert (np.abs(values) <= np.array(bound) * (1 + slack) + slack).all()
    # and the positions sent are those states, cycle after cycle
    period = np.diff(streamed.command.t)
    velocity = np.diff(streamed.command.goals, axis=0) / period[:, None]
    assert (np.abs(velocity) <= np.array(limits.velocity) + 1e-9).all()


def test_the_stream_of_an_optimised_plan_follows_it_within_the_limits(planned, arm):
    plan = planned(TASK_2A, "optimised").plan
    settings = StreamSettings()
    streamed = stream_plan(plan, arm.limits, settings)
    within_limits(streamed, arm.limits)
    trajectory = PlanTrajectory.of(plan)
    t = streamed.command.t
    # held one cycle at the start (the B-spline's first state at rest there), then at each
    # gripper command
    assert streamed.holds[0] == (0.0, pytest.approx(settings.period))
    np.testing.assert_allclose([t for t, _ in streamed.holds[1:]],
                               [command.t for command in trajectory.gripper], atol=1e-12)
    assert trajectory.gripper
    # the goals are where the plan is, on the stream's clock
    plan_t = np.linspace(0.0, trajectory.duration, 400)
    sent = streamed.command.t
    at = streamed.command_time(plan_t)
    goals = np.column_stack([np.interp(at, sent, streamed.command.goals[:, j]) for j in range(4)])
    # Within a mrad: the stream follows a B-spline of the plan's positions, a P^2 / 6 x the
    # acceleration off them (0.5 mrad at 30 rad/s^2), reaching each of its states in one
    # cycle: it starts at rest on the plan's start, and the optimised set-points lie on the
    # stream's 10 ms grid (16 mrad at worst before, 4.6 rms, where it started off the
    # B-spline's first state and the stages' set-points off the grid)
    error = np.abs(goals - trajectory.state(plan_t)[0])
    assert error.max() < 0.001 and np.sqrt(np.mean(error**2)) < 0.0005
    assert streamed.gripper and all(g.t <= t[-1] for g in streamed.gripper)
    np.testing.assert_allclose(streamed.velocity[-1], 0.0, atol=1e-9)  # ends at rest


def test_a_plan_that_breaks_the_limits_is_streamed_within_them(planned, arm):
    reference = planned(TASK_2A, "baseline").plan  # the reference's times: 3-15x too fast
    within_limits(stream_plan(reference, arm.limits), arm.limits)


def test_from_somewhere_else_the_stream_first_goes_to_the_plan(planned, arm):
    plan = planned(TASK_2A, "optimised").plan
    measured_q = np.array([0.4, -0.6, 0.3, 0.5])
    measured_v = np.array([0.5, 0.0, -0.8, 0.0])
    streamed = stream_plan(plan, arm.limits, q_measured=measured_q, v_measured=measured_v)
    within_limits(streamed, arm.limits)
    first = streamed.command.goals[0]
    assert np.abs(first - measured_q).max() < 4.8 * 0.01 + 1e-9  # one cycle from there
    assert streamed.plan_start > 0
    start = PlanTrajectory.of(plan).state(0.0)[0][0]
    k = int(round(streamed.plan_start / 0.01)) - 1
    np.testing.assert_allclose(streamed.command.goals[k], start, atol=1e-6)
    np.testing.assert_allclose(streamed.velocity[k], 0.0, atol=1e-6)


def test_braking_stops_within_the_limits(arm):
    v = np.array([4.0, -3.0, 2.0, 4.5])
    a = np.array([20.0, 0.0, -25.0, 10.0])
    braked = braking_stream(arm.limits, np.zeros(4), v, a)
    within_limits(braked, arm.limits)
    np.testing.assert_allclose(braked.velocity[-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(braked.acceleration[-1], 0.0, atol=1e-9)
    # about as fast as the limits allow: v / a_max + a_max / j_max, plus the initial push
    assert braked.command.t[-1] <= 4.5 / 30 + 30 / 600 + 10 / 600 + 0.2


def test_the_reference_stream_writes_every_set_point(planned):
    plan = planned(TASK_2A, "baseline").plan
    stream = reference_stream(plan)
    assert stream.registers == ProfileRegisters(200, 50)
    assert stream.t[-1] == pytest.approx(plan.duration)
    assert len(stream.t) == sum(len(s.t) for s in plan.stages) - sum(
        1 for s in plan.stages[1:] if s.t[0] == 0)


def test_a_period_the_profile_cannot_serve_is_refused():
    with pytest.raises(InvalidInputError, match="span of at least 40 ms"):
        StreamSettings(period=0.04, registers=ProfileRegisters(30, 10))
    with pytest.raises(InvalidInputError, match="allowed 0.001 to 0.5 s"):
        StreamSettings(period=0.0)
