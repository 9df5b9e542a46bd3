"""The whole task's time, planned and as the arm takes it: every task file planned with the
optimised planner and with `baseline-scaled` (the peer, with the same gripper model), each run
by the executor on the bus emulator (its own process, the servo model's own servos), one at a
time.

    pip install -e '.[bench]' && python benchmarks/whole_task.py [--tasks 2a-demo-day ...]

Prints per plan: its verdict, motion time, planned whole-task time (motions and the holds for
the gripper), the executed time (first goal to last, from the executor's own clock) and their
ratio (goal: within 2%); the gripper's holds with the reference's handling (full travel under
the coursework's profile, waited for) and as planned, grasps and releases apart; and the
executed optimised / baseline-scaled ratio on tasks 2a-2c (goal: at most 0.25).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from tenaci_opt import Arm, plan_task
from tenaci_opt.hardware.emulator import EmulatorProcess
from tenaci_opt.hardware.execute import ExecutionFault, Executor, ExecutorSettings
from tenaci_opt.planners import schedule_gripper
from tenaci_opt.world import replay

TASKS = Path(__file__).resolve().parents[1] / "tasks"
PLANNERS = ("optimised", "baseline-scaled")
PEER_TASKS = ("2a-demo-day", "2b-demo-day", "2c-demo-day")


def holds_by_kind(plan) -> dict[str, float]:
    out = {"grasp": 0.0, "release": 0.0, "move": 0.0}
    for stage in plan.stages:
        if stage.gripper_action is not None:
            out[stage.gripper_action.kind] += stage.gripper_action.hold_s
    return out


def execute(arm: Arm, plan, scene, folder: Path) -> tuple[float | None, str]:
    q = plan.stages[0].q[0]
    ticks = dict(zip(arm.servos.joint_ids, arm.servos.to_ticks(q).tolist(), strict=True))
    ticks[arm.gripper.servo_id] = arm.gripper.ticks(plan.waypoints[0].gripper)
    # the emulated fingers close on the task's own objects, in the order the world has them
    widths = tuple(e.width for e in replay(plan, arm, scene).events if e.kind == "grasp")
    with EmulatorProcess(start_ticks=ticks, arm=arm, grip_width=widths or None) as emulator:
        # the peer's plans touch the holders (the emulator has none): run as timed, not vetted
        settings = ExecutorSettings(port=emulator.path, allow_unverified=True)
        executor = Executor(arm, settings, folder / f"run-{len(list(folder.iterdir()))}.log")
        try:
            summary = executor.run(plan)
        except ExecutionFault as exc:
            return None, f"stopped: {exc}"
    late = sum("after the plan has it done" in e for e in summary.events)
    # the executed time counts the host's stalls too: the note says how much of it they were
    stalls = f", host stalls {summary.host_stall_s:.2f} s" if summary.host_stall_s else ""
    return summary.plan_s, f"{late} gripper waits{stalls}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", help="task names (default: every task file)")
    args = parser.parse_args()
    names = args.tasks or sorted(p.stem for p in TASKS.glob("*.toml"))
    arm = Arm.default()
    rows, executed = [], {}
    with tempfile.TemporaryDirectory() as folder:
        for name in names:
            for planner in PLANNERS:
                if planner != "optimised" and name not in PEER_TASKS:
                    continue
                task = plan_task(TASKS / f"{name}.toml", planner, arm)
                plan = task.plan
                before = holds_by_kind(schedule_gripper(plan, arm, task.scene, "reference"))
                after = holds_by_kind(plan)
                seconds, note = execute(arm, plan, task.scene, Path(folder))
                executed[name, planner] = seconds
                rows.append((name, planner, plan, before, after, seconds, note))
                print(f"  {name} {planner}: planned {plan.whole_time:.2f} s, executed "
                      + ("-" if seconds is None else f"{seconds:.2f} s") + f" ({note})",
                      flush=True)
    print("\n| task | planner | verified | motion (s) | planned whole (s) | executed (s) | "
          "executed / planned | gripper holds, reference handling -> planned (s) | notes |")
    print("|---|---|---|---|---|---|---|---|---|")
    ratios = []
    for name, planner, plan, before, after, seconds, note in rows:
        ratio = None if seconds is None else seconds / plan.whole_time
        if ratio is not None and plan.verification.passed:
            ratios.append(ratio)
        holds = (f"{sum(before.values()):.2f} -> {sum(after.values()):.2f} (grasps "
                 f"{before['grasp']:.2f} -> {after['grasp']:.2f}, releases "
                 f"{before['release']:.2f} -> {after['release']:.2f})")
        print(f"| {name} | {planner} | {'yes' if plan.verification.passed else 'no'} | "
              f"{plan.duration:.2f} | {plan.whole_time:.2f} | "
              + ("-" if seconds is None else f"{seconds:.2f}") + " | "
              + ("-" if ratio is None else f"{ratio:.3f}") + f" | {holds} | {note} |")
    if ratios:
        worst = max(ratios, key=lambda r: abs(r - 1))
        print(f"\nexecuted / planned over the {len(ratios)} verified plans: worst {worst:.3f}, "
              f"median {np.median(ratios):.3f} (goal: within 0.98-1.02)")
    for name in PEER_TASKS:
        mine, peer = executed.get((name, "optimised")), executed.get((name, "baseline-scaled"))
        if mine and peer:
            print(f"{name}: executed optimised / baseline-scaled {mine / peer:.3f} "
                  f"({mine:.2f} / {peer:.2f} s; goal <= 0.25)")


if __name__ == "__main__":
    main()
