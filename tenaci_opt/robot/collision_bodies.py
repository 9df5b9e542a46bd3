"""Collision geometry of the moving arm: boxes on the links and fingers, placed on
URDF-style link frames derived from the DH frames.

Link frames (ROBOTIS URDF convention: x along the link, y the joint axis pointing left, z up
at q = 0): link2 at joint 1 (17 mm above the board), link3 at joint 2, link4 at joint 3, link5
at joint 4, and the fingers at (0.0817, +-(0.021 + opening), 0) in link5. The boxes follow the
outline of the ROBOTIS meshes (dimensions in mm in each link frame, read off docs/robot.md's table
and the mesh sections); `tests/robot/test_robot_geometry.py` checks that they cover the official
meshes where those are available.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.shapes import Primitive, rot_x, rot_z, translation
from .arm import Arm
from .dh import BETA

MM = 0.001
FINGER_X = 0.0817
FINGER_Y = 0.021


def _box(lo_mm, hi_mm) -> Primitive:
    return Primitive.box(np.array(lo_mm) * MM, np.array(hi_mm) * MM)


def _horn(radius_mm: float, half_width_mm: float, at_x_mm: float = 0.0) -> Primitive:
    """A rounded joint end: a cylinder about a joint axis (parallel to the frame's y)."""
    return Primitive.cylinder(radius_mm * MM, 2 * half_width_mm * MM,
                              translation(at_x_mm * MM, 0.0, 0.0) @ rot_x(np.pi / 2))


# Solids per link, in that link's frame. The joint ends are cylinders (the meshes are round
# there, 20 mm about the axis): boxes would stick out 8 mm at their corners, enough to put a
# folded wrist into the base where the real arm clears it.
LINK_SOLIDS: dict[str, tuple[Primitive, ...]] = {
    # shoulder bracket and joint-2 servo (mesh drawn 19 mm above the link2 frame)
    "link2": (_box((-23.5, -19.0, 19.0), (23.5, 23.4, 82.8)),),
    # upper arm: joint-2 horn, the thin bar, the joint-3 servo block
    "link3": (
        _horn(20.0, 26.0),
        _box((-12.8, -26.0, 10.0), (12.8, 26.0, 94.5)),
        _box((-11.2, -19.0, 94.5), (47.3, 23.4, 151.5)),
    ),
    # forearm: joint-3 horn, the thin bar, the joint-4 servo: where it meets the bar, and its
    # round end about joint 4 (124 mm out), with the bearing and the horn hub on its sides
    "link4": (
        _horn(20.0, 26.3),
        _box((13.2, -26.3, -14.0), (69.5, 26.3, 14.0)),
        _box((69.5, -18.5, -14.3), (103.0, 18.5, 19.4)),
        _box((103.0, -17.0, -20.5), (111.5, 17.0, 20.5)),
        _horn(23.6, 17.0, at_x_mm=124.0),
        _box((103.0, -19.0, -13.9), (134.9, 19.0, 13.9)),
        _box((120.0, 19.0, -4.0), (128.0, 23.4, 4.0)),
    ),
    # wrist: joint-4 horn, the gripper servo, the finger rail plate
    "link5": (
        _horn(20.0, 26.0),
        _box((13.2, -26.0, -21.0), (59.0, 26.0, 39.8)),
        _box((59.0, -64.3, -23.0), (68.4, 64.3, 37.8)),
    ),
}

# The left finger in its own frame (the right one is its mirror image in y): the slider on
# the rail, the root where the finger narrows onto the pad, then three boxes as the finger
# tapers to its tip (each slab's extent on the mesh, rounded out to 0.1 mm). The pad's face
# is y = 0.
LEFT_FINGER_BOXES: tuple[Primitive, ...] = (
    _box((-23.1, -12.2, -29.0), (10.0, 27.6, 29.0)),
    _box((10.0, -6.0, -17.5), (26.0, 23.3, 17.5)),
    _box((26.0, 0.0, -16.5), (45.0, 17.8, 16.5)),
    _box((45.0, 0.0, -14.3), (60.0, 11.3, 14.3)),
    _box((60.0, 0.0, -12.6), (65.0, 8.6, 12.6)),
)
FINGER_SLIDER = 1  # LEFT_FINGER_BOXES[:1] ride on the rail; the rest reach towards the tip

# The rubber pad on each finger's inner face (finger frame, from the mesh): the only part of
# the finger that meets a flat face held between the two. Around it the finger stands 0.6 to
# 3 mm back.
PAD_X = (0.0262, 0.0632)  # m
PAD_HALF_HEIGHT = 0.0075  # m, along link5 z
PAD_FACE_Y = 0.0  # m: the pad's face towards the other finger


def _mirror_y(box: Primitive) -> Primitive:
    centre, half = box.pose[:3, 3] * [1, -1, 1], box.half_extents
    return Primitive.box(centre - half, centre + half)


RIGHT_FINGER_BOXES: tuple[Primitive, ...] = tuple(_mirror_y(b) for b in LEFT_FINGER_BOXES)

BODY_NAMES = ("link2", "link3", "link4", "link5", "finger_left", "finger_right")
# The bodies that move with the gripper (and so may touch what it grasps).
GRIPPER_BODIES = ("finger_left", "finger_right")

# URDF link frames from the DH frames: link3 is the DH joint-2 frame turned back by beta (the
# DH x follows the offset upper arm), and every arm link swaps DH (x, y, z) to URDF (x, z, -y).
_DH_TO_URDF = rot_x(-np.pi / 2)
LINK_FROM_DH = {  # link: (index of its DH frame, the fixed turn from it)
    "link2": (0, translation(0.0, 0.0, 0.017)),
    "link3": (1, rot_z(-BETA) @ _DH_TO_URDF),
    "link4": (2, _DH_TO_URDF),
    "link5": (3, _DH_TO_URDF),
}


@dataclass(frozen=True)
class BodyFrames:
    """World frames of every body for a batch of configurations: name -> (..., 4, 4)."""

    frames: dict[str, np.ndarray]


def body_frames(arm: Arm, q: np.ndarray, opening) -> BodyFrames:
    """Link and finger frames for configurations q (..., 4) and gripper openings (...,) m."""
    dh_frames = arm.link_frames(q)
    frames = {name: dh_frames[..., index, :, :] @ fixed
              for name, (index, fixed) in LINK_FROM_DH.items()}
    opening = np.broadcast_to(np.asarray(opening, dtype=float), q.shape[:-1])
    for name, sign in (("finger_left", 1.0), ("finger_right", -1.0)):
        offset = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4)).copy()
        offset[..., 0, 3] = FINGER_X
        offset[..., 1, 3] = sign * (FINGER_Y + opening)
        frames[name] = frames["link5"] @ offset
    return BodyFrames(frames)


def opening_touching(half_width: float) -> float:
    """The gripper opening (m per finger) at which the finger pads meet the faces of an object
    `half_width` either side of the fingers' middle: closing further, the fingers stop there
    and only squeeze."""
    return half_width - FINGER_Y - PAD_FACE_Y


def body_primitives() -> dict[str, tuple[Primitive, ...]]:
    return {**LINK_SOLIDS, "finger_left": LEFT_FINGER_BOXES, "finger_right": RIGHT_FINGER_BOXES}


def link5_frame(arm: Arm, q) -> np.ndarray:
    """The link5 (wrist) frame (..., 4, 4) of configurations q (..., 4): what the fingers and a
    held object ride on."""
    return body_frames(arm, np.asarray(q, float), 0.0).frames["link5"]


def tcp_from_link5() -> np.ndarray:
    return translation(0.126, 0.0, 0.0)
