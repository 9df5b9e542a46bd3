"""Drawing accuracy against time, as the servo model predicts it, on the demo-day pattern
(tasks/3-demo-day) and "ENJOY!" (tasks/3-enjoy); and ruckig's compute time per cycle.

    pip install -e . && python benchmarks/drawing.py [--out docs/figures/drawing-tradeoff.png]

- baseline: the reference's knobs, set-point period 0.1 / 0.05 s and a uniform time scale,
  streamed the coursework's way (every set-point a goal, 200/50 ms profile, 115200 Bd);
- optimised: the optimiser's drawing at decreasing paces, streamed with ruckig (10 ms, 30/10 ms
  profile, 1 Mbps), and its fastest drawing under tracking bounds (each stroke's own pace,
  found by halving: solve, simulate, adjust).

Goal (issue 5): the optimised drawing reaches the accuracy the model gives the reference's
27 s drawing in at most a third of the time the baseline needs for it.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tenaci_opt import Arm
from tenaci_opt.drawing_tradeoff import (
    TrackingBound,
    TrackingBoundError,
    baseline_point,
    fastest_within,
    optimised_point,
)
from tenaci_opt.pipeline import plan_task
from tenaci_opt.plotting import plot_tradeoff
from tenaci_opt.streaming import stream_plan

TASKS = Path(__file__).resolve().parents[1] / "tasks"
TASK_TIMES = (7.1, 9.0, 11.0, 15.0, 20.0, 27.0)  # s: 7.1 is the reference's own timing
PACES = (1.0, 0.7, 0.5, 0.35, 0.2)


def row(point) -> str:
    return (f"  {point.planner:<10}{point.setting:<28}{point.task_time:>8.2f}"
            f"{point.drawing_time:>9.2f}{point.rms_mm:>10.3f}{point.max_mm:>10.3f}")


def time_for(points, rms_mm: float) -> float:
    """The shortest task time at which a sweep reaches `rms_mm` (interpolated; inf if never)."""
    points = sorted(points, key=lambda p: p.task_time)
    for slower, faster in zip(points[1:], points[:-1], strict=False):
        if faster.rms_mm <= rms_mm:
            return faster.task_time
        if slower.rms_mm <= rms_mm:  # between the two, on a log scale of the error
            w = np.log(faster.rms_mm / rms_mm) / np.log(faster.rms_mm / slower.rms_mm)
            return faster.task_time + w * (slower.task_time - faster.task_time)
    return points[-1].task_time if points[-1].rms_mm <= rms_mm else float("inf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="drawing-tradeoff.png", help="the plot (png)")
    args = parser.parse_args()
    arm = Arm.default()
    series = {}
    for task in ("3-demo-day", "3-enjoy"):
        path = TASKS / f"{task}.toml"
        own = plan_task(path, "baseline", arm).plan.duration
        print(f"{task}: {'planner':<10}{'setting':<28}{'task s':>8}{'draw s':>9}"
              f"{'rms mm':>10}{'max mm':>10}")
        for period in (0.1, 0.05):
            points = [baseline_point(path, arm, period, t / own) for t in TASK_TIMES]
            series[f"{task} baseline, period {period:g} s"] = points
            for p in points:
                print(row(p))
        optimised = [optimised_point(path, arm, pace) for pace in PACES]
        series[f"{task} optimised"] = optimised
        for p in optimised:
            print(row(p))
        reference_27 = baseline_point(path, arm, 0.05, 27.0 / own)
        baseline_needs = min(time_for(series[f"{task} baseline, period {p:g} s"],
                                      reference_27.rms_mm) for p in (0.1, 0.05))
        print(f"  the reference's 27 s drawing, modelled: rms {reference_27.rms_mm:.3f} mm, "
              f"max {reference_27.max_mm:.3f} mm; the baseline needs {baseline_needs:.1f} s "
              "for that rms")
        bounds = [TrackingBound(0.5, 1.5), TrackingBound(reference_27.rms_mm,
                                                         reference_27.max_mm)]
        series[f"{task} optimised, fastest within a bound"] = within = []
        for bound in bounds:
            try:
                best = fastest_within(path, arm, bound)
                within.append(best)
                ratio = best.task_time / baseline_needs
                print(f"  fastest optimised within rms {bound.rms_mm:.3f} / max "
                      f"{bound.max_mm:.3f} mm: {best.task_time:.2f} s ({best.setting}; rms "
                      f"{best.rms_mm:.3f}, max {best.max_mm:.3f}); / baseline's time for "
                      f"the 27 s accuracy: {ratio:.3f} (goal <= 1/3)")
            except TrackingBoundError as exc:
                print(f"  within rms {bound.rms_mm:.3f} / max {bound.max_mm:.3f} mm: {exc}")
        print()
    saved = plot_tradeoff(series, args.out, reference_time=27.0)
    print(f"plot: {saved}")

    plan = plan_task(TASKS / "3-enjoy.toml", "optimised", arm).plan
    started = time.perf_counter()
    streamed = stream_plan(plan, arm.limits)
    wall = time.perf_counter() - started
    us = streamed.compute_us
    print(f"ruckig per cycle ({len(us)} cycles of 3-enjoy): median {np.median(us):.1f} us, "
          f"p99 {np.percentile(us, 99):.1f} us (goal < 50); whole stream {wall * 1000:.0f} ms")


if __name__ == "__main__":
    main()
