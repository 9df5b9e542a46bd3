"""Batch throughput: problems per second on 1 and 2 local worker processes and through a Dask
LocalCluster (2 workers), on the same generated layouts, and the per-problem planning time.

    pip install -e . && python benchmarks/batch.py [--count 8] [--planner optimised]

Each run plans the same problems into a fresh folder (nothing skipped). The ratio column is
against the single local worker, the peer run first in the same process.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from distributed import LocalCluster

from tenaci_opt.batch import generate_layouts, run_batch


def timed(layouts, planner, **engine) -> tuple[float, list]:
    out = Path(tempfile.mkdtemp())
    started = time.perf_counter()
    rows = run_batch(layouts, planner, out, **engine).rows
    return time.perf_counter() - started, rows


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--planner", default="optimised")
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    layouts = generate_layouts(args.count, args.seed, Path(tempfile.mkdtemp()))
    runs = {}
    runs["local, 1 worker"] = timed(layouts, args.planner, workers=1)
    runs["local, 2 workers"] = timed(layouts, args.planner, workers=2)
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster:
        runs["Dask LocalCluster, 2 workers"] = timed(layouts, args.planner,
                                                     scheduler=cluster.scheduler_address)
    base = runs["local, 1 worker"][0]
    print(f"{args.count} generated layouts (seed {args.seed}), planner {args.planner}\n")
    print(f"{'engine':<30}{'wall s':>8}{'problems/s':>12}{'speed-up':>10}")
    for name, (wall, _) in runs.items():
        print(f"{name:<30}{wall:>8.1f}{args.count / wall:>12.3f}{base / wall:>10.2f}")
    seconds = np.array([r.plan_seconds for r in runs["local, 1 worker"][1]])
    print(f"\nper-problem planning time (1 worker): min {seconds.min():.2f}, median "
          f"{np.median(seconds):.2f}, p90 {np.percentile(seconds, 90):.2f}, max "
          f"{seconds.max():.2f} s")
    same = all(sorted((r.problem, r.status, r.duration_s) for r in rows)
               == sorted((r.problem, r.status, r.duration_s) for r in runs["local, 1 worker"][1])
               for _, rows in runs.values())
    print(f"same rows on every engine: {same}")


if __name__ == "__main__":
    main()
