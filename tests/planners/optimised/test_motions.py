"""The optimised planner's motions: split at stops, legs at grasps, strokes followed."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners.optimised.knot_functions import (
    GLOBALS,
    held_expr,
)
from tenaci_opt.planners.optimised.leg_point import leg_point
from tenaci_opt.planners.optimised.motions import split_motions
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.plans.waypoint import Role
from tenaci_opt.verify.clearance_check import SITE_RADIUS, SITE_RISE

from ...conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'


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


def test_a_gripper_leg_holds_the_tcp_and_a_pen_leg_the_tip(arm):
    from tenaci_opt.planners.optimised.proxies import gripper_spheres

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
    from tenaci_opt.planners.optimised import planner as optimised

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
    from tenaci_opt.planners.optimised.legs import leg_height
    from tenaci_opt.world.scene import make_cube

    cube = make_cube("cube", 0.1, 0.1, 0.0, "up")  # top at 25 mm
    radius = np.array([0.01])
    over = np.array([[0.1, 0.1, 0.02]])  # bottom at 10 mm, above the cube's footprint
    beside = np.array([[0.1, 0.16, 0.02]])  # 47.5 mm off its side: nothing under it
    assert leg_height(over, radius, [cube], 0.005, 0.005, 0.03) == pytest.approx(0.02)
    assert leg_height(beside, radius, [cube], 0.005, 0.005, 0.03) == 0.005
    assert leg_height(over, radius, [cube], 0.02, 0.005, 0.03) == 0.03  # capped


def test_legs_of_a_motion_move_with_their_heights(planned):
    from tenaci_opt.planners.optimised.motions import with_rises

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

    from tenaci_opt.planners.optimised import solve
    from tenaci_opt.planners.optimised.knot_functions import PhaseAtKnot, path_function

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
