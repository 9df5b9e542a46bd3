"""Replaying a plan's gripper commands against the scene: what is grasped and released where,
so that any plan, whoever made it, is checked with the right world at every stage.

A stage is run with the opening commanded before it. When a stage's command closes the
gripper, the graspable object nearest the TCP (within `GRASP_REACH`) is attached to the
gripper; when a command opens it, the carried object is let go and settles, upright, onto
what is under it. Contact is allowed between the fingers and an object grasped or released at
the end of this stage or the one before (the vertical approach and retreat), and between that
object (and the fingers) and what supports it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..arm import Arm
from ..collision import Attachment
from ..plan import Plan
from ..program.world import support_height
from ..robot_geometry import GRIPPER_BODIES, link5_frame
from ..scene import Scene, SceneObject
from ..shapes import transform

GRASP_REACH = 0.015  # m from the TCP to the object's box
LOW_ON_THE_BOARD = 0.003  # an object this close to the board rests on it
_TCP_IN_LINK5 = np.array([0.126, 0.0, 0.0, 1.0])
_CHANGE = 1e-4  # m of opening that counts as a gripper command


@dataclass(frozen=True, eq=False)
class StageContext:
    opening: float
    attachment: Attachment | None
    objects: tuple[SceneObject, ...]
    allowed: frozenset


@dataclass(frozen=True)
class GripperEvent:
    stage: int
    kind: str  # "grasp", "release", "close on nothing"
    obj: str

    def to_dict(self) -> dict:
        return {"stage": self.stage, "event": self.kind, "object": self.obj}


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


def settle(obj: SceneObject, pose: np.ndarray, objects, scene: Scene) -> SceneObject:
    """The object let go at `pose`, turned upright about its vertical axis and resting on
    what is below it."""
    axis = pose[:3, 0] if abs(pose[2, 0]) < 0.9 else pose[:3, 1]
    upright = transform((pose[0, 3], pose[1, 3], 0.0), float(np.arctan2(axis[1], axis[0])))
    bottom = replace(obj, pose=upright).aabb()[0][2]
    current_bottom = obj.moved_to(pose).aabb()[0][2]
    below = support_height(objects, pose[0, 3], pose[1, 3], scene.holder.floor,
                           scene.holder.inner, below=current_bottom + 0.005)
    upright[2, 3] = below - bottom
    return obj.moved_to(upright)


def replay(plan: Plan, arm: Arm, scene: Scene) -> tuple[list[StageContext], list[GripperEvent]]:
    objects = {o.name: o for o in scene.objects}
    opening = plan.waypoints[0].gripper if plan.waypoints else arm.gripper.opening("open")
    carried: Attachment | None = None
    events: list[GripperEvent] = []
    touched: dict[int, set[tuple[str, str]]] = {}
    contexts = []
    for k, stage in enumerate(plan.stages):
        contexts.append((opening, carried, tuple(objects.values())))
        allowed: set[tuple[str, str]] = set()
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
                events.append(GripperEvent(k, "grasp", obj.name))
                allowed |= _contact_pairs(obj.name, carried.body, below)
            else:
                events.append(GripperEvent(k, "close on nothing", ""))
        elif stage.gripper > opening + _CHANGE and carried is not None:
            placed = settle(carried.obj, link5 @ carried.T_link5_object, objects.values(), scene)
            objects[placed.name] = placed
            events.append(GripperEvent(k, "release", placed.name))
            allowed |= _contact_pairs(placed.name, carried.body, supports(placed,
                                                                         objects.values()))
            carried = None
        touched[k] = allowed
        opening = stage.gripper
    out = []
    for k, (stage_opening, attachment, stage_objects) in enumerate(contexts):
        allowed = touched.get(k, set()) | touched.get(k - 1, set())
        out.append(StageContext(stage_opening, attachment, stage_objects, frozenset(allowed)))
    return out, events


def _contact_pairs(obj: str, carried_body: str, below: set[str]) -> set[tuple[str, str]]:
    pairs = {(finger, obj) for finger in GRIPPER_BODIES}
    for support in below:
        pairs |= {(finger, support) for finger in GRIPPER_BODIES}
        pairs.add((carried_body, support))
    return pairs
