"""The kinematic model of the OpenMANIPULATOR-X: DH table, limits, servos, gripper."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from ..core.errors import InvalidInputError
from ..core.validation import finite_array
from . import branches
from .dh import LINK_FRAMES, OPENMANIPULATOR_X_DH, DHRow, PlanarGeometry
from .fk import chain_frames
from .gripper import Gripper
from .ik import IKSolution, solve_ik
from .limits import JointLimits
from .servo_map import ServoMap

# The reference's start pose for every task: home, rounded as the reference wrote it.
HOME_POSE = (0.0, 0.274, 0.2048, 0.0)


@dataclass(frozen=True)
class Arm:
    """One arm: its DH chain in servo angles, joint limits, servo map and gripper.

    Angles are servo angles (docs/robot.md): positive q1 turns the arm to its left, positive
    q2..q4 pitch it forward/down; the tool pose is (x, y, z, pitch), pitch = -(q2 + q3 + q4).
    """

    limits: JointLimits = field(default_factory=lambda: JointLimits.preset("measured"))
    servos: ServoMap = field(default_factory=ServoMap)
    gripper: Gripper = field(default_factory=Gripper)
    dh: tuple[DHRow, ...] = OPENMANIPULATOR_X_DH
    name: str = "openmanipulator-x"

    @classmethod
    def default(cls) -> Arm:
        """The OpenMANIPULATOR-X with the limits measured on the physical robot."""
        return cls()

    def with_limits(self, limits: JointLimits) -> Arm:
        return replace(self, limits=limits)

    @cached_property
    def geometry(self) -> PlanarGeometry:
        return PlanarGeometry.from_dh(self.dh)

    @property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in LINK_FRAMES)

    # -- forward kinematics -------------------------------------------------------------

    def fk(self, q) -> np.ndarray:
        """(..., 4) servo angles -> (..., 4, 4) T_world_tool."""
        q = finite_array(q, "q", last_dim=4)
        return chain_frames(self.dh, q, (len(self.dh),))[..., 0, :, :]

    def link_frames(self, q) -> np.ndarray:
        """(..., 4) -> (..., 5, 4, 4) world frames at joints 1-4 and the TCP (`frame_names`)."""
        q = finite_array(q, "q", last_dim=4)
        return chain_frames(self.dh, q, tuple(count for _, count in LINK_FRAMES))

    def pose(self, q) -> np.ndarray:
        """(..., 4) servo angles -> (..., 4) tool poses (x, y, z, pitch)."""
        q = finite_array(q, "q", last_dim=4)
        position = self.fk(q)[..., :3, 3]
        pitch = np.mod(-(q[..., 1] + q[..., 2] + q[..., 3]) + math.pi, 2 * math.pi) - math.pi
        return np.concatenate([position, pitch[..., None]], axis=-1)

    @cached_property
    def fk_casadi(self):
        """CasADi Function q (4) -> T_world_tool (4x4), generated from the same DH table."""
        from .fk_symbolic import fk_function

        return fk_function(self.dh, 4)

    def link_frames_symbolic(self, q) -> list:
        """CasADi 4x4 expressions of the frames in `frame_names`, for a symbolic q."""
        from .fk_symbolic import chain_frames_symbolic

        return chain_frames_symbolic(self.dh, q, tuple(count for _, count in LINK_FRAMES))

    # -- inverse kinematics -------------------------------------------------------------

    def ik(self, poses, forward_only: bool = False) -> IKSolution:
        """All four branches for (..., 4) poses, or the two that reach forward; see
        `tenaci_opt.robot.ik.IKSolution`."""
        return solve_ik(self.geometry, self.limits, poses, forward_only)

    def ik_first_valid(self, poses, forward_only: bool = False) -> branches.BranchChoice:
        return branches.first_valid(self.ik(poses, forward_only))

    def ik_nearest(self, poses, q_seed) -> branches.BranchChoice:
        return branches.nearest_valid(self.ik(poses), q_seed, self.limits)

    def ik_one(self, pose, q_seed=None, name: str | None = None) -> np.ndarray:
        """One configuration (4,) for one pose: the first valid branch, or the one nearest
        `q_seed`. Raises UnreachableError naming the pose (and `name`) and the reason."""
        pose = finite_array(pose, "pose", last_dim=4)
        if pose.shape != (4,):
            raise InvalidInputError(f"pose must have shape (4,), got {pose.shape}")
        return branches.solve_one(self.ik(pose), pose, self.limits, q_seed=q_seed, name=name)

    def within_limits(self, q) -> np.ndarray:
        """(..., 4) -> (...,) every joint inside its position limits."""
        q = finite_array(q, "q", last_dim=4)
        return np.all((q >= self.limits.lower_array) & (q <= self.limits.upper_array), axis=-1)
