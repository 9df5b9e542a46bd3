"""Contact checks for grasp and release candidates, on the verification's geometry.

Touching is allowed where the verification allows it: the fingers on the cube they grasp or
let go and on what supports it; the cube on its support, no deeper than `CONTACT_TOLERANCE`.
Everything else must keep `AT_STOP` at the stops, which the planners reach exactly, and
`LEG_BUFFER` along the vertical legs, which the optimiser follows only closely (it may lean
and turn the gripper a little). A candidate that keeps `ROOMY` everywhere is preferred.
"""

from __future__ import annotations

import functools
import weakref
from dataclasses import dataclass

import fcl
import numpy as np

from ..core.box_overlap import TOUCHING, penetration, penetration_grown
from ..core.shapes import world_aabb
from ..robot.arm import Arm
from ..robot.collision_bodies import GRIPPER_BODIES, body_frames, body_primitives
from ..world.collision import (
    ALWAYS_ALLOWED,
    CONTACT_TOLERANCE,
    FLOOR,
    CollisionWorld,
    robot_solids,
    solids_distance,
    static_solids,
)
from ..world.scene import SceneObject

AT_STOP = 1e-5  # m from everything else at the stop itself: not touching, as the verification
LEG_BUFFER = 0.0005  # m from everything else along a stop's legs
ROOMY = 0.002  # m: what the optimiser's lean (5% of a 30 mm leg, in x and y) can use up
_NEAR = ROOMY  # m: the collision world reports exactly below this
_ROBOT = robot_solids()  # the built-in boxes, as the verification checks them
_PRIMITIVES = [p for primitives in body_primitives().values() for p in primitives]
_HALVES = np.array([solid.half for solid in _ROBOT])  # (solids, 3)
_IS_BOX = np.array([p.kind == "box" for p in _PRIMITIVES])
_BOX_HALVES = np.where(_IS_BOX[:, None], _HALVES, 0.0)
_CYLINDERS = np.array([p.size if p.kind == "cylinder" else (0.0, 0.0) for p in _PRIMITIVES])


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


ON_THE_BOARD = -1  # a contact's static index when it is with the board


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contacts of the arm's solids, as arrays (m,): the sample, the arm's solid (an index
    into the built-in solids), the object's solid (an index into `owners`, or
    `ON_THE_BOARD`) and the distance (m, negative: inside)."""

    sample: np.ndarray
    solid: np.ndarray
    static: np.ndarray
    distance: np.ndarray
    owners: tuple[str, ...]  # the object of each static solid

    @staticmethod
    def none(owners: tuple[str, ...]) -> Contacts:
        empty = np.zeros(0, dtype=int)
        return Contacts(empty, empty, empty, np.zeros(0), owners)

    def joined(self, other: Contacts) -> Contacts:
        """These and `other`'s (with the board, or of the same surroundings)."""
        def both(field: str) -> np.ndarray:
            return np.concatenate([getattr(self, field), getattr(other, field)])

        return Contacts(both("sample"), both("solid"), both("static"), both("distance"),
                        self.owners or other.owners)

    def body(self, i: int) -> str:
        return _ROBOT[int(self.solid[i])].body

    def obj(self, i: int) -> str:
        static = int(self.static[i])
        return FLOOR.name if static == ON_THE_BOARD else self.owners[static]

    def rows(self) -> list[tuple[int, str, str, float]]:
        """(sample, body, object, distance) of each."""
        return [(int(self.sample[i]), self.body(i), self.obj(i), float(self.distance[i]))
                for i in range(len(self.sample))]


def finger_pairs(names) -> frozenset[tuple[str, str]]:
    return frozenset((finger, name) for finger in GRIPPER_BODIES for name in names)


@dataclass(frozen=True, eq=False)
class Surroundings:
    """What the arm may meet at a candidate's stop: the objects' solids (FCL objects, and
    each as a box: centre (t, 3), axes (t, 3, 3), half extents (t, 3)), and the board."""

    world: CollisionWorld  # the arm's solids and their frames
    objects: tuple[SceneObject, ...]
    owners: tuple[str, ...]  # per solid
    fcl_objects: tuple
    centres: np.ndarray
    axes: np.ndarray
    halves: np.ndarray
    is_box: np.ndarray  # (t,) the solid is that box (else a cylinder inside it)
    lo: np.ndarray  # (t, 3) the solids' bounding boxes
    hi: np.ndarray


@dataclass(frozen=True, eq=False)
class _ObjectBoxes:
    """One object's solids (FCL objects, owners) and boxes, as `Surroundings` holds them."""

    solids: list
    owners: tuple[str, ...]
    centres: np.ndarray
    axes: np.ndarray
    halves: np.ndarray
    is_box: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


# Each object's solids, built once: a transfer's checks meet the same objects in many worlds.
_BOXES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _boxes_of(obj: SceneObject) -> _ObjectBoxes:
    boxes = _BOXES.get(obj)
    if boxes is not None:
        return boxes
    if obj not in _BOXES:
        solids = static_solids([obj])
        primitives = obj.world_primitives()
        _BOXES[obj] = _ObjectBoxes(
            solids, tuple(obj.name for _ in primitives),
            np.array([p.pose[:3, 3] for p in primitives]).reshape(-1, 3),
            np.array([p.pose[:3, :3] for p in primitives]).reshape(-1, 3, 3),
            np.array([p.half_extents for p in primitives]).reshape(-1, 3),
            np.array([p.kind == "box" for p in primitives], dtype=bool),
            np.array([s.lo for s in solids]).reshape(-1, 3),
            np.array([s.hi for s in solids]).reshape(-1, 3))
    return _BOXES[obj]


def _solids_of(obj: SceneObject) -> list:
    return _boxes_of(obj).solids


@functools.lru_cache(maxsize=8)
def _arm_world(arm: Arm) -> CollisionWorld:
    """The arm's solids and their frames (no objects: `Surroundings` holds those)."""
    return CollisionWorld(arm, (), near=_NEAR, robot=_ROBOT)


def world_of(arm: Arm, objects) -> Surroundings:
    """The surroundings of `objects` and the board."""
    boxes = [_boxes_of(o) for o in objects]

    def joined(field: str, shape: tuple[int, ...]) -> np.ndarray:
        parts = [getattr(b, field) for b in boxes]
        return np.concatenate(parts) if parts else np.zeros((0, *shape))

    return Surroundings(
        _arm_world(arm), tuple(objects),
        tuple(name for b in boxes for name in b.owners),
        tuple(s.fcl_object for b in boxes for s in b.solids),
        joined("centres", (3,)), joined("axes", (3, 3)), joined("halves", (3,)),
        joined("is_box", ()).astype(bool), joined("lo", (3,)), joined("hi", (3,)))


def _lowest_points(pose: np.ndarray, box_halves: np.ndarray, cylinders: np.ndarray,
                   is_box: np.ndarray) -> np.ndarray:
    """(..., solids) height of each solid's lowest point (a box's lowest corner, a cylinder's
    lowest rim point) at world poses (..., solids, 4, 4): its distance to the board, the plane
    z = 0, exactly (FCL's box-to-box depth is unreliable for a face resting on a face)."""
    up = pose[..., 2, :3]  # each solid's axes' heights (..., solids, 3)
    reach = np.einsum("...sj,sj->...s", np.abs(up), box_halves)
    axis_z = np.abs(up[..., 2])
    rim = axis_z * cylinders[:, 1] / 2 + cylinders[:, 0] * np.sqrt(
        np.maximum(1.0 - axis_z ** 2, 0.0))
    return pose[..., 2, 3] - np.where(is_box, reach, rim)


def _floor_contacts(pose: np.ndarray, checked: np.ndarray, required: float,
                    index: np.ndarray) -> Contacts:
    """The arm's solids (world poses (n, m, 4, 4) of the solids `index` (m,)) whose lowest
    point is below `required` above the board, of those `checked` ((m,) bool, or one such
    per sample); the distance is that height."""
    lowest = _lowest_points(pose, _BOX_HALVES[index], _CYLINDERS[index], _IS_BOX[index])
    k, s = np.nonzero((lowest < required) & checked)
    return Contacts(k, index[s], np.full(len(k), ON_THE_BOARD), lowest[k, s], ())


def _object_height(obj: SceneObject) -> float:
    """The height of an object's lowest point above the board."""
    primitives = obj.world_primitives()
    is_box = np.array([p.kind == "box" for p in primitives])
    halves = np.array([p.half_extents if p.kind == "box" else np.zeros(3) for p in primitives])
    cylinders = np.array([p.size if p.kind == "cylinder" else (0.0, 0.0) for p in primitives])
    return float(_lowest_points(np.array([p.pose for p in primitives]), halves, cylinders,
                                is_box).min())


def _object_contacts(around: Surroundings, pose: np.ndarray, checked: np.ndarray,
                     required: float, index: np.ndarray) -> Contacts:
    """Each pair of an arm's solid (poses (n, m, 4, 4) of the solids `index` (m,)) and an
    object's closer than `required`, of the pairs `checked` ((m, statics) bool, or one such
    per sample). Pairs whose bounding boxes come that near are tested on their separating
    axes, one box grown by `required`; FCL measures those the test cannot tell apart."""
    if not around.owners or not len(pose):
        return Contacts.none(around.owners)
    checked = np.broadcast_to(checked, (len(pose), *checked.shape[-2:]))
    halves = _HALVES[index]
    lo, hi = world_aabb(pose, halves)
    # pairs whose boxes come near for some sample first: most objects are far from the arm
    solid, static = np.nonzero(_near(lo.min(axis=0)[:, None], hi.max(axis=0)[:, None],
                                     around.lo[None], around.hi[None], required)
                               & checked.any(axis=0))
    k, pair = np.nonzero(_near(lo[:, solid], hi[:, solid], around.lo[static],
                               around.hi[static], required) & checked[:, solid, static])
    if not k.size:
        return Contacts.none(around.owners)
    s, t = solid[pair], static[pair]  # sorted by sample, then solid
    # two boxes that overlap are as deep in each other as the separating axes say; grown by
    # `required`, those that still do not overlap are that far apart
    depth, grown = penetration_grown(pose[k, s, :3, 3], pose[k, s, :3, :3], halves[s],
                                     around.centres[t], around.axes[t], around.halves[t],
                                     required)
    near = grown >= 0.0
    inside = near & _IS_BOX[index[s]] & around.is_box[t] & (depth >= -TOUCHING)
    distance = np.where(inside, -depth, np.inf)
    request = fcl.DistanceRequest(enable_signed_distance=True)
    placed = None
    for i in np.flatnonzero(near & ~inside):
        k1, s1, t1 = int(k[i]), int(s[i]), int(t[i])
        solid_ = _ROBOT[index[s1]]
        if placed != (k1, s1):  # the pairs come sorted by sample and solid
            solid_.fcl_object.setTransform(fcl.Transform(pose[k1, s1, :3, :3],
                                                         pose[k1, s1, :3, 3]))
            placed = (k1, s1)
        distance[i] = fcl.distance(solid_.fcl_object, around.fcl_objects[t1], request,
                                   fcl.DistanceResult())
    found = distance < required
    return Contacts(k[found], index[s[found]], t[found], distance[found], around.owners)


def _near(lo_a: np.ndarray, hi_a: np.ndarray, lo_b: np.ndarray, hi_b: np.ndarray,
          required: float) -> np.ndarray:
    """Whether boxes a and b (bounds (..., 3), broadcast together) come within `required`."""
    return np.all(np.maximum(lo_b - hi_a, lo_a - hi_b) < required, axis=-1)


@functools.lru_cache(maxsize=256)
def checked_pairs(owners: tuple[str, ...], allowed: frozenset) -> np.ndarray:
    """(solids, statics) bool: the pairs of an arm's solid and an object's not allowed."""
    allowed = allowed | ALWAYS_ALLOWED
    return np.array([[(solid.body, owner) not in allowed for owner in owners]
                     for solid in _ROBOT]).reshape(len(_ROBOT), len(owners))


@functools.lru_cache(maxsize=256)
def allowed_pairs(owners: tuple[str, ...], allowed: frozenset) -> np.ndarray:
    """(solids, statics + 1) bool: the pairs of an arm's solid and an object's that `allowed`
    holds, the board last (a contact's `ON_THE_BOARD` index)."""
    return np.array([[(solid.body, name) in allowed for name in (*owners, FLOOR.name)]
                     for solid in _ROBOT], dtype=bool).reshape(len(_ROBOT), len(owners) + 1)


TOOL_BODIES = ("link5", *GRIPPER_BODIES)  # the bodies that joint 4 turns with the TCP


def tool_solids() -> np.ndarray:
    """(solids,) bool: the arm's solids on the tool's side of joint 4 (the gripper's body and
    fingers), which stand alike about a cube for one grip."""
    return np.array([solid.body in TOOL_BODIES for solid in _ROBOT])


def floor_checked(allowed: frozenset) -> np.ndarray:
    """(solids,) bool: the arm's solids whose contact with the board is not allowed."""
    return np.array([(solid.body, "floor") not in allowed for solid in _ROBOT])


_FRAMES = tuple(dict.fromkeys(solid.frame for solid in _ROBOT))  # the bodies they ride on
_FRAME_OF = np.array([_FRAMES.index(solid.frame) for solid in _ROBOT])
_LOCALS = np.array([solid.local for solid in _ROBOT])  # (solids, 4, 4) in their body's frame


def arm_poses(around: Surroundings, q: np.ndarray, opening,
              solids: np.ndarray | None = None) -> np.ndarray:
    """(..., solids, 4, 4) world poses of the arm's solids (those of index `solids`, default
    all) at configurations q (..., 4) with the gripper's opening (m, broadcast to q's
    batch)."""
    q = np.asarray(q, float)
    flat_opening = np.broadcast_to(np.asarray(opening, float), q.shape[:-1]).reshape(-1)
    frames = body_frames(around.world.arm, q.reshape(-1, 4), flat_opening).frames
    index = np.arange(len(_ROBOT)) if solids is None else np.asarray(solids)
    bodies = np.stack([frames[name] for name in _FRAMES], axis=1)  # (n, bodies, 4, 4)
    poses = bodies[:, _FRAME_OF[index]] @ _LOCALS[index]
    return poses.reshape(*q.shape[:-1], len(index), 4, 4)


def solid_count(obj: SceneObject) -> int:
    """How many solids `obj` brings to a `Surroundings`."""
    return len(_boxes_of(obj).owners)


def contacts_at(around: Surroundings, pose: np.ndarray, pairs: np.ndarray, floor: np.ndarray,
                required: float, solids: np.ndarray | None = None) -> Contacts:
    """Every contact closer than `required` of the arm's solids at poses (n, m, 4, 4), those
    of index `solids` (m,; default all): with the objects, of the `pairs` checked ((n, m,
    statics) bool), and with the board, of the solids `floor` checked ((n, m))."""
    index = np.arange(len(_ROBOT)) if solids is None else np.asarray(solids)
    return _object_contacts(around, pose, pairs, required, index).joined(
        _floor_contacts(pose, floor, required, index))


def path_miss(poses: list[SceneObject], objects, supports: frozenset[str], where: str,
              body: str | None = None) -> Miss | None:
    """The worst contact of a carried object at each of its `poses` (one object moved) with
    `objects` and the floor, the first of the worst in the poses' order: its supports may
    touch it up to the tolerance, nothing else may come within the buffer. Two boxes are
    measured on their separating axes, all pairs at once; FCL measures only those the axes
    leave nearer than needed."""
    name = poses[0].name
    others = [_boxes_of(o) for o in objects if o.name != name]
    solids = [solid for boxes in others for solid in boxes.solids]
    supported = np.array([solid.owner in supports for solid in solids], dtype=bool)
    needed = np.where(supported, -CONTACT_TOLERANCE, LEG_BUFFER)
    found: list[tuple[tuple[int, int, int], Miss]] = []  # (pose, other solid, own solid)
    floor_needed = -CONTACT_TOLERANCE if FLOOR.name in supports else LEG_BUFFER
    for k, obj in enumerate(poses):
        height = _object_height(obj)
        if height < floor_needed:
            found.append(((k, -1, -1), Miss(body or name, FLOOR.name, height, floor_needed,
                                            where)))
    if solids:
        found += _solid_misses(poses, others, solids, needed, where, body or name)
    if not found:
        return None
    # the first of the worst, as a scan in (pose, floor then other solids, own solid) order
    return min(found, key=lambda item: (-item[1].shortfall, item[0]))[1]


def _solid_misses(poses: list[SceneObject], others: list, solids: list, needed: np.ndarray,
                  where: str, body: str) -> list[tuple[tuple[int, int, int], Miss]]:
    """Each pair of a pose's solid and another object's nearer than it needs, as `path_miss`
    orders them."""
    lo = np.concatenate([b.lo for b in others])
    hi = np.concatenate([b.hi for b in others])
    centres = np.concatenate([b.centres for b in others])
    axes = np.concatenate([b.axes for b in others])
    halves = np.concatenate([b.halves for b in others])
    is_box = np.concatenate([b.is_box for b in others])
    pairs = []  # (pose, other solid, own solid, own primitive)
    for k, obj in enumerate(poses):
        primitives = obj.world_primitives()
        own_lo, own_hi = world_aabb(np.array([p.pose for p in primitives]),
                                    np.array([p.half_extents for p in primitives]))
        near = _near(own_lo.min(axis=0), own_hi.max(axis=0), lo, hi, _NEAR)
        pairs += [(k, int(j), i, p) for j in np.flatnonzero(near)
                  for i, p in enumerate(primitives)]
    if not pairs:
        return []
    both_boxes = np.array([is_box[j] and p.kind == "box" for _, j, _, p in pairs])
    depth = np.full(len(pairs), -np.inf)
    boxed = np.flatnonzero(both_boxes)
    if boxed.size:
        own = np.array([pairs[n][3].pose for n in boxed])
        others_at = np.array([pairs[n][1] for n in boxed])
        depth[boxed] = penetration(own[:, :3, 3], own[:, :3, :3],
                                   np.array([pairs[n][3].half_extents for n in boxed]),
                                   centres[others_at], axes[others_at], halves[others_at])
    request = fcl.DistanceRequest(enable_signed_distance=True)
    out = []
    moved: dict[int, list] = {}  # the poses' own solids, built only for FCL
    for n, (k, j, i, _) in enumerate(pairs):
        if both_boxes[n] and depth[n] >= -TOUCHING:
            distance = -float(depth[n])
        elif both_boxes[n] and -depth[n] >= needed[j]:
            continue  # the axes part them by at least what is needed
        else:
            if k not in moved:
                moved[k] = static_solids([poses[k]])
            distance = solids_distance(moved[k][i], solids[j], request)
        if distance < needed[j]:
            out.append(((k, j, i), Miss(body, solids[j].owner, distance, float(needed[j]),
                                        where)))
    return out
