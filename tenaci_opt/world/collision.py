"""The collision world (python-fcl): clearance of the arm, the fingers and a carried object
to the floor and the scene's objects, per sample and continuously between samples.

A cheap numpy AABB test over the whole batch picks the (sample, solid, object) triples that
can matter; FCL then computes exact distances (signed, for boxes and cylinders) or times of
contact only for those. Pairs farther apart than `near` are reported as `near`: clearance
is exact below it.

Two boxes that overlap are measured by their separating axes (`box_overlap`): FCL's depth
for them is not reliable. Pairs that may touch (the fingers on what they grasp, a cube on
its support) are measured too: deeper than `CONTACT_TOLERANCE` they are a contact like any
other, but their touching does not count against the clearance.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np

from ..core.box_overlap import TOUCHING, penetration
from ..core.shapes import Primitive, transform, translation, world_aabb
from ..robot.arm import Arm
from ..robot.collision_bodies import body_frames, body_primitives
from .scene import SceneObject

FLOOR = SceneObject("floor", "base", transform((0.0, 0.0, 0.0)),
                    (Primitive.box((-1.0, -1.0, -0.05), (1.0, 1.0, 0.0)),))
DEFAULT_NEAR = 0.03
# Upper bounds (m) of how far any point of the arm, the fingers or a carried object (up to
# 0.1 m long) can be from each joint's axis: the TCP is 0.274 m from joint 1 at full reach.
LEVER = np.array([0.45, 0.40, 0.30, 0.22])
CONTACT_RESOLUTION = 0.0005  # m of motion below which a segment is not split further
MAX_SPLIT_ROUNDS = 30
# link2 stands on the base servo: touching it is the arm's own joint, not a collision.
ALWAYS_ALLOWED = frozenset({("link2", "base")})
CONTACT_TOLERANCE = 0.001  # m: how deep a pair that may touch may go into each other


def fcl_transform(T: np.ndarray) -> fcl.Transform:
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
    box: np.ndarray | None = None  # a box's world pose (4, 4), else None
    half: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class _MovingSolid:
    body: str
    frame: str  # which body frame it rides on
    local: np.ndarray  # primitive pose in that frame
    half: np.ndarray
    fcl_object: fcl.CollisionObject
    signed: bool = True  # FCL gives penetration depth (boxes, cylinders), not for meshes
    is_box: bool = False


# FCL reports -1 for any penetration of a triangle mesh: a contact whose depth is unknown.
MESH_CONTACT = -1e-6


def static_solids(objects) -> list[_StaticSolid]:
    solids = []
    for obj in objects:
        for p in obj.world_primitives():
            lo, hi = world_aabb(p.pose, p.half_extents)
            box = p.kind == "box"
            solids.append(_StaticSolid(obj.name, fcl.CollisionObject(
                p.fcl_geometry(), fcl_transform(p.pose)), lo, hi,
                p.pose if box else None, p.half_extents if box else None))
    return solids


def solids_distance(a: _StaticSolid, b: _StaticSolid, request: fcl.DistanceRequest) -> float:
    """The distance of two placed solids (negative: how deep they overlap), as
    `signed_distance` measures it."""
    if a.box is not None and b.box is not None and a.half is not None and b.half is not None:
        depth = float(penetration(a.box[:3, 3], a.box[:3, :3], a.half, b.box[:3, 3],
                                  b.box[:3, :3], b.half))
        if depth >= -TOUCHING:
            return -depth
    return float(fcl.distance(a.fcl_object, b.fcl_object, request, fcl.DistanceResult()))


def signed_distance(solid: _MovingSolid, pose: np.ndarray, static: _StaticSolid,
                    request: fcl.DistanceRequest, depth: float | None = None) -> float:
    """The distance of a moving solid at world `pose` to a static one (negative: how deep
    they overlap). Two boxes in contact get the depth of their separating axes (`depth`,
    when the caller has measured it already: `box_depths`)."""
    if depth is None and solid.is_box and static.box is not None and static.half is not None:
        depth = float(penetration(pose[:3, 3], pose[:3, :3], solid.half, static.box[:3, 3],
                                  static.box[:3, :3], static.half))
    if depth is not None and depth >= -TOUCHING:
        return -depth
    solid.fcl_object.setTransform(fcl_transform(pose))
    d = fcl.distance(solid.fcl_object, static.fcl_object, request, fcl.DistanceResult())
    if d < 0 and not solid.signed:
        return MESH_CONTACT
    return float(d)


def box_depths(solids: list[_MovingSolid], poses: list[np.ndarray],
               statics: list[_StaticSolid], items) -> list[float | None]:
    """`penetration` of each (sample, solid index, static index) in `items` that pairs two
    boxes, in one call for all of them; None for the other pairs."""
    depths: list[float | None] = [None] * len(items)
    boxes = [n for n, (_, s, st) in enumerate(items)
             if solids[s].is_box and statics[st].box is not None]
    if not boxes:
        return depths
    moving = np.array([poses[items[n][1]][items[n][0]] for n in boxes])
    fixed = np.array([statics[items[n][2]].box for n in boxes])
    found = penetration(moving[:, :3, 3], moving[:, :3, :3],
                        np.array([solids[items[n][1]].half for n in boxes]),
                        fixed[:, :3, 3], fixed[:, :3, :3],
                        np.array([statics[items[n][2]].half for n in boxes]))
    for n, depth in zip(boxes, found.tolist(), strict=True):
        depths[n] = depth
    return depths


def robot_solids(meshes: dict | None = None) -> list[_MovingSolid]:
    """The arm's solids: the built-in boxes, or one triangle mesh per body (for instance the
    official ROBOTIS meshes, `tenaci_opt.robot.meshes`), each in its body's frame."""
    if meshes is None:
        return [
            _MovingSolid(body, body, p.pose, p.half_extents,
                         fcl.CollisionObject(p.fcl_geometry(), fcl.Transform()),
                         is_box=p.kind == "box")
            for body, primitives in body_primitives().items() for p in primitives
        ]
    solids = []
    for body, mesh in meshes.items():
        lo, hi = mesh.bounds
        centre = (lo + hi) / 2
        model = fcl.BVHModel()
        model.beginModel(len(mesh.vertices), len(mesh.faces))
        model.addSubModel(np.asarray(mesh.vertices) - centre, np.asarray(mesh.faces))
        model.endModel()
        solids.append(_MovingSolid(body, body, translation(*centre), (hi - lo) / 2,
                                   fcl.CollisionObject(model, fcl.Transform()), signed=False))
    return solids


def carried_solids(attachment: Attachment) -> list[_MovingSolid]:
    return [_MovingSolid(attachment.body, "link5", attachment.T_link5_object @ p.pose,
                         p.half_extents, fcl.CollisionObject(p.fcl_geometry(), fcl.Transform()),
                         is_box=p.kind == "box")
            for p in attachment.obj.primitives]


@dataclass(frozen=True)
class Clearance:
    """Per sample: the smallest distance (m, negative = penetration, capped at `near`) and the
    (body, object) pair it is between (empty where nothing is within `near`); and every pair
    closer than the call's `contact_below`, as (sample, body, object, distance)."""

    distance: np.ndarray
    body: tuple[str, ...]
    obj: tuple[str, ...]
    contacts: tuple[tuple[int, str, str, float], ...] = ()


@dataclass(frozen=True)
class SweptContact:
    """A contact found between samples k and k+1, at fraction `fraction` of the way."""

    sample: int
    fraction: float
    body: str
    obj: str


def opening_between(opening, segment: np.ndarray, fraction: np.ndarray):
    """The gripper's opening `fraction` of the way along each `segment` (from its set-point
    to the next): one opening for all, or one per set-point, in between linearly."""
    if np.ndim(opening) == 0:
        return opening
    opening = np.asarray(opening, float)
    return opening[segment] + fraction * (opening[segment + 1] - opening[segment])


class CollisionWorld:
    """The floor, the fixed base and a set of scene objects, against the moving arm."""

    def __init__(self, arm: Arm, objects, near: float = DEFAULT_NEAR,
                 robot: list[_MovingSolid] | None = None):
        """`robot`: the arm's solids (`robot_solids`), built once and shared between worlds;
        default the built-in boxes."""
        self.arm = arm
        self.near = near
        self.robot = robot if robot is not None else robot_solids()
        self._carried: dict[int, list[_MovingSolid]] = {}
        self.statics = static_solids([FLOOR, *objects])
        self._static_lo = np.array([st.lo for st in self.statics])
        self._static_hi = np.array([st.hi for st in self.statics])
        self._distance_request = fcl.DistanceRequest(enable_signed_distance=True)

    def solid_poses(self, q: np.ndarray, opening, attachment: Attachment | None):
        """(moving solids, world poses (n, 4, 4) per solid) for configurations q (n, 4)."""
        frames = body_frames(self.arm, q, opening).frames
        solids = self.robot
        if attachment is not None:
            key = id(attachment)
            if key not in self._carried:
                self._carried[key] = carried_solids(attachment)
            solids = solids + self._carried[key]
        return solids, [frames[s.frame] @ s.local for s in solids]

    def clearance(self, q, opening, attachment: Attachment | None = None,
                  allowed: frozenset = frozenset(), contact_below: float = 0.0,
                  touching: frozenset = frozenset()) -> Clearance:
        """Smallest distance per sample, and every pair closer than `contact_below`;
        `allowed` holds (body, object) pairs not checked, `touching` pairs that may touch
        (a contact only deeper than `CONTACT_TOLERANCE`, and never the smallest distance)."""
        q = np.atleast_2d(q)
        allowed = allowed | ALWAYS_ALLOWED
        n = q.shape[0]
        best = np.full(n, self.near)
        pair_body = [""] * n
        pair_obj = [""] * n
        solids, poses = self.solid_poses(q, opening, attachment)
        # (lower bound, sample, solid index, static index, may touch) to measure
        checks: list[tuple] = []
        for s_index, (solid, pose) in enumerate(zip(solids, poses, strict=True)):
            lo, hi = world_aabb(pose, solid.half)
            pairs = [(solid.body, st.owner) for st in self.statics]
            active = np.array([pair not in allowed for pair in pairs])
            may_touch = np.array([pair in touching for pair in pairs])
            # gap between the boxes' AABBs: a lower bound of their distance
            gap = np.maximum(self._static_lo[None] - hi[:, None],
                             lo[:, None] - self._static_hi[None])
            bound = np.linalg.norm(np.maximum(gap, 0.0), axis=2)
            bound[bound == 0.0] = -np.inf  # overlapping boxes: the solids may interpenetrate
            # a pair that may touch matters only where it may be in contact
            near = np.where(may_touch[None], bound < 0, bound < self.near) & active[None]
            samples, statics = np.nonzero(near)
            checks.extend(zip(bound[samples, statics], samples, [s_index] * samples.size, statics,
                              may_touch[statics], strict=True))
        checks.sort(key=lambda item: item[0])
        depths = box_depths(solids, poses, self.statics,
                            [(k, s_index, st_index) for _, k, s_index, st_index, _ in checks])
        contacts = []
        for (bound, k, s_index, st_index, touch), depth in zip(checks, depths, strict=True):
            if not touch and bound >= best[k] and bound >= contact_below:
                continue  # can neither beat this sample's best nor be a contact
            solid, static = solids[s_index], self.statics[st_index]
            d = signed_distance(solid, poses[s_index][k], static, self._distance_request,
                                depth)
            if touch:
                if d < -CONTACT_TOLERANCE:
                    contacts.append((int(k), solid.body, static.owner, d))
                continue
            if d < best[k]:
                best[k], pair_body[k], pair_obj[k] = d, solid.body, static.owner
            if d < contact_below:
                contacts.append((int(k), solid.body, static.owner, d))
        return Clearance(best, tuple(pair_body), tuple(pair_obj), tuple(contacts))

    def _pair_distances(self, solids, poses, items) -> np.ndarray:
        """The distance for each (point index, solid index, static index) in items."""
        depths = box_depths(solids, poses, self.statics, items)
        return np.array([signed_distance(solids[s_index], poses[s_index][i],
                                         self.statics[st_index], self._distance_request, depth)
                         for (i, s_index, st_index), depth in zip(items, depths, strict=True)]
                        ).reshape(len(items))

    def swept_contacts(self, q, opening, attachment: Attachment | None = None,
                       allowed: frozenset = frozenset(),
                       touching: frozenset = frozenset()) -> list[SweptContact]:
        """Contacts strictly between consecutive samples, the joints moving linearly between
        them (as the servos do over one short step); contacts at the samples themselves are
        the discrete check's.

        Conservative advancement on FCL distances, pair by pair (a solid of the arm and an
        object whose AABBs come near over the segment): no point of the arm moves more than
        D = sum_j |dq_j| * LEVER[j] over a segment, so a pair whose end distances add up to
        more than D cannot touch in between. Other segments are split in joint space and
        measured again (every open pair in one batch per round), down to
        `CONTACT_RESOLUTION` of motion. (FCL's own continuous collision interpolates each
        body's pose rather than the joints, and gave different answers from run to run on
        these boxes.) A pair that may `touch` is a contact where it goes deeper than
        `CONTACT_TOLERANCE`: its distances are measured from that depth.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.shape[0] < 2:
            return []
        allowed = allowed | ALWAYS_ALLOWED
        solids, poses = self.solid_poses(q, opening, attachment)
        pairs = []  # (segment, solid, static)
        for s_index, (solid, pose) in enumerate(zip(solids, poses, strict=True)):
            lo, hi = world_aabb(pose, solid.half)
            swept_lo, swept_hi = np.minimum(lo[:-1], lo[1:]), np.maximum(hi[:-1], hi[1:])
            active = np.array([(solid.body, st.owner) not in allowed for st in self.statics])
            overlap = (np.all(swept_lo[:, None] < self._static_hi[None], axis=2)
                       & np.all(swept_hi[:, None] > self._static_lo[None], axis=2)
                       & active[None])
            for k, st_index in zip(*np.nonzero(overlap), strict=True):
                pairs.append((int(k), s_index, int(st_index)))
        if not pairs:
            return []
        pair = np.array(pairs)
        slack = np.array([CONTACT_TOLERANCE if (solids[s].body, self.statics[st].owner)
                          in touching else 0.0 for _, s, st in pairs])
        da = self._pair_distances(solids, poses, [(k, s, st) for k, s, st in pairs]) + slack
        db = self._pair_distances(solids, poses, [(k + 1, s, st) for k, s, st in pairs]) + slack
        t0, t1 = np.zeros(len(pairs)), np.ones(len(pairs))
        qa, qb = q[pair[:, 0]], q[pair[:, 0] + 1]
        first_contact: dict[tuple[int, str, str], SweptContact] = {}  # per segment and pair
        for _ in range(MAX_SPLIT_ROUNDS):
            travel = np.abs(qb - qa) @ LEVER
            still_open = (da > 0) & (db > 0) & (da + db <= travel) & (travel > CONTACT_RESOLUTION)
            if not still_open.any():
                break
            pair, t0, t1, qa, qb, da, db, travel, slack = (
                a[still_open] for a in (pair, t0, t1, qa, qb, da, db, travel, slack))
            pieces = np.clip(np.ceil(travel / np.maximum(da + db, 2 * CONTACT_RESOLUTION)),
                             2, 16).astype(int)
            owner = np.repeat(np.arange(pieces.size), pieces)
            index = np.arange(owner.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)
            u0, u1 = index / pieces[owner], (index + 1) / pieces[owner]
            step = (qb - qa)[owner]
            sub_qa = qa[owner] + u0[:, None] * step
            sub_qb = qa[owner] + u1[:, None] * step
            interior = np.flatnonzero(index < pieces[owner] - 1)  # new points to measure
            span = (t1 - t0)[owner]
            sub_t0, sub_t1 = t0[owner] + u0 * span, t0[owner] + u1 * span
            point_solids, point_poses = self.solid_poses(
                sub_qb[interior], opening_between(opening, pair[owner[interior], 0],
                                                   sub_t1[interior]), attachment)
            measured = self._pair_distances(point_solids, point_poses, [
                (n, pair[owner[j], 1], pair[owner[j], 2]) for n, j in enumerate(interior)]
            ) + slack[owner[interior]]
            sub_db = db[owner].copy()
            sub_db[interior] = measured
            sub_da = np.empty(owner.size)
            sub_da[index == 0] = da[owner[index == 0]]
            later = np.flatnonzero(index > 0)
            sub_da[later] = sub_db[later - 1]
            for n, j in enumerate(interior):
                if measured[n] <= 0:
                    k, s_index, st_index = (int(v) for v in pair[owner[j]])
                    key = (k, solids[s_index].body, self.statics[st_index].owner)
                    if key not in first_contact or sub_t1[j] < first_contact[key].fraction:
                        first_contact[key] = SweptContact(k, float(sub_t1[j]), *key[1:])
            pair, t0, t1, slack = pair[owner], sub_t0, sub_t1, slack[owner]
            qa, qb, da, db = sub_qa, sub_qb, sub_da, sub_db
        return sorted(first_contact.values(), key=lambda c: (c.sample, c.fraction))
