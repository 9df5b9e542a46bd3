"""The world-aware task planner: a cube task's intent (which cube, from where, to where, with
which red face where) turned into grasps and releases searched against the world as it is at
each step (docs/task-planner.md).

For each cube it takes the fewest rotations (every shortest sequence is tried), each at the
cube's own site or, where that is blocked, at a free site on the board, the cube carried to
one first where it cannot start there; a release leans a little only where an upright one is
blocked. For a stack, the task's order first, then the others. Every transfer's clear
candidates (`candidates`, `checks`) are then ranked together (`ranking`). A task that nothing
can do is refused with its nearest miss.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..core.errors import TenaciError
from ..program.faces import FACE_AFTER, ROTATIONS, Rotation
from ..program.goals import CubeGoal, task_goals
from ..program.task_file import Task
from ..program.tasks import Program, task_scene
from ..robot.arm import Arm
from ..world.replay import supports
from ..world.scene import Scene, SceneObject
from ..world.world_state import support_height
from .candidates import Candidate
from .checks import Checked, Grasps, any_grasp_clear, clear_candidates
from .end_checks import Screens
from .placement import reference_candidate, reference_transfers
from .ranking import Step, ranked
from .sites import free_sites
from .transfer import MAX_TILT, TURN, Transfer, cube_resting

TILTS = (0.0, MAX_TILT, -MAX_TILT)  # rad a cube leans as it is let go, in the order tried


class TaskInfeasibleError(TenaciError):
    """No candidate can do one step of the task; the message names the cube, the action and
    the nearest miss."""


@dataclass(frozen=True, eq=False)
class TaskStops:
    """The searched transfers, the candidate taken for each, and the world at the end."""

    steps: tuple[Step, ...]
    chosen: tuple[Candidate, ...]
    order: tuple[str, ...]
    estimate: float  # s: the ranking's stop-to-stop time
    planning_time: float  # s the search took
    final: tuple[SceneObject, ...]

    def to_dict(self) -> dict:
        rows = []
        for step, taken in zip(self.steps, self.chosen, strict=True):
            t = step.transfer
            rows.append({
                "cube": t.cube, "action": t.action, "turn_deg": round(math.degrees(t.turn)),
                "from": [round(float(v), 4) for v in t.pick.position[:2]],
                "to": [round(float(v), 4) for v in t.place.position[:2]],
                "grasp_pitch": round(taken.pitch_pick, 4),
                "release_pitch": round(taken.pitch_place, 4),
                "release_tilt": round(t.tilt, 4),
                "grip_mm": [round(taken.grip.along * 1000, 1), round(taken.grip.up * 1000, 1)],
                "face_cover": round(taken.cover, 3),
                "own_estimate_s": round(taken.seconds, 4),
                "candidates_checked": step.checked.tried,
                "clear": len(step.checked.clear),
                "room": step.checked.roomy,
                "reference": _reference_outcome(step, taken),
            })
        return {"order": list(self.order), "estimate_s": round(self.estimate, 4),
                "planning_s": round(self.planning_time, 4), "transfers": rows}


def _reference_outcome(step: Step, taken: Candidate) -> str:
    """Why the reference's stops for this step were or were not taken."""
    if taken.reference:
        return "taken: clear, puts the cube where the task says, no slower"
    if step.checked.reference_miss is not None:
        return f"not clear: {step.checked.reference_miss.text()}"
    reference = [c for c in step.checked.clear if c.reference]
    if reference:
        return "clear, but a faster chain was found"
    return step.reference_note or "not checked: enough faster candidates were clear"


def rotation_sequences(start: str, goal: str) -> list[tuple[Rotation, ...]]:
    """Every shortest sequence of rotations taking the red face from start to goal."""
    for length in range(4):
        found = []
        for sequence in itertools.product(ROTATIONS, repeat=length):
            face = start
            for rotation in sequence:
                face = FACE_AFTER[rotation][face]
            if face == goal:
                found.append(sequence)
        if found:
            return found
    raise TaskInfeasibleError(f"no rotations take the red face from {start!r} to {goal!r}")


class _Search:
    def __init__(self, task: Task, arm: Arm, scene: Scene, program: Program | None,
                 prescreens: Screens | None = None):
        self.task, self.arm, self.scene = task, arm, scene
        self.cache: dict[tuple, Checked] = {}
        # (world, cube, site) -> what the cube is let go onto there, and what it stands on
        self.grounds: dict[tuple, tuple[float, frozenset[str], frozenset[str]]] = {}
        self.grasps = Grasps() if prescreens is None else Grasps(shapes=prescreens)
        self.free: dict[tuple, list[tuple[float, float]]] = {}  # (world, from, to) -> sites
        self.references: dict[tuple, tuple] = {}  # (transfer key, step index) -> candidate, note
        self.reference = reference_transfers(task, arm, program)
        self.reserved = [c.start for c in task.cubes] + [c.finish for c in task.cubes
                                                         if c.finish is not None]

    def sites(self, objects: dict[str, SceneObject], here, towards
              ) -> list[tuple[float, float]]:
        """`free_sites` in this world, kept: each pass of the search asks again."""
        key = (tuple(objects.values()), here, towards)
        if key not in self.free:
            self.free[key] = free_sites(self.arm, self.scene, objects.values(), self.reserved,
                                        here, towards)
        return self.free[key]

    # -- one transfer -------------------------------------------------------------------

    def transfer(self, objects: dict[str, SceneObject], intent: CubeGoal, site, turn: float,
                 red_after: str, action: str, tilt: float = 0.0) -> Transfer:
        cube = objects[intent.cube.name]
        world = tuple(objects.values())
        key = (world, cube.name, site)  # every turn and lean of a transfer stands alike
        if key not in self.grounds:
            during = [o for o in world if o.name != cube.name]
            bottom = support_height(during, site[0], site[1], self.scene.holder.floor,
                                    self.scene.holder.inner)
            resting = cube_resting(cube, site[0], site[1], bottom, red_after)
            self.grounds[key] = (bottom, frozenset(supports(cube, world)),
                                 frozenset(supports(resting, during)))
        bottom, supports_pick, supports_place = self.grounds[key]
        place = cube_resting(cube, site[0], site[1], bottom, red_after)
        return Transfer(cube.name, intent.cube.field, action, turn, cube, place, red_after,
                        world, supports_pick, supports_place, tilt)

    def checked(self, transfer: Transfer, index: int) -> tuple[Checked, str]:
        key = (transfer.cube, round(transfer.turn, 6), round(transfer.tilt, 6),
               tuple(np.round(transfer.place.position, 5)),
               tuple((o.name, *np.round(o.position, 5)) for o in transfer.before))
        if (key, index) not in self.references:
            self.references[key, index] = reference_candidate(self.arm, transfer,
                                                              self.reference, index)
        reference, note = self.references[key, index]
        checked_key = (*key, index if reference is not None else -1)
        if checked_key not in self.cache:
            self.cache[checked_key] = clear_candidates(
                self.arm, transfer, [reference] if reference is not None else [], self.grasps)
        return self.cache[checked_key], note

    # -- one cube -----------------------------------------------------------------------

    def cube_steps(self, objects, intent: CubeGoal, earlier: list[Step]
                   ) -> tuple[list[Step], dict]:
        """The fastest feasible transfers for one cube (fewest rotations) after the `earlier`
        steps, and the world after; TaskInfeasibleError with the nearest miss when there are
        none."""
        first_index = len(earlier)
        start = earlier[-1].checked.clear[0].q_place if earlier else None
        name = intent.cube.name
        current = tuple(float(v) for v in objects[name].position[:2])
        best, misses = None, list[Any]()
        sequences = rotation_sequences(objects[name].red, intent.face)
        if not sequences[0] and math.dist(current, intent.finish) < 1e-6:
            return [], objects
        # transfers with room to spare where they exist; a first move to a free site last
        for roomy, relocate in ((True, False), (False, False), (True, True), (False, True)):
            for sequence in sequences:
                found = self._sequence(objects, intent, sequence, first_index, misses, roomy,
                                       relocate)
                if found is not None and (best is None or ranked(self.arm, found[0], start)[1]
                                          < ranked(self.arm, best[0], start)[1]):
                    best = found
            if best is not None:
                break
        if best is None:
            raise TaskInfeasibleError(_refusal(intent, self.exact_misses(misses)))
        return best

    def exact_misses(self, misses: list) -> list:
        """The transfers' misses, those that are a prescreen's bound checked again in full
        where they could be the nearest: a refusal names the true nearest miss."""
        exact = [(t, c) for t, c in misses if c.exact and c.nearest is not None]
        best = min((c.nearest.shortfall for _, c in exact), default=math.inf)
        bounded = sorted(((t, c) for t, c in misses if not c.exact and c.nearest is not None),
                         key=lambda item: item[1].nearest.shortfall)
        for transfer, checked in bounded:
            if checked.nearest.shortfall >= best:
                break
            again = clear_candidates(self.arm, transfer, (), self.grasps, screen=False)
            exact.append((transfer, again))
            if again.nearest is not None:
                best = min(best, again.nearest.shortfall)
        return exact + [(t, c) for t, c in misses if c.nearest is None]

    def _sequence(self, objects, intent: CubeGoal, sequence, index: int, misses: list,
                  roomy: bool, relocate: bool):
        """Transfers for one rotation sequence (or a plain move): each rotation in place (the
        last one on the way to the finish), or where that is blocked at a free site, and the
        cube then carried on; with `relocate`, the cube carried to a free site first and
        turned from there. With `roomy`, only transfers with room to spare. None when nothing
        works."""
        name = intent.cube.name

        def attempt(objects, site, turn, red_after, action, steps):
            for tilt in TILTS:  # upright first; leaning only where that is blocked
                transfer = self.transfer(objects, intent, site, turn, red_after, action, tilt)
                checked, note = self.checked(transfer, index + len(steps))
                if not checked.clear:
                    misses.append((transfer, checked))
                elif checked.roomy or not roomy:
                    break
            else:
                return None
            return {**objects, name: transfer.place}, [*steps, Step(transfer, checked, note)]

        def extend(objects, k, steps, moved=False):
            here = tuple(float(v) for v in objects[name].position[:2])
            at_finish = math.dist(here, intent.finish) < 1e-6
            if k == len(sequence):
                if at_finish:
                    return steps, objects
                action = "stack" if intent.action == "stack" else "move"
                done = attempt(objects, intent.finish, 0.0, objects[name].red, action, steps)
                if done is not None:
                    return done[1], done[0]
                if not (relocate and not moved):
                    return None
                # no one grasp reaches both ends: put the cube down where it can be taken again
                for site in self.sites(objects, here, intent.finish):
                    done = attempt(objects, site, 0.0, objects[name].red, "move to a free site",
                                   steps)
                    if done is not None and (found := extend(done[0], k, done[1], True)):
                        return found
                return None
            red_after = FACE_AFTER[sequence[k]][objects[name].red]
            last = k == len(sequence) - 1
            sites = [(intent.finish if last else here,
                      "rotate" if at_finish or not last else "rotate on the way")]
            sites += [(site, "rotate at a free site")
                      for site in self.sites(objects, here, intent.finish)]
            for j, (site, action) in enumerate(sites):
                done = attempt(objects, site, TURN[sequence[k]], red_after, action, steps)
                if done is not None and (found := extend(done[0], k + 1, done[1], moved)):
                    return found
                if j == 0 and not any(any_grasp_clear(self.arm, self.transfer(
                        objects, intent, site, TURN[sequence[k]], red_after, action, tilt),
                        self.grasps) for tilt in TILTS):
                    break  # the cube cannot be taken for this turn where it stands
            if relocate and k == 0 and not moved:
                for site, _ in sites[1:]:
                    done = attempt(objects, site, 0.0, objects[name].red, "move to a free site",
                                   steps)
                    if done is not None and (found := extend(done[0], 0, done[1], True)):
                        return found
            return None

        return extend(objects, 0, [])


def _refusal(intent: CubeGoal, misses: list) -> str:
    cube = intent.cube
    what = (f"cube {cube.name!r} ({cube.field}): no grasp and release can "
            f"{intent.action} it from ({cube.start[0]:.3f}, {cube.start[1]:.3f}) to "
            f"({intent.finish[0]:.3f}, {intent.finish[1]:.3f}) with its red face {intent.face}")
    tried = [(t, c) for t, c in misses if c.nearest is not None]
    if not tried:
        return f"{what}: no configuration of the arm reaches the grasp and the release"
    transfer, checked = min(tried, key=lambda item: item[1].nearest.shortfall)
    return f"{what}; nearest miss ({transfer.action}): {checked.nearest.text()}"


def choose_stops(task: Task, arm: Arm, scene: Scene | None = None,
                 program: Program | None = None, prescreens: Screens | None = None
                 ) -> TaskStops | None:
    """The searched stops of a cube task (move, rotate, stack); None for other kinds, which
    keep the reference's program (`program`, when it is already built, for its own stops).
    `prescreens`: where the prescreen's misses are kept (default: for the process, shared
    with the tasks planned before and after). TaskInfeasibleError when no candidate can do a
    step."""
    if task.kind not in ("move", "rotate", "stack"):
        return None
    began = time.perf_counter()
    scene = scene or task_scene(task)
    search = _Search(task, arm, scene, program, prescreens)
    intents = list(task_goals(task))
    orders = [intents]
    if task.kind == "stack":
        orders += [list(p) for p in itertools.permutations(intents)][1:]
    first_error: TaskInfeasibleError | None = None
    for order in orders:
        objects = {o.name: o for o in scene.objects}
        steps: list[Step] = []
        try:
            for intent in order:
                found, objects = search.cube_steps(objects, intent, steps)
                steps += found
        except TaskInfeasibleError as exc:
            first_error = first_error or exc
            continue
        chosen, estimate = ranked(arm, steps)
        return TaskStops(tuple(steps), tuple(chosen), tuple(i.cube.name for i in order),
                         estimate, time.perf_counter() - began, tuple(objects.values()))
    assert first_error is not None  # every order was tried, and each failed
    raise first_error

