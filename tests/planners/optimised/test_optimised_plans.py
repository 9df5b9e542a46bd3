"""The optimised planner's plans: clean, on the period grid, retimed to their limits, stops
exact, and the fallback when a solve fails."""

from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.batch.layouts import SCENE, layout_text
from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners import PlanningProblem
from tenaci_opt.planners.optimised import OptimiserReport
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.plans.waypoint import Role
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import build_program, task_scene
from tenaci_opt.task_planner.search import choose_stops
from tenaci_opt.task_planner.waypoints import stops_waypoints
from tenaci_opt.verify import verify_plan
from tenaci_opt.verify.clearance_check import SITE_RADIUS

from ...conftest import REPO
from ...verify.test_verify import contacts, dragging_task, plan_of, task

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'


@pytest.fixture(scope="module")
def optimised_2a(planned):
    return planned(TASK_2A, "optimised")


def test_optimised_plan_of_2a_verifies_clean_and_fast(optimised_2a, planned, arm):
    plan = optimised_2a.plan
    report = OptimiserReport.of(plan)
    assert report.fallbacks == 0, report.motions
    v = plan.verification
    assert v.passed, v.summary
    for name in ("velocity", "acceleration"):  # on the set-points and resampled
        assert v.report.limits.order(name).ratio_dense <= 1 + 1e-9
    assert v.report.limits.jerk.ratio_setpoints <= 1 + 1e-6
    for motion in report.motions:
        assert motion.min_clearance_m >= 0.005 - 1e-9
    scaled = planned(TASK_2A, "baseline-scaled").plan
    assert plan.duration < 0.6 * scaled.duration


def test_optimised_set_points_lie_on_the_plan_s_period_grid(optimised_2a):
    """Every set-point of an optimised stage but its first and last is at a multiple of the
    period from the plan's start, where the stream samples the plan."""
    plan = optimised_2a.plan
    period = plan.settings["period"]
    for start, stage in zip(plan.stage_starts, plan.stages, strict=True):
        if stage.interpolation == "optimised" and stage.t.size > 2:
            cycles = (start + stage.t[1:-1]) / period
            np.testing.assert_allclose(cycles, np.round(cycles), atol=1e-6)
            assert np.diff(stage.t).max() <= period + 1e-9


def test_a_solved_motion_is_retimed_up_to_its_limits_as_verified(arm):
    """An unobstructed motion as solved reads below its bounds (the NLP's headroom); one
    factor on its durations brings its tightest measure up to its share, on the same path."""
    from tenaci_opt.planners.optimised.solve import solve_unobstructed
    from tenaci_opt.planners.optimised.squeeze import squeezed
    from tenaci_opt.plans.derivatives import limit_excess
    from tenaci_opt.plans.plan import Stage

    settings = OptimiserSettings()
    solution = solve_unobstructed(arm, np.array([-0.6, -0.4, 0.3, 0.5]),
                                  np.array([0.9, 0.2, -0.3, 1.1]), 16, settings)

    def set_points(candidate):
        times = np.append(np.arange(0.0, candidate.duration, 0.01), candidate.duration)
        return Stage(t=times, q=candidate.sample(times), gripper=0.0)

    shares = settings.squeeze_shares
    assert limit_excess(set_points(solution), arm.limits, shares) < 0.999
    faster, scale = squeezed(solution, set_points, arm.limits, shares)
    assert scale < 0.999 and faster.duration == pytest.approx(scale * solution.duration)
    assert 1.0 - 1e-3 < limit_excess(set_points(faster), arm.limits, shares) <= 1.0
    times = np.linspace(0.0, solution.duration, 50)
    np.testing.assert_allclose(faster.sample(times * scale), solution.sample(times), atol=1e-12)


def test_the_plan_s_motions_are_retimed_up_to_their_limits(optimised_2a, arm):
    """In 2a's plan every motion's set-points meet a share of a bound (to 1e-3), none more."""
    from tenaci_opt.plans.derivatives import limit_excess

    shares = OptimiserSettings().squeeze_shares
    report = OptimiserReport.of(optimised_2a.plan).motions
    assert all(m.squeeze < 1.0 for m in report)
    for stage in optimised_2a.plan.stages:
        assert 1.0 - 1e-3 < limit_excess(stage, arm.limits, shares) <= 1.0


def test_motions_solved_two_at_a_time_give_the_plan_solved_one_at_a_time(optimised_2a, arm):
    from tenaci_opt.core.errors import InvalidInputError

    alone = plan_task(TASK_2A, OptimisedPlanner(replace(OptimiserSettings(), threads=1)),
                      arm).plan
    assert OptimiserSettings().threads == 2  # what optimised_2a was planned with
    two_at_a_time = optimised_2a.plan
    for one, two in zip(alone.stages, two_at_a_time.stages, strict=True):
        np.testing.assert_array_equal(one.t, two.t)
        np.testing.assert_array_equal(one.q, two.q)
    counts = [m.iterations for m in OptimiserReport.of(alone).motions]
    assert counts == [m.iterations for m in OptimiserReport.of(two_at_a_time).motions]
    for threads in (0, 1.5, True):
        with pytest.raises(InvalidInputError, match="optimiser threads"):
            OptimisedPlanner(replace(OptimiserSettings(), threads=threads))


def test_stops_are_reached_exactly(optimised_2a, arm):
    plan = optimised_2a.plan
    for stage in plan.stages:
        target = plan.waypoints[stage.waypoint]
        if target.role is not Role.STOP:
            continue
        reached = arm.pose(stage.q[-1])
        assert np.linalg.norm(reached[:3] - target.pose[:3]) < 1e-4
        assert abs(reached[3] - target.pitch) < 1e-3


def searched_waypoints(t, arm):
    """The task planner's stops for task `t`, as the waypoints the optimised planner takes."""
    return stops_waypoints(arm, choose_stops(t, arm), t.avoidance_bounce)


def test_the_optimiser_clears_what_the_baseline_drags_through(tmp_path, arm):
    t = dragging_task(tmp_path)
    scene = task_scene(t)
    waypoints = list(searched_waypoints(t, arm))
    grip = next(w for w in waypoints if w.name == "cube 1 move grip")
    for i, w in enumerate(waypoints):  # cube 1 carried across cube 2 at grip height (vias)
        if w.name in ("cube 1 move lift", "cube 1 move above_finish"):
            waypoints[i] = replace(w, z=grip.z, time=1.0)
    baseline = verify_plan(plan_of(arm, waypoints), arm, scene)
    assert ("carried cube 1", "cube 2") in contacts(baseline)
    optimised = OptimisedPlanner().plan(PlanningProblem(arm, tuple(waypoints), scene=scene,
                                                        stops_searched=True))
    v = verify_plan(optimised, arm, scene)
    assert OptimiserReport.of(optimised).fallbacks == 0
    assert not contacts(v), contacts(v)


def test_a_failed_solve_falls_back_and_says_so(tmp_path, arm):
    t = task(tmp_path, 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n')
    program = build_program(t, arm)
    scene = task_scene(t)
    impossible = OptimisedPlanner(replace(OptimiserSettings(), margin=0.3))  # 30 cm clearance
    plan = impossible.plan(PlanningProblem(arm, program.waypoints, scene=scene))
    report = OptimiserReport.of(plan)
    assert report.fallbacks == len(report.motions) > 0
    assert all(m.reason for m in report.motions)
    reference = plan_of(arm, program.waypoints, planner="baseline-scaled")
    assert len(plan.stages) == len(reference.stages)
    for a, b in zip(plan.stages, reference.stages, strict=True):
        np.testing.assert_array_equal(a.q, b.q)


def test_the_optimiser_needs_the_scene(planned, arm):
    from tenaci_opt.core.errors import InvalidInputError

    waypoints = planned(TASK_2A).program.waypoints
    with pytest.raises(InvalidInputError, match="needs the task's scene"):
        OptimisedPlanner().plan(PlanningProblem(arm, waypoints))


def test_a_stop_in_contact_is_turned_about_its_tcp(arm):
    """Given the reference program's stops (as drawing and breakfast tasks still are), 2b's
    third rotation places the cube straight next to the base, where the task's pose folds
    link4 onto the base: no path can reach that stop without contact, so the optimiser turns
    the gripper about the TCP (the cube lands on the same spot) until it clears."""
    t = load_task(REPO / "tasks" / "2b-demo-day.toml")
    program = build_program(t, arm)
    planner = OptimisedPlanner()
    problem = PlanningProblem(arm, program.waypoints, planner.default_period,
                              scene=task_scene(t))
    plan = planner.plan(problem)
    report = OptimiserReport.of(plan)
    assert report.fallbacks == 0, [m.reason for m in report.motions]
    turned = {t["waypoint"]: t for t in report.stops_turned}
    assert turned and all("base" in t["reference_contact"] for t in turned.values())
    for i, (before, after) in enumerate(zip(program.waypoints, plan.waypoints, strict=True)):
        np.testing.assert_allclose(after.pose[:3], before.pose[:3], atol=1e-12)
        if i in turned:
            change = after.pitch - before.pitch
            assert change == pytest.approx(turned[i]["pitch_change_rad"], abs=1e-4)
            assert 0 < abs(change) <= 0.5
            assert turned[i]["clearance_m"] >= 0.005
        else:
            assert after == before


def test_a_low_place_near_the_base_keeps_the_upper_arm_off_the_board(planned):
    """move-with-goal-faces rotates both cubes near joint 1, where the reference's straight
    place puts link3's servo block 6 mm into the board. The task planner's stops are clear,
    and the optimiser keeps the upper arm and forearm (their own solids, in the NLP) clear
    of the board on the way; the plan verifies clean."""
    result = planned(REPO / "tasks" / "move-with-goal-faces.toml", "optimised")
    report = OptimiserReport.of(result.plan)
    assert report.fallbacks == 0, [m.reason for m in report.motions]
    assert report.stops_turned == ()
    assert result.plan.settings["task_planner"]["transfers"]
    v = result.plan.verification
    assert v.passed, v.summary
    assert v.report.min_clearance_in_transit_m >= 0.005 - 1e-9


def below_stops(plan, arm) -> float:
    """The deepest any set-point goes below the stops it leaves or reaches while straight
    above or under them: below the lowest of those it is over (m; 0 when none). A motion
    between two stops at one site may pass the higher one's height on its way to the other."""
    deepest = 0.0
    for k, stage in enumerate(plan.stages):
        ends = [plan.waypoints[stage.waypoint]]
        if k > 0:
            ends.append(plan.waypoints[plan.stages[k - 1].waypoint])
        tcp = arm.pose(stage.q)[:, :3]
        floor = np.full(len(tcp), np.inf)  # the lowest stop each set-point is over
        for stop in (w for w in ends if w.role is Role.STOP):
            above = np.linalg.norm(tcp[:, :2] - stop.pose[:2], axis=1) < SITE_RADIUS
            floor[above] = np.minimum(floor[above], stop.z)
        over = np.isfinite(floor)
        deepest = max(deepest, float(np.max(floor[over] - tcp[over, 2], initial=0.0)))
    return deepest


def test_a_leg_too_low_for_the_fingers_rises_in_the_next_round(arm, tmp_path, monkeypatch):
    """Cube 1's level place beside its holder (generated layout 6 of seed 1), with straight
    legs: the leg's top, high enough for the spheres, once left the real finger 4 mm from
    the holder, and the motion fell back at 4.9 mm after three rounds of growing spheres.
    Where FCL finds a round short of the margin, the spheres grow and the legs rise with them.
    fatrop's answer clears this one now (it stops at 1e-5), so each motion's first check is
    made to report 2 mm short: the next round's legs are higher, and clear."""
    path = tmp_path / "stack.toml"
    path.write_text(layout_text("stack", [(0.05, 0.225), (0.125, 0.125), (-0.125, 0.075)],
                                ["back", "back", "down"], [(-0.025, 0.225)], "low leg", SCENE))
    from tenaci_opt.planners.optimised import planner as optimised

    checked = optimised.OptimisedPlanner._fcl_clearance
    legs: dict[tuple[int, int], list] = {}

    def first_short(world, solution, ctx, motion, margin):
        rises = legs.setdefault((motion.start, motion.end), [])
        rises.append([abs(p.end_pose[2] - p.start_pose[2]) for p in motion.phases
                      if p.kind in ("retreat", "approach")])
        clearance, closest = checked(world, solution, ctx, motion, margin)
        return (margin - 0.002, "made short") if len(rises) == 1 else (clearance, closest)

    monkeypatch.setattr(optimised.OptimisedPlanner, "_fcl_clearance", staticmethod(first_short))
    straight = OptimisedPlanner(replace(OptimiserSettings(), leg_lean=0.0))
    t = load_task(path)  # the reference program's stops: the place beside the holder
    scene = task_scene(t)
    plan = straight.plan(PlanningProblem(arm, build_program(t, arm).waypoints,
                                         straight.default_period, scene=scene))
    plan = replace(plan, verification=verify_plan(plan, arm, scene, margin=straight.default_margin))
    names = [w.name for w in plan.waypoints]
    leaving = next(key for key in legs if names[key[0]] == "cube 1 rotate place"
                   and names[key[1]] == "cube 2 rotate grip")
    before, after = legs[leaving][:2]
    assert all(b >= a for a, b in zip(before, after, strict=True)) and after != before
    report = next(m for m in OptimiserReport.of(plan).motions
                  if m.start == "cube 1 rotate place" and m.end == "cube 2 rotate grip")
    assert report.status == "optimised" and report.rounds == 2
    assert report.sphere_growth_m >= 0.002 and report.min_clearance_m >= 0.005 - 1e-6
    assert OptimiserReport.of(plan).fallbacks == 0
    # the motion itself verifies clean; the reference's grasps put the fingers in the holder
    # walls (a contact the task planner's stops avoid), so the plan as a whole does not
    k = next(i for i, stage in enumerate(plan.stages)
             if names[stage.waypoint] == "cube 2 rotate grip")
    found = plan.verification.report.clearance.collisions
    assert not [c for c in found if c.stage == k], found
    assert any("holder" in c.object and c.body.startswith("finger") for c in found)


def test_legs_never_dip_below_their_stop(arm, tmp_path):
    """A rotation's level place that went 0.2 mm under its own height before the legs kept
    their stop's height (generated layout 12 of seed 1): the fingers brushed the floor."""
    path = tmp_path / "stack.toml"
    path.write_text(layout_text("stack", [(-0.2, -0.05), (0.175, 0.0), (-0.175, 0.1)],
                                ["down", "back", "front"], [(-0.1, 0.225)], "dips", SCENE))
    planned = plan_task(path, "optimised", arm)
    assert OptimiserReport.of(planned.plan).fallbacks == 0
    assert below_stops(planned.plan, arm) < 1e-6
    assert planned.plan.verification.passed, planned.plan.verification.summary
