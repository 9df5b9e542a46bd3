"""The gripper's actions planned, checked and run: the servo model's fingers on a cube, the
plan's timing of each action, the verification of the partial openings, and the whole task
taking on the emulator the time its plan says."""

import time
from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.hardware.emulator.emulator_process import EmulatorProcess
from tenaci_opt.hardware.execute.errors import ExecutionFault
from tenaci_opt.hardware.execute.executor import Executor, ExecutorSettings
from tenaci_opt.hardware.execute.run_log import load_run_log
from tenaci_opt.pipeline import _fingers_cleared
from tenaci_opt.planners import get_planner
from tenaci_opt.planners.gripper_schedule import (
    SQUEEZE,
    _scheduled,
    clear_opening,
    pregrasp_opening,
    schedule_gripper,
    stretches_touching,
)
from tenaci_opt.planners.task_problem import task_problem
from tenaci_opt.plans.plan import GripperAction
from tenaci_opt.plans.plan_file import load_plan, save_plan
from tenaci_opt.program.task_file import load_task
from tenaci_opt.servo import ProfileRegisters
from tenaci_opt.servo.gripper_motion import (
    GRIP_SHARE,
    GripperMove,
    contact_opening,
    done_time,
    fast_registers,
    simulate_gripper,
    squeeze_current,
)
from tenaci_opt.verify import verify_plan
from tenaci_opt.world.replay import replay
from tenaci_opt.world.scene import CUBE_SIZE

from .conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
TASK_2C = REPO / "tasks" / "2c-demo-day.toml"
OPEN, HOLD = 0.007279, -0.009129  # the reference's open and hold_cube, m per finger


def test_a_closing_stops_on_the_cube_and_squeezes_it(arm):
    move = GripperMove(OPEN, HOLD, ProfileRegisters(200, 50), CUBE_SIZE)
    response = simulate_gripper(move, duration=1.0)
    faces = contact_opening(CUBE_SIZE)
    tick = 0.0000183  # m of opening per tick, about
    assert response.opening.min() >= faces - tick
    assert abs(response.opening[-1] - faces) <= tick
    # at rest on the faces, the current is the loop's squeeze: the goal is 0.6 mm a finger
    # past the faces, 0.053 rad of the servo; the P loop's duty for that, at 35.4 per rad/s
    # of its 4.8 rad/s, is 0.39 of the 4.1 N m stall, about 1.6 N m
    assert response.current[-1] == pytest.approx(squeeze_current(move), rel=1e-6)
    torque = 35.4 * 0.0529 / 4.8 * 4.1
    assert squeeze_current(move) == pytest.approx(torque / (4.1 / 2.3) / 0.00269, rel=0.02)
    nothing = simulate_gripper(replace(move, width=None), duration=1.0)
    assert nothing.opening[-1] == pytest.approx(HOLD, abs=tick)


def test_a_grasp_is_done_once_the_grip_holds():
    move = GripperMove(OPEN, HOLD, ProfileRegisters(200, 50), CUBE_SIZE)
    seconds = done_time("grasp", move, contact_opening(CUBE_SIZE))
    response = simulate_gripper(move)
    k = int(round(seconds / 0.001))
    assert response.current[k] >= GRIP_SHARE * squeeze_current(move)
    assert response.current[k - 5] < GRIP_SHARE * squeeze_current(move)


def test_the_fast_profile_is_quicker_and_the_servo_keeps_up():
    start, goal = pregrasp_opening(CUBE_SIZE), contact_opening(CUBE_SIZE) - 0.001
    fast = fast_registers(start, goal)
    reference = GripperMove(OPEN, HOLD, ProfileRegisters(200, 50), CUBE_SIZE)
    quick = GripperMove(start, goal, fast, CUBE_SIZE)
    assert done_time("grasp", quick, contact_opening(CUBE_SIZE)) < 0.5 * done_time(
        "grasp", reference, contact_opening(CUBE_SIZE))
    # the servo follows the profile: its fingers trail the reference by the loop's lag only
    free = simulate_gripper(replace(quick, width=None))
    assert free.opening[-1] == pytest.approx(goal, abs=2e-5)


@pytest.fixture(scope="module")
def plan_2a(planned):
    return planned(TASK_2A, "optimised").plan


def test_the_plan_times_every_gripper_action(plan_2a):
    actions = [s.gripper_action for s in plan_2a.stages if s.gripper_action is not None]
    transfers = len(plan_2a.settings["task_planner"]["transfers"])
    assert transfers >= 3 and [a.kind for a in actions] == ["grasp", "release"] * transfers
    releases = [a for a in actions if a.kind == "release"]
    assert all(a.done == pytest.approx(clear_opening(CUBE_SIZE)) for a in releases)
    # a grasp closes from just wider than the cube and its play, not from open
    grasps = [k for k, s in enumerate(plan_2a.stages)
              if s.gripper_action is not None and s.gripper_action.kind == "grasp"]
    before = [plan_2a.stages[k - 1].gripper if k else plan_2a.waypoints[0].gripper
              for k in grasps]
    assert before == pytest.approx([pregrasp_opening(CUBE_SIZE)] * transfers)
    assert plan_2a.whole_time == pytest.approx(
        plan_2a.duration + sum(a.hold_s for a in actions))
    assert plan_2a.verification.report.gripper.passed


def test_the_plan_file_keeps_the_timing(plan_2a, tmp_path):
    again = load_plan(save_plan(plan_2a, tmp_path / "plan.json"))
    assert [s.gripper_action for s in again.stages] == [s.gripper_action
                                                        for s in plan_2a.stages]
    assert again.whole_time == pytest.approx(plan_2a.whole_time)


def test_a_hold_shorter_than_the_gripper_fails_verification(plan_2a, arm, planned):
    scene = planned(TASK_2A, "optimised").scene
    k = next(k for k, s in enumerate(plan_2a.stages) if s.gripper_action is not None
             and s.gripper_action.kind == "release")
    action = plan_2a.stages[k].gripper_action
    short = replace(action, hold_s=round(action.hold_s - 0.05, 3))
    edited = replace(plan_2a, stages=tuple(replace(s, gripper_action=short) if i == k else s
                                           for i, s in enumerate(plan_2a.stages)))
    verdict = verify_plan(edited, arm, scene, margin=0.005)
    assert not verdict.passed and f"gripper stage {k}" in verdict.summary
    # and a release that lets the arm go with the pads still on the cube
    on_faces = replace(action, done=contact_opening(CUBE_SIZE))
    edited = replace(plan_2a, stages=tuple(replace(s, gripper_action=on_faces) if i == k
                                           else s for i, s in enumerate(plan_2a.stages)))
    verdict = verify_plan(edited, arm, scene, margin=0.005)
    assert not verdict.passed and "not clear" in verdict.summary


def test_an_opening_past_the_fingers_travel_fails_verification(plan_2a, arm, planned):
    """A plan may command only openings the fingers reach; the executor could not send the
    others. A fast grasp of an object nearly as narrow as the closed pads closes only to
    where the fingers stop."""
    scene = planned(TASK_2A, "optimised").scene
    k = next(k for k, s in enumerate(plan_2a.stages) if s.gripper_action is not None
             and s.gripper_action.kind == "grasp")
    edited = replace(plan_2a, stages=tuple(replace(s, gripper=-0.012) if i == k else s
                                           for i, s in enumerate(plan_2a.stages)))
    verdict = verify_plan(edited, arm, scene, margin=0.005)
    assert not verdict.passed
    assert f"stage {k}: the gripper opening -0.01200 m is outside" in verdict.summary
    narrow = 2 * (0.021 - 0.0095)  # its faces meet the pads at -9.5 mm, 0.5 mm from closed
    assert contact_opening(narrow) - SQUEEZE < -0.010
    grasp = next(s for s in _scheduled(replace(plan_2a, stages=tuple(
        replace(st, gripper_action=None) for st in plan_2a.stages)), arm, [
        replace(e, width=narrow) for e in replay(plan_2a, arm, scene).events],
        "fast", set(), 0.01, plan_2a.settings["gripper"]["lead_s"], None).stages
        if s.gripper_action is not None and s.gripper_action.kind == "grasp")
    assert grasp.gripper == pytest.approx(-0.010)


@pytest.fixture(scope="module")
def first_pass_2c(arm):
    """The stack task posed for the optimiser, and its plan with the program's openings, as
    the first pass has them."""
    planner = get_planner("optimised")
    posed = task_problem(load_task(TASK_2C), planner, arm, planner.default_period,
                         planner.default_margin)
    return posed, planner.plan(posed.problem)


def test_fingers_that_would_touch_are_planned_again_at_their_narrow_opening(arm, planned,
                                                                            first_pass_2c):
    """On the stack, the optimiser's retreat from cube 2, planned with the program's open
    fingers, turns them: opening only as far as the next grasp needs, they would catch the
    cube. The verification sees that at the openings the fingers pass through. The task is
    then planned again with the fingers at that opening, which keeps them clear, in less time
    than opening that release fully first."""
    task = planned(TASK_2C, "optimised")
    plan = task.plan
    assert plan.verification.passed
    stretches = plan.settings["gripper"]["planned_narrow"]
    assert stretches and not plan.settings["gripper"]["program_openings"]
    _, first = first_pass_2c
    narrow = schedule_gripper(first, arm, task.scene, "fast")
    verdict = verify_plan(narrow, arm, task.scene, margin=0.005)
    assert not verdict.passed
    touching = [c for c in verdict.report.clearance.collisions if c.body.startswith("finger")]
    assert touching and {c.object for c in touching} <= {"cube 1", "cube 2", "cube 3"}
    sweeps = [a for a in verdict.report.gripper.actions if a.kind == "release"]
    assert sweeps and all(not a.problems for a in sweeps)
    wide = schedule_gripper(first, arm, task.scene, "fast", wide=frozenset(stretches))
    assert verify_plan(wide, arm, task.scene, margin=0.005).passed
    assert plan.whole_time < wide.whole_time
    for k in stretches:
        assert plan.stages[k].gripper < wide.stages[k].gripper  # not open all the way


def test_a_second_pass_whose_fingers_still_touch_keeps_the_programs_opening(arm,
                                                                           first_pass_2c):
    """Where planning again at the narrow opening does not give a plan that verifies, the
    stretches keep the program's opening, and the plan says so."""
    posed, first = first_pass_2c

    class SamePaths:
        """The first pass's plan again, whatever the openings: its fingers still touch."""

        def plan(self, problem):
            return first

    narrow = schedule_gripper(first, arm, posed.scene, "fast")
    verdict = verify_plan(narrow, arm, posed.scene, margin=0.005)
    touching = stretches_touching(narrow, arm, posed.scene, verdict)
    assert touching and not verdict.passed
    plan, verdict = _fingers_cleared(posed, SamePaths(), first, narrow, touching, 0.005)
    assert verdict.passed, verdict.summary
    assert "planned_narrow" not in plan.settings["gripper"]
    assert plan.settings["gripper"]["program_openings"] == sorted(touching)


def _run(arm, plan, tmp_path, **emulated):
    emulated.setdefault("arm", arm)
    q = plan.stages[0].q[0]
    ticks = dict(zip(arm.servos.joint_ids, arm.servos.to_ticks(q).tolist(), strict=True))
    ticks[arm.gripper.servo_id] = arm.gripper.ticks(plan.waypoints[0].gripper)
    with EmulatorProcess(start_ticks=ticks, **emulated) as emulator:
        settings = ExecutorSettings(port=emulator.path, allow_unverified=True, retries=6,
                                    gripper_timeout=1.0)
        executor = Executor(arm, settings, tmp_path / "run.log")
        return executor.run(plan)


def test_the_executor_lifts_once_the_grip_holds(arm, plan_2a, tmp_path):
    grasp = replace(plan_2a, stages=plan_2a.stages[:2])
    summary = _run(arm, grasp, tmp_path)
    assert summary.completed
    log = load_run_log(summary.log_path)
    events = [e for e in log.events if e["event"] in ("gripper", "gripper_done")]
    k = next(i for i, e in enumerate(events) if e["event"] == "gripper"
             and e["text"].endswith("a grasp"))
    held = events[k + 1]
    assert held["event"] == "gripper_done"
    assert held["current"] >= GRIP_SHARE * squeeze_current(GripperMove(
        pregrasp_opening(CUBE_SIZE), grasp.stages[0].gripper, ProfileRegisters(100, 20),
        CUBE_SIZE))
    # the goals stood on the grasp until the grip held, and moved on after it
    at_grasp = np.array(grasp.stages[0].q[-1])
    plan_cycles = [c for c in log.cycles if c["phase"] == "plan"]
    before = [c for c in plan_cycles if events[k]["t"] <= c["t"] <= held["t"]]
    after = [c for c in plan_cycles if c["t"] > held["t"]]
    assert before and all(np.allclose(c["meant"], at_grasp, atol=1e-6) for c in before)
    assert any(not np.allclose(c["meant"], at_grasp, atol=1e-4) for c in after)


def test_the_executor_stops_on_a_grip_that_does_not_hold(arm, plan_2a, tmp_path):
    grasp = replace(plan_2a, stages=plan_2a.stages[:2])
    with pytest.raises(ExecutionFault, match="the grip did not hold: the fingers closed"):
        _run(arm, grasp, tmp_path, grip_width=None)  # nothing between the fingers


def test_the_executor_times_out_on_a_grip_that_never_comes(arm, plan_2a, tmp_path):
    grasp = replace(plan_2a, stages=plan_2a.stages[:2])
    # something wider than the cube: the fingers stop short of where the grip would hold
    with pytest.raises(ExecutionFault, match="the grip did not hold within 1.0 s"):
        _run(arm, grasp, tmp_path, grip_width=CUBE_SIZE + 0.003)


def test_the_whole_task_takes_the_time_its_plan_says(arm, plan_2a, tmp_path):
    """The plan's whole-task time is the arm's, within 2%. A loaded test machine may stall
    the executor for whole periods; that time is the host's, and the run reports it."""
    summary = _run(arm, plan_2a, tmp_path)
    assert summary.completed
    assert summary.plan_s - summary.host_stall_s == pytest.approx(plan_2a.whole_time,
                                                                  rel=0.02)
    late = [e for e in summary.events if "after the plan has it done" in e]
    assert len(late) <= 1, late
    # the motion time alone would be far off
    assert abs(plan_2a.duration / summary.plan_s - 1) > 0.1


def test_a_host_stall_is_counted_apart_from_the_plans_time(arm, plan_2a, tmp_path,
                                                         monkeypatch):
    """The host stalling 0.1 s in the middle of a plan: the schedule moves on from then, and
    the summary counts the stall in `host_stall_s`."""
    grasp = replace(plan_2a, stages=plan_2a.stages[:2])
    write = Executor._write_goals
    writes = []

    def stalling(self, goal):
        writes.append(goal)
        if len(writes) == 40:
            time.sleep(0.1)
        return write(self, goal)

    monkeypatch.setattr(Executor, "_write_goals", stalling)
    summary = _run(arm, grasp, tmp_path)
    assert summary.completed and len(writes) > 40
    assert 0.08 <= summary.host_stall_s <= summary.plan_s
    assert "the host stalled" in "\n".join(summary.lines())


def test_a_plan_with_no_timing_still_runs(arm, plan_2a, tmp_path):
    """A plan from elsewhere, its gripper untimed: the executor waits for each command."""
    untimed = replace(plan_2a, stages=tuple(replace(s, gripper_action=None)
                                            for s in plan_2a.stages[:2]))
    assert isinstance(plan_2a.stages[0].gripper_action, GripperAction)
    summary = _run(arm, untimed, tmp_path)
    assert summary.completed and np.isfinite(summary.plan_s)


@pytest.mark.parametrize("planner", ["baseline", "baseline-scaled"])
def test_the_reference_program_keeps_its_gripper(planned, arm, planner):
    task = planned(TASK_2A, planner)
    actions = [s.gripper_action for s in task.plan.stages if s.gripper_action is not None]
    assert {(a.span_ms, a.acceleration_ms) for a in actions} == {(200, 50)}
    program = [w.gripper for w in task.program.waypoints]
    assert {s.gripper for s in task.plan.stages} <= set(program)
    # a release waits for the fingers all the way open, as the reference did
    fast = schedule_gripper(task.plan, arm, task.scene, "fast")
    assert task.plan.gripper_time > 1.3 * fast.gripper_time


def test_the_emulated_fingers_close_on_each_object_in_turn(arm):
    from tenaci_opt.hardware.emulator.emulator import BusEmulator
    from tenaci_opt.hardware.execute.port import open_port
    from tenaci_opt.hardware.execute.servo_bus import ServoBus

    gripper = arm.gripper
    widths = (0.030, CUBE_SIZE)
    with BusEmulator(ids=(15,), start_ticks={15: gripper.ticks(OPEN)},
                     grip_width=widths) as emulator:
        port = open_port(emulator.path, 1_000_000)
        try:
            bus = ServoBus(port, {15: "gripper"})
            for name, value in (("drive_mode", 4), ("torque_enable", 1)):
                bus.write(15, name, value)
            stood = []
            for _ in widths:
                bus.write(15, "goal_position", gripper.ticks(HOLD))
                time.sleep(0.6)
                stood.append(gripper.opening_of_ticks(bus.read_state([15]).ticks[0]))
                bus.write(15, "goal_position", gripper.ticks(OPEN))
                time.sleep(0.6)
            bus.write(15, "goal_position", gripper.ticks(HOLD))  # nothing left to close on
            time.sleep(0.6)
            stood.append(gripper.opening_of_ticks(bus.read_state([15]).ticks[0]))
        finally:
            port.closePort()
    tick = 0.0000183
    assert stood[0] == pytest.approx(contact_opening(0.030), abs=2 * tick)
    assert stood[1] == pytest.approx(contact_opening(CUBE_SIZE), abs=2 * tick)
    assert stood[2] == pytest.approx(HOLD, abs=2 * tick)


def test_holds_made_for_10_ms_fail_an_executor_at_50_ms(plan_2a, arm, planned):
    """The holds are whole cycles of the period they were made for; at a longer period the
    lag takes more of each, and the verification (the executor's pre-flight) says so."""
    scene = planned(TASK_2A, "optimised").scene
    assert verify_plan(plan_2a, arm, scene, margin=0.005, period=0.01).passed
    verdict = verify_plan(plan_2a, arm, scene, margin=0.005, period=0.05)
    assert not verdict.passed and "gripper stage" in verdict.summary
