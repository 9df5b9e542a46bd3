"""The first optimised plan on a machine, as a new user runs it: `tenaci-opt plan` with an
empty cache, against the same command compiling everything first (as before the first-run
path) and against a run that finds the warm-up's functions compiled.

    pip install -e . && python benchmarks/first_run.py [--task tasks/2c-demo-day.toml]

Each run is a new process with its own cache folder. Goal (issue 25): the first plan at most
10 s, and no later run slower than before.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def timed_plan(task: Path, cache: Path, out: Path, compile_now: bool = False) -> tuple[float, str]:
    environment = {**os.environ, "TENACI_OPT_CACHE": str(cache)}
    environment.pop("TENACI_OPT_COMPILE", None)
    if compile_now:
        environment["TENACI_OPT_COMPILE"] = "1"
    started = time.perf_counter()
    run = subprocess.run(["tenaci-opt", "plan", str(task), "--planner", "optimised",
                          "--out", str(out)], env=environment, capture_output=True, text=True)
    took = time.perf_counter() - started
    if run.returncode != 0:
        raise SystemExit(f"tenaci-opt plan failed:\n{run.stdout}{run.stderr}")
    return took, run.stdout


def wait_for_warm_up(cache: Path, timeout: float = 600.0) -> float:
    started = time.perf_counter()
    while not list(cache.glob("compiled-*")):
        if time.perf_counter() - started > timeout:
            raise SystemExit(f"no warm-up marker in {cache} after {timeout:.0f} s")
        time.sleep(0.5)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", type=Path, default=REPO / "tasks" / "2c-demo-day.toml")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        compiling, _ = timed_plan(args.task, folder / "compiling", folder / "a.json", True)
        first, said = timed_plan(args.task, folder / "first", folder / "b.json")
        assert "compiled for the next run" in said, said
        warm_up = wait_for_warm_up(folder / "first")
        warm, said = timed_plan(args.task, folder / "first", folder / "c.json")
        assert "compiled for the next run" not in said, said
    print(f"task: {args.task.name}, each run a new process with an empty cache folder\n")
    print(f"{'run':58s} {'time (s)':>9s} {'/ warm':>7s}")
    rows = [("compiling everything first (before the first-run path)", compiling),
            ("first run: CasADi's own functions, compiled afterwards", first),
            ("the next run, after the background warm-up", warm)]
    for name, seconds in rows:
        print(f"{name:58s} {seconds:9.2f} {seconds / warm:7.2f}")
    print(f"\nthe warm-up finished {warm_up:.1f} s after the first run ended")
    print(f"first run: {'within' if first <= 10 else 'over'} the 10 s goal")


if __name__ == "__main__":
    main()
