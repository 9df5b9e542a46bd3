"""The collision world (python-fcl): clearance of the arm, the fingers and a carried object
to the floor and the scene's objects, per sample and continuously between samples.

A cheap numpy AABB test over the whole batch picks the (sample, solid, object) triples that
can matter; FCL then computes exact distances (signed, for boxes and cylinders) or times of
contact only for those. Pairs farther apart than `near` are reported as `near`: clearance
is exact below it.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from .arm import Arm
from .robot_geometry import body_frames, body_primitives
from .scene import SceneObject
from .shapes import Primitive, transform, world_aabb

FLOOR = SceneObject("floor", "base", transform((0.0, 0.0, 0.0)),
                    (Primitive.box((-1.0, -1.0, -0.05), (1.0, 1.0, 0.0)),))
DEFAULT_NEAR = 0.03


def _fcl_transform(T: np.ndarray) -> fcl.Transform:
    return fcl.Transform(T[:3, :3], T[:3, 3])


@dataclass(frozen=True, eq=False)
class Attachment:
    """An object carried by the gripper: its pose in the link5 frame at the grasp."""

    obj: SceneObject
    T_link5_object: np.ndarray

    @property
    def body(self) -> str:
        return f"carried {self.obj.name}"


@dataclass(frozen=True, eq=False)
class _StaticSolid:
    owner: str
    fcl_object: fcl.CollisionObject
    lo: np.ndarray
    hi: np.ndarray


@dataclass(frozen=True, eq=False)
class _MovingSolid:
    body: str
    frame: str  # which body frame it rides on
    local: np.ndarray  # primitive pose in that frame
    half: np.ndarray
    fcl_object: fcl.CollisionObject


def static_solids(objects) -> list[_StaticSolid]:
    solids = []
    for obj in objects:
        for p in obj.world_primitives():
            lo, hi = world_aabb(p.pose, p.half_extents)
            solids.append(_StaticSolid(obj.name, fcl.CollisionObject(
                p.fcl_geometry(), _fcl_transform(p.pose)), lo, hi))
    return solids


_ROBOT_GEOMETRY = body_primitives()


def moving_solids(attachment: Attachment | None) -> list[_MovingSolid]:
    solids = [
        _MovingSolid(body, body, p.pose, p.half_extents,
                     fcl.CollisionObject(p.fcl_geometry(), fcl.Transform()))
        for body, primitives in _ROBOT_GEOMETRY.items() for p in primitives
    ]
    if attachment is not None:
        for p in attachment.obj.primitives:
            solids.append(_MovingSolid(attachment.body, "link5", attachment.T_link5_object @ p.pose,
                                       p.half_extents,
                                       fcl.CollisionObject(p.fcl_geometry(), fcl.Transform())))
    return solids


@dataclass(frozen=True)
class Clearance:
    """Per sample: the smallest distance (m, negative = penetration, capped at `near`) and the
    (body, object) pair it is between (empty where nothing is within `near`)."""

    distance: np.ndarray
    body: tuple[str, ...]
    obj: tuple[str, ...]


@dataclass(frozen=True)
class SweptContact:
    """A contact found between samples k and k+1, at fraction `fraction` of the way."""

    sample: int
    fraction: float
    body: str
    obj: str


class CollisionWorld:
    """The floor, the fixed base and a set of scene objects, against the moving arm."""

    def __init__(self, arm: Arm, objects, near: float = DEFAULT_NEAR):
        self.arm = arm
        self.near = near
        self.statics = static_solids([FLOOR, *objects])
        self._distance_request = fcl.DistanceRequest(enable_signed_distance=True)
        self._ccd_request = fcl.ContinuousCollisionRequest()
        self._ccd_request.ccd_motion_type = fcl.CCDMotionType.CCDM_LINEAR
        self._ccd_request.ccd_solver_type = fcl.CCDSolverType.CCDC_CONSERVATIVE_ADVANCEMENT

    def solid_poses(self, q: np.ndarray, opening, attachment: Attachment | None):
        """(moving solids, world poses (n, 4, 4) per solid) for configurations q (n, 4)."""
        frames = body_frames(self.arm, q, opening).frames
        solids = moving_solids(attachment)
        return solids, [frames[s.frame] @ s.local for s in solids]

    def clearance(self, q, opening, attachment: Attachment | None = None,
                  allowed: frozenset = frozenset()) -> Clearance:
        """Smallest distance per sample; `allowed` holds (body, object) pairs not checked."""
        q = np.atleast_2d(q)
        n = q.shape[0]
        best = np.full(n, self.near)
        pair_body = [""] * n
        pair_obj = [""] * n
        solids, poses = self.solid_poses(q, opening, attachment)
        for solid, pose in zip(solids, poses, strict=True):
            lo, hi = world_aabb(pose, solid.half)
            for static in self.statics:
                if (solid.body, static.owner) in allowed:
                    continue
                candidates = np.flatnonzero(
                    np.all((lo - self.near < static.hi) & (hi + self.near > static.lo), axis=1))
                for k in candidates:
                    solid.fcl_object.setTransform(_fcl_transform(pose[k]))
                    d = fcl.distance(solid.fcl_object, static.fcl_object,
                                     self._distance_request, fcl.DistanceResult())
                    if d < best[k]:
                        best[k], pair_body[k], pair_obj[k] = d, solid.body, static.owner
        return Clearance(best, tuple(pair_body), tuple(pair_obj))

    def swept_contacts(self, q, opening, attachment: Attachment | None = None,
                       allowed: frozenset = frozenset()) -> list[SweptContact]:
        """Contacts during the motion between consecutive samples (FCL continuous collision,
        each solid's pose interpolated linearly between the samples)."""
        q = np.atleast_2d(q)
        if q.shape[0] < 2:
            return []
        solids, poses = self.solid_poses(q, opening, attachment)
        contacts = []
        for solid, pose in zip(solids, poses, strict=True):
            lo, hi = world_aabb(pose, solid.half)
            swept_lo = np.minimum(lo[:-1], lo[1:])
            swept_hi = np.maximum(hi[:-1], hi[1:])
            for static in self.statics:
                if (solid.body, static.owner) in allowed:
                    continue
                candidates = np.flatnonzero(
                    np.all((swept_lo < static.hi) & (swept_hi > static.lo), axis=1))
                for k in candidates:
                    solid.fcl_object.setTransform(_fcl_transform(pose[k]))
                    result = fcl.ContinuousCollisionResult()
                    fcl.continuousCollide(solid.fcl_object, _fcl_transform(pose[k + 1]),
                                          static.fcl_object, static.fcl_object.getTransform(),
                                          self._ccd_request, result)
                    if result.is_collide:
                        contacts.append(SweptContact(int(k), float(result.time_of_contact),
                                                     solid.body, static.owner))
        return contacts
