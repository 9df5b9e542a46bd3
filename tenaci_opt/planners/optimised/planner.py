"""`optimised`: every motion between stops refined by this package's CasADi NLP, checked
with FCL on the verification's geometry, re-solved with grown collision spheres where FCL
finds less than the margin, and replaced by the `baseline-scaled` stages of that motion
(marked in the plan) when it cannot be made to work."""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from functools import partial

import numpy as np

from ...core.errors import InvalidInputError, UnreachableError
from ...plans.interpolation import on_grid, sample_times
from ...plans.plan import Plan, Stage
from ...robot.collision_bodies import GRIPPER_BODIES
from ...world.collision import CollisionWorld
from ...world.replay import StageContext, replay
from ..base import PlanningProblem
from ..baseline_scaled import BaselineScaledPlanner
from .arm_floor import SMOOTHING_ERROR, link_floor_heights
from .knot_masks import counted_boxes, counted_floor, stop_anchors
from .legs import leg_height
from .motions import (
    Motion,
    is_drawing,
    is_gripper_event,
    split_motions,
    with_rises,
)
from .on_strokes import keeps_limits, onto_path, stroke_paths
from .proxies import (
    PEN_TIP_RADIUS,
    floor_relief,
    gripper_spheres,
    near_boxes,
    near_pairs,
    scene_boxes,
    solid_relief,
    sphere_centres,
)
from .report import MotionReport, OptimiserReport
from .seed import seed_derivatives, seed_durations, seed_path, within_limits
from .solve import (
    MotionSolution,
    OptimiserSettings,
    SolveEffort,
    for_stroke,
    kept_bounds,
    paced,
    solve_motion,
    straight_legs,
)
from .squeeze import squeezed
from .stops import TOUCHING, MovedStop, clear_stop, stops_in_contact

log = logging.getLogger(__name__)

CHECK_STEP = 0.01  # s between the configurations FCL checks after a solve
STOP_PASSES = 3  # rounds of turning stops in contact


class OptimisedPlanner:
    name = "optimised"
    searches_stops = True  # cube tasks' stops come from the task planner

    def __init__(self, settings: OptimiserSettings | None = None):
        self.settings = settings or OptimiserSettings()
        threads = self.settings.threads
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise InvalidInputError(f"optimiser threads {threads!r}: a whole number, 1 or more")
        self.default_period = self.settings.sample_period
        self.default_margin = self.settings.margin

    def plan(self, problem: PlanningProblem) -> Plan:
        if problem.scene is None:
            raise InvalidInputError("the optimised planner needs the task's scene")
        arm, s = problem.arm, self.settings
        # the reference program's stops (drawing, breakfast) are turned clear where they touch
        waypoints, moved = ((list(problem.waypoints), []) if problem.stops_searched
                            else self._clear_stops(problem))
        problem = replace(problem, waypoints=tuple(waypoints))
        # what `baseline-scaled` itself would do, at its own period (a finer one changes the
        # reference's splines, and their scaled times)
        fallback_plan = BaselineScaledPlanner().plan(
            replace(problem, period=BaselineScaledPlanner.default_period))
        motions = split_motions(waypoints, s.free_intervals, s.vertical_intervals, s.rise)
        stop_q = self._stop_configurations(arm, waypoints, motions)
        contexts = self._contexts(arm, waypoints, motions, stop_q, problem.scene)
        seeds = [self._seed(arm, m, waypoints, stop_q, fallback_plan) for m in motions]
        motions = [self._fit_legs(arm, m, q, ctx)
                   for m, (q, _), ctx in zip(motions, seeds, contexts, strict=True)]
        seeds = [self._seed(arm, m, waypoints, stop_q, fallback_plan) for m in motions]
        outcomes = self._solved(arm, problem, motions, seeds, contexts)
        stages: list[Stage] = []
        report: list[MotionReport] = []
        for motion, (q_seed, _), outcome in zip(motions, seeds, outcomes, strict=True):
            if motion.dwell:
                duration = max(waypoints[motion.end].time, problem.period)
                t = sample_times(duration, problem.period)
                stages.append(Stage(t=t, q=np.repeat(q_seed[:1], t.size, axis=0),
                                    gripper=waypoints[motion.end].gripper,
                                    interpolation="optimised", name=waypoints[motion.end].name,
                                    waypoint=motion.end))
                report.append(self._entry(waypoints, motion, "dwell", duration=duration))
                continue
            solution, entry = outcome
            if solution is None:
                report.append(entry)
                stages.extend(st for st in fallback_plan.stages
                              if motion.start < st.waypoint <= motion.end)
                continue
            elapsed = sum(stage.duration for stage in stages)
            # a stroke keeps the pace it was solved at, and a pen's leg its speed
            if not is_drawing(motion) and not self._held_legs(motion):
                set_points = partial(self._set_points, motion, waypoints=waypoints,
                                     period=problem.period, start=elapsed)
                solution, scale = squeezed(solution, set_points, arm.limits, s.squeeze_shares)
                entry = replace(entry, duration=round(solution.duration, 4),
                                squeeze=round(scale, 4))
            report.append(entry)
            stages.append(self._stage(arm, motion, solution, waypoints, problem.period, elapsed))
        optimiser = OptimiserReport(
            margin_m=s.margin, smoothness=s.smoothness, rise_m=(s.min_rise, s.rise),
            motions=tuple(report), fallbacks=sum(e.status == "fallback" for e in report),
            stops_turned=tuple(m.to_dict() for m in moved), pen_leg_speed_m_s=s.pen_leg_speed,
            pen_lift_speed_m_s=s.pen_lift_speed)
        settings = {**problem.settings, "period": problem.period,
                    "optimiser": optimiser.to_dict()}
        return Plan(self.name, arm.limits, tuple(waypoints), tuple(stages), settings=settings)

    # -- pieces -------------------------------------------------------------------------

    def _held_legs(self, motion: Motion) -> bool:
        """The motion has a leg onto or off the paper held to a speed."""
        return any(p.inks and self.settings.inking_speed(p.kind) is not None
                   for p in motion.phases)

    def _solved(self, arm, problem: PlanningProblem, motions: list[Motion], seeds,
                contexts) -> list:
        """Each motion's (solution or None, report entry), None for a dwell: `threads` motions
        solved at once, as each stands alone (its stops fixed, its world its context); the
        stages are put together in order afterwards."""
        def solve(item):
            motion, (q_seed, total), ctx = item
            if motion.dwell:
                return None
            return self._optimise(arm, problem, motion, q_seed, total, ctx)

        items = list(zip(motions, seeds, contexts, strict=True))
        if self.settings.threads == 1:
            return [solve(item) for item in items]
        with ThreadPoolExecutor(max_workers=self.settings.threads) as pool:
            return list(pool.map(solve, items))

    @staticmethod
    def _set_points(motion: Motion, solution: MotionSolution, waypoints, period: float,
                    start: float) -> Stage:
        """The solved motion as set-points at its start, on the plan's period grid (the stage
        starting `start` s into the plan) and at its end (the stop, or the corner of a
        stroke)."""
        times = np.concatenate([[0.0], on_grid(start, solution.duration, period),
                                [solution.duration]])
        return Stage(t=times, q=solution.sample(times), gripper=waypoints[motion.end].gripper,
                     interpolation="optimised", name=waypoints[motion.end].name,
                     waypoint=motion.end)

    def _stage(self, arm, motion: Motion, solution: MotionSolution, waypoints,
               period: float, start: float) -> Stage:
        """The solved motion's set-points (`_set_points`); a drawing motion's put exactly onto
        its line, or onto its chords with their joints rounded, where that keeps the limits."""
        s = self.settings
        stage = self._set_points(motion, solution, waypoints, period, start)
        for path in stroke_paths(motion):  # the closest to the strokes that keeps the limits
            on_path = onto_path(arm, motion, stage.q, path)
            if on_path is stage.q:
                continue
            exact = replace(stage, q=on_path)
            if keeps_limits(exact, arm.limits, s.acceleration_headroom, s.jerk_headroom):
                return exact
        return stage

    def _contexts(self, arm, waypoints, motions: list[Motion], stop_q, scene
                  ) -> tuple[StageContext, ...]:
        """The world at each motion (what is carried, what may be touched), from a plan that
        jumps from stop to stop: the gripper acts only at stops."""
        stages = [Stage(t=np.array([0.0, 1.0]), q=np.stack([stop_q[m.start], stop_q[m.end]]),
                        gripper=waypoints[m.end].gripper, waypoint=m.end) for m in motions]
        jumps = Plan(self.name, arm.limits, tuple(waypoints), tuple(stages))
        return replay(jumps, arm, scene).contexts

    def _clear_stops(self, problem: PlanningProblem) -> tuple[list, list[MovedStop]]:
        """The waypoints with each grasp or release of a cube that is in contact turned about
        its TCP until clear (see `stops`); a turned grasp holds the cube differently
        at its release, so the check runs again (a bounded number of times)."""
        s, arm = self.settings, problem.arm
        waypoints = list(problem.waypoints)
        moved: dict[int, MovedStop] = {}
        for _ in range(STOP_PASSES):
            touching, contexts_of = self._touching(arm, waypoints, problem.scene)
            changed = False
            for index, was in touching.items():
                before = waypoints[index]
                turned, clearance = clear_stop(arm, before, contexts_of[index], s.margin)
                if turned is before:
                    continue
                waypoints[index] = turned
                earlier = moved.get(index)  # turned in an earlier pass: report the total
                moved[index] = MovedStop(
                    index, turned.name, turned.pitch - problem.waypoints[index].pitch,
                    earlier.was if earlier else was, clearance)
                changed = True
            if not changed:
                break
        return waypoints, [moved[i] for i in sorted(moved)]

    def _touching(self, arm, waypoints, scene) -> tuple[dict[int, str], dict[int, list]]:
        """The gripper events (grasps, releases) in contact, and each one's stage contexts
        (the motion that reaches it and the one that leaves)."""
        s = self.settings
        motions = split_motions(waypoints, s.free_intervals, s.vertical_intervals, s.rise)
        stop_q = self._stop_configurations(arm, waypoints, motions)
        contexts = self._contexts(arm, waypoints, motions, stop_q, scene)
        contexts_of: dict[int, list] = {}
        for motion, ctx in zip(motions, contexts, strict=True):
            for index in (motion.start, motion.end):
                if is_gripper_event(waypoints, index):
                    contexts_of.setdefault(index, []).append(ctx)
        for index, stop_contexts in list(contexts_of.items()):
            if any(c.attachment is not None and c.attachment.obj.kind == "pen"
                   for c in stop_contexts):
                del contexts_of[index]  # the strokes assume the pen held as the task has it
        return stops_in_contact(arm, stop_q, contexts_of), contexts_of

    @staticmethod
    def _stop_configurations(arm, waypoints, motions: list[Motion]) -> dict[int, np.ndarray]:
        """Each stop's configuration: the reference's first valid branch (the exact pose), so
        a fallback motion joins its neighbours."""
        stops = sorted({i for m in motions for i in (m.start, m.end)})
        return {i: arm.ik_one(waypoints[i].pose, name=waypoints[i].name) for i in stops}

    def _seed(self, arm, motion: Motion, waypoints, stop_q, fallback_plan):
        q = seed_path(arm, motion, waypoints, stop_q[motion.start], stop_q[motion.end])
        total = sum(st.duration for st in fallback_plan.stages
                    if motion.start < st.waypoint <= motion.end)
        return q, max(total, 0.05)

    @staticmethod
    def _entry(waypoints, motion: Motion, status: str, **fields) -> MotionReport:
        entry = MotionReport(waypoints[motion.start].name, waypoints[motion.end].name, status,
                             **fields)
        log.info("%s -> %s: %s %s", entry.start, entry.end, status,
                 ", ".join(f"{k} {v}" for k, v in fields.items()))
        return entry

    def _optimise(self, arm, problem, motion: Motion, q_seed, total, ctx):
        waypoints = problem.waypoints
        s = for_stroke(self.settings, waypoints[motion.end].name)
        if waypoints[motion.start].tight or waypoints[motion.end].tight:
            s = straight_legs(s)
        spheres = gripper_spheres(ctx.opening, ctx.attachment)

        def sphere_points(q):  # (knots, spheres, 3) world centres along a joint path
            return sphere_centres(arm, spheres, q, ctx.opening)

        boxes = near_boxes(scene_boxes(list(ctx.objects)), sphere_points(q_seed).reshape(-1, 3),
                           s.box_reach)
        boxes = boxes.padded(max(1, len(boxes.owners)))  # a far dummy when nothing is near
        touchable = {obj for body, obj in ctx.touching if body in GRIPPER_BODIES}
        mask = counted_boxes(motion, boxes, touchable)
        anchor = stop_anchors(motion)
        floor_mask = counted_floor(motion, spheres, ctx.attachment, "floor" in touchable)
        drawing = is_drawing(motion)
        limits = paced(arm.limits, s.drawing_pace) if drawing else arm.limits
        h = np.concatenate([np.full(p.intervals, v) for p, v in
                            zip(motion.phases, seed_durations(motion, q_seed, total),
                                strict=True)])
        if not drawing:  # strokes: from the reference's timing IPOPT was faster, fatrop the same
            h = within_limits(q_seed, h, *kept_bounds(limits, s))
        v, a, j = seed_derivatives(q_seed, h)
        world = CollisionWorld(arm, ctx.objects)
        ends = world.clearance(np.stack([q_seed[0], q_seed[-1]]), ctx.opening, ctx.attachment,
                               touching=ctx.touching)
        for i, stop in enumerate((motion.start, motion.end)):
            if ends.distance[i] < -TOUCHING:  # no path can fix a stop that is in contact
                return None, self._entry(
                    waypoints, motion, "fallback",
                    reason=f"the stop {waypoints[stop].name!r} itself is in contact "
                           f"({ends.body[i]} with {ends.obj[i]}, {ends.distance[i] * 1000:.1f} mm)")
        warm, grown = None, 0.0
        last, clearance, closest = None, 0.0, ""
        effort = SolveEffort()

        def solve(sphere_set, box_mask, floor, start, path):
            # constraints only for the sphere-box pairs that come near along the path
            points = sphere_points(path)
            pairs = near_pairs(sphere_set, boxes, points, box_mask, s.pair_reach,
                               s.margin + s.cushion, anchor)
            # (a later round measures the floor's reach along the path it solved)
            relief = floor_relief(sphere_set, points, floor, s.margin + s.cushion, anchor,
                                  s.floor_reach)
            links = solid_relief(link_floor_heights(arm, path) - SMOOTHING_ERROR,
                                 s.margin + s.cushion, anchor, s.floor_reach)
            return effort.add(solve_motion(arm, limits, motion, q_seed[0], q_seed[-1], q_seed,
                                           h, v, a, j, sphere_set, boxes, pairs, relief, links,
                                           s, start))

        path = q_seed
        for round_index in range(s.rounds):
            try:
                solution = solve(spheres.grown(grown), mask, floor_mask, warm, path)
                if not solution.success and warm is None:
                    # From the seed IPOPT can get lost between the clearance constraints;
                    # the same motion without them is easy, and a good start for them.
                    free = solve(spheres, mask * 0, floor_mask * 0, None, path)
                    solution = solve(spheres.grown(grown), mask, floor_mask, free.x,
                                     free.knots_q)
            except (RuntimeError, UnreachableError) as exc:
                return None, self._entry(waypoints, motion, "fallback",
                                         reason=f"solver error: {exc}")
            last = solution
            if not solution.success:
                after = (f" in round {round_index + 1}, after FCL found {closest} at "
                         f"{clearance * 1000:.1f} mm" if round_index else "")
                return None, self._entry(waypoints, motion, "fallback",
                                         reason=f"{solution.solver}: {solution.status}{after}",
                                         solve_s=round(effort.seconds, 4),
                                         iterations=effort.iterations)
            clearance, closest = self._fcl_clearance(world, solution, ctx, motion, s.margin)
            if clearance >= s.margin - 1e-6:  # rounding: a cube in its holder is 5.0 mm up
                return solution, self._entry(
                    waypoints, motion, "optimised", duration=round(solution.duration, 4),
                    seed_duration=round(total, 4), solve_s=round(effort.seconds, 4),
                    iterations=effort.iterations,
                    rounds=round_index + 1, min_clearance_m=round(clearance, 5),
                    sphere_growth_m=round(grown, 4), solver=solution.solver)
            grown += s.margin - clearance + 0.001
            # the legs' tops are relieved like the legs (the stop's clearance caps them), so a
            # leg too low for the real fingers leaves the free phase starting short of the
            # margin, whatever the spheres there: the legs rise with the spheres
            motion = self._fit_legs(arm, motion, q_seed, ctx, grown)
            warm, path = solution.x, solution.knots_q
        return None, self._entry(waypoints, motion, "fallback",
                                 reason=f"clearance {clearance * 1000:.1f} mm ({closest}) after "
                                        f"{s.rounds} rounds (margin {s.margin * 1000:.0f} mm)",
                                 solve_s=round(effort.seconds, 4), iterations=effort.iterations,
                                 duration=round(last.duration, 4) if last else None)

    def _fit_legs(self, arm, motion: Motion, q_seed: np.ndarray, ctx,
                  grown: float = 0.0) -> Motion:
        """The motion with each vertical leg as high as its site needs (see `legs`) for the
        spheres grown by `grown`, as the FCL rounds grow them."""
        kinds = {p.kind for p in motion.phases}
        if not kinds & {"retreat", "approach"}:
            return motion
        s = self.settings
        spheres = gripper_spheres(ctx.opening, ctx.attachment)
        ends = sphere_centres(arm, spheres, q_seed[[0, -1]], ctx.opening)
        # a pen's tip on the paper leaves it straight up by `pen_leg` (the transfer's tip
        # clearance then rises to the margin, `floor_relief`)
        on_paper = (ends[:, spheres.pen_tip, 2] - spheres.radii[spheres.pen_tip]).min(
            axis=1, initial=np.inf) < PEN_TIP_RADIUS
        retreat, approach = (s.pen_leg if on_paper[i] else
                             leg_height(ends[i], spheres.radii + grown, ctx.objects,
                                        s.margin + s.cushion, s.min_rise, s.rise)
                             for i in (0, 1))
        inking = {"retreat": bool(on_paper[0]), "approach": bool(on_paper[1])}
        phases = tuple(replace(p, inks=inking.get(p.kind, False)) for p in motion.phases)
        return with_rises(replace(motion, phases=phases), retreat, approach)

    @staticmethod
    def _fcl_clearance(world: CollisionWorld, solution: MotionSolution, ctx, motion: Motion,
                       margin: float) -> tuple[float, str]:
        """The smallest FCL clearance along the solution, in units the margin applies to: on
        the vertical legs a carried cube sits as low as its holder lets it (5 mm above the
        board), so there the requirement is only to touch nothing (the shortfall below the
        margin is forgiven)."""
        times = np.append(np.arange(0.0, solution.duration, CHECK_STEP), solution.duration)
        q = solution.sample(times)
        allowed: frozenset[tuple[str, str]] = frozenset()
        if ctx.attachment is not None and ctx.attachment.obj.kind == "pen":
            # the pen writes on the paper: the verification checks that it never goes in
            allowed = frozenset({(ctx.attachment.body, "floor")})
        result = world.clearance(q, ctx.opening, ctx.attachment, allowed, touching=ctx.touching)
        vertical = np.zeros(times.size, dtype=bool)
        start = 0.0
        k = 0
        for phase in motion.phases:
            end = start + float(solution.h[k:k + phase.intervals].sum())
            if phase.kind in ("retreat", "approach"):
                vertical |= (times >= start - 1e-9) & (times <= end + 1e-9)
            start, k = end, k + phase.intervals
        distance = np.where(vertical & (result.distance >= -1e-9),
                            np.maximum(result.distance, margin), result.distance)
        i = int(np.argmin(distance))
        return float(distance[i]), f"{result.body[i]} to {result.obj[i]}"
