"""How the fingers hold a cube: where its centre sits in the gripper's frame, and how much of
its side faces the finger pads cover.

Everything happens in the arm's vertical plane through the cube (radial r, height z). At pitch
p the gripper points along d = (cos p, sin p) and its "up" (the link5 z axis) is
u = (-sin p, cos p). A grip puts the cube's centre at `along` d plus `up` u from the TCP. The
fingers close across the plane, on the cube's two side faces, so the cube turns about the
fingers' axis with the gripper: released at pitch p_r after a grasp at p_g, it has turned by
p_r - p_g, and it stands upright again when that is a multiple of a quarter turn.
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass

import numpy as np

from ..robot.collision_bodies import (
    FINGER_SLIDER,
    FINGER_X,
    LEFT_FINGER_BOXES,
    PAD_HALF_HEIGHT,
    PAD_X,
    tcp_from_link5,
)
from ..world.replay import GRASP_REACH
from ..world.scene import CUBE_SIZE

# The rubber pad in the TCP frame (m): along the gripper (tip at +x) and across it (link5 z).
PAD_ALONG = tuple(FINGER_X + x - tcp_from_link5()[0, 3] for x in PAD_X)
PAD_UP = (-PAD_HALF_HEIGHT, PAD_HALF_HEIGHT)
# The corners of the finger's boxes beyond the slider, in the TCP frame's (along, up) plane:
# none may reach below the cube.
_FINGER_CORNERS = np.array([(FINGER_X + x - tcp_from_link5()[0, 3], z)
                            for box in LEFT_FINGER_BOXES[FINGER_SLIDER:]
                            for x in (box.pose[0, 3] - box.half_extents[0],
                                      box.pose[0, 3] + box.half_extents[0])
                            for z in (box.pose[2, 3] - box.half_extents[2],
                                      box.pose[2, 3] + box.half_extents[2])])
BELOW_BOTTOM = 0.001  # m the fingers may reach below the cube's bottom (the contact tolerance)
# Of a side face under the rubber pads: a 15 by 6 mm patch at least, which holds a 10 g cube
# against slipping and turning many times over (docs/task-planner.md).
MIN_COVER = 0.15
GRIP_STEP = 0.005  # m between the grip points tried
_FACE_SAMPLES = 15  # per side of the face, for its covered share


@dataclass(frozen=True)
class Grip:
    """The cube's centre in the TCP frame: `along` the gripper and `up` across it (m)."""

    along: float
    up: float


def directions(pitch) -> tuple[np.ndarray, np.ndarray]:
    """(d, u): the gripper's pointing and up directions in (r, z), each (..., 2)."""
    pitch = np.asarray(pitch, float)
    c, s = np.cos(pitch), np.sin(pitch)
    return np.stack([c, s], axis=-1), np.stack([-s, c], axis=-1)


def tcp_for_centre(centre_rz: np.ndarray, pitch, along, up) -> np.ndarray:
    """(..., 2) TCP (r, z) that holds a cube centred at `centre_rz` with the grip (along,
    up), each (...,)."""
    d, u = directions(pitch)
    along, up = np.asarray(along, float)[..., None], np.asarray(up, float)[..., None]
    return np.asarray(centre_rz, float) - along * d - up * u


def face_cover(pitch, along, up) -> np.ndarray:
    """(...,) share of an upright cube's side face that the pads cover at this pitch and
    grip (each (...,))."""
    half = CUBE_SIZE / 2
    grid = (np.arange(_FACE_SAMPLES) + 0.5) / _FACE_SAMPLES * CUBE_SIZE - half
    sr, sz = np.meshgrid(grid, grid)
    points = np.stack([sr.ravel(), sz.ravel()], axis=-1)  # face points about the centre (r, z)
    d, u = directions(pitch)
    # face points in the TCP frame: (along, up), (..., points)
    in_along = np.asarray(along, float)[..., None] + np.einsum("pk,...k->...p", points, d)
    in_up = np.asarray(up, float)[..., None] + np.einsum("pk,...k->...p", points, u)
    inside = ((in_along >= PAD_ALONG[0]) & (in_along <= PAD_ALONG[1])
              & (in_up >= PAD_UP[0]) & (in_up <= PAD_UP[1]))
    return inside.mean(axis=-1)


def tcp_to_cube(pitch, along, up) -> np.ndarray:
    """(...,) distance (m) from the TCP to the cube's box (upright, about the centre)."""
    d, u = directions(pitch)
    offset = np.abs(np.asarray(along, float)[..., None] * d + np.asarray(up, float)[..., None] * u)
    return np.linalg.norm(np.maximum(offset - CUBE_SIZE / 2, 0.0), axis=-1)


def fingers_above_bottom(pitch, along, up) -> np.ndarray:
    """(...,) the fingers stay above the bottom of an upright cube held at this pitch and
    grip: lower, they would press into whatever supports it."""
    d, u = directions(pitch)
    relative_along = _FINGER_CORNERS[:, 0] - np.asarray(along, float)[..., None]
    relative_up = _FINGER_CORNERS[:, 1] - np.asarray(up, float)[..., None]
    height = relative_along * d[..., 1:] + relative_up * u[..., 1:]  # about the centre
    return height.min(axis=-1) >= -CUBE_SIZE / 2 - BELOW_BOTTOM


def holds(pitch, along, up) -> np.ndarray:
    """(...,) the pads cover enough of the cube, the fingers stay above its bottom, and the
    TCP is near enough for the verification to see the cube grasped (within `GRASP_REACH` of
    it, less a margin)."""
    return ((face_cover(pitch, along, up) >= MIN_COVER)
            & fingers_above_bottom(pitch, along, up)
            & (tcp_to_cube(pitch, along, up) <= GRASP_REACH - 0.002))


@dataclass(frozen=True, eq=False)
class GripTable:
    """Every (grasp pitch, grip) pair tried that holds the cube, as arrays (n,)."""

    pitch: np.ndarray
    along: np.ndarray
    up: np.ndarray
    cover: np.ndarray

    @functools.cached_property
    def key(self) -> bytes:
        """The table's contents as a key: equal tables, however built, share what is kept of
        them (an identity would be reused once a table is gone)."""
        digest = hashlib.blake2b(digest_size=16)
        for values in (self.pitch, self.along, self.up):
            digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
        return digest.digest()


@functools.cache
def grip_table(pitch_low: float, pitch_high: float, pitch_step: float) -> GripTable:
    """The grips tried, the cube's centre from the pad's tip region to its middle along the
    gripper and across the pad from one edge region to the other (5 mm steps), at every
    pitch of the range; only those that hold."""
    pitches = np.arange(pitch_low, pitch_high + 1e-9, pitch_step)
    along = np.arange(GRIP_STEP / 2, 0.03, GRIP_STEP)
    up = np.arange(-0.02, 0.02 + 1e-9, GRIP_STEP)
    p, a, u = (x.ravel() for x in np.meshgrid(pitches, along, up, indexing="ij"))
    kept = holds(p, a, u)
    return GripTable(p[kept], a[kept], u[kept], face_cover(p[kept], a[kept], u[kept]))
