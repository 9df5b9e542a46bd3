"""The OpenMANIPULATOR-X itself: DH table, kinematics, limits, gripper, servo map and
servo parameters, robot files, and the collision bodies of its links.

CasADi's FK (`robot.fk_symbolic`) loads on first use through `Arm`, so that importing the
arm stays quick."""

from .arm import HOME_POSE, Arm
from .branches import BranchChoice, explain_unreachable, first_valid, nearest_valid
from .collision_bodies import (
    BODY_NAMES,
    GRIPPER_BODIES,
    BodyFrames,
    body_frames,
    body_primitives,
    link5_frame,
    tcp_from_link5,
)
from .dh import OPENMANIPULATOR_X_DH, DHRow
from .gripper import FINGER_CLOSED_M, FINGER_OPEN_M, Gripper
from .ik import BRANCH_NAMES, IKSolution, solve_ik
from .limits import N_JOINTS, JointLimits
from .meshes import MeshFolderError, load_robotis_meshes
from .robot_file import load_robot, load_servo_model
from .servo_map import ServoMap
from .servo_params import ServoParams

__all__ = [
    "Arm",
    "body_frames",
    "BODY_NAMES",
    "body_primitives",
    "BodyFrames",
    "BRANCH_NAMES",
    "BranchChoice",
    "DHRow",
    "explain_unreachable",
    "FINGER_CLOSED_M",
    "FINGER_OPEN_M",
    "first_valid",
    "Gripper",
    "GRIPPER_BODIES",
    "HOME_POSE",
    "IKSolution",
    "JointLimits",
    "link5_frame",
    "load_robot",
    "load_robotis_meshes",
    "load_servo_model",
    "MeshFolderError",
    "N_JOINTS",
    "nearest_valid",
    "OPENMANIPULATOR_X_DH",
    "ServoMap",
    "ServoParams",
    "solve_ik",
    "tcp_from_link5",
]
