"""The servo model's physics: the loop's stiffness under a load, the torque-speed line and the
supply, backlash, the encoder's ticks, parameters per joint, the arm's gravity and the pen's
drag, the coursework's stream, the band and compensation."""

from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError, RobotFileError
from tenaci_opt.robot.collision_bodies import body_frames
from tenaci_opt.robot.robot_file import load_servo_model
from tenaci_opt.robot.servo_params import FACTORY_P_GAIN, JOINT_P_GAIN, TICK, loop_gain
from tenaci_opt.servo import CommandStream, ProfileRegisters, ServoParams, simulate
from tenaci_opt.servo.band import RANGES, band_params
from tenaci_opt.servo.calibrate import fit_servo_model
from tenaci_opt.servo.compensation import compensated, plan_compensated
from tenaci_opt.servo.coursework_stream import coursework_stream, write_round_trip
from tenaci_opt.servo.loads import (
    GRAVITY,
    INKS,
    LINK_MASSES,
    LoadTimeline,
    joint_loads,
    pen_friction,
)
from tenaci_opt.servo.streaming import StreamSettings, stream_plan
from tenaci_opt.servo.tracking import pen_tip_in_link5
from tenaci_opt.studies import coursework_band

from ..conftest import REPO
from .test_servo import excited_log

STEP = ProfileRegisters(0, 0)


def held(goal, params, load=None, settle=2.0):
    """The joints after `settle` s at one goal, from rest there, under a constant load."""
    stream = CommandStream(np.array([0.0]), np.array([goal], float), ProfileRegisters(30, 10))
    loads = None if load is None else LoadTimeline(np.array([0.0, 10.0]),
                                                   np.array([load, load], float))
    return simulate(stream, params, settle=settle, loads=loads)


def test_a_load_deflects_a_joint_by_torque_over_the_loops_stiffness():
    load = [0.0, 0.4, -0.3, 0.1]
    sags = {}
    for p_gain in (FACTORY_P_GAIN, JOINT_P_GAIN):
        params = ServoParams(position_gain=loop_gain(p_gain), quantise=0, backlash=0.0)
        response = held([0.0, 0.5, -0.5, 0.2], params, load)
        sags[p_gain] = response.q[-1] - [0.0, 0.5, -0.5, 0.2]
        # the P loop's duty per rad of error, times the stall torque (docs/servo-model.md)
        stiffness = loop_gain(p_gain) / 4.8 * 4.1
        np.testing.assert_allclose(sags[p_gain], np.array(load) / stiffness, rtol=0.01,
                                   atol=1e-9)
    # gravity's share on joint 2: over ten ticks at the factory's gain, 800/1280 of it at ours
    assert abs(sags[FACTORY_P_GAIN][1]) / TICK > 10
    np.testing.assert_allclose(sags[JOINT_P_GAIN], sags[FACTORY_P_GAIN] * 800 / 1280,
                               rtol=0.01, atol=1e-9)


def test_the_supply_and_the_load_slow_the_motor_on_its_torque_speed_line():
    def top_speed(against=0.0, **fields):
        params = ServoParams(quantise=0, backlash=0.0, **fields)
        stream = CommandStream(np.array([0.0]), np.array([[3.0, 0, 0, 0]]), STEP)
        loads = LoadTimeline(np.array([0.0, 5.0]), np.array([[-against, 0, 0, 0]] * 2))
        return simulate(stream, params, q0=np.zeros(4), settle=2.0, loads=loads).v[:, 0].max()

    assert top_speed() == pytest.approx(4.8, rel=1e-3)
    assert top_speed(supply_voltage=11.1) == pytest.approx(4.8 * 11.1 / 12, rel=1e-3)
    # 1 N m against the motion takes 1 / 4.1 of the no-load speed
    assert top_speed(against=1.0) == pytest.approx(4.8 * (1 - 1 / 4.1), rel=1e-3)


def test_an_unloaded_joint_stands_still_in_its_backlash_when_it_reverses():
    def response(backlash):
        t = np.arange(0.0, 1.0, 0.01)
        goal = np.where(t < 0.5, 0.4 * t, 0.4 * (1.0 - t))  # out and back at 0.4 rad/s
        stream = CommandStream(t, np.column_stack([goal] + [np.zeros_like(t)] * 3),
                               ProfileRegisters(30, 10))
        return simulate(stream, ServoParams(quantise=0, backlash=backlash), settle=3.0)

    loose, tight = response(0.01), response(0.0)
    after = (loose.t > 0.5) & (loose.t < 0.9)  # after the reversal
    extra = loose.q[after, 0] - tight.q[after, 0]
    assert extra.max() > 0.5 * 0.01  # still out there while the motor crosses the play
    # an overshoot inside the play is undone only once the motor has crossed it again
    settled = loose.t > 3.5
    np.testing.assert_allclose(loose.q[settled, 0], tight.q[settled, 0], atol=2e-4)


def test_the_loop_reads_whole_ticks():
    # from 0, a goal 0.3 of a tick away: a servo that reads whole ticks is there already
    stream = CommandStream(np.array([0.0]), np.array([[0.3 * TICK, 0, 0, 0]]), STEP)

    def rest(**fields):
        response = simulate(stream, ServoParams(backlash=0.0, **fields), q0=np.zeros(4))
        return response.q[-1, 0]

    assert rest(quantise=0) == pytest.approx(0.3 * TICK, rel=1e-3)
    assert rest(quantise=1) == 0.0


def test_parameters_per_joint(tmp_path):
    params = ServoParams(backlash=[0.0, 0.001, 0.002, 0.003])
    np.testing.assert_allclose(params.joint_values("backlash", 4), [0, 0.001, 0.002, 0.003])
    assert params.for_joint(2).backlash == 0.002 and params.for_joint(4).backlash == 0.003
    with pytest.raises(InvalidInputError, match="list of 4"):
        ServoParams(position_gain=[20.0, 21.0])
    robot = tmp_path / "robot.toml"
    robot.write_text("[servo_model]\nstall_torque = [4.0, 4.1, 4.2, 3.9]\nbacklash = 0.003\n")
    loaded = load_servo_model(robot)
    assert loaded.stall_torque == (4.0, 4.1, 4.2, 3.9) and loaded.backlash == 0.003
    robot.write_text("[servo_model]\nbacklash = [0.1, 0.2, 0.3]\n")
    with pytest.raises(RobotFileError, match="backlash.*list of 4"):
        load_servo_model(robot)


def test_a_joint_with_a_slower_servo_lags_more(arm):
    params = ServoParams(position_gain=[22.0, 22.0, 11.0, 22.0], quantise=0, backlash=0.0)
    t = np.arange(0.0, 1.0, 0.01)
    stream = CommandStream(t, np.column_stack([0.3 * t] * 4), ProfileRegisters(30, 10))
    response = simulate(stream, params)
    lag = 0.3 * response.t[700] - response.q[700]
    assert lag[2] - lag[0] == pytest.approx(0.3 * (1 / 11 - 1 / 22), rel=0.05)


def test_gravity_is_the_weight_of_each_link_times_its_lever_about_the_joint(arm):
    q = np.array([0.3, 0.4, -0.6, 0.5])
    torque = joint_loads(arm, [q], [0.0], ServoParams())[0]
    frames = body_frames(arm, q[None], 0.0).frames
    assert torque[0] == pytest.approx(0.0, abs=1e-9)  # joint 1 turns about the vertical
    # joint 2's axis: link3's frame; the weights of links 3-5 pull with their reach beyond it
    axis = frames["link3"][0]
    ahead = frames["link5"][0][:3, 3] - axis[:3, 3]  # the arm's plane, horizontally
    radial = np.array([ahead[0], ahead[1], 0.0]) / np.hypot(ahead[0], ahead[1])
    expected = 0.0
    for name in ("link3", "link4", "link5"):
        mass, centre = LINK_MASSES[name]
        reach = (frames[name][0] @ np.array([*centre, 1.0]))[:3] - axis[:3, 3]
        expected += mass * GRAVITY * reach @ radial
    # forward of the shoulder, the weight turns joint 2 forward (its positive sense)
    assert expected > 0 and torque[1] == pytest.approx(expected, rel=1e-4)


def test_the_pens_drag_works_against_its_motion(arm):
    tip = np.array([0.126, 0.0, -0.07])  # in link5: a pen below the TCP
    t = np.linspace(0.0, 1.0, 50)
    q = np.column_stack([0.3 * t, np.full_like(t, 0.9), np.full_like(t, -0.4),
                         np.full_like(t, 1.1)])
    heights = [(body_frames(arm, qk[None], 0.0).frames["link5"][0] @ [*tip, 1])[2] for qk in q]
    assert max(heights) < 0.0005  # on the paper throughout
    params = ServoParams(pen_drag=0.3)
    drag = joint_loads(arm, q, t, params, tip) - joint_loads(arm, q, t, ServoParams(), tip)
    velocity = np.gradient(q, t, axis=0)
    assert np.all(np.sum(drag * velocity, axis=1)[1:-1] < 0)  # it takes work, never gives it
    assert np.abs(drag).max() > 0.01


def test_the_paper_holds_a_standing_pen_tip_as_hard_as_it_dragged_it():
    """Sliding along x, the tip feels the drag against it; standing, the paper holds it with
    the same force (the arm, deflected by the drag, still pushes as hard); lifted, nothing;
    landed and standing without having slid, nothing either."""
    t = np.arange(0.0, 1.0, 0.01)
    x = np.clip(t, 0.0, 0.3) * 0.05  # slides for 0.3 s at 50 mm/s, then stands
    z = np.where((t > 0.5) & (t < 0.7), 0.003, 0.0)  # lifted from 0.5 to 0.7 s
    tip = np.column_stack([x, np.zeros_like(t), z])
    force = pen_friction(tip, t, 0.3)
    sliding, standing = (t > 0.02) & (t < 0.28), (t > 0.32) & (t < 0.5)
    lifted, landed = (t > 0.51) & (t < 0.69), t > 0.71
    np.testing.assert_allclose(force[sliding], [[-0.3, 0.0, 0.0]] * sliding.sum())
    np.testing.assert_allclose(force[standing], [[-0.3, 0.0, 0.0]] * standing.sum())
    assert not force[lifted].any() and not force[landed].any()
    assert z[lifted].min() > INKS


def test_the_coursework_wrote_one_servo_after_another(planned, arm):
    trip = write_round_trip()
    assert trip == pytest.approx(27 * 10 / 115200 + 0.0005 + 0.016)
    plan = planned(REPO / "tasks" / "3-demo-day.toml", "baseline").plan
    stream = coursework_stream(plan)
    assert stream.cycle == pytest.approx(4 * trip + 0.025)
    np.testing.assert_allclose(stream.command.joint_offsets, trip * np.arange(4))
    # the plan's 50 ms set-points take twice as long on the bus
    assert stream.duration == pytest.approx(plan.duration * stream.cycle / 0.05, rel=0.02)
    goals = CommandStream(np.array([0.0]), np.array([[0.2, 0.2, 0.2, 0.2]]), STEP,
                          joint_offsets=trip * np.arange(4))
    response = simulate(goals, ServoParams(baud_rate=115200), q0=np.zeros(4), settle=0.2)
    starts = [response.t[np.argmax(np.abs(response.q[:, j]) > 1e-4)] for j in range(4)]
    np.testing.assert_allclose(np.diff(starts), trip, atol=0.002)


def test_the_band_is_seeded_holds_the_nominal_set_and_stays_in_its_ranges():
    band = band_params(ServoParams(pen_drag=0.2), samples=6, seed=3)
    assert band == band_params(ServoParams(pen_drag=0.2), samples=6, seed=3)
    assert band[0] == ServoParams(pen_drag=0.2) and len(band) == 6
    assert band != band_params(ServoParams(pen_drag=0.2), samples=6, seed=4)
    for params in band[1:]:
        for name, (low, high) in RANGES.items():
            values = np.atleast_1d(getattr(params, name))
            assert np.all((values >= low) & (values <= high)), name
        share = params.supply_voltage / 12
        np.testing.assert_allclose(params.position_gain,
                                   [loop_gain(JOINT_P_GAIN, v * share)
                                    for v in params.max_velocity])
    factory = band_params(ServoParams(pen_drag=0.2), samples=6, seed=3, p_gain=FACTORY_P_GAIN)
    for ours, theirs in zip(band[1:], factory[1:], strict=True):
        np.testing.assert_allclose(np.array(theirs.position_gain) * 1280 / 800,
                                   ours.position_gain)
    with pytest.raises(InvalidInputError, match="band samples"):
        band_params(samples=0)


def test_the_coursework_drawings_run_on_the_factory_gain():
    """The lab kept the factory's P gain, so the reference's drawings are judged on it."""
    band = coursework_band(samples=3)
    assert band[0].position_gain == pytest.approx(loop_gain(FACTORY_P_GAIN), abs=0.01)
    assert all(p.baud_rate == 115_200 for p in band)
    for params in band[1:]:
        share = params.supply_voltage / 12
        np.testing.assert_allclose(params.position_gain,
                                   [loop_gain(FACTORY_P_GAIN, v * share)
                                    for v in params.max_velocity])


def test_compensation_lands_a_loaded_joint_on_its_goal():
    params = ServoParams(quantise=0)
    load = np.array([0.0, 0.55, 0.3, 0.05])
    goal = np.array([[0.0, 0.5, -0.5, 0.2]])
    stream = CommandStream(np.array([0.0]), goal, ProfileRegisters(30, 10))
    loads = LoadTimeline(np.array([0.0, 10.0]), np.array([load, load]))
    plain = simulate(stream, params, settle=2.0, loads=loads).q[-1]
    better = simulate(compensated(stream, load[None], params), params, q0=goal[0], settle=2.0,
                      loads=loads).q[-1]
    assert np.abs(plain - goal[0]).max() > 10 * TICK
    np.testing.assert_allclose(better, goal[0], atol=1e-4)


def test_compensation_takes_up_the_backlash_at_a_reversal():
    params = ServoParams(quantise=0, backlash=0.01)
    t = np.arange(0.0, 1.0, 0.01)
    goal = np.where(t < 0.5, 0.4 * t, 0.4 * (1.0 - t))
    stream = CommandStream(t, np.column_stack([goal] + [np.zeros_like(t)] * 3),
                           ProfileRegisters(30, 10))
    ideal = simulate(stream, ServoParams(quantise=0, backlash=0.0))
    plain = simulate(stream, params)
    better = simulate(compensated(stream, np.zeros_like(stream.goals), params), params)
    window = (ideal.t > 0.5) & (ideal.t < 0.8)
    plain_error = np.abs(plain.q[window, 0] - ideal.q[window, 0]).max()
    better_error = np.abs(better.q[window, 0] - ideal.q[window, 0]).max()
    assert better_error < 0.5 * plain_error


def test_where_a_plan_draws_its_goals_lead_the_pen_against_its_drag(planned, arm):
    """The executor's compensation (`plan_compensated`) carries the pen's drag where the plan
    draws: the more drag, the further each goal leads the pen along its motion."""
    plan = planned(REPO / "tasks" / "3-demo-day.toml", "optimised").plan
    params = ServoParams()
    streamed = stream_plan(plan, arm.limits, StreamSettings.for_servos(params))
    more, less = (plan_compensated(arm, plan, streamed.command, streamed.stream_time,
                                   streamed.arrival_lag, replace(params, pen_drag=drag))
                  for drag in (0.4, 0.1))
    lead = more.goals - less.goals
    tips = body_frames(arm, streamed.command.goals, 0.0).frames["link5"] \
        @ pen_tip_in_link5(arm, plan)
    drawing = (tips[:, 2] <= INKS) & (np.linalg.norm(streamed.velocity, axis=1) > 0.05)
    assert drawing.sum() > 100
    assert np.all(np.sum(lead * streamed.velocity, axis=1)[drawing] > 0)


def test_calibration_recovers_the_backlash():
    truth = ServoParams(position_gain=18.0, velocity_time_constant=0.03, latency=0.003,
                        backlash=0.008)
    fit = fit_servo_model(excited_log(truth))
    assert fit.params.backlash == pytest.approx(0.008, abs=0.0015)
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4), 18.0, rtol=0.05)


def test_simulate_reports_a_drawing_over_the_band(planned, tmp_path, capsys):
    from tenaci_opt.cli import main
    from tenaci_opt.plans.plan_file import save_plan

    path = save_plan(planned(REPO / "tasks" / "3-demo-day.toml", "optimised").plan,
                     tmp_path / "plan.json")
    assert main(["simulate", str(path), "--band", "3", "--compensate"]) == 0
    out = capsys.readouterr().out
    assert "drawing (compensated goals)" in out and "over the band (3 parameter sets" in out
    worst = {line.split()[0] + line.split()[1]: float(line.split("/")[-1].split()[0])
             for line in out.splitlines() if line.startswith("  shape")}
    assert set(worst) == {"shaperms", "shapemax"} and worst["shapemax"] >= worst["shaperms"]
    with pytest.raises(SystemExit) as caught:
        main(["simulate", str(path), "--band", "1"])
    assert caught.value.code == 2 and "allowed 2 to 200" in capsys.readouterr().err


def test_simulate_s_band_without_a_number_is_the_band_s_default_size(capsys):
    from tenaci_opt.cli import main
    from tenaci_opt.cli.parser import build_parser
    from tenaci_opt.servo.band import BAND_SAMPLES

    assert build_parser().parse_args(["simulate", "plan.json", "--band"]).band is True
    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    assert f"(default {BAND_SAMPLES})" in " ".join(capsys.readouterr().out.split())


def test_loads_that_do_not_fit_the_goals_are_refused(arm):
    stream = CommandStream(np.array([0.0, 0.1]), np.zeros((2, 4)), ProfileRegisters(30, 10))
    with pytest.raises(InvalidInputError, match=r"loads must be \(2, 4\)"):
        compensated(stream, np.zeros((2, 3)), ServoParams())
    with pytest.raises(InvalidInputError, match="times .* and torques"):
        LoadTimeline(np.array([0.0, 1.0]), np.zeros((3, 4)))
    with pytest.raises(InvalidInputError, match="for 3 joints, the stream has 4"):
        simulate(stream, loads=LoadTimeline(np.array([0.0, 1.0]), np.zeros((2, 3))))
