"""Contact checks for grasp and release candidates, on the verification's geometry.

Touching is allowed where the verification allows it: the fingers on the cube they grasp or
let go and on what supports it; the cube on its support, no deeper than `CONTACT_TOLERANCE`.
Everything else must keep `AT_STOP` at the stops, which the planners reach exactly, and
`LEG_BUFFER` along the vertical legs, which the optimiser follows only closely (it may lean
and turn the gripper a little). A candidate that keeps `ROOMY` everywhere is preferred.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from ..arm import Arm
from ..collision import FLOOR, CollisionWorld, robot_solids, static_solids
from ..robot_geometry import BODY_NAMES, GRIPPER_BODIES, body_primitives
from ..scene import SceneObject

CONTACT_TOLERANCE = 0.001  # m of penetration allowed between an object and its support
AT_STOP = 1e-5  # m from everything else at the stop itself: not touching, as the verification
LEG_BUFFER = 0.0005  # m from everything else along a stop's legs
ROOMY = 0.002  # m: what the optimiser's lean (5% of a 30 mm leg, in x and y) can use up
_NEAR = ROOMY  # m: the collision world reports exactly below this
_ROBOT = robot_solids()  # the built-in boxes, as the verification checks them
_PRIMITIVES = [p for primitives in body_primitives().values() for p in primitives]
_OFF_THE_FLOOR = frozenset((body, "floor") for body in BODY_NAMES)  # `_floor_contacts` does it


@dataclass(frozen=True)
class Miss:
    """A contact that rules a candidate out: `body` with `obj` at `distance` m (negative:
    inside), where `required` m was needed, found `where` ("at the grasp", ...)."""

    body: str
    obj: str
    distance: float
    required: float
    where: str

    @property
    def shortfall(self) -> float:
        return self.required - self.distance

    def text(self) -> str:
        depth = (f"{-self.distance * 1000:.1f} mm into it" if self.distance < 0
                 else f"{self.distance * 1000:.1f} mm from it")
        return f"{self.body} with {self.obj}, {depth} {self.where}"


def finger_pairs(names) -> frozenset[tuple[str, str]]:
    return frozenset((finger, name) for finger in GRIPPER_BODIES for name in names)


def world_of(arm: Arm, objects) -> CollisionWorld:
    """The collision world of `objects` and the floor, exact up to the distances checked."""
    return CollisionWorld(arm, objects, near=_NEAR, robot=_ROBOT)


def _floor_contacts(world: CollisionWorld, q: np.ndarray, opening: float, allowed: frozenset,
                    required: float) -> list[tuple[int, str, str, float]]:
    """(sample, body, "floor", height) for each solid of the arm whose lowest point is below
    `required`: the board is the plane z = 0, so its distance is that height, exactly (a box's
    lowest corner; a cylinder's lowest rim point), which FCL would compute pair by pair."""
    _, poses = world.solid_poses(q, opening, None)
    found = []
    for solid, primitive, pose in zip(world.robot, _PRIMITIVES, poses, strict=True):
        if (solid.body, "floor") in allowed:
            continue
        if primitive.kind == "box":
            reach = np.abs(pose[:, 2, :3]) @ primitive.half_extents
        else:
            radius, height = primitive.size
            axis_z = np.abs(pose[:, 2, 2])
            reach = axis_z * height / 2 + radius * np.sqrt(np.maximum(1.0 - axis_z ** 2, 0.0))
        lowest = pose[:, 2, 3] - reach
        found += [(int(k), solid.body, "floor", float(lowest[k]))
                  for k in np.flatnonzero(lowest < required)]
    return found


def arm_misses(world: CollisionWorld, q: np.ndarray, opening: float, where: str,
               allowed: frozenset = frozenset(), required: float = ROOMY
               ) -> list[Miss | None]:
    """Per configuration of q (n, 4): the worst contact the arm (no carried object) makes
    with the world closer than `required`, or None; `allowed` pairs are not checked."""
    q = np.atleast_2d(q)
    found = world.clearance(q, opening, None, allowed | _OFF_THE_FLOOR, contact_below=required)
    contacts = [*found.contacts, *_floor_contacts(world, q, opening, allowed, required)]
    worst: list[Miss | None] = [None] * len(q)
    for k, body, obj, distance in contacts:
        miss = Miss(body, obj, distance, required, where)
        if worst[k] is None or miss.shortfall > worst[k].shortfall:
            worst[k] = miss
    return worst


def object_miss(obj: SceneObject, objects, supports: frozenset[str], where: str,
                body: str | None = None) -> Miss | None:
    """The worst contact of `obj` (a carried cube at one pose) with `objects` and the floor:
    its supports may touch it up to the tolerance, nothing else may come within the buffer."""
    mine = static_solids([obj])
    request = fcl.DistanceRequest(enable_signed_distance=True)
    worst = None
    for other in static_solids([FLOOR, *(o for o in objects if o.name != obj.name)]):
        if np.any(other.lo > mine[0].hi + _NEAR) or np.any(mine[0].lo > other.hi + _NEAR):
            continue
        for solid in mine:
            distance = fcl.distance(solid.fcl_object, other.fcl_object, request,
                                    fcl.DistanceResult())
            required = -CONTACT_TOLERANCE if other.owner in supports else LEG_BUFFER
            if distance < required:
                miss = Miss(body or obj.name, other.owner, distance, required, where)
                if worst is None or miss.shortfall > worst.shortfall:
                    worst = miss
    return worst
