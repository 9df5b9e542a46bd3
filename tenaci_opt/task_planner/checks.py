"""Which of a transfer's candidates touch nothing they may not: checked a batch at a time in
the pool's order until enough are clear, at the grasp and the release with the fingers
holding, closing and open, and along both vertical legs, where the optimiser's motions leave
and reach the stops (`end_checks`). What is learnt of a cube's grasps is kept for the next
transfer of it (`Grasps`). The clear ones are then timed with ruckig (`estimate.rest_to_rest`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..robot.arm import Arm
from ..world.scene import SceneObject
from .candidates import (
    LEG_HEIGHTS,
    NEAR_MISSES,
    PITCH_RANGE,
    PITCH_STEP,
    Candidate,
    Pool,
    around,
    enumerate_candidates,
    grasps_for,
)
from .contacts import (
    Miss,
    path_miss,
)
from .end_checks import (
    PRESCREENS,
    EndChecks,
    Screens,
    Verdict,
    check,
    cube_lifted,
    phases,
)
from .estimate import rest_to_rest
from .grip import Grip, GripTable, grip_table
from .transfer import Transfer

SCREEN_FIRST = 32  # candidates prescreened before the first checks (then all the rest)
BATCH = 8  # candidates checked at once (then twice as many, and so on)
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
    exact: bool = True  # False: `nearest` is a prescreen's miss, a bound of the true nearest


@dataclass
class Grasps:
    """What the checks learn of grasping a cube, kept between transfers: every transfer of a
    cube from one world state (to any site, turned or not) grasps and lifts it alike.
    Keys: (cube, the world's objects before the grasp), and the grip table."""

    verdicts: dict[tuple, dict[int, Verdict]] = field(default_factory=dict)  # by grip row
    screens: dict[tuple, dict[int, Miss | None]] = field(default_factory=dict)  # prescreen's
    lifts: dict[tuple, Miss | None] = field(default_factory=dict)  # the cube's own lift
    checks: dict[tuple, EndChecks] = field(default_factory=dict)
    # finer grips about a transfer's nearest misses, by those misses' grips: transfers of one
    # cube that miss alike share the table, and so what is learnt of its grasps
    refined: dict[tuple, GripTable] = field(default_factory=dict)
    # the prescreen's, at either end, kept for the process
    shapes: Screens = field(default_factory=lambda: PRESCREENS)

    def table_around(self, candidates: list[Candidate]) -> GripTable:
        key = tuple((round(c.pitch_pick, 9), round(c.grip.along, 9), round(c.grip.up, 9))
                    for c in candidates[:NEAR_MISSES])
        if key not in self.refined:
            self.refined[key] = around(candidates)
        return self.refined[key]

    def checks_of(self, arm: Arm, transfer: Transfer) -> EndChecks:
        key = (transfer.pick, tuple(transfer.before))
        if key not in self.checks:
            self.checks[key] = phases(arm, transfer, "pick")
        return self.checks[key]

    def verdicts_of(self, transfer: Transfer, table) -> dict[int, Verdict]:
        return self.verdicts.setdefault((transfer.pick, tuple(transfer.before), table), {})

    def screens_of(self, transfer: Transfer, table) -> dict[int, Miss | None]:
        return self.screens.setdefault((transfer.pick, tuple(transfer.before), table), {})

    def screened(self, arm: Arm, transfer: Transfer, table, rows: np.ndarray,
                 legs: np.ndarray) -> dict[int, Miss | None]:
        """The prescreen's miss of each grasp by grip row (`rows` of `table`, their legs at
        the pick), those not known yet screened now."""
        known = self.screens_of(transfer, table)
        wanted = rows.tolist()
        fresh = [i for i, row in enumerate(wanted) if row not in known]
        known.update({wanted[i]: miss for i, miss in zip(fresh, self.shapes.of(
            self.checks_of(arm, transfer), table, 0.0, rows[fresh], legs[fresh]), strict=True)})
        return known

    def lift_miss(self, transfer: Transfer) -> Miss | None:
        key = (transfer.pick, tuple(transfer.before))
        if key not in self.lifts:
            self.lifts[key] = _path_miss(transfer, transfer.pick, transfer.supports_pick,
                                         "lifted")
        return self.lifts[key]


def check_both(pick: EndChecks, place: Callable[[], EndChecks], legs_pick: np.ndarray,
               legs_place: np.ndarray,
               known: dict[int, Verdict], rows: np.ndarray) -> list[Verdict]:
    """Per candidate: the grasp's checks, then the release's (`place()`, built only when some
    grasp is clear) where the grasp is clear. `known` holds the grasp's verdicts by grip row
    (`rows`, one per candidate; -1: not kept), and is filled in."""
    n = legs_pick.shape[0]
    grips = rows.tolist()
    todo = [k for k in range(n) if grips[k] < 0 or grips[k] not in known]
    found = dict(zip(todo, check(pick, legs_pick[todo]),
                     strict=True))
    known.update({grips[k]: verdict for k, verdict in found.items() if grips[k] >= 0})
    picks = [found[k] if k in found else known[grips[k]] for k in range(n)]
    alive = [k for k in range(n) if picks[k].miss is None]
    places = dict(zip(alive, check(place(), legs_place[alive]), strict=True)) if alive else {}
    return [picks[k] if k not in places else Verdict(places[k].miss,
                                                     picks[k].roomy and places[k].roomy)
            for k in range(n)]


def _path_miss(transfer: Transfer, source: SceneObject, supports: frozenset[str],
               where: str) -> Miss | None:
    """The carried cube's worst contact along one leg, from `source` up."""
    return path_miss([cube_lifted(source, h) for h in LEG_HEIGHTS], transfer.during, supports,
                     f"as it is {where}", body=f"carried {transfer.cube}")


class _LoweredCubeTouches(Exception):
    """The carried cube itself touches as it is lowered to the release: no candidate can make
    the transfer (the same for every one)."""

    def __init__(self, miss: Miss):
        super().__init__(miss.text())
        self.miss = miss


def _grasp_misses(transfer: Transfer, pool: Pool, grasps: Grasps, screen: bool
                  ) -> tuple[dict[int, Miss], dict[int, Miss]] | None:
    """The misses of the pool's grasps by candidate index, the prescreen's (bounds) and the
    full checks' (exact), when what the grasps learnt already rules out every candidate;
    None when some grasp is clear or not yet checked."""
    screens = grasps.screens_of(transfer, pool.table) if screen else {}
    verdicts = grasps.verdicts_of(transfer, pool.table)
    bounds, exact = {}, {}
    for i, row in enumerate(pool.rows):
        if (miss := screens.get(int(row))) is not None:
            bounds[i] = miss
        elif (verdict := verdicts.get(int(row))) is not None and verdict.miss is not None:
            exact[i] = verdict.miss
        else:
            return None
    return bounds, exact


def _failed_grasps(arm: Arm, transfer: Transfer, pool: Pool, grasps: Grasps, screen: bool
                   ) -> Checked | None:
    """A transfer every one of whose grasps, and those of the finer search about its nearest
    misses, earlier transfers of the cube from the same world found touching: its result
    without a check of its own. None when some grasp is clear or unknown. (A cube taken
    alike for every site, most free sites tried for one rotation fail so.)"""
    known = _grasp_misses(transfer, pool, grasps, screen)
    if known is None:
        return None
    bounds, exact = list(known[0].values()), list(known[1].values())
    tried = len(pool)
    # the finer search starts from the near misses in the order `clear_candidates` meets
    # them: the prescreen's, then the full checks'
    near = sorted([(miss.shortfall, pool.candidate(i)) for misses in known
                   for i, miss in misses.items() if miss.shortfall < REFINE],
                  key=lambda item: item[0])
    if near:
        refined = enumerate_candidates(arm, transfer, grasps.table_around([c for _, c in near]))
        if len(refined):
            more = _grasp_misses(transfer, refined, grasps, screen)
            if more is None:
                return None
            bounds += more[0].values()
            exact += more[1].values()
            tried += len(refined)
    nearest = min(exact, key=lambda m: m.shortfall, default=None)
    bound = min(bounds, key=lambda m: m.shortfall, default=None)
    is_exact = bound is None or (nearest is not None and nearest.shortfall <= bound.shortfall)
    return Checked((), nearest if is_exact else bound, tried, None, False, is_exact)


def any_grasp_clear(arm: Arm, transfer: Transfer, grasps: Grasps) -> bool:
    """Whether any grasp that `transfer`'s turn and lean allow is clear where the cube stands,
    whatever the release: among every grip that reaches it, then the finer ones about the
    nearest misses. When none is, no site can take the cube so. What is learnt is kept."""
    checks = grasps.checks_of(arm, transfer)
    near: list[tuple[float, Candidate]] = []
    for table in (grip_table(*PITCH_RANGE, PITCH_STEP), None):
        if table is None:  # the finer grips about the nearest misses
            if not near:
                return False
            near.sort(key=lambda item: item[0])
            table = grasps.table_around([c for _, c in near])
        rows, legs = grasps_for(arm, transfer, table)
        screens = grasps.screened(arm, transfer, table, rows, legs)
        verdicts = grasps.verdicts_of(transfer, table)
        grips = rows.tolist()
        todo = [i for i, row in enumerate(grips)
                if screens[row] is None and row not in verdicts]
        verdicts.update({grips[i]: verdict for i, verdict in zip(
            todo, check(checks, legs[todo]), strict=True)})
        for i, row in enumerate(grips):
            miss = screens[row] or verdicts[row].miss
            if miss is None:
                return True
            if miss.shortfall < REFINE:
                near.append((miss.shortfall, _grip_candidate(table, row, legs[i])))
    return False


def _grip_candidate(table: GripTable, row: int, legs: np.ndarray) -> Candidate:
    """A grasp of `table` as a candidate to search about (its release not worked out)."""
    return Candidate(float(table.pitch[row]), float(table.pitch[row]),
                     Grip(float(table.along[row]), float(table.up[row])), np.zeros(4),
                     np.zeros(4), legs[0], legs[0], 0.0, float(table.cover[row]))


def clear_candidates(arm: Arm, transfer: Transfer,
                     extra: Sequence[tuple[Candidate, np.ndarray, np.ndarray]] = (),
                     grasps: Grasps | None = None, screen: bool = True) -> Checked:
    """The fastest clear candidates (at most ENOUGH, plus any clear `extra` ones), checked a
    batch at a time in order of their bound, those with room where there are any; the
    nearest miss when none is clear. `grasps` keeps what is learnt of the grasp between
    calls. With `screen`, the candidates `prescreen` rules out are not checked in full: their
    misses are bounds, and the search about the nearest misses starts from them too."""
    grasps = Grasps() if grasps is None else grasps
    pool = enumerate_candidates(arm, transfer)
    if not len(pool) and not extra:
        return Checked((), None, 0)
    if not extra and (known := _failed_grasps(arm, transfer, pool, grasps, screen)) is not None:
        return known
    lifted = grasps.lift_miss(transfer)  # the carried cube's own path up, kept per grasp
    if lifted is not None:
        return Checked((), lifted, 0)
    roomy: list[Any] = []
    tight: list[Any] = []
    nearest, tried, reference_miss = None, 0, None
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

    pick_checks = grasps.checks_of(arm, transfer)

    @functools.cache  # many transfers fail at the grasp, and need no release's checks
    def place_checks() -> EndChecks:
        lowered = _path_miss(transfer, transfer.released, transfer.supports_place, "lowered")
        if lowered is not None:
            raise _LoweredCubeTouches(lowered)
        return phases(arm, transfer, "place")

    screen_near: list[tuple[float, Candidate]] = []  # the prescreen's near misses

    def screened(pool: Pool, span: range) -> tuple[np.ndarray, list[Miss]]:
        """The pool's candidates in `span` (indices, in its order) that pass `prescreen` at
        both ends, and the prescreen's misses of the others (each a bound of its own)."""
        if not screen:
            return np.array(span, dtype=int), []
        ids = np.array(span, dtype=int)
        known = grasps.screened(arm, transfer, pool.table, pool.rows[ids], pool.legs_pick[ids])
        grips = pool.rows[ids].tolist()
        misses = {i: miss for i, row in zip(span, grips, strict=True)
                  if (miss := known[row]) is not None}
        # a grasp already checked in full and failed needs no release screened: its own miss
        # comes from what the grasps learnt
        checked = grasps.verdicts_of(transfer, pool.table)
        alive = [i for i, row in zip(span, grips, strict=True) if i not in misses and not (
            (verdict := checked.get(row)) is not None and verdict.miss is not None)]
        misses.update({i: miss for i, miss in zip(
            alive, grasps.shapes.of(place_checks(), pool.table, pool.turn, pool.rows[alive],
                                    pool.legs_place[alive]), strict=True)
            if miss is not None} if alive else {})
        # near enough to search about, as a full check's near misses are
        screen_near.extend((miss.shortfall, pool.candidate(i)) for i, miss in misses.items()
                           if miss.shortfall < REFINE)
        return (np.array([i for i in span if i not in misses], dtype=int),
                list(misses.values()))

    def check_rows(pool: Pool, rows, first=()):
        """`first` (candidates outside the pool, with their legs), then the pool's `rows`."""
        candidates = [e[0] for e in first] + [pool.candidate(i) for i in rows]
        legs_pick = np.concatenate([[e[1] for e in first], pool.legs_pick[rows]]
                                   ) if first else pool.legs_pick[rows]
        legs_place = np.concatenate([[e[2] for e in first], pool.legs_place[rows]]
                                    ) if first else pool.legs_place[rows]
        keys = np.concatenate([np.full(len(first), -1), pool.rows[rows]])
        verdicts = check_both(pick_checks, place_checks, legs_pick, legs_place,
                              grasps.verdicts_of(transfer, pool.table), keys)
        for candidate, verdict in zip(candidates, verdicts, strict=True):
            record(candidate, verdict)
        return len(candidates)

    out: list[Miss] = []
    survivors, screened_to = np.zeros(0, dtype=int), 0
    try:  # the release's checks are built (and the cube's own path down found) only once
        # some grasp passes the prescreen
        start, size, first = 0, BATCH, list(extra)  # the extra ones go with the first batch
        while (first or start < len(pool)) and len([c for c in roomy if not c.reference]) < ENOUGH:
            if start + size > screened_to and screened_to < len(pool):
                # the first stretch alone, then all the rest: most transfers stop in the first
                end = min(SCREEN_FIRST if not screened_to else len(pool), len(pool))
                passed, missed = screened(pool, range(screened_to, end))
                survivors, screened_to = np.concatenate([survivors, passed]), end
                out += missed
                tried += len(missed)
            # the batches span the whole pool, as if none were screened out: the same ones clear
            rows = survivors[(survivors >= start) & (survivors < start + size)]
            start, size = start + size, 2 * size  # a pool that keeps failing: larger calls
            tried += check_rows(pool, rows, first)
            first = []
        if not roomy and not tight and (screen_near or near_misses):
            near_misses[:0] = screen_near
            near_misses.sort(key=lambda item: item[0])
            refined = enumerate_candidates(arm, transfer,
                                           grasps.table_around([c for _, c in near_misses]))
            if len(refined):
                kept, refined_out = screened(refined, range(len(refined)))
                tried += len(refined_out) + check_rows(refined, kept)
                out += refined_out
    except _LoweredCubeTouches as touching:
        return Checked((), touching.miss, tried)
    bound = min(out, key=lambda m: m.shortfall, default=None)
    exact = bound is None or (nearest is not None and nearest.shortfall <= bound.shortfall)
    if not exact:
        nearest = bound
    clear = [replace(c, seconds=rest_to_rest(arm.limits, c.q_pick, c.q_place))
             for c in (roomy or tight)[:ENOUGH + 1]]
    clear.sort(key=lambda c: c.rank)
    return Checked(tuple(clear), None if clear else nearest, tried, reference_miss,
                   bool(roomy), exact or bool(clear))
