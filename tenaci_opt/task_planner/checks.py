"""Which of a transfer's candidates touch nothing they may not: checked a batch at a time in
the pool's order until enough are clear, at the grasp and the release with the fingers
holding, closing and open, and along both vertical legs, where the optimiser's motions leave
and reach the stops. The clear ones are then timed with ruckig (`estimate.rest_to_rest`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..arm import Arm
from ..scene import SceneObject
from ..shapes import transform
from .candidates import LEG_HEIGHTS, Candidate, around, enumerate_candidates
from .contacts import (
    AT_STOP,
    LEG_BUFFER,
    ROOMY,
    Miss,
    Surroundings,
    arm_misses,
    finger_pairs,
    object_miss,
    world_of,
)
from .estimate import rest_to_rest
from .transfer import Transfer

BATCH = 24  # candidates checked at once
ENOUGH = 4  # clear candidates kept per transfer for the ranking
REFINE = 0.002  # m: a transfer with nothing clear is searched more finely about misses this near


@dataclass(frozen=True)
class Checked:
    """The clear candidates (fastest first) and, when there are none, the nearest miss."""

    clear: tuple[Candidate, ...]
    nearest: Miss | None
    tried: int
    reference_miss: Miss | None = None  # what the reference's own stops touch
    roomy: bool = False  # the clear ones keep `ROOMY` from everything they may not touch


def _cube_lifted(cube: SceneObject, height: float) -> SceneObject:
    return cube.moved_to(transform((0.0, 0.0, height)) @ cube.pose)


@dataclass(frozen=True, eq=False)
class Phase:
    """One check of the candidates: the arm at these leg heights (indices into LEG_HEIGHTS)
    above the pick or the place, with this opening, in this world, these pairs allowed."""

    end: str  # "pick" or "place"
    heights: tuple[int, ...]
    opening: float
    world: Surroundings
    allowed: frozenset
    where: str


def phases(arm: Arm, transfer: Transfer) -> list[Phase]:
    """The checks of a transfer's candidates, most telling first."""
    gripper = arm.gripper
    opened, held = gripper.opening("open"), gripper.opening("hold_cube")
    between = (opened + held) / 2
    at_pick = finger_pairs({transfer.cube, *transfer.supports_pick})
    at_place = finger_pairs({transfer.cube, *transfer.supports_place})
    up = range(1, len(LEG_HEIGHTS))
    every = tuple(range(len(LEG_HEIGHTS)))
    before, after = world_of(arm, transfer.before), world_of(arm, transfer.after)
    rows = [("pick", (0,), held, before, at_pick, "closing at the grasp"),
            ("place", (0,), held, world_of(arm, (*transfer.during, transfer.released)),
             at_place, "at the release")]
    rows += [("pick", (h,), held, world_of(arm, (*transfer.during, _cube_lifted(
        transfer.pick, LEG_HEIGHTS[h]))), at_pick, "lifting the cube") for h in up]
    rows += [("place", (h,), held, world_of(arm, (*transfer.during, _cube_lifted(
        transfer.released, LEG_HEIGHTS[h]))), at_place, "lowering the cube") for h in up]
    rows += [("pick", every, opened, before, at_pick, "coming down to the grasp"),
             ("pick", (0,), between, before, at_pick, "closing at the grasp"),
             ("place", (0,), between, after, at_place, "opening at the release"),
             ("place", every, opened, after, at_place, "leaving the release")]
    return [Phase(*row) for row in rows]


@dataclass(frozen=True)
class Verdict:
    """A candidate's checks: the contact that rules it out (None: clear), and whether it
    keeps `ROOMY` from everything it may not touch."""

    miss: Miss | None
    roomy: bool


def check(checks: list[Phase], legs_pick: np.ndarray, legs_place: np.ndarray
          ) -> list[Verdict]:
    """Per candidate (legs (n, heights, 4) at pick and place): its worst contact in the first
    check it fails, or that it passes them all (and whether with room)."""
    n = legs_pick.shape[0]
    misses: list[Miss | None] = [None] * n
    roomy = [True] * n
    for phase in checks:
        alive = [k for k in range(n) if misses[k] is None]
        if not alive:
            break
        legs = legs_pick if phase.end == "pick" else legs_place
        q = legs[alive][:, list(phase.heights)].reshape(-1, 4)
        found = arm_misses(phase.world, q, phase.opening, phase.where, phase.allowed, ROOMY)
        count = len(phase.heights)
        for i, k in enumerate(alive):
            for h, miss in zip(phase.heights, found[i * count:(i + 1) * count], strict=True):
                if miss is None:
                    continue
                roomy[k] = False
                needed = AT_STOP if h == 0 else LEG_BUFFER
                if miss.distance < needed:
                    ruled_out = replace(miss, required=needed)
                    if misses[k] is None or ruled_out.shortfall > misses[k].shortfall:
                        misses[k] = ruled_out
    return [Verdict(miss, miss is None and room) for miss, room in zip(misses, roomy,
                                                                          strict=True)]


def cube_path_miss(transfer: Transfer) -> Miss | None:
    """The carried cube's own contacts along both legs (the same for every candidate)."""
    worst = None
    for source, supports, where in ((transfer.pick, transfer.supports_pick, "lifted"),
                                    (transfer.released, transfer.supports_place, "lowered")):
        for h in LEG_HEIGHTS:
            miss = object_miss(_cube_lifted(source, h), transfer.during, supports,
                               f"as it is {where}", body=f"carried {transfer.cube}")
            if miss is not None and (worst is None or miss.shortfall > worst.shortfall):
                worst = miss
    return worst


def clear_candidates(arm: Arm, transfer: Transfer,
                     extra: list[tuple[Candidate, np.ndarray, np.ndarray]] = ()) -> Checked:
    """The fastest clear candidates (at most ENOUGH, plus any clear `extra` ones), checked a
    batch at a time in order of their bound, those with room where there are any; the
    nearest miss when none is clear."""
    cube_miss = cube_path_miss(transfer)
    if cube_miss is not None:
        return Checked((), cube_miss, 0)
    roomy, tight, nearest, tried, reference_miss = [], [], None, 0, None
    near_misses: list[tuple[float, Candidate]] = []  # (shortfall, candidate) within REFINE

    def record(candidate: Candidate, verdict: Verdict):
        nonlocal nearest, reference_miss
        miss = verdict.miss
        if miss is None:
            (roomy if verdict.roomy else tight).append(candidate)
            return
        if candidate.reference:
            reference_miss = miss
        elif miss.shortfall < REFINE:
            near_misses.append((miss.shortfall, candidate))
        if nearest is None or miss.shortfall < nearest.shortfall:
            nearest = miss

    checks = phases(arm, transfer)
    for candidate, legs_pick, legs_place in extra:
        record(candidate, check(checks, legs_pick[None], legs_place[None])[0])
        tried += 1
    pool = enumerate_candidates(arm, transfer)
    start, size = 0, BATCH
    while start < len(pool) and len([c for c in roomy if not c.reference]) < ENOUGH:
        batch = range(start, min(start + size, len(pool)))
        start, size = start + len(batch), 2 * size  # a pool that keeps failing: larger calls
        tried += len(batch)
        verdicts = check(checks, pool.legs_pick[batch.start:batch.stop],
                         pool.legs_place[batch.start:batch.stop])
        for i, verdict in zip(batch, verdicts, strict=True):
            record(pool.candidate(i), verdict)
    if not roomy and not tight and near_misses:
        near_misses.sort(key=lambda item: item[0])
        refined = enumerate_candidates(arm, transfer, around([c for _, c in near_misses]))
        tried += len(refined)
        if len(refined):
            for i, verdict in enumerate(check(checks, refined.legs_pick, refined.legs_place)):
                record(refined.candidate(i), verdict)
    clear = [replace(c, seconds=rest_to_rest(arm.limits, c.q_pick, c.q_place))
             for c in (roomy or tight)[:ENOUGH + 1]]
    clear.sort(key=lambda c: c.rank)
    return Checked(tuple(clear), None if clear else nearest, tried, reference_miss,
                   bool(roomy))
