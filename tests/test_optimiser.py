"""The optimised planner: structure, gradients, a clean plan, a rescue, and the fallback."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tenaci_opt.batch.layouts import SCENE, layout_text
from tenaci_opt.optimise.knot_functions import (
    CONTROL_UNITS,
    GLOBALS,
    STATE_UNITS,
    box_distance_expr,
    dynamics_function,
    held_expr,
    link5_expr,
    tcp_expr,
)
from tenaci_opt.optimise.leg_point import leg_point
from tenaci_opt.optimise.motions import split_motions
from tenaci_opt.optimise.solve import OptimiserSettings
from tenaci_opt.optimise.transcription import POSITION_INSET
from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners import PlanningProblem
from tenaci_opt.planners.optimised import OptimisedPlanner
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import build_program, task_scene
from tenaci_opt.robot_geometry import body_frames
from tenaci_opt.shapes import Primitive, translation
from tenaci_opt.task_planner.search import choose_stops
from tenaci_opt.task_planner.waypoints import stops_waypoints
from tenaci_opt.verify import verify_plan
from tenaci_opt.verify.clearance_check import SITE_RADIUS, SITE_RISE
from tenaci_opt.waypoint import Role

from .conftest import REPO
from .test_verify import contacts, dragging_task, plan_of, task

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"


def test_motions_split_at_stops_with_vertical_legs_at_grasps(planned):
    waypoints = list(planned(TASK_2A).program.waypoints)
    motions = split_motions(waypoints)
    stops = [i for i, w in enumerate(waypoints) if w.role is Role.STOP]
    assert [m.end for m in motions] == stops[1:] + [len(waypoints) - 1]
    first, second = motions[0], motions[1]
    assert [p.kind for p in first.phases] == ["free", "approach"]  # home -> grip
    assert [p.kind for p in second.phases] == ["retreat", "free", "approach"]  # grip -> place
    np.testing.assert_allclose(second.phases[0].end_pose - second.phases[0].start_pose,
                               [0, 0, 0.03, 0])


def test_drawing_motions_follow_segments(planned):
    waypoints = list(planned(REPO / "tasks" / "3-demo-day.toml").program.waypoints)
    drawing = [m for m in split_motions(waypoints) if m.phases[0].kind == "segment"]
    # one motion from corner to corner: the three lines of stroke 1, then the arc's chords
    assert [len(m.phases) for m in drawing] == [1, 1, 1, 48]
    for before, after in zip(drawing, drawing[1:], strict=False):
        assert before.end == after.start
    for motion in drawing:
        assert waypoints[motion.end].role is Role.PASS_THROUGH
        phases = motion.phases
        for a, b in zip(phases, phases[1:], strict=False):
            np.testing.assert_array_equal(a.end_pose, b.start_pose)
            assert not a.rest_after  # the pen passes through
        assert phases[-1].rest_after and all(p.kind == "segment" for p in phases)


def jacobian_check(function, point, step=1e-6):
    x = ca.SX.sym("x", point.size)
    jac = ca.Function("j", [x], [ca.jacobian(function(x), x)])(point)
    numeric = np.column_stack([
        (np.array(function(point + step * e)) - np.array(function(point - step * e))).ravel()
        / (2 * step) for e in np.eye(point.size)])
    np.testing.assert_allclose(np.array(jac), numeric, atol=1e-6)


def test_constraint_gradients_match_finite_differences(arm):
    rng = np.random.default_rng(4)
    centre, half, yaw = np.array([0.1, 0.15, 0.01]), np.array([0.02, 0.015, 0.01]), 0.7
    for _ in range(5):
        q = rng.uniform(np.array(arm.limits.lower) * 0.7, np.array(arm.limits.upper) * 0.7)
        jacobian_check(lambda v: tcp_expr(arm, v), q)
        jacobian_check(lambda v: held_expr(arm, v, ca.DM([0.15, 0.0, -0.07])), q)
        sphere = np.array([0.14, 0.02, 0.0])

        def clearance(v, sphere=sphere):
            frame = link5_expr(arm, v)
            point = ca.mtimes(frame[:3, :3], ca.DM(sphere)) + frame[:3, 3]
            return box_distance_expr(point, ca.DM(centre), ca.DM(half), yaw)

        jacobian_check(clearance, q)
    # the box distance is the true distance outside the box
    point = np.array([0.2, 0.3, 0.05])
    d = float(box_distance_expr(ca.DM(point), ca.DM(centre), ca.DM(half), 0.0))
    assert d == pytest.approx(np.linalg.norm(np.maximum(np.abs(point - centre) - half, 0)),
                              abs=1e-4)
    # and the symbolic link5 frame is the collision geometry's link5 frame
    q_sym = ca.SX.sym("q", 4)
    link5 = ca.Function("link5", [q_sym], [link5_expr(arm, q_sym)])
    q = np.array([0.3, -0.2, 0.5, 0.4])
    np.testing.assert_allclose(np.array(link5(q)), body_frames(arm, q, 0.0).frames["link5"],
                               atol=1e-12)


@pytest.fixture(scope="module")
def optimised_2a(planned):
    return planned(TASK_2A, "optimised")


def test_optimised_plan_of_2a_verifies_clean_and_fast(optimised_2a, planned, arm):
    plan = optimised_2a.plan
    report = plan.settings["optimiser"]
    assert report["fallbacks"] == 0, report["motions"]
    v = plan.verification
    assert v.passed, v.summary
    for name in ("velocity", "acceleration"):  # on the set-points and resampled
        assert v.details["limits"][name]["ratio_dense"] <= 1 + 1e-9
    assert v.details["limits"]["jerk"]["ratio_setpoints"] <= 1 + 1e-6
    for motion in report["motions"]:
        assert motion["min_clearance_m"] >= 0.005 - 1e-9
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
    from tenaci_opt.derivatives import limit_excess
    from tenaci_opt.optimise.solve import solve_unobstructed
    from tenaci_opt.optimise.squeeze import squeezed
    from tenaci_opt.plan import Stage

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
    from tenaci_opt.derivatives import limit_excess

    shares = OptimiserSettings().squeeze_shares
    report = optimised_2a.plan.settings["optimiser"]["motions"]
    assert all(m["squeeze"] < 1.0 for m in report)
    for stage in optimised_2a.plan.stages:
        assert 1.0 - 1e-3 < limit_excess(stage, arm.limits, shares) <= 1.0


def test_motions_solved_two_at_a_time_give_the_plan_solved_one_at_a_time(optimised_2a, arm):
    from tenaci_opt.errors import InvalidInputError

    alone = plan_task(TASK_2A, OptimisedPlanner(replace(OptimiserSettings(), threads=1)),
                      arm).plan
    assert OptimiserSettings().threads == 2  # what optimised_2a was planned with
    two_at_a_time = optimised_2a.plan
    for one, two in zip(alone.stages, two_at_a_time.stages, strict=True):
        np.testing.assert_array_equal(one.t, two.t)
        np.testing.assert_array_equal(one.q, two.q)
    counts = [m.get("iterations") for m in alone.settings["optimiser"]["motions"]]
    assert counts == [m.get("iterations") for m in two_at_a_time.settings["optimiser"]["motions"]]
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
    assert optimised.settings["optimiser"]["fallbacks"] == 0
    assert not contacts(v), contacts(v)


def test_a_failed_solve_falls_back_and_says_so(tmp_path, arm):
    t = task(tmp_path, 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n')
    program = build_program(t, arm)
    scene = task_scene(t)
    impossible = OptimisedPlanner(replace(OptimiserSettings(), margin=0.3))  # 30 cm clearance
    plan = impossible.plan(PlanningProblem(arm, program.waypoints, scene=scene))
    report = plan.settings["optimiser"]
    assert report["fallbacks"] == len(report["motions"]) > 0
    assert all(m["reason"] for m in report["motions"])
    reference = plan_of(arm, program.waypoints, planner="baseline-scaled")
    assert len(plan.stages) == len(reference.stages)
    for a, b in zip(plan.stages, reference.stages, strict=True):
        np.testing.assert_array_equal(a.q, b.q)


def test_the_optimiser_needs_the_scene(planned, arm):
    from tenaci_opt.errors import InvalidInputError

    waypoints = planned(TASK_2A).program.waypoints
    with pytest.raises(InvalidInputError, match="needs the task's scene"):
        OptimisedPlanner().plan(PlanningProblem(arm, waypoints))


def test_near_a_stop_a_pair_needs_no_more_clearance_than_the_stop_has():
    from tenaci_opt.optimise.proxies import RELIEVED, Boxes, Spheres, near_pairs

    sphere = Spheres(np.zeros((1, 3)), np.array([0.01]), np.array([False]), np.array([False]))
    block = Boxes(np.array([[0.0, 0.0, -0.05]]), np.array([[0.05, 0.05, 0.028]]), np.zeros(1),
                  ("block",))  # top at z = -0.022
    heights = np.array([-0.010, 0.0, 0.01, 0.02, 0.03])  # gaps 2, 12, 22, 32, 42 mm
    points = np.zeros((5, 1, 3))
    points[:, 0, 2] = heights
    counts = np.ones((5, 1))
    counts[3] = 0  # the block does not count at knot 3
    pairs = near_pairs(sphere, block, points, counts, reach=0.05, margin=0.0055,
                       anchor=np.array([0, 0, -1, -1, 4]))
    np.testing.assert_allclose(pairs.relief[:, 0], [0.0035, 0.0035, 0.0, RELIEVED, 0.0])
    assert (pairs.relief[:, 1:] == RELIEVED).all()  # padding slots


def test_pairs_are_padded_to_fours_and_a_motion_near_nothing_has_none():
    from tenaci_opt.optimise.proxies import RELIEVED, Boxes, Spheres, near_pairs

    spheres = Spheres(np.zeros((5, 3)), np.full(5, 0.01), np.zeros(5, bool), np.zeros(5, bool))
    block = Boxes(np.array([[0.0, 0.0, -0.05]]), np.array([[0.05, 0.05, 0.028]]), np.zeros(1),
                  ("block",))  # top at z = -0.022
    points = np.zeros((3, 5, 3))
    points[..., 2] = np.array([0.0, 0.0, 0.5, 0.5, 0.5])  # two spheres 12 mm above, three far
    args = dict(reach=0.05, margin=0.0055, anchor=np.full(3, -1))
    near = near_pairs(spheres, block, points, np.ones((3, 1)), **args)
    assert list(near.sphere[:2]) == [0, 1] and len(near.sphere) == 4
    assert (near.relief[:, :2] == 0.0).all() and (near.relief[:, 2:] == RELIEVED).all()
    points[..., 2] = 0.5
    assert len(near_pairs(spheres, block, points, np.ones((3, 1)), **args).sphere) == 0


def test_only_spheres_that_come_near_the_floor_get_its_constraint():
    from tenaci_opt.optimise.proxies import RELIEVED, Spheres, floor_relief, floor_rows

    spheres = Spheres(np.zeros((3, 3)), np.full(3, 0.01), np.zeros(3, bool), np.zeros(3, bool))
    points = np.zeros((4, 3, 3))
    points[..., 2] = [0.03, 0.2, 0.2]  # sphere 0 5 mm short of the 5 cm reach, the others far
    points[2, 1, 2] = 0.05  # sphere 1 within it at one knot
    args = (spheres, points, np.ones((4, 3)), 0.0055, np.full(4, -1))
    relief = floor_relief(*args, reach=0.05)
    assert (relief[:, :2] == 0.0).all() and (relief[:, 2] == RELIEVED).all()
    assert (floor_relief(*args) == 0.0).all()  # no reach given: every sphere holds
    rows, row_relief = floor_rows(relief)
    assert list(rows) == [0, 1, 2, 0] and (row_relief[:, :2] == 0.0).all()
    assert (row_relief[:, 2:] == RELIEVED).all()  # padding holds nothing, a repeat neither
    none, none_relief = floor_rows(np.full((4, 3), RELIEVED))
    assert none.size == 0 and none_relief.shape == (4, 0)


def test_only_the_links_solids_that_come_near_the_floor_get_its_constraint():
    from tenaci_opt.optimise.proxies import RELIEVED, floor_rows, solid_relief

    heights = np.full((5, 10), 0.2)
    heights[:, 3] = 0.03  # solid 3 within the 5 cm reach throughout
    heights[2, 7] = 0.049  # solid 7 at one knot
    anchor = np.array([0, 0, -1, -1, 4])  # the first two knots near the first stop
    heights[0, 3] = 0.002  # the stop leaves solid 3 short of the margin there
    relief = solid_relief(heights, 0.0055, anchor, reach=0.05)
    assert (relief[:, [0, 1, 2, 4, 5, 6, 8, 9]] == RELIEVED).all()
    np.testing.assert_allclose(relief[:, 3], [0.0035, 0.0035, 0.0, 0.0, 0.0])
    assert (relief[:, 7] == 0.0).all()
    rows, row_relief = floor_rows(relief)
    assert list(rows[:2]) == [3, 7] and len(rows) == 4
    assert (row_relief[:, 2:] == RELIEVED).all()
    assert (solid_relief(heights, 0.0055, anchor) < RELIEVED).all()  # no reach: all of them


def test_knots_far_enough_inside_the_limits_keep_the_cubics_between_them_inside():
    """Where `near_limits` says no (knots h^2 a_max / 8 inside the limits), every cubic within
    the acceleration bound stays inside between its knots; nearer, some leave. And
    `cubics_leave_limits` finds exactly those that leave (against a dense sampling)."""
    from tenaci_opt.optimise.between_knots import cubics_leave_limits, near_limits

    rng = np.random.default_rng(7)
    lower, upper, a_max = np.full(1, -1.0), np.full(1, 1.0), np.full(1, 30.0)  # one joint
    tau = np.linspace(0.0, 1.0, 4001)[:, None]
    trusted = escaped = 0
    for _ in range(4000):
        h = rng.uniform(0.02, 0.08)
        q0, v0 = rng.uniform(0.95, 1.0, 1), rng.uniform(-0.5, 1.5, 1)
        a0, a1 = rng.uniform(-30, 10, 1), rng.uniform(-30, 30, 1)
        j = (a1 - a0) / h  # constant jerk from one knot's acceleration to the next's
        t = tau * h
        cubic = q0 + v0 * t + a0 * t**2 / 2 + j * t**3 / 6
        if np.abs(cubic[-1]).max() > 1.0:
            continue  # the next knot itself out: its bounds as a variable forbid it
        inside = np.abs(cubic).max() <= 1.0
        q1, v1 = cubic[-1], v0 + a0 * h + j * h**2 / 2
        states = [np.stack([q0, q1]), np.stack([v0, v1]), np.stack([a0, a1])]
        leaves = cubics_leave_limits(*states, j[None], np.array([h]), lower, upper)
        if abs(np.abs(cubic).max() - 1.0) > 1e-6:  # (a peak at the limit itself: either way)
            assert leaves == (not inside)
        if not near_limits(cubic[[0, -1]], np.array([h]), lower, upper, a_max):
            trusted += 1
            assert inside
        escaped += not inside
    assert trusted > 1000 and escaped > 30


def test_a_solution_that_leaves_the_limits_between_knots_is_solved_again_with_them(
        arm, monkeypatch):
    """A motion seeded away from the joint limits solves without their rows between the
    knots; if its answer leaves the limits between two knots, it is solved again with them,
    from there."""
    from tenaci_opt.optimise import solve

    real, checks, built = solve.cubics_leave_limits, [], []
    real_build = solve.build_nlp

    def leaves_once(*args):  # as if the first answer had left them
        checks.append(real(*args))
        return len(checks) == 1

    def build(arm, structure, name):
        built.append(structure.limited)
        return real_build(arm, structure, name)

    monkeypatch.setattr(solve, "cubics_leave_limits", leaves_once)
    monkeypatch.setattr(solve, "build_nlp", build)
    q_start = np.array([-0.6, -0.3, 0.4, 0.9])
    solution = solve.solve_unobstructed(arm, q_start, q_start + 0.5, 16)
    assert built == [False, True] and checks == [False]  # far from them, then with them
    assert solution.success and len(solution.iterations) == 2
    monkeypatch.undo()
    once = solve.solve_unobstructed(arm, q_start, q_start + 0.5, 16)
    assert len(once.iterations) == 1  # (left alone: solved once)
    assert solution.duration == pytest.approx(once.duration, abs=1e-5)


@pytest.mark.parametrize("primitive", [
    Primitive.box((-0.0125, -0.0125, -0.01), (0.0125, 0.0125, 0.01)),
    Primitive.cylinder(0.005, 0.0625, translation(0.01, 0.0, 0.02) @ np.array(  # lying in x
        [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]]))], ids=["box", "cylinder"])
def test_a_carried_primitive_lies_within_its_spheres(primitive):
    """Every point of a carried box or cylinder (its surface and inside, sampled) is inside
    one of its spheres, and a cylinder's spheres reach no farther off its axis than needed."""
    from tenaci_opt.optimise.proxies import _covering_spheres

    rng = np.random.default_rng(3)
    half = primitive.half_extents
    local = rng.uniform(-half, half, (20000, 3))
    local = np.vstack([local, np.clip(local * 10, -half, half)])  # many on the faces and edges
    points = local @ primitive.pose[:3, :3].T + primitive.pose[:3, 3]
    inside = primitive.contains(points)
    spheres = _covering_spheres(primitive)
    centres = np.array([primitive.pose[:3, :3] @ c + primitive.pose[:3, 3] for c, _ in spheres])
    radii = np.array([r for _, r in spheres])
    gaps = np.linalg.norm(points[:, None] - centres[None], axis=2) - radii
    assert inside.sum() > 10000 and (gaps[inside].min(axis=1) <= 1e-12).all()
    if primitive.kind == "cylinder":
        radius, height = primitive.size
        assert len(spheres) == 2 and radii.max() == pytest.approx(np.hypot(radius, height / 4))


def test_a_gripper_leg_holds_the_tcp_and_a_pen_leg_the_tip(arm):
    from tenaci_opt.optimise.proxies import gripper_spheres

    gripper = gripper_spheres(0.01, None)
    q = np.array([0.4, -0.3, 0.5, 0.9])
    at = np.array(held_expr(arm, ca.DM(q), ca.DM(leg_point(gripper)))).ravel()
    np.testing.assert_allclose(at, arm.pose(q), atol=1e-12)
    tip = np.array([0.12, 0.0, -0.08])  # a sphere marked as a pen's tip
    pen = replace(gripper, centres=np.vstack([gripper.centres, tip]),
                  radii=np.append(gripper.radii, 0.002),
                  fingers=np.append(gripper.fingers, False),
                  carried=np.append(gripper.carried, True),
                  pen_tip=np.append(np.zeros(len(gripper.radii), bool), True))
    np.testing.assert_array_equal(leg_point(pen), tip)


def test_a_gripper_leg_leans_out_within_its_grasp_site(arm, monkeypatch):
    """On its way up from a grasp (down to a place) the TCP may lean out of the vertical by
    `leg_lean` per metre risen, in x and in y: the arm starts turning without braking first,
    and the square's corner stays inside the verification's grasp site up to its top."""
    from tenaci_opt.planners import optimised

    settings = OptimiserSettings()
    corner = np.sqrt(2) * (settings.tolerance_xy + settings.leg_lean * SITE_RISE)
    assert settings.rise <= SITE_RISE and corner <= SITE_RADIUS
    solved = []

    def recording(*args, **kwargs):
        solution = solve_motion(*args, **kwargs)
        solved.append((args[2], solution))
        return solution

    solve_motion = optimised.solve_motion
    monkeypatch.setattr(optimised, "solve_motion", recording)
    planned = plan_task(TASK_2A, "optimised", arm)
    assert planned.plan.verification.passed, planned.plan.verification.summary
    leaned = 0.0
    for motion, solution in solved:
        first = 0
        for phase in motion.phases:
            knots = slice(first, first + phase.intervals + 1)
            first += phase.intervals
            if phase.kind not in ("retreat", "approach"):
                continue
            stop = phase.start_pose if phase.kind == "retreat" else phase.end_pose
            tcp = arm.pose(solution.knots_q[knots])
            off = np.abs(tcp[:, :2] - stop[:2]).max(axis=1)
            allowed = settings.tolerance_xy + settings.leg_lean * (tcp[:, 2] - stop[2])
            assert (off <= allowed + 1e-7).all()
            leaned = max(leaned, float((off - settings.tolerance_xy).max()))
    assert leaned > 0.5e-3  # and the lean is used


def test_legs_rise_until_the_gripper_clears_what_is_under_it():
    from tenaci_opt.optimise.legs import leg_height
    from tenaci_opt.scene import make_cube

    cube = make_cube("cube", 0.1, 0.1, 0.0, "up")  # top at 25 mm
    radius = np.array([0.01])
    over = np.array([[0.1, 0.1, 0.02]])  # bottom at 10 mm, above the cube's footprint
    beside = np.array([[0.1, 0.16, 0.02]])  # 47.5 mm off its side: nothing under it
    assert leg_height(over, radius, [cube], 0.005, 0.005, 0.03) == pytest.approx(0.02)
    assert leg_height(beside, radius, [cube], 0.005, 0.005, 0.03) == 0.005
    assert leg_height(over, radius, [cube], 0.02, 0.005, 0.03) == 0.03  # capped


def test_legs_of_a_motion_move_with_their_heights(planned):
    from tenaci_opt.optimise.motions import with_rises

    waypoints = list(planned(TASK_2A).program.waypoints)
    motion = split_motions(waypoints)[1]  # retreat, free, approach
    fitted = with_rises(motion, 0.012, 0.021)
    retreat, free, approach = fitted.phases
    assert retreat.end_pose[2] - retreat.start_pose[2] == pytest.approx(0.012)
    assert approach.start_pose[2] - approach.end_pose[2] == pytest.approx(0.021)
    np.testing.assert_array_equal(free.start_pose, retreat.end_pose)
    np.testing.assert_array_equal(free.end_pose, approach.start_pose)


def test_a_pen_s_paths_are_held_halfway_between_knots_and_a_gripper_s_legs_are_not(
        arm, monkeypatch):
    """The halfway rows hold a pen's tip on its strokes and legs between the knots (where it
    inks the paper); a gripper's legs, with a tolerance and a lean far inside their site, go
    without them."""
    import casadi as ca

    from tenaci_opt.optimise import solve
    from tenaci_opt.optimise.knot_functions import PhaseAtKnot, path_function

    for kind in ("approach", "segment"):
        held, free = (path_function(arm, PhaseAtKnot(kind, False, False, halfway))
                      for halfway in (True, False))
        q, halfway = ca.MX.sym("q", 4), ca.MX.sym("halfway", 4)
        rest = [ca.DM.ones(8), ca.DM.ones(GLOBALS)]
        for path, depends in ((held, True), (free, False)):
            rows = path.function(q, halfway, *rest)
            assert ca.depends_on(rows, halfway) == depends
        assert held.lbg.size > free.lbg.size
    built = []
    real_build = solve.build_nlp

    def build(arm, structure, name):
        built.append(structure)
        return real_build(arm, structure, name)

    monkeypatch.setattr(solve, "build_nlp", build)
    plan_task(REPO / "tasks" / "3-demo-day.toml", OptimisedPlanner(OptimiserSettings(threads=1)),
              arm)
    strokes = [s for s in built if any(kind == "segment" for kind, _ in s.phases)]
    assert strokes and all(s.halfway for s in strokes)
    pen_legs = [s for s in built if s.halfway and s not in strokes]  # between two strokes
    assert pen_legs and all(kind != "segment" for s in pen_legs for kind, _ in s.phases)
    built.clear()
    plan_task(TASK_2A, OptimisedPlanner(OptimiserSettings(threads=1)), arm)
    assert built and not any(s.halfway for s in built)


def test_a_cubic_whose_control_points_keep_the_limits_keeps_them_throughout():
    """The dynamics function bounds each interval's two inner Bezier control points: any
    interval that passes (random knot states and jerks) stays within the limits at every
    instant, where the knots and the halfway point alone would let some cubics out."""
    dynamics = dynamics_function(True, False, False)
    globals_ = np.zeros(GLOBALS)
    globals_[2:7] = 600.0, 5.0, 5.0, 5.0, 5.0  # bounds the velocity constraints never reach
    globals_[12:16], globals_[16:20] = -1.0, 1.0  # the joint limits
    rng = np.random.default_rng(5)
    tau = np.linspace(0.0, 1.0, 201)[:, None]
    kept = escaped = missed = 0
    for _ in range(400):
        # near the upper limit, slowing towards it: the cubic may peak between the samples
        q, v = rng.uniform(0.97, 1.0, 4), rng.uniform(-0.3, 0.6, 4)
        a, j, h = rng.uniform(-30, 10, 4), rng.uniform(-600, 600, 4), rng.uniform(0.02, 0.08)
        z = np.concatenate([q, v, a, [h], j, [h]]) / np.concatenate([STATE_UNITS, CONTROL_UNITS])
        _, constraints, halfway, _ = (np.array(out).ravel() for out in dynamics.function(
            z, globals_))
        t = tau * h
        cubic = q + v * t + a * t**2 / 2 + j * t**3 / 6
        inside = np.abs(cubic).max() <= 1.0
        if (constraints <= dynamics.ubg).all() and np.abs(cubic[-1]).max() <= 1.0:
            kept += 1  # (the next knot is bounded as a variable)
            assert inside
        elif np.abs(cubic[[0, -1]]).max() <= 1.0 and np.abs(halfway).max() <= 1.0:
            missed += not inside  # the knots and halfway in, the cubic out
        escaped += not inside
    assert kept > 50 and missed > 0 and escaped > missed


def test_a_stop_at_a_joint_limit_is_approached_without_passing_it(arm):
    """A generated stack whose rotate place puts joint 3 0.4 mrad from its limit, inside the
    inset the knots keep: the bound there is the stop itself, and between the knots the
    cubics' control points hold it (with the knots alone it passed by 2.6 mrad, with the
    halfway points too by 0.15 mrad on another layout)."""
    from .conftest import DATA

    t = load_task(DATA / "stack-near-joint-limit.toml")  # the reference program's stops
    scene, planner = task_scene(t), OptimisedPlanner()
    plan = planner.plan(PlanningProblem(arm, build_program(t, arm).waypoints,
                                        planner.default_period, scene=scene))
    plan = replace(plan, verification=verify_plan(plan, arm, scene, margin=planner.default_margin))
    position = plan.verification.details["limits"]["position"]
    assert position["passed"] and position["excess_rad"] == 0.0
    ends = [stage.q[-1] for stage in plan.stages]
    assert max(q[2] for q in ends) > arm.limits.upper[2] - POSITION_INSET  # within the inset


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
    report = plan.settings["optimiser"]
    assert report["fallbacks"] == 0, [m.get("reason") for m in report["motions"]]
    turned = {t["waypoint"]: t for t in report["stops_turned"]}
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


MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'


def _plan_move(tmp_path, arm, settings):
    t = task(tmp_path, MOVE)
    scene = task_scene(t)
    plan = OptimisedPlanner(settings).plan(PlanningProblem(
        arm, searched_waypoints(t, arm), 0.01, scene=scene, stops_searched=True))
    return plan, verify_plan(plan, arm, scene)


def test_fatrop_and_ipopt_find_the_same_motions(tmp_path, arm):
    """The stage-ordered NLP solved by either solver: the same durations, both clean."""
    durations = {}
    for solver in ("fatrop", "ipopt"):
        plan, verification = _plan_move(tmp_path, arm, OptimiserSettings(solver=solver))
        motions = plan.settings["optimiser"]["motions"]
        assert verification.passed, verification.summary
        assert {m["solver"] for m in motions if m["status"] == "optimised"} == {solver}
        durations[solver] = np.array([m["duration"] for m in motions])
    np.testing.assert_allclose(durations["fatrop"], durations["ipopt"], rtol=0.01)


def test_a_motion_fatrop_fails_is_solved_by_ipopt(tmp_path, arm, monkeypatch):
    from tenaci_opt.optimise import transcription

    transcription.build_nlp.cache_clear()  # solvers built with the crippled options only here
    monkeypatch.setitem(transcription.FATROP_OPTIONS, "max_iter", 3)
    try:
        plan, verification = _plan_move(tmp_path, arm, OptimiserSettings())
    finally:
        transcription.build_nlp.cache_clear()
    report = plan.settings["optimiser"]
    assert report["fallbacks"] == 0 and verification.passed, verification.summary
    optimised = [m for m in report["motions"] if m["status"] == "optimised"]
    assert {m["solver"] for m in optimised} == {"ipopt"}
    # the report counts both solvers' iterations
    assert all(m["iterations"]["fatrop"] >= 3 and m["iterations"]["ipopt"] > 0
               for m in optimised)


class _Recorded:
    """A solver that keeps what it was given and what it returned."""

    def __init__(self, solver, calls):
        self.solver, self.calls = solver, calls

    def __call__(self, **arguments):
        result = self.solver(**arguments)
        self.calls.append((arguments, result))
        return result

    def stats(self):
        return self.solver.stats()


def test_ipopt_goes_on_from_where_fatrop_stopped(arm, monkeypatch):
    """Far from its start fatrop can stall at its iteration limit; IPOPT then starts from
    fatrop's last point, not the seed (on 50 generated layouts: 35 iterations instead of
    214, to the same durations)."""
    from tenaci_opt.optimise import solve, transcription

    calls = []

    def recording(arm_, structure, name="fatrop"):
        nlp = transcription.build_nlp(arm_, structure, name)
        return replace(nlp, solver=_Recorded(nlp.solver, calls))

    transcription.build_nlp.cache_clear()  # solvers built with the crippled options only here
    monkeypatch.setitem(transcription.FATROP_OPTIONS, "max_iter", 5)
    monkeypatch.setattr(solve, "build_nlp", recording)
    try:
        solution = solve.solve_unobstructed(arm, np.array([0.3, -0.5, 0.4, 0.9]),
                                            np.array([-1.2, 0.3, -0.2, 0.4]), 16)
    finally:
        transcription.build_nlp.cache_clear()
    assert solution.success and [name for name, _ in solution.iterations] == ["fatrop", "ipopt"]
    assert solution.iterations[0][1] >= 5
    (fatrop_in, fatrop_out), (ipopt_in, _) = calls
    stopped = np.clip(np.array(fatrop_out["x"]).ravel(), np.array(ipopt_in["lbx"]).ravel(),
                      np.array(ipopt_in["ubx"]).ravel())
    np.testing.assert_allclose(np.array(ipopt_in["x0"]).ravel(), stopped, rtol=1e-12, atol=1e-12)
    assert not np.allclose(np.array(ipopt_in["x0"]), np.array(fatrop_in["x0"]))


def test_a_low_place_near_the_base_keeps_the_upper_arm_off_the_board(planned):
    """move-with-goal-faces rotates both cubes near joint 1, where the reference's straight
    place puts link3's servo block 6 mm into the board. The task planner's stops are clear,
    and the optimiser keeps the upper arm and forearm (their own solids, in the NLP) clear
    of the board on the way; the plan verifies clean."""
    result = planned(REPO / "tasks" / "move-with-goal-faces.toml", "optimised")
    report = result.plan.settings["optimiser"]
    assert report["fallbacks"] == 0, [m.get("reason") for m in report["motions"]]
    assert report["stops_turned"] == []
    assert result.plan.settings["task_planner"]["transfers"]
    v = result.plan.verification
    assert v.passed, v.summary
    assert v.details["min_clearance_in_transit_m"] >= 0.005 - 1e-9


def test_an_answer_is_not_taken_on_the_solver_s_word_alone():
    """fatrop says success at its iteration limit; any solver's 'success' with a constraint
    off is refused too."""
    from types import SimpleNamespace

    from tenaci_opt.optimise.solve import _outcome

    def nlp(iterations, limit=300):
        stats = {"success": True, "return_status": 0, "iter_count": iterations,
                 "unified_return_status": "SOLVER_RET_SUCCESS"}
        return SimpleNamespace(solver=SimpleNamespace(stats=lambda: stats), max_iterations=limit,
                               lbg=np.zeros(2), ubg=np.array([0.0, np.inf]), x_unit=np.ones(2))

    bounds = (np.zeros(2), np.ones(2))
    x = np.array([0.5, 0.5])
    assert _outcome(nlp(20), {"g": np.array([0.0, 3.0])}, x, *bounds) == (
        "SOLVER_RET_SUCCESS", True)
    status, ok = _outcome(nlp(300), {"g": np.array([0.0, 3.0])}, x, *bounds)
    assert not ok and "iteration limit (300)" in status
    status, ok = _outcome(nlp(20), {"g": np.array([1e-3, 3.0])}, x, *bounds)
    assert not ok and "constraint off by 1.0e-03" in status
    status, ok = _outcome(nlp(20), {"g": np.zeros(2)}, np.array([0.5, 1.01]), *bounds)
    assert not ok and "off by 1.0e-02" in status


def test_narrow_strokes_and_a_casadi_without_fatrop_go_to_ipopt(monkeypatch, planned):
    from tenaci_opt.optimise import solve

    motions = split_motions(list(planned(REPO / "tasks" / "3-demo-day.toml").program.waypoints))
    stroke = next(m for m in motions if all(p.kind == "segment" for p in m.phases))
    transfer = next(m for m in motions if any(p.kind == "free" for p in m.phases))
    settings = OptimiserSettings()
    assert solve._solvers(stroke, settings) == ("fatrop", "ipopt")
    narrow = replace(settings, tolerance_xy=0.0001)
    assert solve._solvers(stroke, narrow) == ("ipopt",)
    assert solve._solvers(transfer, narrow) == ("fatrop", "ipopt")
    assert solve._solvers(transfer, settings) == ("fatrop", "ipopt")
    assert solve._solvers(transfer, replace(settings, solver="ipopt")) == ("ipopt",)
    monkeypatch.setattr(solve, "has_fatrop", lambda: False)
    assert solve._solvers(transfer, settings) == ("ipopt",)


def below_stops(plan, arm) -> float:
    """The deepest any set-point goes below a stop it leaves or reaches while straight above
    or under it (m; 0 when none)."""
    deepest = 0.0
    for k, stage in enumerate(plan.stages):
        ends = [plan.waypoints[stage.waypoint]]
        if k > 0:
            ends.append(plan.waypoints[plan.stages[k - 1].waypoint])
        tcp = arm.pose(stage.q)[:, :3]
        for stop in (w for w in ends if w.role is Role.STOP):
            above = np.linalg.norm(tcp[:, :2] - stop.pose[:2], axis=1) < SITE_RADIUS
            deepest = max(deepest, float(np.max(stop.z - tcp[above, 2], initial=0.0)))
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
    from tenaci_opt.planners import optimised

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
    report = next(m for m in plan.settings["optimiser"]["motions"]
                  if m["from"] == "cube 1 rotate place" and m["to"] == "cube 2 rotate grip")
    assert report["status"] == "optimised" and report["rounds"] == 2
    assert report["sphere_growth_m"] >= 0.002 and report["min_clearance_m"] >= 0.005 - 1e-6
    assert plan.settings["optimiser"]["fallbacks"] == 0
    # the motion itself verifies clean; the reference's grasps put the fingers in the holder
    # walls (a contact the task planner's stops avoid), so the plan as a whole does not
    k = next(i for i, stage in enumerate(plan.stages)
             if names[stage.waypoint] == "cube 2 rotate grip")
    found = plan.verification.details["clearance"]["collisions"]
    assert not [c for c in found if c["stage"] == k], found
    assert any("holder" in c["object"] and c["body"].startswith("finger") for c in found)


def test_legs_never_dip_below_their_stop(arm, tmp_path):
    """A rotation's level place that went 0.2 mm under its own height before the legs kept
    their stop's height (generated layout 12 of seed 1): the fingers brushed the floor."""
    path = tmp_path / "stack.toml"
    path.write_text(layout_text("stack", [(-0.2, -0.05), (0.175, 0.0), (-0.175, 0.1)],
                                ["down", "back", "front"], [(-0.1, 0.225)], "dips", SCENE))
    planned = plan_task(path, "optimised", arm)
    assert planned.plan.settings["optimiser"]["fallbacks"] == 0
    assert below_stops(planned.plan, arm) < 1e-6
    assert planned.plan.verification.passed, planned.plan.verification.summary
