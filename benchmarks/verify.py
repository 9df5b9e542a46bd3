"""Time to verify the demo-day stack task's plan (discrete and continuous clearance, plus
limits), against a straightforward peer run in the same process: FCL distance between every
solid of the arm and every object at every set-point, without the AABB prefilter.

    python benchmarks/verify.py [--repeat 5]

Goal: under 0.2 s for the whole stack task, discrete and continuous.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import fcl
import numpy as np

from tenaci_opt import Arm, plan_task, verify_plan
from tenaci_opt.world import ALWAYS_ALLOWED, CollisionWorld, fcl_transform, replay

TASK = Path(__file__).resolve().parents[1] / "tasks" / "2c-demo-day.toml"


def naive_min_clearance(plan, arm, scene) -> float:
    """Every pair at every set-point, exact FCL distance; the same replayed world."""
    contexts, _ = replay(plan, arm, scene)
    request = fcl.DistanceRequest(enable_signed_distance=True)
    best = np.inf
    for stage, ctx in zip(plan.stages, contexts, strict=True):
        world = CollisionWorld(arm, ctx.objects)
        solids, poses = world.solid_poses(stage.q, ctx.opening, ctx.attachment)
        allowed = ctx.allowed | ALWAYS_ALLOWED
        for solid, pose in zip(solids, poses, strict=True):
            for static in world.statics:
                if (solid.body, static.owner) in allowed:
                    continue
                for T in pose:
                    solid.fcl_object.setTransform(fcl_transform(T))
                    best = min(best, fcl.distance(solid.fcl_object, static.fcl_object, request,
                                                  fcl.DistanceResult()))
    return best


def best_of(function, repeat):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return min(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    arm = Arm.default()
    print(f"task: {TASK.name}")
    print(f"{'planner':<17}{'set-points':>11}{'discrete s':>12}{'+continuous s':>15}"
          f"{'naive discrete s':>18}{'speed-up':>10}")
    for planner in ("baseline", "baseline-scaled"):
        planned = plan_task(TASK, planner, arm)
        plan, scene = planned.plan, planned.scene
        n = sum(s.t.size for s in plan.stages)
        t_discrete, v_discrete = best_of(
            lambda p=plan, s=scene: verify_plan(p, arm, s, continuous=False), args.repeat)
        t_full, _ = best_of(lambda p=plan, s=scene: verify_plan(p, arm, s), args.repeat)
        t_naive, naive = best_of(lambda p=plan, s=scene: naive_min_clearance(p, arm, s), 1)
        ours = v_discrete.report.min_clearance_m
        assert abs(min(ours, 0.03) - min(naive, 0.03)) < 1e-9, (ours, naive)
        print(f"{planner:<17}{n:>11}{t_discrete:>12.3f}{t_full:>15.3f}{t_naive:>18.3f}"
              f"{t_naive / t_discrete:>9.1f}x")
    print("goal: discrete + continuous verification of the stack task under 0.2 s")


if __name__ == "__main__":
    main()
