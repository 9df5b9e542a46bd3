"""Clearance of a plan: FCL distances at every set-point and continuous collision between
consecutive set-points (and across stage boundaries), with the world replayed stage by
stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm import Arm
from ..collision import CollisionWorld
from ..plan import Plan
from ..scene import Scene
from .events import replay

MAX_LISTED = 20


@dataclass(frozen=True)
class ClearanceSeries:
    """Per stage: the set-point clearances (m, capped at the world's `near`)."""

    distances: tuple[np.ndarray, ...]


def check_clearance(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                    continuous: bool = True) -> dict:
    """The clearance report (goes into the plan's verification)."""
    return clearance_with_series(plan, arm, scene, margin, continuous)[0]


def clearance_with_series(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                          continuous: bool = True) -> tuple[dict, ClearanceSeries]:
    contexts, events = replay(plan, arm, scene)
    series = []
    worst = {"clearance_m": np.inf, "stage": None, "time": None, "body": None, "object": None}
    collisions = []
    worlds: dict[tuple, CollisionWorld] = {}
    previous_q = None
    for k, (stage, ctx) in enumerate(zip(plan.stages, contexts, strict=True)):
        key = tuple(id(o) for o in ctx.objects)
        world = worlds.get(key) or worlds.setdefault(key, CollisionWorld(arm, ctx.objects))
        result = world.clearance(stage.q, ctx.opening, ctx.attachment, ctx.allowed)
        series.append(result.distance)
        i = int(np.argmin(result.distance))
        if result.distance[i] < worst["clearance_m"]:
            worst.update(clearance_m=float(result.distance[i]), stage=k, time=float(stage.t[i]),
                         body=result.body[i] or None, object=result.obj[i] or None)
        for i in np.flatnonzero(result.distance < margin):
            collisions.append({"kind": "discrete", "stage": k, "time": float(stage.t[i]),
                               "body": result.body[i], "object": result.obj[i],
                               "distance_m": float(result.distance[i])})
        if continuous:
            q = stage.q if previous_q is None else np.vstack([previous_q, stage.q])
            times = stage.t if previous_q is None else np.concatenate([[stage.t[0]], stage.t])
            if previous_q is None:
                samples = result
            else:
                first = world.clearance(previous_q[None], ctx.opening, ctx.attachment, ctx.allowed)
                samples = type(result)(np.concatenate([first.distance, result.distance]),
                                       first.body + result.body, first.obj + result.obj)
            for contact in world.swept_contacts(q, ctx.opening, ctx.attachment, ctx.allowed,
                                                samples):
                t0, t1 = times[contact.sample], times[contact.sample + 1]
                collisions.append({"kind": "continuous", "stage": k,
                                   "time": float(t0 + contact.fraction * (t1 - t0)),
                                   "body": contact.body, "object": contact.obj})
        previous_q = stage.q[-1]
    if not np.isfinite(worst["clearance_m"]):
        worst["clearance_m"] = None
    report = {
        "passed": not collisions,
        "margin_m": margin,
        "min_clearance": worst,
        "n_collisions": len(collisions),
        "collisions": collisions[:MAX_LISTED],
        "events": [e.to_dict() for e in events],
    }
    return report, ClearanceSeries(tuple(series))
