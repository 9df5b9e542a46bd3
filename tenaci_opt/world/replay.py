"""Replaying a plan's gripper commands against the scene: what is grasped and released where,
so that any plan, whoever made it, is checked with the right world at every stage.

A stage is run with the opening commanded before it. When a stage's command closes the
gripper, the graspable object nearest the TCP (within `GRASP_REACH`) is attached to the
gripper. When a command opens it, the carried object is let go where the fingers hold it.
The release is checked as it happens: something must be under it within `RELEASE_DROP`, it
may not be let go inside anything, and it may lean at most `RELEASE_TILT`. It then falls
flat about its lowest point onto what is under it (a cube let go leaning lands on an edge and
tips back onto its face). The fingers may touch an object grasped or released at the end of
this stage or the one before (the vertical approach and retreat), and the object and the
fingers may touch what supports it, each no deeper than `CONTACT_TOLERANCE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import fcl
import numpy as np

from ..plans.plan import Plan
from ..robot.arm import Arm
from ..robot.collision_bodies import GRIPPER_BODIES, link5_frame, opening_touching
from .collision import (
    CONTACT_TOLERANCE,
    FLOOR,
    Attachment,
    solids_distance,
    static_solids,
)
from .scene import Scene, SceneObject
from .world_state import support_under

GRASP_REACH = 0.015  # m from the TCP to the object's box
LOW_ON_THE_BOARD = 0.003  # an object this close to the board rests on it
RELEASE_DROP = 0.003  # m: the most an object may fall when let go
RELEASE_TILT = math.radians(15)  # leaning more, where it lands is not where it was let go
_TCP_IN_LINK5 = np.array([0.126, 0.0, 0.0, 1.0])
_CHANGE = 1e-4  # m of opening that counts as a gripper command
_FACES = {"front": (1.0, 0.0, 0.0), "back": (-1.0, 0.0, 0.0), "up": (0.0, 0.0, 1.0),
          "down": (0.0, 0.0, -1.0)}  # a red face's normal in a cube's frame (x: radial)


@dataclass(frozen=True, eq=False)
class StageContext:
    opening: float | np.ndarray  # m; per set-point where the fingers move in the stage
    attachment: Attachment | None
    objects: tuple[SceneObject, ...]
    touching: frozenset  # (body, object) pairs that may touch, up to the tolerance


@dataclass(frozen=True)
class GripperEvent:
    stage: int
    kind: str  # "grasp", "release", "close on nothing"
    obj: str
    width: float | None = None  # m across the object between the pads

    def to_dict(self) -> dict:
        return {"stage": self.stage, "event": self.kind, "object": self.obj}


@dataclass(frozen=True)
class ReleaseFault:
    """A release that does not put the object down: dropped from too high, let go inside
    another object, or leaning too far."""

    stage: int
    obj: str
    other: str  # what it falls onto or is let go inside
    kind: str  # "drop", "inside", "tilt", "overlap"
    value: float  # m (a drop or a depth) or rad (a tilt)

    def text(self) -> str:
        if self.kind == "drop":
            return f"{self.obj} let go {self.value * 1000:.1f} mm above {self.other}"
        if self.kind == "inside":
            return f"{self.obj} let go {self.value * 1000:.1f} mm inside {self.other}"
        if self.kind == "overlap":
            return f"{self.obj} comes to rest {self.value * 1000:.1f} mm inside {self.other}"
        return (f"{self.obj} let go leaning {math.degrees(self.value):.0f} degrees onto "
                f"{self.other} (at most {math.degrees(RELEASE_TILT):.0f})")

    def to_dict(self) -> dict:
        return {"stage": self.stage, "object": self.obj, "other": self.other,
                "kind": self.kind, "value": round(self.value, 6), "text": self.text()}


@dataclass(frozen=True, eq=False)
class Replay:
    """The stage contexts, the gripper events, the faulty releases, and where the world ends
    up: every object, and each cube's red face as a direction in the world."""

    contexts: tuple[StageContext, ...]
    events: tuple[GripperEvent, ...]
    faults: tuple[ReleaseFault, ...]
    final: tuple[SceneObject, ...]
    red: dict[str, np.ndarray]


def _distance_to_box(point: np.ndarray, obj: SceneObject) -> float:
    lo, hi = obj.aabb()
    return float(np.linalg.norm(np.maximum(np.maximum(lo - point, 0.0), point - hi)))


def supports(obj: SceneObject, objects) -> set[str]:
    """Names of what `obj` rests on: the holder around it, the cube or prop under it, or the
    floor."""
    lo, hi = obj.aabb()
    names = set()
    for other in objects:
        if other.name == obj.name or other.kind == "base":
            continue
        olo, ohi = other.aabb()
        overlaps = np.all(lo[:2] < ohi[:2]) and np.all(hi[:2] > olo[:2])
        if overlaps and olo[2] <= lo[2] + 0.003 and ohi[2] >= lo[2] - 0.003:
            names.add(other.name)
    if lo[2] < LOW_ON_THE_BOARD:
        names.add("floor")
    return names


def deepest_overlap(obj: SceneObject, objects) -> tuple[str, float]:
    """The object (or the board) `obj` goes deepest into, and how deep (m; 0 if none)."""
    mine = static_solids([obj])
    lo, hi = obj.aabb()
    request = fcl.DistanceRequest(enable_signed_distance=True)
    worst = ("", 0.0)
    for static in static_solids([FLOOR, *(o for o in objects if o.name != obj.name)]):
        if np.any(static.lo > hi) or np.any(lo > static.hi):
            continue
        for solid in mine:
            depth = -solids_distance(solid, static, request)
            if depth > worst[1]:
                worst = (static.owner, depth)
    return worst


def _lowest_point(obj: SceneObject) -> np.ndarray:
    """The lowest corner of an object's boxes (its bounding box's for other shapes)."""
    corners = []
    for p in obj.world_primitives():
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
        corners.append(p.pose[:3, 3] + (signs * p.half_extents) @ p.pose[:3, :3].T)
    points = np.concatenate(corners)
    return points[np.argmin(points[:, 2])]


def _flattening(rotation: np.ndarray) -> tuple[np.ndarray, float]:
    """The least rotation (3, 3) that turns an object at `rotation` onto the face nearest
    its bottom, and the angle it turns by (the lean)."""
    axis = int(np.argmax(np.abs(rotation[2, :3])))
    down = -np.sign(rotation[2, axis]) * rotation[:3, axis]  # its bottom face's normal
    target = np.array([0.0, 0.0, -1.0])
    angle = math.acos(float(np.clip(down @ target, -1.0, 1.0)))
    turn_axis = np.cross(down, target)
    if np.linalg.norm(turn_axis) < 1e-12:
        return np.eye(3), 0.0
    k = turn_axis / np.linalg.norm(turn_axis)
    skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * skew + (1 - math.cos(angle)) * skew @ skew, angle


def let_go(obj: SceneObject, pose: np.ndarray, objects, scene: Scene, stage: int = 0
           ) -> tuple[SceneObject, np.ndarray, list[ReleaseFault]]:
    """The object let go at `pose`: where it comes to rest (fallen flat about its lowest
    point, onto what is under it), the turn that took it there, and what was wrong with the
    release."""
    held = obj.moved_to(pose)
    faults = []
    flatten, lean = _flattening(pose[:3, :3])
    lowest = _lowest_point(held)
    top, support = support_under(objects, pose[0, 3], pose[1, 3], scene.holder.floor,
                                 scene.holder.inner, below=lowest[2] + CONTACT_TOLERANCE)
    inside, depth = deepest_overlap(held, objects)
    if depth > CONTACT_TOLERANCE:
        faults.append(ReleaseFault(stage, obj.name, inside, "inside", depth))
    elif lowest[2] - top > RELEASE_DROP:
        faults.append(ReleaseFault(stage, obj.name, support, "drop", lowest[2] - top))
    if lean > RELEASE_TILT:
        faults.append(ReleaseFault(stage, obj.name, support, "tilt", lean))
    rested = np.eye(4)
    rested[:3, :3] = flatten @ pose[:3, :3]
    rested[:3, 3] = lowest + flatten @ (pose[:3, 3] - lowest)
    rested[2, 3] += top - _lowest_point(obj.moved_to(rested))[2]
    placed = obj.moved_to(rested)
    if not faults:
        other, overlap = deepest_overlap(placed, objects)
        if overlap > CONTACT_TOLERANCE:
            faults.append(ReleaseFault(stage, obj.name, other, "overlap", overlap))
    return placed, flatten, faults


def red_direction(cube: SceneObject) -> np.ndarray | None:
    """A cube's red face as a direction in the world (None for other objects)."""
    if cube.kind != "cube" or cube.red not in _FACES:
        return None
    return cube.pose[:3, :3] @ np.array(_FACES[cube.red])


def red_face(position: np.ndarray, direction: np.ndarray) -> str:
    """The face name (front, back, up, down, or side) of a red face pointing along
    `direction` on a cube standing at `position`: front is away from the base."""
    radial = np.append(position[:2] / max(np.linalg.norm(position[:2]), 1e-9), 0.0)
    names = {"front": radial, "back": -radial, "up": np.array([0.0, 0.0, 1.0]),
             "down": np.array([0.0, 0.0, -1.0])}
    best = max(names, key=lambda face: float(names[face] @ direction))
    return best if float(names[best] @ direction) > math.cos(math.radians(30)) else "side"


def held_width(attachment: Attachment) -> float:
    """m across the carried object between the finger pads (along the fingers' axis)."""
    return 2 * max(float(np.abs((attachment.T_link5_object @ p.pose)[1, :3]) @ p.half_extents)
                   for p in attachment.obj.primitives)


def held_opening(opening: float, attachment: Attachment | None) -> float:
    """The fingers' opening with `attachment` between them: a command to close further only
    squeezes it, the fingers stay on its faces."""
    if attachment is None:
        return opening
    return max(opening, opening_touching(held_width(attachment) / 2))


def replay(plan: Plan, arm: Arm, scene: Scene) -> Replay:
    objects = {o.name: o for o in scene.objects}
    red = {o.name: d for o in scene.objects if (d := red_direction(o)) is not None}
    opening = plan.waypoints[0].gripper if plan.waypoints else arm.gripper.opening("open")
    carried: Attachment | None = None
    events: list[GripperEvent] = []
    faults: list[ReleaseFault] = []
    touched: dict[int, set[tuple[str, str]]] = {}
    contexts = []
    for k, stage in enumerate(plan.stages):
        contexts.append((held_opening(opening, carried), carried, tuple(objects.values())))
        pairs: set[tuple[str, str]] = set()
        link5 = link5_frame(arm, stage.q[-1])
        if stage.gripper < opening - _CHANGE and carried is None:
            tcp = (link5 @ _TCP_IN_LINK5)[:3]
            candidates = [(o, _distance_to_box(tcp, o)) for o in objects.values() if o.graspable]
            near = [(d, o) for o, d in candidates if d <= GRASP_REACH]
            if near:
                obj = min(near, key=lambda item: item[0])[1]
                below = supports(obj, objects.values())
                carried = Attachment(obj, np.linalg.inv(link5) @ obj.pose)
                del objects[obj.name]
                events.append(GripperEvent(k, "grasp", obj.name, held_width(carried)))
                pairs |= _contact_pairs(obj.name, carried.body, below)
            else:
                events.append(GripperEvent(k, "close on nothing", ""))
        elif stage.gripper > opening + _CHANGE and carried is not None:
            at = link5 @ carried.T_link5_object
            placed, turn, found = let_go(carried.obj, at, objects.values(), scene, k)
            faults += found
            if placed.name in red:  # the red face turns with the gripper, then as it falls
                red[placed.name] = turn @ at[:3, :3] @ carried.obj.pose[:3, :3].T @ red[
                    placed.name]
            objects[placed.name] = placed
            events.append(GripperEvent(k, "release", placed.name, held_width(carried)))
            pairs |= _contact_pairs(placed.name, carried.body, supports(placed,
                                                                       objects.values()))
            carried = None
        touched[k] = pairs
        opening = stage.gripper
    out = []
    for k, (stage_opening, attachment, stage_objects) in enumerate(contexts):
        pairs = touched.get(k, set()) | touched.get(k - 1, set())
        out.append(StageContext(stage_opening, attachment, stage_objects, frozenset(pairs)))
    return Replay(tuple(out), tuple(events), tuple(faults), tuple(objects.values()), red)


def _contact_pairs(obj: str, carried_body: str, below: set[str]) -> set[tuple[str, str]]:
    pairs = {(finger, obj) for finger in GRIPPER_BODIES}
    for support in below:
        pairs |= {(finger, support) for finger in GRIPPER_BODIES}
        pairs.add((carried_body, support))
    return pairs

