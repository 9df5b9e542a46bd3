"""Candidate grasp-release pairs for one transfer, and the ones that touch nothing they may not.

A candidate is a grasp pitch, a grip point (`grip.Grip`) and the release pitch that follows
from the transfer's turn; the cube then lands exactly where the transfer puts it. Candidates
are checked in order of a bound of their own grasp-to-release time (`estimate.travel_bound`),
a batch at a time, until enough are clear: at the grasp and the release with the fingers open,
closing and holding, and along both vertical legs, where the optimiser's motions leave and
reach the stops. The clear ones are then timed with ruckig (`estimate.rest_to_rest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..arm import Arm
from ..ik import BRANCH_NAMES
from ..scene import SceneObject
from ..shapes import transform
from .contacts import AT_STOP, STOP_BUFFER, Miss, arm_misses, finger_pairs, object_miss
from .estimate import rest_to_rest, travel_bound
from .grip import Grip, face_cover, grip_candidates, holds, tcp_for_centre
from .transfer import Transfer, radial_frame

PITCH_STEP = 0.05  # rad between the grasp pitches tried
PITCH_RANGE = (-math.pi / 2 - 0.6, 0.6)  # rad: past facing down (towards the base) to up
LEG_HEIGHTS = (0.0, 0.01, 0.02, 0.03)  # m above a stop: the optimiser's vertical legs
BATCH = 24  # candidates checked at once
ENOUGH = 6  # clear candidates kept per transfer for the ranking
FIRST_BACKWARD_BRANCH = BRANCH_NAMES.index("backward elbow-up")


@dataclass(frozen=True)
class Candidate:
    """A grasp and release for one transfer: tool poses (x, y, z, pitch) and configurations
    (4,) at both and at the tops of their legs, the grip, and the own time estimate (s):
    a bound before the checks, ruckig's once clear."""

    pitch_pick: float
    pitch_place: float
    grip: Grip
    pose_pick: np.ndarray
    pose_place: np.ndarray
    q_pick: np.ndarray
    q_place: np.ndarray
    q_pick_top: np.ndarray
    q_place_top: np.ndarray
    seconds: float
    cover: float  # share of the side faces under the pads
    reference: bool = False

    @property
    def rank(self) -> tuple[float, float]:
        """Faster first (to the millisecond), then the fuller grip."""
        return (round(self.seconds, 3), -self.cover)


@dataclass(frozen=True)
class Checked:
    """The clear candidates (fastest first) and, when there are none, the nearest miss."""

    clear: tuple[Candidate, ...]
    nearest: Miss | None
    tried: int
    reference_miss: Miss | None = None  # what the reference's own stops touch


def _tool_poses(centre: np.ndarray, pitch: np.ndarray, grip: Grip) -> np.ndarray:
    """(n, 4) TCP poses holding a cube centred at `centre` (3,) with this grip at `pitch`."""
    radial, r, z = radial_frame(centre)
    tcp = tcp_for_centre(np.array([r, z]), pitch, grip)
    xy = tcp[:, :1] * radial[None]
    return np.column_stack([xy, tcp[:, 1], pitch])


def _raised(poses: np.ndarray, height: float) -> np.ndarray:
    return poses + np.array([0.0, 0.0, height, 0.0])


def legs_above(arm: Arm, poses: np.ndarray) -> np.ndarray:
    """(heights, n, 4) IK along the vertical leg above each pose: the first valid branch, as
    the planners take it, and the same forward-facing one all the way up (NaN otherwise:
    facing backward, the arm would turn the cube end over end)."""
    raised = np.stack([_raised(poses, h) for h in LEG_HEIGHTS])
    choice = arm.ik_first_valid(raised)
    same = np.all(choice.branch == choice.branch[:1], axis=0) & (choice.branch[0] >= 0) & (
        choice.branch[0] < FIRST_BACKWARD_BRANCH)
    return np.where(same[None, :, None], choice.q, np.nan)


def _cube_lifted(cube: SceneObject, height: float) -> SceneObject:
    return cube.moved_to(transform((0.0, 0.0, height)) @ cube.pose)


def enumerate_candidates(arm: Arm, transfer: Transfer) -> list[tuple[Candidate, np.ndarray,
                                                                     np.ndarray]]:
    """Every reachable candidate with the legs' configurations at pick and place, each
    (heights, 4), in order of its own time estimate."""
    pitches = np.arange(PITCH_RANGE[0], PITCH_RANGE[1] + 1e-9, PITCH_STEP)
    pitches = pitches[(pitches + transfer.turn >= PITCH_RANGE[0] - 1e-9)
                      & (pitches + transfer.turn <= PITCH_RANGE[1] + 1e-9)]
    out = []
    for grip in grip_candidates():
        cover = face_cover(pitches, grip)
        kept = holds(pitches, grip)
        held, cover = pitches[kept], cover[kept]
        if held.size == 0:
            continue
        picks = _tool_poses(transfer.pick.position, held, grip)
        places = _tool_poses(transfer.place.position, held + transfer.turn, grip)
        q_picks, q_places = legs_above(arm, picks), legs_above(arm, places)
        ok = np.all(np.isfinite(q_picks), axis=(0, 2)) & np.all(np.isfinite(q_places),
                                                                 axis=(0, 2))
        bound = travel_bound(arm.limits, q_picks[0], q_places[0])
        for i in np.flatnonzero(ok):
            out.append((Candidate(float(held[i]), float(held[i] + transfer.turn), grip,
                                  picks[i], places[i], q_picks[0, i], q_places[0, i],
                                  q_picks[-1, i], q_places[-1, i], float(bound[i]),
                                  float(cover[i])),
                        q_picks[:, i], q_places[:, i]))
    out.sort(key=lambda item: item[0].rank)
    return out


def _phases(arm: Arm, transfer: Transfer):
    """The checks of a candidate, most telling first: (configurations' leg heights at the
    pick or the place, opening, objects, allowed pairs, where)."""
    gripper = arm.gripper
    opened, held = gripper.opening("open"), gripper.opening("hold_cube")
    between = (opened + held) / 2
    at_pick = finger_pairs({transfer.cube, *transfer.supports_pick})
    at_place = finger_pairs({transfer.cube, *transfer.supports_place})
    up = range(1, len(LEG_HEIGHTS))
    phases = [("pick", (0,), held, transfer.before, at_pick, "closing at the grasp"),
              ("place", (0,), held, (*transfer.during, transfer.place), at_place,
               "at the release")]
    phases += [("pick", (h,), held, (*transfer.during, _cube_lifted(transfer.pick,
                                                                    LEG_HEIGHTS[h])),
                at_pick, "lifting the cube") for h in up]
    phases += [("place", (h,), held, (*transfer.during, _cube_lifted(transfer.place,
                                                                     LEG_HEIGHTS[h])),
                at_place, "lowering the cube") for h in up]
    phases += [("pick", tuple(range(len(LEG_HEIGHTS))), opened, transfer.before, at_pick,
                "coming down to the grasp"),
               ("pick", (0,), between, transfer.before, at_pick, "closing at the grasp"),
               ("place", (0,), between, transfer.after, at_place, "opening at the release"),
               ("place", tuple(range(len(LEG_HEIGHTS))), opened, transfer.after, at_place,
                "leaving the release")]
    return phases


def check(arm: Arm, transfer: Transfer, legs_pick: np.ndarray, legs_place: np.ndarray
          ) -> list[Miss | None]:
    """Per candidate (legs (n, heights, 4) at pick and place): its worst contact in the first
    check it fails, or None when it passes them all."""
    n = legs_pick.shape[0]
    misses: list[Miss | None] = [None] * n
    for end, heights, opening, objects, allowed, where in _phases(arm, transfer):
        alive = [k for k in range(n) if misses[k] is None]
        if not alive:
            break
        legs = legs_pick if end == "pick" else legs_place
        q = legs[alive][:, list(heights)].reshape(-1, 4)
        required = AT_STOP if heights == (0,) else STOP_BUFFER
        found = arm_misses(arm, objects, q, opening, where, allowed, required)
        for i, k in enumerate(alive):
            mine = [m for m in found[i * len(heights):(i + 1) * len(heights)] if m is not None]
            if mine:
                misses[k] = max(mine, key=lambda m: m.shortfall)
    return misses


def cube_path_miss(transfer: Transfer) -> Miss | None:
    """The carried cube's own contacts along both legs (the same for every candidate)."""
    worst = None
    for source, supports, where in ((transfer.pick, transfer.supports_pick, "lifted"),
                                    (transfer.place, transfer.supports_place, "lowered")):
        for h in LEG_HEIGHTS:
            miss = object_miss(_cube_lifted(source, h), transfer.during, supports,
                               f"as it is {where}", body=f"carried {transfer.cube}")
            if miss is not None and (worst is None or miss.shortfall > worst.shortfall):
                worst = miss
    return worst


def clear_candidates(arm: Arm, transfer: Transfer,
                     extra: list[tuple[Candidate, np.ndarray, np.ndarray]] = ()) -> Checked:
    """The fastest clear candidates (at most ENOUGH, plus any clear `extra` ones), checked a
    batch at a time in order of their own time; the nearest miss when none is clear."""
    cube_miss = cube_path_miss(transfer)
    if cube_miss is not None:
        return Checked((), cube_miss, 0)
    ordered = list(extra) + enumerate_candidates(arm, transfer)
    clear, nearest, tried, reference_miss = [], None, 0, None
    start = 0
    while start < len(ordered) and len([c for c in clear if not c.reference]) < ENOUGH:
        batch = ordered[start:start + BATCH]
        start += len(batch)
        tried += len(batch)
        misses = check(arm, transfer, np.stack([b[1] for b in batch]),
                       np.stack([b[2] for b in batch]))
        for (candidate, _, _), miss in zip(batch, misses, strict=True):
            if miss is None:
                clear.append(candidate)
            elif candidate.reference:
                reference_miss = miss
            if miss is not None and (nearest is None or miss.shortfall < nearest.shortfall):
                nearest = miss
    clear = [replace(c, seconds=rest_to_rest(arm.limits, c.q_pick, c.q_place)) for c in clear]
    clear.sort(key=lambda c: c.rank)
    return Checked(tuple(clear), None if clear else nearest, tried, reference_miss)
