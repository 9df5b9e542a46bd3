"""Optimised against baseline-scaled, task by task, and each optimised motion against a lower
bound on what any planner could achieve: the larger of TOPP-RA's time-optimal duration on the
optimised joint path (velocity and acceleration limits) and ruckig's time-optimal
rest-to-rest duration between the motion's end configurations (velocity, acceleration and
jerk limits). Everything runs in this process.

    pip install -e '.[bench]' && python benchmarks/planners.py [--tasks 2a-demo-day ...]

Goals (issue 4): optimised / baseline-scaled <= 0.6 on tasks 2a-2c with clearance >= 5 mm;
optimised / lower bound <= 1.05; median solve <= 30 ms per motion; the stack task < 3 s.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tenaci_opt import Arm
from tenaci_opt.pipeline import plan_task

TASKS = Path(__file__).resolve().parents[1] / "tasks"


def toppra_duration(q: np.ndarray, limits) -> float:
    import toppra
    import toppra.algorithm as algorithm
    import toppra.constraint as constraint

    keep = np.concatenate([[True], np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-9])
    q = q[keep]
    if len(q) < 2:
        return 0.0
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])
    path = toppra.SplineInterpolator(s / s[-1], q)
    v, a = np.array(limits.velocity), np.array(limits.acceleration)
    instance = algorithm.TOPPRA([constraint.JointVelocityConstraint(np.column_stack([-v, v])),
                                 constraint.JointAccelerationConstraint(
                                     np.column_stack([-a, a]))],
                                path, parametrizer="ParametrizeConstAccel")
    trajectory = instance.compute_trajectory()
    return float(trajectory.duration) if trajectory is not None else float("nan")


def ruckig_duration(q0, q1, limits) -> float:
    from ruckig import InputParameter, Ruckig, Trajectory

    generator = Ruckig(4)
    given = InputParameter(4)
    given.current_position, given.target_position = list(q0), list(q1)
    given.max_velocity = list(limits.velocity)
    given.max_acceleration = list(limits.acceleration)
    given.max_jerk = list(limits.jerk)
    trajectory = Trajectory(4)
    generator.calculate(given, trajectory)
    return float(trajectory.duration)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", help="task file stems (default: all)")
    args = parser.parse_args()
    arm = Arm.default()
    paths = sorted(TASKS.glob("*.toml"))
    if args.tasks:
        paths = [p for p in paths if p.stem in args.tasks]
    print(f"{'task':<26}{'scaled s':>9}{'optim s':>9}{'ratio':>7}{'clear mm':>16}"
          f"{'solve med/p95 ms':>18}{'task s':>8}{'fallbk':>7}{'vs bound med/max':>18}")
    for path in paths:
        scaled = plan_task(path, "baseline-scaled", arm)
        started = time.perf_counter()
        optimised = plan_task(path, "optimised", arm)
        task_seconds = time.perf_counter() - started
        report = optimised.plan.settings["optimiser"]["motions"]
        solves = [m["solve_s"] * 1000 for m in report if "solve_s" in m]
        ratios = []
        for stage in optimised.plan.stages:
            if stage.interpolation != "optimised" or stage.duration < 1e-6 or \
                    np.ptp(stage.q, axis=0).max() < 1e-6:
                continue
            bound = max(toppra_duration(stage.q, arm.limits),
                        ruckig_duration(stage.q[0], stage.q[-1], arm.limits))
            ratios.append(stage.duration / bound)
        clear = (f"{(scaled.plan.verification.details['min_clearance_m'] or 0) * 1000:.1f}/"
                 f"{(optimised.plan.verification.details['min_clearance_m'] or 0) * 1000:.1f}")
        solve = (f"{np.median(solves):.0f}/{np.percentile(solves, 95):.0f}" if solves else "-")
        bound_text = (f"{np.median(ratios):.2f}/{np.max(ratios):.2f}" if ratios else "-")
        fallbacks = optimised.plan.settings["optimiser"]["fallbacks"]
        print(f"{path.stem:<26}{scaled.plan.duration:>9.2f}{optimised.plan.duration:>9.2f}"
              f"{optimised.plan.duration / scaled.plan.duration:>7.2f}{clear:>16}{solve:>18}"
              f"{task_seconds:>8.1f}{fallbacks:>7}{bound_text:>18}")
    print("clear mm: minimum clearance, baseline-scaled / optimised (FCL, whole plan)")


if __name__ == "__main__":
    main()
