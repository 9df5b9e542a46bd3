"""Clearance of a plan: FCL distances at every set-point and continuous collision between
consecutive set-points (and across stage boundaries), with the world replayed stage by
stage.

The margin applies in transit. At a grasp or release the fingers must reach the cube where
the task put it, next to holder walls and neighbouring holders, so on the vertical leg above
each gripper-event site (the TCP within `SITE_RADIUS` of the site's vertical, up to
`SITE_RISE` above it) the requirement is only to touch nothing that is not allowed. A carried
pen writes on the board: it may touch it, never go into it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..plans.plan import Plan
from ..plans.verification import (
    ClearanceReport,
    Closest,
    ClosestSelf,
    Contact,
    EventRecord,
    ReleaseFaultRecord,
    SelfCollisionReport,
)
from ..robot.arm import Arm
from ..world.collision import CollisionWorld, robot_solids
from ..world.replay import Replay, replay
from ..world.scene import Scene
from ..world.self_collision import SELF_TOLERANCE, SelfCollision
from .gripper_check import FingerSweep

ROUNDING = 1e-9  # m: surfaces placed exactly against each other (a gripper on the board)
MAX_LISTED = 50  # contacts listed in the report, one per (stage, kind, body, object)
SITE_RADIUS = 0.003  # m from a grasp or release site's vertical
SITE_RISE = 0.031  # m above the site: the optimiser's 30 mm vertical legs, and rounding


@dataclass(frozen=True)
class ClearanceSeries:
    """Per stage: the set-point clearances (m, capped at the world's `near`)."""

    distances: tuple[np.ndarray, ...]


def check_clearance(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                    continuous: bool = True, robot_meshes: dict | None = None,
                    replayed: Replay | None = None, sweep: FingerSweep | None = None,
                    only: frozenset[int] | None = None) -> ClearanceReport:
    """The clearance report (goes into the plan's verification). `robot_meshes`: check the
    arm with these meshes (body name -> trimesh) instead of the built-in boxes; `sweep`: the
    openings the fingers pass through, stage by stage, checked as well; `only`: these stages
    alone."""
    return clearance_with_series(plan, arm, scene, margin, continuous, robot_meshes,
                                 replayed, sweep, only)[0]


def clearance_with_series(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                          continuous: bool = True, robot_meshes: dict | None = None,
                          replayed: Replay | None = None, sweep: FingerSweep | None = None,
                          only: frozenset[int] | None = None
                          ) -> tuple[ClearanceReport, ClearanceSeries]:
    replayed = replayed or replay(plan, arm, scene)
    contexts, events = replayed.contexts, replayed.events
    robot = robot_solids(robot_meshes)
    sites = np.array([arm.pose(plan.stages[e.stage].q[-1])[:3] for e in events
                      if e.kind in ("grasp", "release")]).reshape(-1, 3)
    series = []
    worst: dict[str, Any] = {"clearance_m": np.inf, "stage": None, "time": None, "body": None,
                             "object": None}
    transit = dict(worst)
    # (stage, kind, body, object) -> first time, worst
    collisions: dict[tuple, dict[str, Any]] = {}

    def record(kind: str, stage: int, time: float, body: str, obj: str, distance=None):
        entry = collisions.setdefault((stage, kind, body, obj), {
            "kind": kind, "stage": stage, "time": time, "body": body, "object": obj,
            "samples": 0})
        entry["samples"] += 1
        if distance is not None:
            entry["distance_m"] = min(entry.get("distance_m", np.inf), distance)

    worlds: dict[tuple, CollisionWorld] = {}
    self_collision = SelfCollision(arm)
    closest_self: dict[str, Any] = {"distance_m": None, "stage": None, "time": None, "bodies": None}
    previous_q = None
    for k, (stage, stage_ctx) in enumerate(zip(plan.stages, contexts, strict=True)):
        if only is not None and k not in only:
            series.append(np.full(len(stage.t), np.inf))
            previous_q = stage.q[-1]
            continue
        key = tuple(id(o) for o in stage_ctx.objects)
        if key not in worlds:
            worlds[key] = CollisionWorld(arm, stage_ctx.objects, robot=robot)
        world = worlds[key]
        # the fingers stand on a carried object's faces; otherwise they may be moving: then
        # their opening at each set-point, and along the path the stage's start first
        fingers = sweep.openings[k] if sweep is not None and stage_ctx.attachment is None \
            else None
        ctx = stage_ctx if fingers is None else replace(stage_ctx, opening=fingers[1:])
        path_opening = ctx.opening if fingers is None else (
            fingers if previous_q is not None else fingers[1:])
        result = world.clearance(stage.q, ctx.opening, ctx.attachment,
                                 contact_below=margin - ROUNDING, touching=ctx.touching)
        series.append(result.distance)
        at_site = _at_sites(arm.pose(stage.q)[:, :3], sites)
        pen = ctx.attachment.body if (ctx.attachment is not None
                                      and ctx.attachment.obj.kind == "pen") else None
        # in transit, what the margin is about: not the pen on the paper
        moving = result if pen is None else world.clearance(
            stage.q, ctx.opening, ctx.attachment, frozenset({(pen, "floor")}),
            touching=ctx.touching)
        for summary, found in ((worst, result), (transit, moving)):
            candidates = found.distance if summary is worst else np.where(at_site, np.inf,
                                                                          found.distance)
            i = int(np.argmin(candidates))
            if candidates[i] < summary["clearance_m"]:
                summary.update(clearance_m=float(candidates[i]), stage=k,
                               time=float(stage.t[i]), body=found.body[i] or None,
                               object=found.obj[i] or None)
        for i, body, obj, distance in result.contacts:
            touching_only = at_site[i] or (body == pen and obj == "floor")
            if distance < -ROUNDING or not touching_only:
                record("discrete", k, float(stage.t[i]), body, obj, distance)
        # a stage's path begins where the last one ended
        q = stage.q if previous_q is None else np.vstack([previous_q, stage.q])
        times = stage.t if previous_q is None else np.concatenate([[stage.t[0]], stage.t])
        if continuous:
            for swept in world.swept_contacts(q, path_opening, ctx.attachment,
                                              touching=ctx.touching):
                record("continuous", k, _time_at(times, swept.sample, swept.fraction),
                       swept.body, swept.obj)
        own = self_collision.check(q, path_opening, ctx.attachment, between=continuous)
        for contact in own.contacts:
            record("self", k, _time_at(times, contact.sample, contact.fraction),
                   contact.body, contact.other, contact.distance)
        if own.closest_pair is not None and own.closest_sample is not None and (
                closest_self["distance_m"] is None
                                             or own.closest < closest_self["distance_m"]):
            closest_self.update(distance_m=own.closest, stage=k,
                                time=_time_at(times, own.closest_sample, 0.0),
                                bodies=tuple(own.closest_pair))
        previous_q = stage.q[-1]
    for summary in (worst, transit):
        if not np.isfinite(summary["clearance_m"]):
            summary["clearance_m"] = None
    listed = [Contact(**c) for c in sorted(collisions.values(),
                                           key=lambda c: (c["stage"], c["time"]))]
    report = ClearanceReport(
        passed=not listed and not replayed.faults,
        robot_geometry="meshes" if robot_meshes is not None else "built-in boxes",
        margin_m=margin,
        min_clearance=Closest(**worst),
        min_clearance_in_transit=Closest(**transit),
        self_collision=SelfCollisionReport(
            geometry="the ROBOTIS meshes (surface points, distance grids)",
            tolerance_m=SELF_TOLERANCE, closest=ClosestSelf(**closest_self),
            contacts=tuple(c for c in listed if c.kind == "self")),
        n_collisions=len(listed),
        collisions=tuple(listed[:MAX_LISTED]),
        events=tuple(EventRecord.from_dict(e.to_dict()) for e in events),
        release_faults=tuple(ReleaseFaultRecord.from_dict(f.to_dict())
                             for f in replayed.faults),
    )
    return report, ClearanceSeries(tuple(series))


def _time_at(times: np.ndarray, sample: int, fraction: float) -> float:
    """The time `fraction` of the way from set-point `sample` to the next."""
    later = times[min(sample + 1, len(times) - 1)]
    return float(times[sample] + fraction * (later - times[sample]))


def _at_sites(tcp: np.ndarray, sites: np.ndarray) -> np.ndarray:
    """(n,) bool: which TCP positions (n, 3) are on the vertical leg of a gripper-event site."""
    if not len(sites):
        return np.zeros(len(tcp), dtype=bool)
    offset = tcp[:, None, :] - sites[None]
    level = np.linalg.norm(offset[..., :2], axis=2) <= SITE_RADIUS
    height = (offset[..., 2] >= -ROUNDING) & (offset[..., 2] <= SITE_RISE)
    return (level & height).any(axis=1)
