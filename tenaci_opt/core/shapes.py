"""Solid primitives (boxes and cylinders) placed in a body's frame, and rigid transforms.

The same primitives feed python-fcl (collision), trimesh (meshes, plots) and the numpy AABB
prefilter, so collision and drawings always show the same geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

ShapeKind = Literal["box", "cylinder"]


def transform(position=(0.0, 0.0, 0.0), yaw: float = 0.0) -> np.ndarray:
    """4x4 pose: rotation about z by `yaw` (rad), then at `position`."""
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = position
    return T


def rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def rot_z(angle: float) -> np.ndarray:
    return transform(yaw=angle)


def translation(x: float, y: float, z: float) -> np.ndarray:
    return transform((x, y, z))


@dataclass(frozen=True, eq=False)
class Primitive:
    """A box (full extents sx, sy, sz) or a cylinder (radius, height; axis = local z), centred
    at `pose` (4x4) in its body's frame."""

    kind: ShapeKind
    size: tuple[float, ...]
    pose: np.ndarray

    @classmethod
    def box(cls, lo, hi) -> Primitive:
        """An axis-aligned box between corners lo and hi (body frame)."""
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        return cls("box", tuple(hi - lo), translation(*((lo + hi) / 2)))

    @classmethod
    def cylinder(cls, radius: float, height: float, pose=None) -> Primitive:
        return cls("cylinder", (radius, height), np.eye(4) if pose is None else pose)

    @property
    def half_extents(self) -> np.ndarray:
        """Half extents of the primitive's own bounding box (local axes)."""
        if self.kind == "box":
            return np.array(self.size) / 2
        radius, height = self.size
        return np.array([radius, radius, height / 2])

    def moved(self, T: np.ndarray) -> Primitive:
        return Primitive(self.kind, self.size, T @ self.pose)

    def contains(self, points: np.ndarray, tolerance: float = 0.0) -> np.ndarray:
        """(n,) bool: which points (n, 3), in the body frame, lie inside (within tolerance)."""
        local = (np.asarray(points) - self.pose[:3, 3]) @ self.pose[:3, :3]
        if self.kind == "box":
            return np.all(np.abs(local) <= self.half_extents + tolerance, axis=1)
        radius, height = self.size
        return ((np.hypot(local[:, 0], local[:, 1]) <= radius + tolerance)
                & (np.abs(local[:, 2]) <= height / 2 + tolerance))

    def volume(self) -> float:
        if self.kind == "box":
            return float(np.prod(self.size))
        radius, height = self.size
        return math.pi * radius**2 * height

    def mesh(self):
        """A trimesh of the primitive in the body frame."""
        import trimesh

        if self.kind == "box":
            return trimesh.creation.box(extents=self.size, transform=self.pose)
        radius, height = self.size
        return trimesh.creation.cylinder(radius=radius, height=height, transform=self.pose,
                                         sections=24)

    def fcl_geometry(self):
        import fcl

        if self.kind == "box":
            return fcl.Box(*self.size)
        radius, height = self.size
        return fcl.Cylinder(radius, height)


def world_aabb(poses: np.ndarray, half_extents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """AABBs of boxes with local half extents (3,), or one set per pose (..., 3), at world
    poses (..., 4, 4): (lo, hi)."""
    centre = poses[..., :3, 3]
    reach = (np.abs(poses[..., :3, :3]) @ np.asarray(half_extents)[..., None])[..., 0]
    return centre - reach, centre + reach
