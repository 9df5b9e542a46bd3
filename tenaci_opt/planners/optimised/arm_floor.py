"""The upper arm and forearm against the board, exactly: the lowest point of each of their
solids (the verification's own boxes and cylinders, `collision_bodies.LINK_SOLIDS`).

A far, low reach brings the joint-3 servo block of link3 down to the board, and the gripper's
spheres know nothing of it; a box's or a cylinder's height above a plane has a closed form, so
the NLP keeps the links themselves clear, with no proxy to grow. numpy for the seeds and the
reliefs at stops, CasADi for the constraints: one formula, two array libraries.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...robot.arm import Arm
from ...robot.collision_bodies import LINK_FROM_DH, LINK_SOLIDS, body_frames

FLOOR_LINKS = ("link3", "link4")
SOLIDS = tuple((link, solid) for link in FLOOR_LINKS for solid in LINK_SOLIDS[link])
# m^2 under the square roots: |x| ~ sqrt(x^2 + SMOOTH) keeps the constraint differentiable and
# errs on the safe side by at most 1e-4 x a half extent
SMOOTH = 1e-8
# m the smoothed heights may lie below the exact ones (1e-4 x the half extents, summed): a
# relief computed from exact heights at a stop is this much short in the NLP, where the stop's
# configuration is fixed
SMOOTHING_ERROR = 2e-5


def _lowest(z, row, kind: str, size, sqrt, absolute):
    """Height above z = 0 of the lowest point of a solid centred at height z, whose local
    axes have the world z components `row` (the third row of its rotation)."""
    if kind == "box":
        return z - sum(absolute(row[i]) * size[i] / 2 for i in range(3))
    radius, height = size  # a cylinder about its local z
    return z - radius * sqrt(1 - row[2] ** 2) - height / 2 * absolute(row[2])


def link_floor_heights(arm: Arm, q: np.ndarray) -> np.ndarray:
    """(n, solids) exact heights of the solids' lowest points for configurations q (n, 4)."""
    frames = body_frames(arm, np.atleast_2d(q), 0.0).frames
    heights = []
    for link, solid in SOLIDS:
        pose = frames[link] @ solid.pose
        heights.append(_lowest(pose[..., 2, 3], [pose[..., 2, i] for i in range(3)], solid.kind,
                               solid.size, lambda x: np.sqrt(np.maximum(x, 0.0)), np.abs))
    return np.stack(heights, axis=-1)


def link_floor_heights_symbolic(arm: Arm, q) -> ca.SX:
    """(solids,) the same for a symbolic q, smoothed."""
    dh_frames = arm.link_frames_symbolic(q)
    heights = []
    for link, solid in SOLIDS:
        index, fixed = LINK_FROM_DH[link]
        pose = ca.mtimes(dh_frames[index], ca.DM(fixed @ solid.pose))
        heights.append(_lowest(pose[2, 3], [pose[2, i] for i in range(3)], solid.kind,
                               solid.size, lambda x: ca.sqrt(x + SMOOTH),
                               lambda x: ca.sqrt(x**2 + SMOOTH)))
    return ca.vertcat(*heights)
