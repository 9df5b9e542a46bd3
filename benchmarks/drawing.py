"""Drawing accuracy against time on the demo-day pattern (tasks/3-demo-day), as the servo model
predicts it over its parameter band; and ruckig's compute time per cycle.

    pip install -e . && python benchmarks/drawing.py [--samples 24] [--out FIGURE]

- The reference's drawings at 7, 11 and 27 s, streamed as the coursework did (four
  acknowledged writes per set-point at 115200 Bd, then 25 ms; those are the times the arm
  took), each with the band's median and worst shape error.
- Whether the band agrees with the coursework report: 27 s almost perfect, 7 s visibly off.
- The optimised drawing's fastest time within the visible bound (0.5 mm of shape error in the
  band's worst case), with and without compensation, as a ratio to the time the reference
  needs for that worst-case accuracy (goal: at most 1/3); and that drawing on a fresh band
  (another seed), since it was chosen on this one.
- What the compensation leaves when it knows each parameter set exactly (a perfect
  calibration), at the slowest pace the table shows.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tenaci_opt import Arm, plan_task, stream_plan
from tenaci_opt.servo import BAND_SAMPLES, coursework_stream
from tenaci_opt.studies import (
    VISIBLE,
    TrackingBound,
    TrackingBoundError,
    baseline_point,
    coursework_band,
    coursework_scale,
    drawing_band,
    fastest_within,
    on_band,
    optimised_point,
    own_model_point,
)
from tenaci_opt.viz import plot_tradeoff

TASK = Path(__file__).resolve().parents[1] / "tasks" / "3-demo-day.toml"
REPORTED = (7.0, 11.0, 27.0)  # s: the report's drawings
SWEEP = (7.0, 9.0, 11.0, 15.0, 20.0, 27.0, 40.0, 60.0)  # s as the arm took them
PACES = (1.0, 0.5, 0.2)
FRESH_SEED = 1  # of a second band, on which each fastest drawing is checked
MEASURES = (("shape_max_mm", "shape max"), ("shape_rms_mm", "shape rms"),
            ("max_mm", "on sheet max"))


def row(point) -> str:
    cells = "".join(f"{point.median(m):>9.3f}{point.worst(m):>8.3f}" for m, _ in MEASURES)
    return f"  {point.planner:<10}{point.setting:<40}{point.task_time:>7.2f}{cells}"


def header() -> str:
    names = "".join(f"{label:>17}" for _, label in MEASURES)
    return (f"  {'planner':<10}{'setting':<40}{'time s':>7}{names}\n"
            f"  {'':<57}" + "   median   worst" * len(MEASURES))


def time_needed(points, bound_mm: float) -> float:
    """The shortest time at which the sweep's worst shape max is within `bound_mm`
    (interpolated on a log scale of the error; inf if never)."""
    points = sorted(points, key=lambda p: p.task_time)
    errors = [p.worst("shape_max_mm") for p in points]
    for k, (point, error) in enumerate(zip(points, errors, strict=True)):
        if error <= bound_mm:
            if k == 0:
                return point.task_time
            w = np.log(errors[k - 1] / bound_mm) / np.log(errors[k - 1] / error)
            return points[k - 1].task_time + w * (point.task_time - points[k - 1].task_time)
    return float("inf")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=BAND_SAMPLES,
                        help="parameter sets in the band")
    parser.add_argument("--out", default="drawing-tradeoff.png", help="the plot (png)")
    args = parser.parse_args()
    arm = Arm.default()
    reference_band = coursework_band(args.samples)
    band = drawing_band(samples=args.samples)
    fresh_band = drawing_band(samples=args.samples, seed=FRESH_SEED)
    own = coursework_stream(plan_task(TASK, "baseline", arm, period=0.05).plan).duration
    print(f"{TASK.name}: the reference's own timing takes {own:.1f} s streamed as the "
          f"coursework did; band of {args.samples} parameter sets (seed 0); shape error: the "
          "marks off the strokes once the whole drawing is shifted onto them (mm)")
    print(header())
    sweep = [baseline_point(TASK, arm, 0.05, coursework_scale(TASK, arm, 0.05, t),
                            reference_band) for t in SWEEP]
    for point in sweep:
        print(row(point))
    reported = {t: min(sweep, key=lambda p, t=t: abs(p.task_time - t)) for t in REPORTED}
    fine, coarse = reported[27.0], reported[7.0]
    print(f"  the report: 27 s almost perfect, 7 s visibly off. The band: 27 s draws within "
          f"{fine.median('shape_max_mm'):.2f} mm (median) and {fine.worst('shape_max_mm'):.2f}"
          f" mm (worst) of shape error, 7 s within {coarse.median('shape_max_mm'):.2f} / "
          f"{coarse.worst('shape_max_mm'):.2f} mm.")
    agrees = fine.worst("shape_max_mm") <= VISIBLE.max_mm < coarse.median("shape_max_mm")
    print("  agrees with the report" if agrees else
          "  does NOT agree with the report: " + (
              "the 27 s drawing is visibly off in the band's worst case"
              if fine.worst("shape_max_mm") > VISIBLE.max_mm
              else "the 7 s drawing is within a pen line"))
    needs = time_needed(sweep, VISIBLE.max_mm)
    print(f"  the reference needs {needs:.1f} s for {VISIBLE.max_mm} mm of shape error in "
          f"the band's worst case" if np.isfinite(needs) else
          f"  the reference never draws within {VISIBLE.max_mm} mm in the band's worst case "
          f"up to {SWEEP[-1]:.0f} s")
    # the visible bound, and the 27 s drawing's own worst case (which the reference reaches)
    bounds = [("the visible bound", VISIBLE, needs),
              ("the 27 s drawing's worst case",
               TrackingBound(fine.worst("shape_rms_mm"), fine.worst("shape_max_mm")),
               fine.task_time)]
    print()
    print(header())
    series = {"reference (coursework stream)": sweep}
    for compensate in (False, True):
        how = ", compensated" if compensate else ""
        paced = [optimised_point(TASK, arm, pace, band, compensate=compensate)
                 for pace in PACES]
        for point in paced:
            print(row(point))
        series[f"optimised{how}"] = paced
        for name, bound, reference_time in bounds:
            try:
                best = fastest_within(TASK, arm, bound, band, compensate=compensate)
            except TrackingBoundError as exc:
                print(f"  within {name}{how}: {exc}")
                continue
            print(row(best))
            ratio = (f"{best.task_time / reference_time:.3f} of the reference's "
                     f"{reference_time:.1f} s (goal <= 1/3)" if np.isfinite(reference_time)
                     else "the reference never gets there")
            print(f"  fastest within {name} (shape rms {bound.rms_mm:.2f}, max "
                  f"{bound.max_mm:.2f} mm in the band's worst case){how}: "
                  f"{best.task_time:.2f} s; {ratio}")
            fresh = on_band(arm, best, fresh_band)
            print(f"    the same drawing on a fresh band ({args.samples} sets, seed "
                  f"{FRESH_SEED}): worst shape rms {fresh.worst('shape_rms_mm'):.3f}, max "
                  f"{fresh.worst('shape_max_mm'):.3f} mm; "
                  + ("keeps the bound" if bound.holds(fresh.band) else "does NOT keep it"))
    own = own_model_point(TASK, arm, PACES[-1], band)
    print(row(own))
    print(f"  compensated for each set's own model (a perfect calibration) at pace {PACES[-1]}: "
          f"worst {own.worst('shape_max_mm'):.2f} mm, where the nominal model's compensation "
          f"leaves {series['optimised, compensated'][-1].worst('shape_max_mm'):.2f} mm")
    print()
    saved = plot_tradeoff(series, args.out, reference_time=27.0, measure="shape_max_mm")
    print(f"plot: {saved}")

    plan = plan_task(TASK.parent / "3-enjoy.toml", "optimised", arm).plan
    started = time.perf_counter()
    streamed = stream_plan(plan, arm.limits)
    wall = time.perf_counter() - started
    us = streamed.compute_us
    print(f"ruckig per cycle ({len(us)} cycles of 3-enjoy): median {np.median(us):.1f} us, "
          f"p99 {np.percentile(us, 99):.1f} us (goal < 50); whole stream {wall * 1000:.0f} ms")


if __name__ == "__main__":
    main()
