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

from dataclasses import dataclass

import numpy as np

from ..robot_geometry import FINGER_X, LEFT_FINGER_BOXES, tcp_from_link5
from ..scene import CUBE_SIZE
from ..verify.events import GRASP_REACH

# The finger pad in the TCP frame (m): along the gripper (tip at +x) and across it (link5 z).
_pad = LEFT_FINGER_BOXES[1]
_pad_lo = _pad.pose[:3, 3] - _pad.half_extents
_pad_hi = _pad.pose[:3, 3] + _pad.half_extents
PAD_ALONG = (FINGER_X + _pad_lo[0] - tcp_from_link5()[0, 3], FINGER_X + _pad_hi[0]
             - tcp_from_link5()[0, 3])
PAD_UP = (float(_pad_lo[2]), float(_pad_hi[2]))
MIN_COVER = 0.4  # of a side face under the pads: less and the cube may turn in the grip
_FACE_SAMPLES = 9  # per side of the face, for its covered share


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


def tcp_for_centre(centre_rz: np.ndarray, pitch, grip: Grip) -> np.ndarray:
    """(..., 2) TCP (r, z) that holds a cube centred at `centre_rz` with this grip."""
    d, u = directions(pitch)
    return np.asarray(centre_rz, float) - grip.along * d - grip.up * u


def face_cover(pitch, grip: Grip) -> np.ndarray:
    """(...,) share of an upright cube's side face that the pads cover at this pitch."""
    pitch = np.asarray(pitch, float)
    half = CUBE_SIZE / 2
    grid = (np.arange(_FACE_SAMPLES) + 0.5) / _FACE_SAMPLES * CUBE_SIZE - half
    sr, sz = np.meshgrid(grid, grid)
    points = np.stack([sr.ravel(), sz.ravel()], axis=-1)  # face points about the centre (r, z)
    d, u = directions(pitch)
    # face points in the TCP frame: (along, up)
    along = grip.along + points @ d[..., None, :].swapaxes(-1, -2)
    up = grip.up + points @ u[..., None, :].swapaxes(-1, -2)
    inside = ((along >= PAD_ALONG[0]) & (along <= PAD_ALONG[1])
              & (up >= PAD_UP[0]) & (up <= PAD_UP[1]))
    return inside.mean(axis=(-2, -1))


def tcp_to_cube(pitch, grip: Grip) -> np.ndarray:
    """(...,) distance (m) from the TCP to the cube's box (upright, about the centre)."""
    d, u = directions(pitch)
    offset = np.abs(grip.along * d + grip.up * u)
    return np.linalg.norm(np.maximum(offset - CUBE_SIZE / 2, 0.0), axis=-1)


def holds(pitch, grip: Grip) -> np.ndarray:
    """(...,) the pads cover enough of the cube, and the TCP is near enough for the
    verification to see the cube grasped (within `GRASP_REACH` of it, less a margin)."""
    return (face_cover(pitch, grip) >= MIN_COVER) & (tcp_to_cube(pitch, grip)
                                                    <= GRASP_REACH - 0.002)


def grip_candidates() -> tuple[Grip, ...]:
    """The grip points tried: the cube's centre from the pad's tip region to its middle along
    the gripper, and across the pad from one edge region to the other (5 mm steps)."""
    along = np.arange(0.0, 0.0301, 0.005)
    up = np.arange(-0.015, 0.0151, 0.005)
    return tuple(Grip(float(a), float(u)) for a in along for u in up)
