"""The executor with the real Dynamixel SDK over a pty to the bus emulator: a whole plan, the
refusals (nothing sent), and each fault ending in the safe stop with a complete log."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.hardware.emulator.emulator import SYNC_WRITE, WRITE, BusEmulator
from tenaci_opt.hardware.emulator.emulator_process import EmulatorProcess
from tenaci_opt.hardware.emulator.faults import Fault
from tenaci_opt.hardware.execute.errors import ArmRefused, ExecutionFault, PlanRefused
from tenaci_opt.hardware.execute.executor import Executor, ExecutorSettings
from tenaci_opt.hardware.execute.run_log import RunLogError, load_run_log
from tenaci_opt.plans.plan import Verification
from tenaci_opt.plans.plan_file import save_plan
from tenaci_opt.robot.limits import JointLimits
from tenaci_opt.robot.servo_params import FACTORY_P_GAIN, JOINT_P_GAIN, TICK
from tenaci_opt.servo import ServoParams
from tenaci_opt.servo.compensation import sag
from tenaci_opt.servo.loads import joint_loads

from ..conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
PARAMS = ServoParams(position_gain=26.0)  # the emulated servos: not the executor's default
# the whole run's emulated servos differ from PARAMS too, as a real arm from its model
EMULATED_STALL, EMULATED_BACKLASH = 3.3, 0.007


@pytest.fixture(scope="module")
def plan(planned):
    return planned(TASK_2A, "optimised").plan


@pytest.fixture(scope="module")
def short_plan(plan):
    """The first two stages of the verified plan (a grasp): the faults need no more."""
    return replace(plan, stages=plan.stages[:2])


def start_ticks(arm, plan, offset=None):
    q = plan.stages[0].q[0] + (0 if offset is None else np.asarray(offset))
    ticks = dict(zip(arm.servos.joint_ids, arm.servos.to_ticks(q).tolist(), strict=True))
    ticks[arm.gripper.servo_id] = arm.gripper.ticks(plan.waypoints[0].gripper)
    return ticks


def emulator_for(arm, plan, offset=None, in_process=False, **fields):
    """The emulated arm at the plan's start, in a process of its own so that its servos keep
    time on a loaded machine; `in_process` for the tests that reach into its servos' memory."""
    fields.setdefault("params", PARAMS)
    fields.setdefault("arm", arm)  # gravity on the emulated joints, as on the real arm
    kind = BusEmulator if in_process else EmulatorProcess
    return kind(start_ticks=start_ticks(arm, plan, offset), **fields)


# These tests are about refusals and faults, not tracking quality: a wider bound than the
# default 0.15 rad keeps a loaded machine's late cycles from tripping a tracking fault first
# (seen on a noisy host: 0.16 rad at p99 jitter 70 ms). A stalled joint still passes it.
FAULT_TEST_TRACKING = 0.3


def run(arm, plan, emulator, tmp_path, **settings):
    settings.setdefault("max_tracking_error", FAULT_TEST_TRACKING)
    # a loaded machine can hold any reply past the SDK's timeout now and then
    settings.setdefault("retries", 6)
    # the fault tests run the verified plan's first stages: no longer the plan verified, so
    # they insist, as a user would, with --allow-unverified
    settings.setdefault("allow_unverified", True)
    executor = Executor(arm, ExecutorSettings(port=emulator.path, **settings),
                        tmp_path / "run.log", PARAMS)
    return executor.run(plan)


def eventually(condition, seconds=0.5):
    """The bus carries a write after the executor returns: give it a moment."""
    deadline = time.monotonic() + seconds
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def log_records(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def whole_run(arm, plan, tmp_path_factory):
    """The whole plan, with the emulator as its own program (as a user runs it): its record of
    every packet received is what the tests read off the wire."""
    folder = tmp_path_factory.mktemp("whole")
    save_plan(plan, folder / "plan.json")
    robot = folder / "robot.toml"
    robot.write_text((REPO / "robots" / "lab-default.toml").read_text()
                     .replace("position_gain = 35.4", f"position_gain = {PARAMS.position_gain}")
                     .replace("stall_torque = 4.1", f"stall_torque = {EMULATED_STALL}")
                     .replace("backlash = 0.0044", f"backlash = {EMULATED_BACKLASH}"))
    emulate = subprocess.Popen([sys.executable, "-m", "tenaci_opt.cli", "emulate", "--at",
                                str(folder / "plan.json"), "--robot", str(robot), "--record",
                                str(folder / "wire.jsonl")], stdout=subprocess.PIPE, text=True)
    try:
        port = emulate.stdout.readline().split()[3]
        executor = Executor(arm, ExecutorSettings(port=port, retries=6), folder / "run.log", PARAMS)
        summary = executor.run(plan)
    finally:
        emulate.send_signal(signal.SIGTERM)
        emulate.wait(timeout=10)
    wire = [json.loads(line) for line in (folder / "wire.jsonl").read_text().splitlines()]
    packets = [bytes.fromhex(w["raw"]) for w in wire]
    # Goal Position (116) alone, or written with the profile registers before it (108 on)
    goal_at = {116: 10, 108: 18}
    gripper_writes = [int.from_bytes(raw[start:start + 4], "little") for raw in packets
                      if raw[4] == arm.gripper.servo_id and raw[7] == WRITE
                      and (start := goal_at.get(int.from_bytes(raw[8:10], "little")))
                      and len(raw) >= start + 4 + 2]  # and the CRC after it
    goal_writes = sum(raw[7] == SYNC_WRITE for raw in packets)
    first_goals = next(k for k, raw in enumerate(packets) if raw[7] == SYNC_WRITE)
    # each servo's Position P Gain (84) as written before the first goals
    p_gains = {raw[4]: int.from_bytes(raw[10:12], "little") for raw in packets[:first_goals]
               if raw[7] == WRITE and int.from_bytes(raw[8:10], "little") == 84}
    return summary, gripper_writes, goal_writes, p_gains


def test_a_whole_task_plan_executes(whole_run, plan, arm):
    summary, _, _, _ = whole_run
    assert summary.completed and summary.fault is None
    final = [r for r in log_records(summary.log_path) if r.get("event") == "final"][0]
    np.testing.assert_allclose(final["present"], plan.stages[-1].q[-1], atol=0.01)
    assert summary.final_error_rad < 0.01
    # the stream leads by the servos' lag: without it the lag alone would cost
    # v_max x lead = 4.8 x 0.05 = 0.24 rad (measured 0.022-0.029 on a quiet machine, up to
    # 0.08 on a noisy one)
    assert summary.worst_tracking_rad < 0.1


def test_the_gripper_commands_come_in_order(whole_run, plan, arm):
    summary, gripper_writes, _, _ = whole_run
    openings = [plan.waypoints[0].gripper]
    for stage in plan.stages:
        if abs(stage.gripper - openings[-1]) > 1e-9:
            openings.append(stage.gripper)
    # a write whose reply came too late is sent again: the same goal twice, one retry each
    commands = [w for k, w in enumerate(gripper_writes) if k == 0 or w != gripper_writes[k - 1]]
    assert commands == [arm.gripper.ticks(o) for o in openings]
    assert len(gripper_writes) - len(commands) <= summary.retries


def test_every_servo_runs_at_the_p_gain_the_servo_model_assumes(whole_run, arm):
    *_, p_gains = whole_run
    assert p_gains == {i: JOINT_P_GAIN for i in (*arm.servos.joint_ids, arm.gripper.servo_id)}


def test_the_log_says_the_p_gain_its_servos_ran_at(whole_run, tmp_path):
    summary, *_ = whole_run
    assert load_run_log(summary.log_path).servo_log().p_gain == JOINT_P_GAIN
    header, *rest = summary.log_path.read_text().splitlines()
    fields = json.loads(header)
    del fields["p_gain"]  # as a log from before the executor wrote it
    old = tmp_path / "old.log"
    old.write_text("\n".join([json.dumps(fields), *rest]))
    assert load_run_log(old).servo_log().p_gain == FACTORY_P_GAIN
    old.write_text("\n".join([json.dumps({**fields, "p_gain": -5}), *rest]))
    with pytest.raises(RunLogError, match="header.p_gain"):
        load_run_log(old).servo_log()


def test_the_log_holds_every_cycle(whole_run):
    summary, _, goal_writes, _ = whole_run
    records = log_records(summary.log_path)
    cycles = [r for r in records if r["type"] == "cycle"]
    assert records[0]["type"] == "header" and records[-1]["type"] == "summary"
    assert [c["k"] for c in cycles] == list(range(1, summary.cycles + 1))
    assert len(cycles) == goal_writes  # one logged cycle for each Sync Write on the wire
    assert all(c["written"] for c in cycles)
    assert sum("present" in c for c in cycles) >= summary.cycles - 1  # read every cycle
    times = np.array([c["t"] for c in cycles])
    assert np.all(np.diff(times) > 0)


def test_calibration_recovers_the_emulated_servos(whole_run, arm):
    from tenaci_opt.servo.calibrate import fit_servo_model

    summary, *_ = whole_run
    log = load_run_log(summary.log_path).servo_log()
    fit = fit_servo_model(log, ServoParams(), arm)  # from the defaults: 35.4, 4.1 N m, 0.0044
    assert fit.rms_rad < fit.rms_rad_before
    np.testing.assert_allclose(fit.params.joint_values("position_gain", 4),
                               PARAMS.position_gain, rtol=0.15)
    assert fit.params.stall_torque == pytest.approx(EMULATED_STALL, rel=0.15)  # the sag
    assert fit.params.backlash == pytest.approx(EMULATED_BACKLASH, abs=0.002)


def test_an_unverified_plan_is_refused_before_the_port_opens(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan) as emulator:
        failed = Verification(False, "clearance -2 mm", short_plan.verification.report)
        for verification in (Verification.unverified(), failed):
            with pytest.raises(PlanRefused, match="verification"):
                run(arm, replace(short_plan, verification=verification), emulator, tmp_path,
                    allow_unverified=False)
        time.sleep(0.05)
        assert emulator.packets() == []  # nothing was sent at all
    assert not (tmp_path / "run.log").exists()


def _edited(plan, how: str):
    """The verified plan, still marked passed, with one inner stage edited: a set-point that
    leaps 0.4 rad on joint 2, or the whole stage pitched 0.5 rad down."""
    k = len(plan.stages) // 2
    q = plan.stages[k].q.copy()
    if how == "leap":
        q[len(q) // 2, 1] += 0.4
    else:
        q[:, 3] += 0.5
    stages = list(plan.stages)
    stages[k] = replace(stages[k], q=q)
    return replace(plan, stages=tuple(stages))


@pytest.mark.parametrize("how", ["leap", "pitch"])
def test_an_edited_plan_still_marked_passed_is_refused(arm, plan, tmp_path, how):
    """The executor verifies the plan it is given again: an edit fails, and nothing is sent."""
    edited = _edited(plan, how)
    assert edited.verification.passed  # what the file says
    with emulator_for(arm, edited) as emulator:
        with pytest.raises(PlanRefused, match="checked again here") as caught:
            run(arm, edited, emulator, tmp_path, allow_unverified=False)
        time.sleep(0.05)
        assert emulator.packets() == []
    assert "\n" not in str(caught.value)
    assert not (tmp_path / "run.log").exists()


def test_a_changed_task_file_is_refused_until_verified_again(arm, plan, tmp_path):
    """Its task file edited (a comment) after the plan was verified: the plan still passes,
    but it was not verified on this file: refused, saying what changed; `verify --write`
    records the new verdict, and then it runs (dry)."""
    from tenaci_opt.cli import main
    from tenaci_opt.plans.plan_file import load_plan

    task = tmp_path / "task.toml"
    task.write_text(TASK_2A.read_text().replace('"../scenes/', f'"{REPO}/scenes/'))
    path = tmp_path / "plan.json"
    save_plan(replace(plan, settings={**plan.settings, "task": str(task)}), path)
    assert main(["verify", str(path), "--write"]) == 0
    task.write_text(task.read_text() + "# moved the board\n")
    with emulator_for(arm, plan) as emulator:
        with pytest.raises(PlanRefused, match="the task file changed since it was verified"):
            run(arm, load_plan(path), emulator, tmp_path, allow_unverified=False)
        assert emulator.packets() == []
        assert main(["verify", str(path), "--write"]) == 0
        summary = run(arm, load_plan(path), emulator, tmp_path, allow_unverified=False,
                      dry_run=True)
    assert summary.lines()


def test_a_plan_for_other_limits_or_calibration_is_refused(arm, short_plan, tmp_path):
    other = JointLimits.preset("urdf")
    with emulator_for(arm, short_plan) as emulator:
        with pytest.raises(PlanRefused, match="other limits"):
            run(arm, replace(short_plan, limits=other), emulator, tmp_path)
        settings = {k: v for k, v in short_plan.settings.items() if k != "servo_offsets"}
        with pytest.raises(PlanRefused, match="calibration"):
            run(arm, replace(short_plan, settings=settings), emulator, tmp_path)
        with pytest.raises(PlanRefused, match="another calibration"):
            run(arm, replace(short_plan, settings={**settings, "servo_offsets": [0.02] * 4}),
                emulator, tmp_path)
        assert emulator.packets() == []


def test_a_dry_run_moves_nothing(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan) as emulator:
        before = [emulator.present_ticks(i) for i in emulator.ids]
        summary = run(arm, short_plan, emulator, tmp_path, dry_run=True)
        assert emulator.packets(WRITE) == [] and emulator.packets(SYNC_WRITE) == []
        assert [emulator.present_ticks(i) for i in emulator.ids] == before
        assert not any(s.torque_on for s in emulator.servos.values())
    assert summary.completed and summary.dry_run and summary.cycles > 100
    cycles = [r for r in log_records(summary.log_path) if r["type"] == "cycle"]
    assert len(cycles) == summary.cycles and not any(c["written"] for c in cycles)


def test_a_missing_servo_is_refused_before_torque(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, ids=(11, 12, 13, 15)) as emulator:
        with pytest.raises(ArmRefused, match=r"servo 14 \(joint 4\) does not answer"):
            run(arm, short_plan, emulator, tmp_path)
        assert emulator.packets(WRITE) == []


def test_a_servo_of_the_wrong_model_is_refused(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, in_process=True) as emulator:
        emulator.servos[13].memory[0:2] = (1060).to_bytes(2, "little")
        with pytest.raises(ArmRefused, match=r"servo 13 \(joint 3\) is a XL430-W250"):
            run(arm, short_plan, emulator, tmp_path)
        assert emulator.packets(WRITE) == []


def test_a_standing_hardware_error_is_refused(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, in_process=True) as emulator:
        emulator.servos[12].raise_hardware_error(emulator.now(), 0x04)
        with pytest.raises(ArmRefused, match="servo 12 .* overheating"):
            run(arm, short_plan, emulator, tmp_path)
        assert emulator.packets(WRITE) == []


def test_away_from_the_start_refused_or_moved_there_slowly(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, offset=[0.3, 0, 0, 0]) as emulator:
        with pytest.raises(ArmRefused, match="joint 1 is at"):
            run(arm, short_plan, emulator, tmp_path)
        assert emulator.packets(SYNC_WRITE) == []
        summary = run(arm, short_plan, emulator, tmp_path / "moved", move_to_start=True)
    assert summary.completed
    cycles = [c for c in log_records(summary.log_path) if c["type"] == "cycle"]
    assert {c["phase"] for c in cycles} == {"approach", "plan"}
    approach = np.array([c["goal"] for c in cycles if c["phase"] == "approach"])
    speed = np.abs(np.diff(approach, axis=0)).max(axis=0) / 0.01
    assert np.all(speed <= 0.2 * np.array(arm.limits.velocity) + 1e-6)  # slowly
    first = next(c["goal"] for c in cycles if c["phase"] == "plan")
    np.testing.assert_allclose(approach[-1], first, atol=1e-6)  # it ends where the plan starts
    np.testing.assert_allclose(first, short_plan.stages[0].q[0], atol=1e-3)


def assert_safe_stop(summary_path, emulator, arm, faulted=(), observed=True):
    records = log_records(summary_path)
    events = [r["event"] for r in records if r["type"] == "event"]
    assert "fault" in events and events[-2:] == ["hold", "final"] or events[-1] == "hold"
    assert records[-1]["type"] == "summary" and not records[-1]["completed"]
    cycles = [r for r in records if r["type"] == "cycle"]
    # braked, then held where the joints stand (those that answer)
    assert [c["phase"] for c in cycles[-2:]] == ["brake", "hold"]
    brake = [c for c in cycles if c["phase"] == "brake"]
    # the arm seen stopping (read without retries until a read fails), unless the bus itself
    # is suspect: then it is not read at all
    seen = [("present" in c) for c in brake]
    assert seen[0] == observed and seen == sorted(seen, reverse=True)
    for c in brake[:sum(seen)]:
        assert [v is None for v in c["present"]] == [i in faulted for i in arm.servos.joint_ids]
    # one cycle for each Sync Write on the wire (the last may still be on its way)
    assert eventually(lambda: len(cycles) == len(emulator.packets(SYNC_WRITE)))
    for servo_id in arm.servos.joint_ids:
        if servo_id not in faulted:
            assert emulator.servos[servo_id].torque_on  # holding
    still = [emulator.present_ticks(i) for i in arm.servos.joint_ids]
    time.sleep(0.15)
    assert np.abs(np.array([emulator.present_ticks(i) for i in arm.servos.joint_ids])
                  - still).max() <= 2  # stopped


@pytest.mark.parametrize("fault, kind, message, faulted", [
    (Fault("overload", 12, 0.5), "hardware", r"servo 12 \(joint 2\).*overload", (12,)),
    (Fault("vanish", 13, 0.5), "communication", r"servo 13 \(joint 3\).*no valid reply", ()),
    (Fault("crc", 11, 0.5, 20), "communication", r"servo 11 \(joint 1\).*Incorrect status", ()),
    (Fault("stall", 12, 0.3), "tracking", r"servo 12 \(joint 2\) is .* rad from where", ()),
])
def test_each_fault_ends_in_the_safe_stop(arm, short_plan, tmp_path, fault, kind, message,
                                          faulted):
    with emulator_for(arm, short_plan, faults=(fault,)) as emulator:
        with pytest.raises(ExecutionFault, match=message) as caught:
            run(arm, short_plan, emulator, tmp_path)
        assert caught.value.kind == kind
        assert "holds position" in str(caught.value)
        assert_safe_stop(tmp_path / "run.log", emulator, arm, faulted,
                         observed=kind != "communication")


def test_a_blocked_joint_is_held_where_it_stands(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, faults=(Fault("stall", 12, 0.3),)) as emulator:
        with pytest.raises(ExecutionFault, match="from where it should be"):
            run(arm, short_plan, emulator, tmp_path)
        servo = emulator.servos[12]
        # no longer pushing towards the goal it could not reach, only holding against
        # gravity where it stands (once the bus has carried the last write: the executor
        # does not wait for a sync write)
        ticks = [emulator.present_ticks(i) for i in arm.servos.joint_ids]
        standing = arm.servos.from_ticks(np.array(ticks))
        holding = sag(joint_loads(arm, standing[None], [0.0], PARAMS), PARAMS)[0, 1]
        assert holding > 0.01  # a sag of some ticks, which the hold takes up
        assert eventually(lambda: abs(servo.value("goal_position") - emulator.present_ticks(12)
                                      + holding / TICK) <= 2)


def test_a_servo_faster_than_the_model_is_on_track(arm, plan, tmp_path):
    """Servos that reach each goal almost at once (through the SDK on a pty), under the
    default bound: ahead of the executor's model but never past the command, so the whole
    plan runs, and its worst tracking error is far inside the bound."""
    bound = ExecutorSettings(port="unused").max_tracking_error
    instant = ServoParams(position_gain=500.0, velocity_time_constant=0.001,
                          max_velocity=40.0, max_acceleration=20000.0)
    with emulator_for(arm, plan, params=instant) as emulator:
        summary = run(arm, plan, emulator, tmp_path, allow_unverified=False,
                      max_tracking_error=bound)
    assert summary.completed
    assert summary.worst_tracking_rad < bound / 2


def test_a_dropped_reply_is_retried_and_the_run_goes_on(arm, short_plan, tmp_path):
    with emulator_for(arm, short_plan, faults=(Fault("drop", 12, 0.4, 2),)) as emulator:
        summary = run(arm, short_plan, emulator, tmp_path)
    assert summary.completed and summary.retries >= 2
    events = [r for r in log_records(summary.log_path) if r.get("event") == "retry"]
    # each dropped reply retried (a shared machine may add a late reply of its own)
    assert len(events) == summary.retries and sum(e["servo"] == 12 for e in events) == 2


def test_replies_that_come_late_are_not_taken_for_the_next_ones(arm, short_plan, tmp_path):
    """Servo 12 shuts down and its next replies come after the host stopped waiting: each
    late reply is thrown away, and the error is read from the reply to its own read (a late
    state reply read in its place would say bits 0x00). The host tries again at least once;
    whether the second late reply costs a try of its own depends on where it falls among
    the host's waits."""
    faults = (Fault("overload", 12, 0.5), Fault("late", 12, 0.5, 2))
    with emulator_for(arm, short_plan, faults=faults) as emulator:
        with pytest.raises(ExecutionFault, match=r"servo 12 \(joint 2\).*: overload;"):
            run(arm, short_plan, emulator, tmp_path)
    assert sum(r.get("event") == "retry" for r in log_records(tmp_path / "run.log")) >= 1


def test_sigterm_brakes_and_holds(arm, short_plan, tmp_path):
    log = tmp_path / "run.log"

    def terminate_once_moving():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if log.exists() and '"phase":"plan"' in log.read_text():
                os.kill(os.getpid(), signal.SIGTERM)
                return
            time.sleep(0.02)

    # a SIGTERM outside the executor's own handler must not end the test session
    stray = signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        with emulator_for(arm, short_plan) as emulator:
            threading.Thread(target=terminate_once_moving, daemon=True).start()
            with pytest.raises(ExecutionFault, match="SIGTERM") as caught:
                run(arm, short_plan, emulator, tmp_path)
            assert caught.value.kind == "interrupted"
            assert_safe_stop(log, emulator, arm)
    finally:
        signal.signal(signal.SIGTERM, stray)


def test_the_shipped_calibration_run_fits_the_arm_it_ran_on(planned, arm, tmp_path):
    """tasks/calibrate.toml, run on an arm unlike the model's defaults, and its log fitted:
    the fit finds each joint's own gain, and the arm's stall torque (its sag) and backlash."""
    from tenaci_opt.servo.calibrate import fit_servo_model

    plan = planned(REPO / "tasks" / "calibrate.toml", "optimised").plan
    assert plan.verification.passed, plan.verification.summary
    truth = ServoParams(position_gain=(30.0, 26.0, 34.0, 18.0),
                        velocity_time_constant=(0.02, 0.03, 0.015, 0.025), stall_torque=3.4,
                        backlash=0.0065)
    with emulator_for(arm, plan, params=truth) as emulator:
        summary = run(arm, plan, emulator, tmp_path, allow_unverified=False)
    assert summary.completed
    fit = fit_servo_model(load_run_log(summary.log_path).servo_log(), ServoParams(), arm)
    assert fit.rms_rad < 0.5 * fit.rms_rad_before
    for name in ("position_gain", "velocity_time_constant"):
        np.testing.assert_allclose(fit.params.joint_values(name, 4),
                                   truth.joint_values(name, 4), rtol=0.15, err_msg=name)
    assert fit.params.stall_torque == pytest.approx(3.4, rel=0.15)
    assert fit.params.backlash == pytest.approx(0.0065, abs=0.002)
