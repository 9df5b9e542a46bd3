"""The servo model: the e-Manual's time-based profile, the loop and motor, and calibration."""

from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.robot.servo_params import FACTORY_P_GAIN, JOINT_P_GAIN, TICK
from tenaci_opt.servo import CommandStream, Profile, ProfileRegisters, ServoParams, simulate
from tenaci_opt.servo.calibrate import ServoLog, fit_servo_model


def sampled(profile, t_end, step=1e-4):
    t = np.arange(profile.t0, t_end, step)
    x, v = zip(*(profile.state(s) for s in t), strict=True)
    return t, np.array(x), np.array(v)


def test_trapezoid_from_rest_spans_the_time_and_accelerates_for_its_time():
    registers = ProfileRegisters(200, 50)
    p = Profile.start(0.0, [0.0], [0.0], [1.0], registers)
    assert registers.shape == "trapezoidal"
    np.testing.assert_allclose(p.state(0.2)[0], [1.0])
    np.testing.assert_allclose(p.state(0.1)[1], [1.0 / 0.15])  # D / (T - t_a)
    np.testing.assert_allclose(p.state(0.025)[1], [0.5 / 0.15])  # halfway up the ramp
    t, x, v = sampled(p, 0.2)
    assert np.abs(np.diff(v[:, 0])).max() <= 133.4 * 1e-4  # continuous: no more than a dt
    np.testing.assert_allclose(np.sum(v[:, 0]) * 1e-4, 1.0, atol=1e-3)  # its area is D


def test_acceleration_time_is_capped_at_half_the_span():
    registers = ProfileRegisters(100, 80)
    assert registers.shape == "triangular" and registers.acceleration_time == 0.05
    p = Profile.start(0.0, [0.0], [0.0], [0.3], registers)
    np.testing.assert_allclose(p.state(0.05)[1], [2 * 0.3 / 0.1])  # peak 2 D / T
    np.testing.assert_allclose(p.state(0.1)[0], [0.3])


def test_rectangular_and_step_profiles():
    rectangular = Profile.start(0.0, [0.0], [0.0], [0.4], ProfileRegisters(100, 0))
    assert ProfileRegisters(100, 0).shape == "rectangular"
    for t in (0.0, 0.03, 0.09):
        x, v = rectangular.state(t)
        np.testing.assert_allclose(v, [4.0])
        np.testing.assert_allclose(x, [4.0 * t])
    step = Profile.start(0.0, [0.0], [0.0], [0.4], ProfileRegisters(0, 50))
    assert ProfileRegisters(0, 50).shape == "step"
    np.testing.assert_allclose(step.state(0.0)[0], [0.4])


def test_a_goal_mid_profile_keeps_the_velocity_continuous():
    registers = ProfileRegisters(120, 40)
    first = Profile.start(0.0, [0.0, 0.0], [0.0, 0.0], [1.0, -0.5], registers)
    x_before, v_before = first.state(0.07)
    second = first.retarget(0.07, [0.2, 0.5], registers)  # one joint turns back
    x_after, v_after = second.state(0.07)
    np.testing.assert_allclose(x_after, x_before)
    np.testing.assert_allclose(v_after, v_before)
    np.testing.assert_allclose(second.state(0.07 + 0.12)[0], [0.2, 0.5])
    t, _, v = sampled(second, 0.19)
    assert np.abs(np.diff(v, axis=0)).max() < 0.1


@pytest.mark.parametrize("span, acceleration", [(-1, 0), (40000, 10), (1.5, 10), (30, True)])
def test_register_values_are_checked(span, acceleration):
    with pytest.raises(InvalidInputError, match="profile register"):
        ProfileRegisters(span, acceleration)


def test_a_ramp_is_followed_with_the_lag_the_model_predicts():
    params = ServoParams()
    registers = ProfileRegisters(30, 10)
    t = np.arange(0.0, 2.0, 0.01)
    speed = 0.5
    stream = CommandStream(t, np.column_stack([speed * t] + [np.zeros_like(t)] * 3), registers)
    response = simulate(stream, params)
    steady = (response.t > 1.0) & (response.t < 1.9)
    lag = speed * response.t[steady] - response.q[steady, 0]
    # the profile, the bus delay and the P loop
    expected = speed * (registers.lag + params.bus_delay() + 1 / params.position_gain)
    np.testing.assert_allclose(lag.mean(), expected, rtol=0.05)


def test_the_motor_saturates_at_its_speed_and_torque():
    params = ServoParams()
    stream = CommandStream(np.array([0.0]), np.array([[2.0, 0.0, 0.0, 0.0]]),
                           ProfileRegisters(0, 0))  # a step: no profile
    response = simulate(stream, params, q0=np.zeros(4), settle=1.5)
    assert np.abs(response.v).max() <= params.max_velocity + 1e-9
    acceleration = np.diff(response.v[:, 0]) / params.step
    assert np.abs(acceleration).max() <= params.max_acceleration * (1 + 1e-9)
    # it rests where the encoder reads the goal's own tick
    assert round(response.q[-1, 0] / TICK) == round(2.0 / TICK)


def test_bus_delay_counts_the_bytes_at_the_baud_rate():
    assert ServoParams(baud_rate=1_000_000, latency=0.0).bus_delay(4) == pytest.approx(34e-5)
    assert ServoParams(baud_rate=115_200, latency=0.001).bus_delay(4) == pytest.approx(
        340 / 115_200 + 0.001)


def test_bad_model_inputs_name_what_is_wrong():
    with pytest.raises(InvalidInputError, match="position_gain"):
        ServoParams(position_gain=-1.0)
    with pytest.raises(InvalidInputError, match=r"t\[2\]"):
        CommandStream(np.array([0.0, 0.1, 0.1]), np.zeros((3, 4)), ProfileRegisters(30, 10))
    stream = CommandStream(np.array([0.0]), np.zeros((1, 4)), ProfileRegisters(30, 10))
    with pytest.raises(InvalidInputError, match="q0"):
        simulate(stream, q0=np.zeros(3))


def excited_log(params: ServoParams, noise: float = 2e-4) -> ServoLog:
    t = np.arange(0.0, 2.0, 0.01)
    goals = np.column_stack([0.5 * np.sin(3 * t), 0.3 * np.sin(5 * t + 1), 0.2 * (t > 0.5),
                             0.4 * np.sin(2 * t)])
    command = CommandStream(t, goals, ProfileRegisters(30, 10))
    response = simulate(command, params, q0=goals[0])
    read = np.arange(0.005, 2.2, 0.01)
    measured = response.at(read) + np.random.default_rng(0).normal(0, noise, (read.size, 4))
    return ServoLog(command, read, measured)


def test_calibration_recovers_known_parameters_from_a_simulated_log():
    truth = ServoParams(position_gain=18.0, velocity_time_constant=0.035, latency=0.004)
    fit = fit_servo_model(excited_log(truth))
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4), 18.0, rtol=0.03)
    np.testing.assert_allclose(fit.params.joint_values("velocity_time_constant", 4), 0.035,
                               rtol=0.05)
    assert fit.params.latency == pytest.approx(0.004, abs=5e-4)
    assert fit.rms_rad < 0.05 * fit.rms_rad_before


def test_calibration_tells_the_joints_apart():
    """Each joint's servo its own: the fit finds each joint's gain and time constant, not one
    value between them."""
    truth = ServoParams(position_gain=(15.0, 30.0, 20.0, 26.0),
                        velocity_time_constant=(0.02, 0.035, 0.03, 0.015), latency=0.003,
                        backlash=0.006)
    fit = fit_servo_model(excited_log(truth))
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4),
                               truth.joint_values("position_gain", 4), rtol=0.03)
    np.testing.assert_allclose(fit.params.joint_values("velocity_time_constant", 4),
                               truth.joint_values("velocity_time_constant", 4), rtol=0.08)
    assert fit.params.backlash == pytest.approx(0.006, abs=0.0015)
    assert fit.rms_rad < 0.05 * fit.rms_rad_before
    # each joint explained alike: the residual of each is the readings' noise (0.2 mrad)
    assert len(fit.rms_rad_per_joint) == 4 and max(fit.rms_rad_per_joint) < 0.0005
    assert fit.rms_rad == pytest.approx(np.sqrt(np.mean(np.square(fit.rms_rad_per_joint))))


def test_a_joint_that_stood_keeps_its_own_values():
    """A log in which joint 1 never moved says nothing of its gain or time constant: they
    keep their starting values, and the fit says which joint stood."""
    truth = ServoParams(position_gain=(15.0, 30.0, 20.0, 26.0), latency=0.003)
    log = excited_log(truth)
    goals = log.command.goals.copy()
    goals[:, 0] = 0.1
    command = CommandStream(log.command.t, goals, log.command.registers)
    response = simulate(command, truth, q0=goals[0])
    still = ServoLog(command, log.measured_t, response.at(log.measured_t))
    start = ServoParams(position_gain=22.1)
    fit = fit_servo_model(still, start)
    assert fit.stood == (1,)
    assert fit.params.joint_values("position_gain", 4)[0] == 22.1
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4)[1:],
                               (30.0, 20.0, 26.0), rtol=0.03)


def test_a_log_run_at_another_p_gain_is_fitted_at_its_own_and_converted():
    """The same servos logged at the factory's P gain: the fit gives their gains at the
    executor's, which is what the robot file holds."""
    ours = 30.0
    ran = ServoParams(position_gain=ours * FACTORY_P_GAIN / JOINT_P_GAIN, latency=0.003)
    log = replace(excited_log(ran), p_gain=FACTORY_P_GAIN)
    fit = fit_servo_model(log)
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4), ours, rtol=0.03)
    with pytest.raises(InvalidInputError, match="p_gain"):
        replace(log, p_gain=0)


def test_a_log_with_missing_joints_or_unordered_times_is_refused():
    log = excited_log(ServoParams())
    with pytest.raises(InvalidInputError, match="a column per joint"):
        ServoLog(log.command, log.measured_t, log.measured[:, :3])
    shuffled = log.measured_t.copy()
    shuffled[[3, 4]] = shuffled[[4, 3]]
    with pytest.raises(InvalidInputError, match="must increase"):
        ServoLog(log.command, shuffled, log.measured)
