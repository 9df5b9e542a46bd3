"""Candidate grasp-release pairs for one transfer: a grasp pitch, a grip point (`grip.Grip`)
and the release pitch that follows from the transfer's turn and lean; the cube then lands
exactly where the transfer lets it go. A transfer's reachable candidates form a pool, in order
of a bound of their own grasp-to-release time (`estimate.travel_bound`); `checks` finds the
clear ones.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..robot.arm import Arm
from .estimate import travel_bound
from .grip import (
    GRIP_STEP,
    Grip,
    GripTable,
    face_cover,
    fingers_above_bottom,
    grip_table,
    holds,
    tcp_for_centre,
)
from .transfer import Transfer, radial_frame

PITCH_STEP = 0.05  # rad between the grasp pitches tried
PITCH_RANGE = (-math.pi / 2 - 0.6, 0.6)  # rad: past facing down (towards the base) to up
LEG_HEIGHTS = (0.0, 0.015, 0.03)  # m above a stop: the optimiser's vertical legs
NEAR_MISSES = 4  # nearest misses a finer search is made about


@dataclass(frozen=True)
class Candidate:
    """A grasp and release for one transfer: tool poses (x, y, z, pitch) and configurations
    (4,) at both, the grip, and the own time estimate (s): a bound before the checks,
    ruckig's once clear."""

    pitch_pick: float
    pitch_place: float
    grip: Grip
    pose_pick: np.ndarray
    pose_place: np.ndarray
    q_pick: np.ndarray
    q_place: np.ndarray
    seconds: float
    cover: float  # share of the side faces under the pads
    reference: bool = False

    @property
    def rank(self) -> tuple[float, float]:
        """Faster first (to the millisecond), then the fuller grip."""
        return (round(self.seconds, 3), -self.cover)


def _tool_poses(centre: np.ndarray, pitch: np.ndarray, along: np.ndarray,
                up: np.ndarray) -> np.ndarray:
    """(n, 4) TCP poses holding a cube centred at `centre` (3,) with grips (along, up) at
    `pitch`, each (n,)."""
    radial, r, z = radial_frame(centre)
    tcp = tcp_for_centre(np.array([r, z]), pitch, along, up)
    xy = tcp[:, :1] * radial[None]
    return np.column_stack([xy, tcp[:, 1], pitch])


def _raised(poses: np.ndarray, height: float) -> np.ndarray:
    return poses + np.array([0.0, 0.0, height, 0.0])


def legs_above(arm: Arm, poses: np.ndarray) -> np.ndarray:
    """(heights, n, 4) IK along the vertical leg above each pose: the first valid branch, as
    the planners take it, and the same forward-facing one all the way up (NaN otherwise:
    facing backward, the arm would turn the cube end over end)."""
    raised = np.stack([_raised(poses, h) for h in LEG_HEIGHTS])
    # a pose whose first valid branch faces backward has no forward one: the forward ones do
    choice = arm.ik_first_valid(raised, forward_only=True)
    same = np.all(choice.branch == choice.branch[:1], axis=0) & (choice.branch[0] >= 0)
    return np.where(same[None, :, None], choice.q, np.nan)


@dataclass(frozen=True, eq=False)
class Pool:
    """A transfer's reachable candidates as arrays, in order of their bound (`seconds`):
    the grasp and release poses (n, 4) and the legs above them (n, heights, 4); `rows` are
    their grips' indices in `table`."""

    table: GripTable
    rows: np.ndarray
    pitch: np.ndarray
    grip_along: np.ndarray
    grip_up: np.ndarray
    cover: np.ndarray
    turn: float
    poses_pick: np.ndarray
    poses_place: np.ndarray
    legs_pick: np.ndarray
    legs_place: np.ndarray
    seconds: np.ndarray

    def __len__(self) -> int:
        return len(self.pitch)

    def candidate(self, i: int) -> Candidate:
        return Candidate(float(self.pitch[i]), float(self.pitch[i] + self.turn),
                         Grip(float(self.grip_along[i]), float(self.grip_up[i])),
                         self.poses_pick[i], self.poses_place[i], self.legs_pick[i, 0],
                         self.legs_place[i, 0], float(self.seconds[i]), float(self.cover[i]))


@functools.lru_cache(maxsize=1024)  # 80 kB for the main table; a layout meets about 7
def _grasps(arm: Arm, centre: tuple[float, ...], table: GripTable
            ) -> tuple[np.ndarray, np.ndarray]:
    """Every grip of `table` on a cube standing at `centre`: tool poses (n, 4) and the legs
    above them (n, heights, 4). Kept: every transfer of a cube from one place grasps it alike."""
    poses = _tool_poses(np.array(centre), table.pitch, table.along, table.up)
    return poses, legs_above(arm, poses).swapaxes(0, 1)


@functools.lru_cache(maxsize=256)
def _releasable(table: GripTable, turn: float) -> np.ndarray:
    """The rows of `table` whose grip, turned by `turn` rad, is still a release pitch tried
    and keeps the fingers above the cube's bottom."""
    place_pitch = table.pitch + turn
    return np.flatnonzero((place_pitch >= PITCH_RANGE[0] - 1e-9)
                          & (place_pitch <= PITCH_RANGE[1] + 1e-9)
                          & fingers_above_bottom(place_pitch, table.along, table.up))


def grasps_for(arm: Arm, transfer: Transfer, table: GripTable | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """The grips of `table` (default: the whole `grip_table`) that `transfer`'s turn and lean
    leave a release pitch for and that reach its pick, wherever it goes: their rows and the
    legs above the grasp (n, heights, 4)."""
    table = table or grip_table(*PITCH_RANGE, PITCH_STEP)
    rows = _releasable(table, round(transfer.turn + transfer.tilt, 9))
    legs = _grasps(arm, tuple(np.round(transfer.pick.position, 9)), table)[1][rows]
    reach = np.all(np.isfinite(legs), axis=(1, 2))
    return rows[reach], legs[reach]


def enumerate_candidates(arm: Arm, transfer: Transfer, table: GripTable | None = None) -> Pool:
    """Every reachable candidate of the grips in `table` (default: the whole `grip_table`),
    in order of the bound of its own time."""
    table = table or grip_table(*PITCH_RANGE, PITCH_STEP)
    turn = transfer.turn + transfer.tilt
    rows, legs_pick = grasps_for(arm, transfer, table)  # the release's IK only where they reach
    picks = _grasps(arm, tuple(np.round(transfer.pick.position, 9)), table)[0][rows]
    pitch, along, up = table.pitch[rows], table.along[rows], table.up[rows]
    places = _tool_poses(transfer.released.position, pitch + turn, along, up)
    legs_place = legs_above(arm, places).swapaxes(0, 1)
    ok = np.all(np.isfinite(legs_place), axis=(1, 2))
    bound = travel_bound(arm.limits, legs_pick[:, 0], legs_place[:, 0])
    cover = table.cover[rows]
    order = np.flatnonzero(ok)[np.lexsort((-cover[ok], np.round(bound[ok], 3)))]
    return Pool(table, rows[order], pitch[order], along[order], up[order], cover[order], turn,
                picks[order], places[order], legs_pick[order], legs_place[order],
                bound[order])


def around(candidates: list[Candidate]) -> GripTable:
    """Finer grips about the nearest misses (the first `NEAR_MISSES`): their pitch and grip
    point moved by half and two fifths of the table's steps, those that hold."""
    return _around(tuple((c.pitch_pick, c.grip.along, c.grip.up)
                         for c in candidates[:NEAR_MISSES]))


@functools.lru_cache(maxsize=1024)
def _around(grips: tuple[tuple[float, float, float], ...]) -> GripTable:
    """`around` the grips (pitch, along, up), kept: like holders give like near misses, from
    one layout to the next."""
    rows = [(pitch + dp, along + da, up + du)
            for pitch, along, up in grips
            for dp in PITCH_STEP * np.array([-0.5, 0.0, 0.5])
            for da in GRIP_STEP * np.array([-0.4, 0.0, 0.4])
            for du in GRIP_STEP * np.array([-0.4, 0.0, 0.4])]
    pitch, along, up = (np.array(v) for v in zip(*rows, strict=True))
    kept = holds(pitch, along, up)
    return GripTable(pitch[kept], along[kept], up[kept],
                     face_cover(pitch[kept], along[kept], up[kept]))
