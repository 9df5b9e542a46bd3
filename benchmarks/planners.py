"""Optimised against baseline-scaled, task by task, and each optimised motion against a lower
bound on what any planner could achieve (`tenaci_opt.studies.time_bound`): the larger of
ruckig's jerk-limited rest-to-rest optimum between the motion's ends and TOPP-RA's
time-optimal timing of the optimised joint path, each joint's speed held to what the jerk
lets it reach from rest at either end. Everything runs in this process.

    pip install -e '.[bench]' && python benchmarks/planners.py [--tasks 2a-demo-day ...]

Goals (issue 4): optimised / baseline-scaled <= 0.6 on tasks 2a-2c with clearance >= 5 mm;
optimised / lower bound <= 1.05; median solve <= 30 ms per motion; the stack task < 3 s.
The table plans one motion at a time (each solve's own time); the stack task is timed as a user
runs it (the default: motions solved two at a time) and one at a time.

A third table times unobstructed rest-to-rest motions (random configurations, one free phase)
against ruckig under identical limits: how close the transcription itself comes to the
jerk-limited optimum when no path constraint is in the way.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from tenaci_opt import Arm, plan_task
from tenaci_opt.studies import motion_bound
from tenaci_opt.task_planner import rest_to_rest

TASKS = Path(__file__).resolve().parents[1] / "tasks"


STACK_TIMING = """
import sys, time
from tenaci_opt import Arm
from tenaci_opt.planners.optimised import OptimiserSettings
from tenaci_opt import plan_task
from tenaci_opt.planners.optimised import OptimisedPlanner
arm = Arm.default()
seconds = []
for planner in ("optimised", "optimised", OptimisedPlanner(OptimiserSettings(threads=1))):
    started = time.perf_counter()
    plan_task(sys.argv[1], planner, arm)
    seconds.append(time.perf_counter() - started)
print(*seconds)
"""


def stack_timings(stack: Path, cached_runs: int = 3) -> None:
    """The stack task planned and verified in new processes: the first with an empty compiler
    cache (a machine's first plan: every knot function compiled), then `cached_runs` with it
    filled (any later process; the median and range, this machine being noisy), each then
    planned again in the same process (its NLPs built)."""
    from tenaci_opt.planners.optimised import OptimiserSettings

    threads = OptimiserSettings().threads
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "TENACI_OPT_CACHE": cache}
        runs = []
        for _ in range(1 + cached_runs):
            out = subprocess.run([sys.executable, "-c", STACK_TIMING, str(stack)], env=env,
                                 capture_output=True, text=True, check=True).stdout
            runs.append([float(v) for v in out.split()])
    (empty, again_empty, _), cached = runs[0], np.array(runs[1:])
    print(f"stack task (2c-demo-day), plan + verify in a new process ({threads} motions solved "
          f"at once): {empty:.2f} s with nothing compiled yet (a machine's first plan), "
          f"{np.median(cached[:, 0]):.2f} s (median of {cached_runs}, "
          f"{cached[:, 0].min():.2f}-{cached[:, 0].max():.2f}) with the compiled functions "
          f"cached (goal < 3 s); planned again in the same process: "
          f"{np.median(cached[:, 1]):.2f} s (and {again_empty:.2f}), one motion at a time "
          f"{np.median(cached[:, 2]):.2f} s\n")


def free_motion_ratios(arm, intervals: int, trials: int, seed: int = 0) -> list[float]:
    """Optimised / ruckig durations of unobstructed rest-to-rest motions."""
    from tenaci_opt.planners.optimised import (
        OptimiserSettings,
        kept_bounds,
        solve_unobstructed,
    )

    settings, limits = OptimiserSettings(), arm.limits
    velocity, acceleration, _ = kept_bounds(limits, settings)
    same = replace(limits, velocity=tuple(velocity), acceleration=tuple(acceleration))
    rng = np.random.default_rng(seed)
    lower, upper = np.array(limits.lower) / 2, np.array(limits.upper) / 2
    ratios = []
    for _ in range(trials):
        q0, q1 = rng.uniform(lower, upper), rng.uniform(lower, upper)
        solution = solve_unobstructed(arm, q0, q1, intervals, settings)
        ratios.append(solution.duration / rest_to_rest(same, q0, q1))
    return ratios


def solver_table(arm, paths) -> None:
    """The same NLPs solved by fatrop (IPOPT where it fails, the default) and by IPOPT alone:
    solve time per motion and the plan's duration."""
    from tenaci_opt.planners.optimised import OptimisedPlanner, OptimiserReport, OptimiserSettings

    if not paths:
        return
    print(f"{'solver':<26}{'fatrop med ms':>14}{'ipopt med ms':>14}{'ratio':>7}"
          f"{'fatrop s':>10}{'ipopt s':>9}{'fatrop->ipopt':>15}")
    for path in paths:
        runs = {}
        for solver in ("fatrop", "ipopt"):
            planner = OptimisedPlanner(OptimiserSettings(solver=solver, threads=1))
            plan_task(path, planner, arm)  # every NLP built
            planned = plan_task(path, planner, arm)
            report = OptimiserReport.of(planned.plan).motions
            runs[solver] = ([m.solve_s * 1000 for m in report if m.solve_s is not None],
                            planned.plan.duration,
                            sum(m.solver == "ipopt" for m in report))
        fatrop, ipopt = runs["fatrop"], runs["ipopt"]
        print(f"{path.stem:<26}{np.median(fatrop[0]):>14.0f}{np.median(ipopt[0]):>14.0f}"
              f"{np.median(fatrop[0]) / np.median(ipopt[0]):>7.2f}{fatrop[1]:>10.2f}"
              f"{ipopt[1]:>9.2f}{fatrop[2]:>15}")
    print("(fatrop->ipopt: motions IPOPT solved in the fatrop run, going on from where fatrop "
          "stopped: those fatrop failed)\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="*", help="task file stems (default: all)")
    args = parser.parse_args()
    arm = Arm.default()
    paths = sorted(TASKS.glob("*.toml"))
    if args.tasks:
        paths = [p for p in paths if p.stem in args.tasks]

    stack = TASKS / "2c-demo-day.toml"
    if stack in paths:
        stack_timings(stack)

    from tenaci_opt.planners.optimised import OptimisedPlanner, OptimiserReport, OptimiserSettings

    # each solve's time on its own: two at once share the cores' caches and run slower each
    one_at_a_time = OptimisedPlanner(OptimiserSettings(threads=1))

    from tenaci_opt.planners.optimised import VELOCITY_SHARE

    # the same bound with the velocity the plans keep to (a share of the arm's: the servos'
    # headroom under load)
    kept = replace(arm.limits, velocity=tuple(v * VELOCITY_SHARE for v in arm.limits.velocity))
    print(f"{'task':<26}{'scaled s':>9}{'optim s':>9}{'ratio':>7}{'whole s':>13}{'ratio':>7}"
          f"{'transit mm':>12}{'anywhere mm':>13}{'solve med/p95 ms':>18}{'task s':>8}"
          f"{'fallbk':>7}{'vs bound med/max':>18}")
    all_solves, all_iterations = [], []
    ratios_by = {"bound": [], "at the kept velocity": [], "without the ramps": []}
    binding: list[str] = []
    for path in paths:
        scaled = plan_task(path, "baseline-scaled", arm, margin=0.005)
        started = time.perf_counter()
        optimised = plan_task(path, one_at_a_time, arm)
        task_seconds = time.perf_counter() - started
        report = OptimiserReport.of(optimised.plan).motions
        solves = [m.solve_s * 1000 for m in report if m.solve_s is not None]
        all_iterations += [sum(m.iterations.values()) for m in report if m.iterations]
        ratios = []
        for stage in optimised.plan.stages:
            if stage.interpolation != "optimised" or stage.duration < 1e-6 or \
                    np.ptp(stage.q, axis=0).max() < 1e-6:
                continue
            bound = motion_bound(stage.q, arm.limits)
            ratios.append(stage.duration / bound.seconds)
            binding.append(bound.binding)
            ratios_by["at the kept velocity"].append(
                stage.duration / motion_bound(stage.q, kept).seconds)
            # the bound before the ramps (TOPP-RA finds nothing on some very short strokes)
            ratios_by["without the ramps"].append(
                stage.duration / float(np.fmax(bound.toppra, bound.ruckig)))
        all_solves += solves
        ratios_by["bound"] += ratios

        def mm(planned, key):
            value = getattr(planned.plan.verification.report, key)
            return f"{value * 1000:.1f}" if value is not None else "-"

        transit = f"{mm(scaled, 'min_clearance_in_transit_m')}/" \
                  f"{mm(optimised, 'min_clearance_in_transit_m')}"
        anywhere = f"{mm(scaled, 'min_clearance_m')}/{mm(optimised, 'min_clearance_m')}"
        solve = (f"{np.median(solves):.0f}/{np.percentile(solves, 95):.0f}" if solves else "-")
        bound_text = (f"{np.median(ratios):.2f}/{np.max(ratios):.2f}" if ratios else "-")
        fallbacks = OptimiserReport.of(optimised.plan).fallbacks
        whole = f"{scaled.plan.whole_time:.2f}/{optimised.plan.whole_time:.2f}"
        print(f"{path.stem:<26}{scaled.plan.duration:>9.2f}{optimised.plan.duration:>9.2f}"
              f"{optimised.plan.duration / scaled.plan.duration:>7.2f}{whole:>13}"
              f"{optimised.plan.whole_time / scaled.plan.whole_time:>7.2f}{transit:>12}"
              f"{anywhere:>13}{solve:>18}{task_seconds:>8.1f}{fallbacks:>7}{bound_text:>18}")
    print("whole s: the whole task as planned (motions and the holds for the gripper, the "
          "same gripper model for both), baseline-scaled/optimised, and their ratio;")
    print("transit mm: minimum FCL clearance away from the grasp and release legs (where the "
          "5 mm margin applies), baseline-scaled / optimised;\nanywhere mm: including those "
          "legs and the stops the task fixed")
    if all_solves:
        ratios = ratios_by["bound"]
        counts = {name: binding.count(name) for name in ("toppra_ramps", "ruckig", "toppra")}
        print(f"all motions: median solve {np.median(all_solves):.0f} ms (goal 30; a median "
              f"{np.median(all_iterations):.0f} iterations)")
        print(f"optimised / lower bound over the {len(ratios)} motions: median "
              f"{np.median(ratios):.4f} (goal 1.05), least {np.min(ratios):.4f}; the bound is "
              f"TOPP-RA's with the jerk's ramps on {counts['toppra_ramps']}, ruckig's on "
              f"{counts['ruckig']}, TOPP-RA's without the ramps on {counts['toppra']}")
        print(f"against the bound at the velocity the plans keep to ({VELOCITY_SHARE} of the "
              f"arm's): median {np.median(ratios_by['at the kept velocity']):.4f}; against the "
              f"bound without the ramps (TOPP-RA and ruckig alone): median "
              f"{np.nanmedian(ratios_by['without the ramps']):.4f}\n")

    solver_table(arm, [p for p in paths if p.stem in ("2a-demo-day", "2b-demo-day",
                                                      "2c-demo-day", "3-demo-day")])

    print(f"{'unobstructed motions':<26}{'intervals':>10}{'optimised / ruckig med/max':>30}")
    for intervals in (8, 16, 24):
        ratios = free_motion_ratios(arm, intervals, trials=10)
        print(f"{'':<26}{intervals:>10}{np.median(ratios):>21.3f}/{np.max(ratios):.3f}")
    print("(ruckig with the optimiser's acceleration headroom; the planner uses 16 intervals "
          "per free phase)")


if __name__ == "__main__":
    main()
