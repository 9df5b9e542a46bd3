"""Clearance of a plan: FCL distances at every set-point and continuous collision between
consecutive set-points (and across stage boundaries), with the world replayed stage by
stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arm import Arm
from ..collision import CollisionWorld, robot_solids
from ..plan import Plan
from ..scene import Scene
from .events import replay

ROUNDING = 1e-9  # m: surfaces placed exactly against each other (a gripper on the board)
MAX_LISTED = 50  # contacts listed in the report, one per (stage, kind, body, object)


@dataclass(frozen=True)
class ClearanceSeries:
    """Per stage: the set-point clearances (m, capped at the world's `near`)."""

    distances: tuple[np.ndarray, ...]


def check_clearance(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                    continuous: bool = True, robot_meshes: dict | None = None) -> dict:
    """The clearance report (goes into the plan's verification). `robot_meshes`: check the
    arm with these meshes (body name -> trimesh) instead of the built-in boxes."""
    return clearance_with_series(plan, arm, scene, margin, continuous, robot_meshes)[0]


def clearance_with_series(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                          continuous: bool = True, robot_meshes: dict | None = None
                          ) -> tuple[dict, ClearanceSeries]:
    contexts, events = replay(plan, arm, scene)
    robot = robot_solids(robot_meshes)
    series = []
    worst = {"clearance_m": np.inf, "stage": None, "time": None, "body": None, "object": None}
    collisions: dict[tuple, dict] = {}  # (stage, kind, body, object) -> first time, worst

    def record(kind: str, stage: int, time: float, body: str, obj: str, distance=None):
        entry = collisions.setdefault((stage, kind, body, obj), {
            "kind": kind, "stage": stage, "time": time, "body": body, "object": obj,
            "samples": 0})
        entry["samples"] += 1
        if distance is not None:
            entry["distance_m"] = min(entry.get("distance_m", np.inf), distance)

    worlds: dict[tuple, CollisionWorld] = {}
    previous_q = None
    for k, (stage, ctx) in enumerate(zip(plan.stages, contexts, strict=True)):
        key = tuple(id(o) for o in ctx.objects)
        if key not in worlds:
            worlds[key] = CollisionWorld(arm, ctx.objects, robot=robot)
        world = worlds[key]
        result = world.clearance(stage.q, ctx.opening, ctx.attachment, ctx.allowed,
                                 contact_below=margin - ROUNDING)
        series.append(result.distance)
        i = int(np.argmin(result.distance))
        if result.distance[i] < worst["clearance_m"]:
            worst.update(clearance_m=float(result.distance[i]), stage=k, time=float(stage.t[i]),
                         body=result.body[i] or None, object=result.obj[i] or None)
        for i, body, obj, distance in result.contacts:
            record("discrete", k, float(stage.t[i]), body, obj, distance)
        if continuous:
            q = stage.q if previous_q is None else np.vstack([previous_q, stage.q])
            times = stage.t if previous_q is None else np.concatenate([[stage.t[0]], stage.t])
            for contact in world.swept_contacts(q, ctx.opening, ctx.attachment, ctx.allowed):
                t0, t1 = times[contact.sample], times[contact.sample + 1]
                record("continuous", k, float(t0 + contact.fraction * (t1 - t0)), contact.body,
                       contact.obj)
        previous_q = stage.q[-1]
    if not np.isfinite(worst["clearance_m"]):
        worst["clearance_m"] = None
    listed = sorted(collisions.values(), key=lambda c: (c["stage"], c["time"]))
    report = {
        "passed": not listed,
        "robot_geometry": "meshes" if robot_meshes is not None else "built-in boxes",
        "margin_m": margin,
        "min_clearance": worst,
        "n_collisions": len(listed),
        "collisions": listed[:MAX_LISTED],
        "events": [e.to_dict() for e in events],
    }
    return report, ClearanceSeries(tuple(series))
