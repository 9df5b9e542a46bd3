"""The checks of one end of a transfer (the grasp or the release) for a whole array of
candidates at once, on the verification's geometry: the fingers holding the cube at the stop,
along the vertical leg with it, then opening and open (`phases`, `check`), and the quick
screen of the fingers against the cube and what it stands in (`prescreen`), kept for every
end where those stand alike about the cube (`Screens`).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ..core.shapes import transform
from ..robot.arm import Arm
from ..robot.collision_bodies import opening_touching
from ..robot.dh import OPENMANIPULATOR_X_DH
from ..world.collision import CONTACT_TOLERANCE, FLOOR
from ..world.scene import CUBE_SIZE, SceneObject
from ..world.self_collision import elbow_fold_limit
from .candidates import LEG_HEIGHTS
from .contacts import (
    AT_STOP,
    LEG_BUFFER,
    ROOMY,
    Miss,
    Surroundings,
    allowed_pairs,
    arm_poses,
    checked_pairs,
    contacts_at,
    finger_pairs,
    floor_checked,
    solid_count,
    tool_solids,
    world_of,
)
from .grip import GripTable
from .transfer import Transfer

FOREARM = OPENMANIPULATOR_X_DH[5].a  # m from the elbow to the wrist


def cube_lifted(cube: SceneObject, height: float) -> SceneObject:
    return cube.moved_to(transform((0.0, 0.0, height)) @ cube.pose)


@dataclass(frozen=True, eq=False)
class Phase:
    """One check of the candidates: the arm at these leg heights (indices into LEG_HEIGHTS)
    above the pick or the place, with this opening, in this world, these pairs allowed."""

    end: str  # "pick" or "place"
    heights: tuple[int, ...]
    opening: float
    objects: tuple[SceneObject, ...]
    allowed: frozenset
    where: str


@dataclass(frozen=True, eq=False)
class EndChecks:
    """The checks of one end of a transfer, run as one: every phase's objects in one world,
    each phase measuring only its own, less the pairs it allows."""

    phases: tuple[Phase, ...]
    world: Surroundings
    pairs: np.ndarray  # (phases, arm solids, statics) bool: measured in each phase
    floor: np.ndarray  # (phases, arm solids) bool: the board measured in each phase
    # (phases, arm solids, statics + 1) bool: the pairs each phase allows to touch, the board
    # last (a contact's `ON_THE_BOARD` index)
    allowed: np.ndarray
    # what the prescreen measures, the cube and what it stands in or on, as seen from the
    # cube's centre facing away from the base, and the board below (`held_shape`), and their
    # names in that order
    held_shape: tuple
    held_names: tuple[str, ...]


def phases(arm: Arm, transfer: Transfer, end: str) -> EndChecks:
    """The checks of a transfer's candidates at one end ("pick" or "place"), most telling
    first: holding at the stop, along the leg with the cube, then opening and open."""
    gripper = arm.gripper
    opened = gripper.opening("open")
    held = max(gripper.opening("hold_cube"), opening_touching(CUBE_SIZE / 2))  # on the faces
    between = (opened + held) / 2
    if end == "pick":
        cube, supports, at_stop, opening = (transfer.pick, transfer.supports_pick,
                                            transfer.before, transfer.before)
        names = ("closing at the grasp", "lifting the cube", "coming down to the grasp",
                 "closing at the grasp")
    else:
        cube, supports, at_stop, opening = (transfer.released, transfer.supports_place,
                                            (*transfer.during, transfer.released),
                                            transfer.after)
        names = ("at the release", "lowering the cube", "leaving the release",
                 "opening at the release")
    allowed = finger_pairs({transfer.cube, *supports})
    rows: list[tuple] = [(end, (0,), held, tuple(at_stop), allowed, names[0])]
    rows += [(end, (h,), held, (*transfer.during, cube_lifted(cube, LEG_HEIGHTS[h])), allowed,
              names[1]) for h in range(1, len(LEG_HEIGHTS))]
    rows += [(end, tuple(range(len(LEG_HEIGHTS))), opened, tuple(opening), allowed, names[2]),
             (end, (0,), between, tuple(opening), allowed, names[3])]
    checks = [Phase(*row) for row in rows]
    objects = list(dict.fromkeys(o for phase in checks for o in phase.objects))
    world = world_of(arm, objects)
    owner = [o for o in objects for _ in range(solid_count(o))]  # each static's object
    # every pair is measured (those a phase allows may touch, up to the tolerance), each phase
    # against its own objects
    present = np.array([[o in members for o in owner]
                        for members in (set(phase.objects) for phase in checks)], dtype=bool)
    pairs = present[:, None, :] & checked_pairs(world.owners, frozenset())[None]
    floor = np.tile(floor_checked(frozenset()), (len(checks), 1))
    allowed_by_phase = np.stack([allowed_pairs(world.owners, phase.allowed) for phase in checks])
    shape, held_names = held_shape(at_stop, {transfer.cube, *supports}, cube.position)
    return EndChecks(tuple(checks), world, pairs.reshape(len(checks), -1, len(owner)), floor,
                     allowed_by_phase, shape, held_names)


def held_shape(objects, names: set[str], centre: np.ndarray
               ) -> tuple[tuple, tuple[str, ...]]:
    """The solids of the `objects` named `names`, placed in the frame at the cube's `centre`
    that faces away from the base, as a key; and their names in the key's order. Every grip
    puts the fingers alike in that frame, so ends with equal keys prescreen alike."""
    seen_from = np.linalg.inv(transform(centre, math.atan2(centre[1], centre[0])))
    parts = sorted((tuple((p.kind, p.size, tuple(np.round(seen_from @ o.pose @ p.pose, 9)[:3]
                                                  .ravel()))
                          for p in o.primitives), o.name)
                   for o in objects if o.name in names)
    # the board's height below the cube, and whether the fingers may touch it
    board = (round(float(centre[2]), 9), FLOOR.name in names)
    return (*(shape for shape, _ in parts), board), tuple(name for _, name in parts)


@dataclass(frozen=True)
class Verdict:
    """A candidate's checks: the contact that rules it out (None: clear), and whether it
    keeps `ROOMY` from everything it may not touch."""

    miss: Miss | None
    roomy: bool


def check(checks: EndChecks, legs: np.ndarray) -> list[Verdict]:
    """Per candidate (legs (n, heights, 4) at the end these checks are of): its worst contact
    in the first check it fails, or that it passes them all (and whether with room). Every
    phase of every candidate is measured in one call."""
    n = legs.shape[0]
    if not n:
        return []
    phases_ = checks.phases
    openings = sorted({phase.opening for phase in phases_})
    poses = arm_poses(checks.world, np.broadcast_to(legs, (len(openings), *legs.shape)),
                      np.reshape(openings, (-1, 1, 1)))  # (openings, n, heights, solids, 4, 4)
    rows = np.array([(i, k, h) for i, phase in enumerate(phases_) for k in range(n)
                     for h in phase.heights])
    phase_of, candidate, height = rows.T
    which_opening = np.array([openings.index(phase.opening) for phase in phases_])
    found = contacts_at(checks.world, poses[which_opening[phase_of], candidate, height],
                        checks.pairs[phase_of], checks.floor[phase_of], ROOMY)
    phase, k = phase_of[found.sample], candidate[found.sample]
    # may touch: the fingers on the cube, or its support; all else keeps its distance
    allowed = checks.allowed[phase, found.solid, found.static]
    needed = np.where(allowed, -CONTACT_TOLERANCE,
                      np.where(height[found.sample] == 0, AT_STOP, LEG_BUFFER))
    tight = np.zeros(n, dtype=bool)
    tight[k[~allowed]] = True
    failing = np.flatnonzero(found.distance < needed)
    # each candidate's miss: in the first phase it fails, the worst there
    order = failing[np.lexsort(((found.distance - needed)[failing], phase[failing],
                                k[failing]))]
    firsts = order[np.r_[True, k[order][1:] != k[order][:-1]]] if order.size else order
    first: dict[int, tuple[int, Miss]] = {
        int(k[j]): (int(phase[j]), Miss(found.body(j), found.obj(j), float(found.distance[j]),
                                        float(needed[j]), phases_[phase[j]].where))
        for j in firsts}
    for k, miss in _folded(legs).items():
        first.setdefault(k, (-1, miss))
    return [Verdict(first[c][1], False) if c in first else Verdict(None, not tight[c])
            for c in range(n)]


@dataclass
class Screens:
    """The prescreen's misses kept by what they depend on alone: the arm, the held solids as
    the fingers meet them (`EndChecks.held_shape`), the grip table, the pitch added to its
    rows (a release's turn and lean) and the row. Cubes in like holders, or on like supports,
    share them, in one task and in the next one a batch plans (`PRESCREENS`). A miss is kept
    as (body, the held solid's place in the key or the board after them, distance, distance
    needed). The least recently used of more than `most` keys are let go."""

    most: int = 2048
    kept: OrderedDict[tuple, dict[int, tuple[str, int, float, float] | None]] = field(
        default_factory=OrderedDict)
    # the same as misses, by (key, the held solids' names, where): building them is most of
    # a kept answer's cost
    named: OrderedDict[tuple, dict[int, Miss | None]] = field(default_factory=OrderedDict)
    # the tasks of one process may plan in threads (a Dask worker's): the keys' order and
    # eviction change under the lock; a row's miss is the same whoever measures it
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def of(self, checks: EndChecks, table: GripTable, added_pitch: float, rows: np.ndarray,
           legs: np.ndarray) -> list[Miss | None]:
        """`prescreen` of the candidates of grip `rows` (legs (n, heights, 4))."""
        key = (checks.world.world.arm, checks.held_shape, table.key, round(added_pitch, 9))
        names = (*checks.held_names, FLOOR.name)
        where = checks.phases[0].where
        with self.lock:
            kept = self._entry(self.kept, key)
            named = self._entry(self.named, (key, names, where))
        wanted = rows.tolist()
        fresh = [i for i, row in enumerate(wanted) if row not in kept]
        for i, miss in zip(fresh, prescreen(checks, legs[fresh]), strict=True):
            kept[wanted[i]] = None if miss is None else (
                miss.body, names.index(miss.obj), miss.distance, miss.required)
        for row in wanted:
            if row not in named:
                found = kept[row]
                named[row] = None if found is None else Miss(found[0], names[found[1]],
                                                             found[2], found[3], where)
        return [named[row] for row in wanted]

    def _entry(self, store: OrderedDict, key: tuple) -> dict:
        """The dict kept under `key` in `store` (a new one if none), now the most recently
        used; the least recently used let go past `most`."""
        entry = store.get(key)
        if entry is None:
            entry = store[key] = {}
            if len(store) > self.most:
                store.popitem(last=False)
        else:
            store.move_to_end(key)
        return entry


# The prescreen's misses kept for the process: like holders and supports recur from one
# layout to the next, and what is kept depends on nothing else.
PRESCREENS = Screens()


def prescreen(checks: EndChecks, legs: np.ndarray) -> list[Miss | None]:
    """Per candidate (legs (n, heights, 4)): the gripper's body and fingers at the stop
    against the cube, what it stands in or on, and the board: the pairs that rule out most
    candidates, measured for all of them at once. A miss there is a miss of `check`'s first
    phase, so only the others need `check`."""
    n = legs.shape[0]
    phase = checks.phases[0]
    held = {obj for _, obj in phase.allowed}
    tool = np.flatnonzero(tool_solids())
    pairs = (checks.pairs[0][tool]
             & np.array([owner in held for owner in checks.world.owners])[None, :])
    floor = checks.floor[0][tool]
    if not n or not (pairs.any() or floor.any()):
        return [None] * n
    poses = arm_poses(checks.world, legs[:, 0], phase.opening, tool)
    found = contacts_at(checks.world, poses, np.broadcast_to(pairs, (n, *pairs.shape)),
                        np.broadcast_to(floor, (n, len(tool))), AT_STOP, tool)
    needed = np.where(checks.allowed[0][found.solid, found.static], -CONTACT_TOLERANCE,
                      AT_STOP)
    failing = np.flatnonzero(found.distance < needed)
    order = failing[np.lexsort(((found.distance - needed)[failing], found.sample[failing]))]
    samples = found.sample[order]
    worst = {int(found.sample[j]): Miss(found.body(j), found.obj(j), float(found.distance[j]),
                                        float(needed[j]), phase.where)
             for j in (order[np.r_[True, samples[1:] != samples[:-1]]] if order.size else ())}
    return [worst.get(k) for k in range(n)]


def _folded(legs: np.ndarray) -> dict[int, Miss]:
    """The candidates whose legs (n, heights, 4) fold the elbow past where the forearm meets
    the shoulder bracket; the distance is the wrist end's arc past it (the forearm's length
    times the angle), a measure of how far, not a clearance."""
    past = legs[..., 2] - elbow_fold_limit(legs[..., 1])
    return {int(k): Miss("link4", "link2", -float(past[k].max()) * FOREARM, 0.0,
                         "with the elbow folded")
            for k in np.flatnonzero((past > 0).any(axis=1))}
