"""Vectorised analytic inverse kinematics: all four branches of every pose at once.

Branch order (the reference's): reach forward elbow-up, forward elbow-down, backward
elbow-up, backward elbow-down. "Elbow-up" is geometric: joint 3 lies above the line from the
shoulder to the wrist. Choosing one branch is a separate step (`tenaci_opt.robot.branches`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.validation import finite_array
from .dh import PlanarGeometry
from .limits import JointLimits

BRANCH_NAMES = (
    "forward elbow-up",
    "forward elbow-down",
    "backward elbow-up",
    "backward elbow-down",
)
N_BRANCHES = len(BRANCH_NAMES)

# |cos q3'| may exceed 1 by rounding for a pose on the edge of the workspace.
_REACH_TOLERANCE = 1e-9


@dataclass(frozen=True)
class IKSolution:
    """Every branch of every pose (or the forward ones: 2 branches, not 4).

    q: (..., 4, 4) servo angles (pose, branch, joint), wrapped to [-pi, pi); NaN where the
       branch cannot reach the pose.
    reachable: (..., 4) the branch's planar 2R problem has a solution.
    within_limits: (..., 4) reachable and every joint inside the limits.
    """

    q: np.ndarray
    reachable: np.ndarray
    within_limits: np.ndarray

    @property
    def any_valid(self) -> np.ndarray:
        """(...,) some branch is usable."""
        return np.asarray(self.within_limits.any(axis=-1))


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles to [-pi, pi), in place."""
    angle += math.pi
    np.mod(angle, 2 * math.pi, out=angle)
    angle -= math.pi
    return angle


def solve_ik(geometry: PlanarGeometry, limits: JointLimits, poses,
             forward_only: bool = False) -> IKSolution:
    """All four IK branches for poses (..., 4) = (x, y, z, pitch) in the world frame; with
    `forward_only`, the two that reach forward alone (branches 0 and 1)."""
    poses = finite_array(poses, "poses", last_dim=4)
    batch = poses.shape[:-1]
    flat = poses.reshape(-1, 4)
    x, y, z, pitch = flat[:, 0], flat[:, 1], flat[:, 2], flat[:, 3]
    g = geometry
    n = flat.shape[0]

    radius = np.hypot(x, y)
    cos_p, sin_p = np.cos(pitch), np.sin(pitch)
    # Wrist point (joint 4) in the arm's vertical plane, relative to the shoulder; index 0
    # reaches forward (+r), index 1 backward (q1 + pi, the radius negated).
    wrist_z = z - g.shoulder_height - g.tool * sin_p
    sides = 1 if forward_only else 2
    wrist_r = np.empty((sides, n))
    np.subtract(radius, g.tool * cos_p, out=wrist_r[0])
    if not forward_only:
        np.subtract(-radius, g.tool * cos_p, out=wrist_r[1])

    l1, l2 = g.upper, g.forearm
    cos_elbow = (wrist_r**2 + wrist_z**2 - (l1 * l1 + l2 * l2)) / (2 * l1 * l2)
    reach = np.abs(cos_elbow) <= 1 + _REACH_TOLERANCE
    np.clip(cos_elbow, -1.0, 1.0, out=cos_elbow)
    elbow = np.arccos(cos_elbow)  # |relative angle of forearm to upper arm|
    gamma = np.arctan2(l2 * np.sin(elbow), l1 + l2 * cos_elbow)
    direction = np.arctan2(wrist_z, wrist_r)  # shoulder -> wrist

    branches = 2 * sides
    q = np.empty((n, branches, 4))
    q1_forward = np.arctan2(y, x) - math.pi / 2
    q[:, 0, 0] = q[:, 1, 0] = q1_forward
    if not forward_only:
        q[:, 2, 0] = q[:, 3, 0] = q1_forward + math.pi
    # Planar angles: upper arm at theta_a = direction +- gamma, forearm bent by theta_b = -+ elbow.
    # Elbow-up rotates the upper arm towards +z from the shoulder-wrist line; for the backward
    # reach that line points towards -r, so the signs flip.
    for branch, side, up_sign in ((0, 0, 1.0), (1, 0, -1.0), (2, 1, -1.0), (3, 1, 1.0))[:branches]:
        theta_a = direction[side] + up_sign * gamma[side]
        theta_b = -up_sign * elbow[side]
        q[:, branch, 1] = g.beta - theta_a
        q[:, branch, 2] = -theta_b - g.beta
        q[:, branch, 3] = -pitch - q[:, branch, 1] - q[:, branch, 2]
    _wrap(q)

    reachable = np.empty((n, branches), dtype=bool)
    reachable[:, 0] = reachable[:, 1] = reach[0]
    if not forward_only:
        reachable[:, 2] = reachable[:, 3] = reach[1]
    inside = (q >= limits.lower_array) & (q <= limits.upper_array)
    within = reachable & inside.all(axis=-1)
    q[~reachable] = np.nan
    return IKSolution(
        q=q.reshape(batch + (branches, 4)),
        reachable=reachable.reshape(batch + (branches,)),
        within_limits=within.reshape(batch + (branches,)),
    )
