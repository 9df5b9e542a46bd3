"""The same plans before and after a change: every task file with every planner, written as
plan files, or compared with plan files written before.

    pip install -e . && python benchmarks/same_plans.py --write DIR     # before the change
    pip install -e . && python benchmarks/same_plans.py --compare DIR   # after it

The comparison walks each plan's JSON. Numbers must agree to 1e-9 (radians, seconds,
metres), everything else exactly, except the wall-clock times a plan records (`solve_s`,
`planning_s`). The checkout's own path is written as `<repo>`. It prints one row per plan
with its largest difference and exits 1 when any plan differs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from tenaci_opt import Arm, TenaciError, plan_task, save_plan

REPO = Path(__file__).resolve().parents[1]
TASKS = REPO / "tasks"
PLANNERS = ("baseline", "baseline-scaled", "optimised")
WALL_CLOCK = {"solve_s", "planning_s"}
TOLERANCE = 1e-9


def plan_name(task: Path, planner: str) -> str:
    return f"{task.stem}--{planner}.json"


def write_plans(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    arm = Arm.default()
    for task in sorted(TASKS.glob("*.toml")):
        for planner in PLANNERS:
            try:
                plan = plan_task(task, planner, arm).plan
            except TenaciError as exc:
                (out / plan_name(task, planner)).write_text(json.dumps({"error": str(exc)}))
                print(f"{task.stem:28s} {planner:16s} refused: {exc}")
                continue
            written = save_plan(plan, out / plan_name(task, planner))
            # the checkout's own path, so that two checkouts' plans compare
            written.write_text(written.read_text().replace(str(REPO), "<repo>"))
            print(f"{task.stem:28s} {planner:16s} written")


def differences(before, after, path: str = ""):
    """(path, size) of each difference: size is the gap between numbers, or inf."""
    if isinstance(before, bool) or isinstance(after, bool):
        if before is not after:
            yield path, float("inf")
    elif isinstance(before, int | float) and isinstance(after, int | float):
        if abs(before - after) > 0:
            yield path, abs(before - after)
    elif isinstance(before, dict) and isinstance(after, dict):
        for key in sorted(set(before) | set(after)):
            if key in WALL_CLOCK:
                continue
            if key not in before or key not in after:
                yield f"{path}.{key}", float("inf")
            else:
                yield from differences(before[key], after[key], f"{path}.{key}")
    elif isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            yield f"{path}[len]", float("inf")
        else:
            for index, (one, other) in enumerate(zip(before, after, strict=True)):
                yield from differences(one, other, f"{path}[{index}]")
    elif before != after:
        yield path, float("inf")


def compare_plans(before_dir: Path, after_dir: Path) -> bool:
    same = True
    print(f"{'task':28s} {'planner':16s} {'largest difference':>20s}  where")
    for before_file in sorted(before_dir.glob("*.json")):
        after_file = after_dir / before_file.name
        before = json.loads(before_file.read_text())
        after = json.loads(after_file.read_text()) if after_file.exists() else {"missing": 1}
        found = list(differences(before, after))
        largest = max(found, key=lambda item: item[1], default=("", 0.0))
        ok = largest[1] <= TOLERANCE
        same &= ok
        task, planner = before_file.stem.split("--")
        print(f"{task:28s} {planner:16s} {largest[1]:20.3g}  {largest[0] or '-'}"
              f"{'' if ok else '  DIFFERS'}")
    return same


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write", type=Path, help="folder to write the plans to")
    group.add_argument("--compare", type=Path, help="folder of plans written before")
    args = parser.parse_args()
    if args.write:
        write_plans(args.write)
        return
    after = Path(f"{args.compare}-after")
    write_plans(after)
    same = compare_plans(args.compare, after)
    print("the same plans" if same else "the plans differ")
    sys.exit(0 if same else 1)


if __name__ == "__main__":
    main()
