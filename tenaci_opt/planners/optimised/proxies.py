"""Differentiable collision proxies: spheres on the gripper and a carried object (in the
link5 frame), oriented boxes for the scene, and the floor plane.

The spheres approximate the verification's geometry (the boxes of `robot.collision_bodies`);
what they miss, the FCL check after the solve finds, and the planner grows the spheres and
solves again.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from itertools import product

import numpy as np

from ...core.shapes import Primitive
from ...robot.collision_bodies import FINGER_X, FINGER_Y, body_frames
from ...world.collision import Attachment
from ...world.scene import SceneObject

PEN_TIP_RADIUS = 0.001  # m: the tip's ball
PEN_TIP_RAMP = 4  # knots of a transfer over which the tip's height above the paper rises to
# the margin (at a 16-interval transfer's second knot 2.4 mm, then 3.7, 5.1, 6.5)
# (x, y, z, radius) in the link5 frame; y of the fingers is added per opening.
_FINGER_SPHERES = ((0.040, 0.0087, 0.0, 0.014), (0.060, 0.0087, 0.0, 0.013))
# The last is joint 4 itself, where the forearm's servo end and the wrist's horn meet: round
# about the joint, so a sphere there fits both links whatever q4 (a folded wrist brings it
# down onto the base).
_WRIST_SPHERES = ((0.036, 0.0, 0.009, 0.030), (0.064, 0.042, 0.007, 0.028),
                  (0.064, -0.042, 0.007, 0.028), (0.0, 0.0, 0.0, 0.026))


@dataclass(frozen=True)
class Spheres:
    """centres (n, 3) in the link5 frame, radii (n,), and which ones belong to the gripper's
    fingers (they may touch what they grasp), to the carried object, or are a carried pen's
    tip (on the paper while drawing, above it by the margin in between)."""

    centres: np.ndarray
    radii: np.ndarray
    fingers: np.ndarray  # (n,) bool
    carried: np.ndarray  # (n,) bool: on the carried object
    # (n,) bool; none given: no pen
    pen_tip: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def __post_init__(self):
        if self.pen_tip.size == 0 and len(self.radii):
            object.__setattr__(self, "pen_tip", np.zeros(len(self.radii), dtype=bool))

    def grown(self, by: float) -> Spheres:
        return replace(self, radii=self.radii + by)


def sphere_centres(arm, spheres: Spheres, q: np.ndarray, opening: float) -> np.ndarray:
    """(knots, spheres, 3) world centres of the spheres along a joint path q (knots, 4)."""
    frames = body_frames(arm, np.atleast_2d(q), opening).frames["link5"]
    return (frames[:, :3, :3] @ spheres.centres.T).transpose(0, 2, 1) + frames[:, None, :3, 3]


def gripper_spheres(opening: float, attachment: Attachment | None) -> Spheres:
    centres, radii, fingers, carried = [], [], [], []
    for side in (1.0, -1.0):
        for x, y, z, r in _FINGER_SPHERES:
            centres.append((FINGER_X + x, side * (FINGER_Y + opening + y), z))
            radii.append(r)
            fingers.append(True)
            carried.append(False)
    for x, y, z, r in _WRIST_SPHERES:
        centres.append((x, y, z))
        radii.append(r)
        fingers.append(False)
        carried.append(False)
    if attachment is not None:
        for primitive in attachment.obj.primitives:
            pose = attachment.T_link5_object @ primitive.pose
            for centre, radius in _covering_spheres(primitive):
                centres.append((pose @ np.append(centre, 1.0))[:3])
                radii.append(radius)
                fingers.append(False)
                carried.append(True)
    pen_tip = [False] * len(radii)
    if attachment is not None and attachment.obj.tip is not None:
        centres.append((attachment.T_link5_object @ np.append(attachment.obj.tip, 1.0))[:3])
        radii.append(PEN_TIP_RADIUS)
        fingers.append(False)
        carried.append(True)
        pen_tip.append(True)
    return Spheres(np.array(centres), np.array(radii), np.array(fingers), np.array(carried),
                   np.array(pen_tip))


def _covering_spheres(primitive: Primitive) -> list[tuple[np.ndarray, float]]:
    """Spheres (centre in the primitive's frame, radius) whose union holds the primitive: a
    box's 8 octants each in the sphere through its corners; a cylinder's two halves each in
    the sphere about its axis through its rims (a pen's shaft: 2 spheres where the box's
    corners took 8, and reaching 16.4 mm off its axis where their union reached 19.5)."""
    if primitive.kind == "cylinder":
        radius, height = primitive.size
        return [(np.array([0.0, 0.0, side * height / 4]), float(np.hypot(radius, height / 4)))
                for side in (-1.0, 1.0)]
    half = primitive.half_extents
    return [(half * np.array(signs), float(np.linalg.norm(half / 2)))
            for signs in product((-0.5, 0.5), repeat=3)]


@dataclass(frozen=True)
class Boxes:
    """Oriented boxes: centres (m, 3), half extents (m, 3), yaw (m,), owner names."""

    centres: np.ndarray
    halves: np.ndarray
    yaws: np.ndarray
    owners: tuple[str, ...]

    def padded(self, count: int) -> Boxes:
        """Exactly `count` boxes: extra ones are tiny and far away (same NLP structure)."""
        extra = count - len(self.owners)
        if extra < 0:
            raise ValueError("more boxes than slots")
        far = np.tile([[0.0, 0.0, -5.0]], (extra, 1))
        return Boxes(np.vstack([self.centres, far]) if extra else self.centres,
                     np.vstack([self.halves, np.full((extra, 3), 1e-3)]) if extra else
                     self.halves,
                     np.concatenate([self.yaws, np.zeros(extra)]),
                     self.owners + ("",) * extra)


def scene_boxes(objects: list[SceneObject]) -> Boxes:
    """One oriented box per object: the bounding box of its primitives in its own frame (a
    holder becomes a solid block as high as its walls: nothing but its own cube goes in)."""
    centres, halves, yaws, owners = [], [], [], []
    for obj in objects:
        corners = np.array([(p.pose @ np.append(p.half_extents * signs, 1.0))[:3]
                            for p in obj.primitives for signs in product((-1.0, 1.0), repeat=3)])
        lo, hi = corners.min(axis=0), corners.max(axis=0)
        centres.append((obj.pose @ np.append((lo + hi) / 2, 1.0))[:3])
        halves.append((hi - lo) / 2)
        yaws.append(float(np.arctan2(obj.pose[1, 0], obj.pose[0, 0])))
        owners.append(obj.name)
    if not centres:
        return Boxes(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), ())
    return Boxes(np.array(centres), np.array(halves), np.array(yaws), tuple(owners))


def near_boxes(boxes: Boxes, points: np.ndarray, reach: float) -> Boxes:
    """The boxes within `reach` of any of the points (n, 3)."""
    if not boxes.owners:
        return boxes
    outside = np.maximum(np.abs(points[:, None, :] - boxes.centres[None]) -
                         (boxes.halves[None] + reach), 0.0)
    keep = np.flatnonzero((np.linalg.norm(outside, axis=2) == 0).any(axis=0))
    return Boxes(boxes.centres[keep], boxes.halves[keep], boxes.yaws[keep],
                 tuple(boxes.owners[i] for i in keep))


def box_distance(points: np.ndarray, boxes: Boxes) -> np.ndarray:
    """(n, m) signed distance from points (n, 3) to each of the m oriented boxes."""
    c, s = np.cos(boxes.yaws), np.sin(boxes.yaws)
    d = points[:, None, :] - boxes.centres[None]
    local = np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1], d[..., 2]],
                     axis=-1)
    excess = np.abs(local) - boxes.halves[None]
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=-1)
    return outside + np.minimum(excess.max(axis=-1), 0.0)


RELIEVED = 10.0  # m of relief that takes a pair's constraint out at a knot


@dataclass(frozen=True)
class Pairs:
    """The sphere-box pairs that get a clearance constraint, and per knot how much of the
    margin each is let off (m; 0: all of it holds, `RELIEVED`: none)."""

    sphere: np.ndarray  # (p,) sphere index
    box: np.ndarray  # (p,) box index
    relief: np.ndarray  # (knots, p)


def near_pairs(spheres: Spheres, boxes: Boxes, points: np.ndarray, box_mask: np.ndarray,
               reach: float, margin: float, anchor: np.ndarray, slots_of: int = 4) -> Pairs:
    """Pairs whose clearance along the path (sphere centres `points` (knots, spheres, 3)) comes
    within `reach` where the box counts; padded with relieved pairs to a multiple of
    `slots_of` so that NLP structures repeat (none at all where none comes near: the tasks'
    median motion has 2 near pairs, and every slot costs each iteration a pair's Hessian).

    `anchor` (knots,): for a knot near a stop (its vertical leg), the knot of that stop, else
    -1. There a pair needs no more clearance than it has at the stop, which the task fixed
    (the spheres are rounder than the gripper, so they may come closer than it does)."""
    knots, count = points.shape[0], len(spheres.radii)
    distance = box_distance(points.reshape(-1, 3), boxes).reshape(knots, count, -1)
    gap = distance - spheres.radii[None, :, None]
    counted = np.where(box_mask[:, None, :] > 0, gap, np.inf)
    sphere, box = np.nonzero(counted.min(axis=0) < reach)
    slots = _slots(len(sphere), slots_of)
    relief = np.full((knots, slots), RELIEVED)
    relief[:, :len(sphere)] = stop_relief(gap[:, sphere, box], margin, anchor)
    relief[:, :len(sphere)][box_mask[:, box] == 0] = RELIEVED
    pad = slots - len(sphere)
    return Pairs(np.concatenate([sphere, np.zeros(pad, dtype=int)]),
                 np.concatenate([box, np.zeros(pad, dtype=int)]), relief)


def stop_relief(gap: np.ndarray, margin: float, anchor: np.ndarray) -> np.ndarray:
    """(knots, n) m of the margin let off where knots are near a stop (`anchor`, as in
    `near_pairs`): whatever the stop itself lacks of it, given the gaps (knots, n) along the
    path (the task fixed the stop's pose)."""
    near_stop = anchor >= 0
    at_stop = gap[np.where(near_stop, anchor, 0)]
    return np.where(near_stop[:, None], np.maximum(margin - at_stop, 0.0), 0.0)


def floor_relief(spheres: Spheres, points: np.ndarray, floor_mask: np.ndarray, margin: float,
                 anchor: np.ndarray, reach: float = np.inf) -> np.ndarray:
    """(knots, spheres) m of the floor margin each sphere is let off at each knot: `RELIEVED`
    where the mask (1: must clear the floor) frees it, and near a stop what the stop lacks (a
    straight grip 29 mm above the board leaves the joint-4 sphere less than the margin); and
    `RELIEVED` throughout for a sphere that stays `reach` above the floor wherever it counts
    (the tasks' motions carry 15 spheres on average, 3.3 of them within 3 cm of the floor)."""
    heights = points[..., 2] - spheres.radii[None]
    relief = stop_relief(heights, margin, anchor)
    # a pen's tip leaves the paper on a short straight leg and reaches the margin above it
    # over the transfer's first knots (and comes down the same way): a pen plotter's lift
    near_stop = np.flatnonzero(anchor >= 0)
    if spheres.pen_tip.any() and near_stop.size:
        knots = np.arange(len(anchor))
        away = np.abs(knots[:, None] - near_stop[None]).min(axis=1)
        ramp = margin * np.clip(1.0 - away / PEN_TIP_RAMP, 0.0, 1.0)
        relief[:, spheres.pen_tip] = np.maximum(relief[:, spheres.pen_tip], ramp[:, None])
    return _beyond_reach(np.where(floor_mask > 0, relief, RELIEVED), heights, reach)


def solid_relief(heights: np.ndarray, margin: float, anchor: np.ndarray,
                 reach: float = np.inf) -> np.ndarray:
    """(knots, solids) m of the floor margin the links' solids are let off at each knot, given
    their heights along the path (knots, solids): near a stop what the stop lacks, and
    `RELIEVED` throughout for a solid that stays `reach` above the floor (the tasks' motions
    bring 0.4 of the 10 within 3 cm of it, on average)."""
    return _beyond_reach(stop_relief(heights, margin, anchor), heights, reach)


def _beyond_reach(relief: np.ndarray, heights: np.ndarray, reach: float) -> np.ndarray:
    """The reliefs, with `RELIEVED` throughout for a column (a sphere, a solid) that stays
    `reach` above the floor wherever it is not relieved already."""
    relief[:, ((heights >= reach) | (relief >= RELIEVED)).all(axis=0)] = RELIEVED
    return relief


def floor_rows(floor_relief: np.ndarray, slots_of: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """The spheres (or the links' solids) that get a floor constraint and their reliefs
    (knots, rows): those not relieved at every knot come first, then others (or the same
    again) up to a multiple of `slots_of` so that NLP structures repeat, relieved."""
    live = (floor_relief < RELIEVED).any(axis=0)
    order = np.concatenate([np.flatnonzero(live), np.flatnonzero(~live)])
    rows = np.resize(order, _slots(int(live.sum()), slots_of))
    relief = floor_relief[:, rows]
    relief[:, int(live.sum()):] = RELIEVED
    return rows, relief


def _slots(count: int, slots_of: int) -> int:
    """`count` rounded up to a multiple of `slots_of` (0 stays 0)."""
    return int(np.ceil(count / slots_of)) * slots_of
