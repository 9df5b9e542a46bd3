"""Layouts as a lab draws them: the optimised planner on generated boards, 100 of each kind
(move, rotate, stack) with a fixed seed, every layout kept.

    pip install -e . && python benchmarks/layouts.py [--count 100] [--seed 21] [--workers 2]

Prints the share that plans verified with no fallback (each failure with its reason), the
task planner's time per task (median, max, and its share of the whole plan's; and again with
an empty store of prescreens, as a single plan meets it), and, on the
layouts where the reference program's own stops touch nothing, the plan's motion time with
the searched stops against the same planner given the reference's stops (the peer run, in
the same process): on all of them, on those where the reference lets every cube go as the
task says, and on those where it drops or tips one.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from tenaci_opt.batch import KINDS, generate_layouts


def one_layout(path: str) -> dict:
    from tenaci_opt import Arm, TenaciError, load_task, plan_task, verify_plan
    from tenaci_opt.planners import PlanningProblem
    from tenaci_opt.planners.optimised import OptimisedPlanner, OptimiserReport, OptimiserSettings
    from tenaci_opt.program import build_program, task_scene
    from tenaci_opt.task_planner import TaskInfeasibleError, choose_stops

    arm = Arm.default()
    planner = OptimisedPlanner(OptimiserSettings(threads=1))
    task = load_task(path)
    row = {"layout": Path(path).stem, "kind": task.kind}
    started = time.perf_counter()
    try:
        plan = plan_task(path, planner, arm).plan
    except TaskInfeasibleError as exc:
        # the refusal's own time: the search alone, given the scene and program as in plan
        scene, program = task_scene(task), build_program(task, arm)
        started = time.perf_counter()
        try:
            choose_stops(task, arm, scene, program)
        except TaskInfeasibleError:
            pass
        row.update(search_s=time.perf_counter() - started, status="refused", reason=str(exc),
                   alone_s=_search_alone(task, arm, scene, program))
        return row
    except TenaciError as exc:
        row.update(status="error", reason=str(exc))
        return row
    row["plan_s"] = time.perf_counter() - started
    row["search_s"] = plan.settings["task_planner"]["planning_s"]
    row["alone_s"] = _search_alone(task, arm, task_scene(task), build_program(task, arm))
    report = OptimiserReport.of(plan)
    fallbacks = report.fallbacks
    if not plan.verification.passed:
        row.update(status="failed", reason=plan.verification.summary)
    elif fallbacks:
        row.update(status="fallback", reason="; ".join(
            m.reason or "" for m in report.motions if m.status == "fallback"))
    else:
        row["status"] = "ok"
    row["duration"] = plan.duration
    gripper = plan.settings.get("gripper", {})
    row["planned_narrow"] = bool(gripper.get("planned_narrow"))
    row["program_openings"] = bool(gripper.get("program_openings"))
    notes = [t["reference"] for t in plan.settings["task_planner"]["transfers"]]
    row["reference_places_right"] = all(n.startswith(("taken", "clear, but")) for n in notes)
    # the peer: the same planner given the reference program's stops, where none touches
    scene = task_scene(task)
    reference = planner.plan(PlanningProblem(arm, build_program(task, arm).waypoints,
                                             planner.default_period, scene=scene))
    reference = replace(reference, verification=verify_plan(reference, arm, scene,
                                                            margin=planner.default_margin))
    peer = OptimiserReport.of(reference)
    clean = reference.verification.passed and not peer.fallbacks
    row["reference_clean"] = clean
    if clean and not peer.stops_turned:
        row["reference_duration"] = reference.duration
    return row


def _search_alone(task, arm, scene, program) -> float:
    """The task planner's time with none of the prescreen's misses kept from other layouts,
    as a single `plan` meets it."""
    from tenaci_opt.task_planner import Screens, TaskInfeasibleError, choose_stops

    started = time.perf_counter()
    try:
        choose_stops(task, arm, scene, program, prescreens=Screens())
    except TaskInfeasibleError:
        pass
    return time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=100, help="layouts per kind")
    parser.add_argument("--seed", type=int, default=21)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rows", help="also write every layout's row to this JSON file")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp())
    paths = [str(p) for kind in KINDS
             for p in generate_layouts(args.count, args.seed, folder, kind=kind)]
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        rows = list(pool.map(one_layout, paths))
    if args.rows:
        Path(args.rows).write_text(json.dumps(rows, indent=1))
    print(f"{len(rows)} generated layouts (seed {args.seed}, {args.count} per kind), "
          "optimised planner\n")
    print(f"{'kind':<8}{'layouts':>8}{'clean':>7}{'refused':>9}{'fallback':>9}{'failed':>8}")
    for kind in (*KINDS, "all"):
        mine = [r for r in rows if kind in ("all", r["kind"])]
        count = {s: sum(r.get("status") == s for r in mine)
                 for s in ("ok", "refused", "fallback", "failed")}
        print(f"{kind:<8}{len(mine):>8}{count['ok']:>7}{count['refused']:>9}"
              f"{count['fallback']:>9}{count['failed']:>8}")
    search = np.array([r["search_s"] for r in rows if "search_s" in r])
    share = np.array([r["search_s"] / r["plan_s"] for r in rows if "plan_s" in r
                      and r.get("status") != "refused"])
    alone = np.array([r["alone_s"] for r in rows if "alone_s" in r])
    print(f"\ntask planner per task: median {np.median(search):.3f} s, max {search.max():.3f} s;"
          f" share of the whole plan time: median {np.median(share):.1%}, max {share.max():.1%}")
    print(f"  the same with nothing kept from other layouts (a single plan): median "
          f"{np.median(alone):.3f} s, max {alone.max():.3f} s")
    print(f"narrow fingers touching after the first pass: planned again at the narrow "
          f"opening on {sum(r.get('planned_narrow', False) for r in rows)} layouts, the "
          f"program's opening kept on {sum(r.get('program_openings', False) for r in rows)}")
    paired = [r for r in rows if "reference_duration" in r and r.get("status") == "ok"]
    print("\nwhere the reference's stops touch nothing: plan time with the searched stops / "
          "with the reference's")
    for label, mine in (("all of them", paired),
                        ("the reference lets every cube go as the task says",
                         [r for r in paired if r["reference_places_right"]]),
                        ("it drops or tips a cube somewhere",
                         [r for r in paired if not r["reference_places_right"]])):
        if not mine:
            print(f"  {label}: none")
            continue
        ratio = np.array([r["duration"] / r["reference_duration"] for r in mine])
        total = sum(r["duration"] for r in mine) / sum(r["reference_duration"] for r in mine)
        worst = mine[int(np.argmax(ratio))]["layout"]
        print(f"  {label} ({len(mine)} layouts): total {total:.3f}, median "
              f"{np.median(ratio):.3f}, max {ratio.max():.3f} ({worst}), slower by more than "
              f"0.1% on {int(np.sum(ratio > 1.001))}")
    before = [r for r in rows if "reference_clean" in r]
    rescued = [r["layout"] for r in before if not r["reference_clean"] and r.get("status") == "ok"]
    print(f"\nthe reference's stops (turned where in contact, as before the task planner): "
          f"{sum(r['reference_clean'] for r in before)} of {len(before)} clean; "
          f"{len(rescued)} layouts clean now that were not: {', '.join(rescued)}")
    print("\nfailures:")
    for r in rows:
        if r.get("status") != "ok":
            print(f"  {r['layout']} ({r['kind']}): {r.get('status')}: {r.get('reason', '')}")


if __name__ == "__main__":
    main()
