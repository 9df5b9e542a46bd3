"""Contact checks for grasp and release candidates, on the verification's geometry.

Touching is allowed where the verification allows it: the fingers on the cube they grasp or
let go and on what supports it; the cube on its support, no deeper than `CONTACT_TOLERANCE`.
Everything else must stay `STOP_BUFFER` away: the optimiser's legs follow the vertical only
closely.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from ..arm import Arm
from ..collision import FLOOR, CollisionWorld, static_solids
from ..robot_geometry import GRIPPER_BODIES
from ..scene import SceneObject

CONTACT_TOLERANCE = 0.001  # m of penetration allowed between an object and its support
STOP_BUFFER = 0.002  # m kept from everything else along a stop's legs (the optimiser's lean)
AT_STOP = 0.0001  # m at the stop itself, which the planners reach exactly
_NEAR = 0.003  # m: the collision world reports exactly below this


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


def arm_misses(arm: Arm, objects, q: np.ndarray, opening: float, where: str,
               allowed: frozenset = frozenset(), required: float = STOP_BUFFER
               ) -> list[Miss | None]:
    """Per configuration of q (n, 4): the worst contact the arm (no carried object) makes
    with `objects` and the floor closer than `required`, or None; `allowed` pairs are not
    checked."""
    q = np.atleast_2d(q)
    world = CollisionWorld(arm, objects, near=_NEAR)
    found = world.clearance(q, opening, None, allowed, contact_below=required)
    worst: list[Miss | None] = [None] * len(q)
    for k, body, obj, distance in found.contacts:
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
            required = -CONTACT_TOLERANCE if other.owner in supports else STOP_BUFFER
            if distance < required:
                miss = Miss(body or obj.name, other.owner, distance, required, where)
                if worst is None or miss.shortfall > worst.shortfall:
                    worst = miss
    return worst
