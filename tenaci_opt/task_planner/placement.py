"""Where a grasp and a release put the cube, and whether the reference program's own stops
for a transfer do what the task says: the cube let go within `PLACE_TOLERANCE` of its place,
leaning `MAX_TILT` at most, its lowest corner at most `MAX_DROP` above its support."""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import TenaciError
from ..program.cube_actions import MoveCube, RotateCube
from ..program.task_file import Task
from ..program.tasks import Program, build_program
from ..robot.arm import Arm
from ..robot.collision_bodies import link5_frame
from ..world.collision import CONTACT_TOLERANCE
from ..world.scene import CUBE_SIZE
from .candidates import Candidate, legs_above
from .grip import Grip, face_cover
from .transfer import MAX_TILT, TURN, Transfer, radial_frame

PLACE_TOLERANCE = 0.002  # m from the task's place, in x-y
MAX_DROP = 0.0012  # m of fall at most when the fingers let go


def released_pose(arm: Arm, cube_pose: np.ndarray, q_pick: np.ndarray,
                  q_place: np.ndarray) -> np.ndarray:
    """(4, 4) the cube's pose at the release: held as grasped at q_pick, let go at q_place."""
    held = np.linalg.inv(link5_frame(arm, q_pick)) @ cube_pose
    return link5_frame(arm, q_place) @ held


def placement_error(transfer: Transfer, released: np.ndarray) -> str | None:
    """Why a cube let go at `released` (4, 4) does not land where the transfer says, or None:
    off its place, leaning more than `MAX_TILT`, or its lowest corner more than `MAX_DROP`
    above its support (or inside it)."""
    target = transfer.place.position
    off = float(np.linalg.norm(released[:2, 3] - target[:2]))
    tilt = math.acos(min(1.0, float(np.max(np.abs(released[2, :3])))))
    half = CUBE_SIZE / 2
    corners = np.array([[x, y, z, 1.0] for x in (-half, half) for y in (-half, half)
                        for z in (-half, half)])
    lowest = float(np.min((released @ corners.T)[2]))
    drop = lowest - (transfer.place.position[2] - half)
    problems = []
    if off > PLACE_TOLERANCE:
        problems.append(f"{off * 1000:.1f} mm from its place")
    if tilt > MAX_TILT + 1e-9:
        problems.append(f"tilted {math.degrees(tilt):.1f} degrees")
    if drop > MAX_DROP:
        problems.append(f"{drop * 1000:.1f} mm above its support")
    elif drop < -CONTACT_TOLERANCE:
        problems.append(f"{-drop * 1000:.1f} mm inside its support")
    return f"lets {transfer.cube} go " + ", ".join(problems) if problems else None


def reference_candidate(arm: Arm, transfer: Transfer, reference, index: int
                        ) -> tuple[tuple | None, str]:
    """(the reference's stops for transfer `index` as an extra candidate with its legs, or
    None; a note on why it is not a candidate)."""
    if index >= len(reference):
        return None, "the reference's program has no such transfer"
    cube, turn, site, grasp, release = reference[index]
    same_site = math.dist(site, transfer.place.position[:2]) < 1e-3
    if cube != transfer.cube or abs(turn - transfer.turn) > 1e-6 or not same_site:
        return None, "the reference's program does this step differently"
    try:
        q_pick, q_place = arm.ik_one(grasp), arm.ik_one(release)
    except TenaciError as exc:
        return None, f"the reference's stop is unreachable: {exc}"
    problem = placement_error(transfer, released_pose(arm, transfer.pick.pose, q_pick, q_place))
    if problem is not None:
        return None, f"the reference's release {problem}"
    legs_pick, legs_place = legs_above(arm, grasp[None])[:, 0], legs_above(arm, release[None])[:, 0]
    if not (np.all(np.isfinite(legs_pick)) and np.all(np.isfinite(legs_place))):
        return None, "the reference's vertical legs leave the arm's reach"
    radial, r, z = radial_frame(transfer.pick.position)
    tcp_r = float(np.dot(grasp[:2], radial))
    d = np.array([math.cos(grasp[3]), math.sin(grasp[3])])
    u = np.array([-math.sin(grasp[3]), math.cos(grasp[3])])
    offset = np.array([r - tcp_r, z - grasp[2]])
    grip = Grip(float(offset @ d), float(offset @ u))
    candidate = Candidate(float(grasp[3]), float(release[3]), grip, grasp, release, q_pick,
                          q_place, 0.0,
                          float(face_cover(grasp[3], grip.along, grip.up)), reference=True)
    return (candidate, legs_pick, legs_place), ""


def reference_transfers(task: Task, arm: Arm, program: Program | None = None
                        ) -> list[tuple[str, float, tuple, np.ndarray, np.ndarray]]:
    """The reference program's transfers (of `program`, or built here): (cube, turn, place
    site, grasp pose, release pose) in order; empty when it has none for this task."""
    try:
        program = program or build_program(task, arm)
    except TenaciError:
        return []
    grasps, releases = [], []
    for before, waypoint in zip(program.waypoints, program.waypoints[1:], strict=False):
        if waypoint.gripper < before.gripper:
            grasps.append(waypoint.pose)
        elif waypoint.gripper > before.gripper:
            releases.append(waypoint.pose)
    out = []
    cube_actions = [a for a in program.actions if isinstance(a, MoveCube | RotateCube)]
    for action, grasp, release in zip(cube_actions, grasps, releases, strict=False):
        turn = TURN[action.rotation] if isinstance(action, RotateCube) else 0.0
        out.append((action.cube, turn, (action.finish.x, action.finish.y), grasp, release))
    return out
