"""The optimised planner's motions: split at stops, legs at grasps, strokes followed."""

from dataclasses import replace

import casadi as ca
import numpy as np

from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners.optimised.knot_functions import (
    held_expr,
)
from tenaci_opt.planners.optimised.leg_point import leg_point
from tenaci_opt.planners.optimised.motions import split_motions
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.plans.waypoint import Role
from tenaci_opt.program.task_file import load_task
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


def _legs(arm, motion, solution):
    """(stop pose, the TCP's poses along the leg) of each retreat and approach phase."""
    first = 0
    for phase in motion.phases:
        knots = slice(first, first + phase.intervals + 1)
        first += phase.intervals
        if phase.kind in ("retreat", "approach"):
            stop = phase.start_pose if phase.kind == "retreat" else phase.end_pose
            yield stop, arm.pose(solution.knots_q[knots])


def _recording_solves(monkeypatch) -> list:
    """[(motion, solution)] of every solve the optimised planner makes from now on."""
    from tenaci_opt.planners.optimised import planner as optimised

    solved = []
    solve_motion = optimised.solve_motion

    def recording(*args, **kwargs):
        solution = solve_motion(*args, **kwargs)
        solved.append((args[2], solution))
        return solution

    monkeypatch.setattr(optimised, "solve_motion", recording)
    return solved


def _solved_motions(monkeypatch, task, arm):
    """(the plan, [(motion, solution)] of every solve made planning `task`)."""
    solved = _recording_solves(monkeypatch)
    return plan_task(task, "optimised", arm).plan, solved


def test_a_gripper_leg_leans_out_within_its_grasp_site(arm, monkeypatch):
    """On its way up from a grasp (down to a place) the TCP may lean out of the vertical by
    `leg_lean` per metre risen, in x and in y: the arm starts turning without braking first,
    and the square's corner stays inside the verification's grasp site up to its top."""
    settings = OptimiserSettings()
    corner = np.sqrt(2) * (settings.tolerance_xy + settings.leg_lean * SITE_RISE)
    assert settings.rise <= SITE_RISE and corner <= SITE_RADIUS
    plan, solved = _solved_motions(monkeypatch, TASK_2A, arm)
    assert plan.verification.passed, plan.verification.summary
    leaned = 0.0
    for motion, solution in solved:
        for stop, tcp in _legs(arm, motion, solution):
            off = np.abs(tcp[:, :2] - stop[:2]).max(axis=1)
            allowed = settings.tolerance_xy + settings.leg_lean * (tcp[:, 2] - stop[2])
            assert (off <= allowed + 1e-7).all()
            leaned = max(leaned, float((off - settings.tolerance_xy).max()))
    # and the lean is used: some leg leans out by more than half of what it may at its top
    assert leaned > 0.5 * settings.leg_lean * settings.rise


def test_the_legs_of_a_tight_stop_go_straight_up(arm, monkeypatch):
    """A stop the task planner found tight (less than 2 mm of room) is left and reached
    straight up and down, the gripper not turning; the legs of the others still lean. (2a's
    first grasp, marked tight.)"""
    from tenaci_opt.planners.task_problem import task_problem

    settings = OptimiserSettings()
    planner = OptimisedPlanner(settings)
    problem = task_problem(load_task(TASK_2A), planner, arm, settings.sample_period,
                           settings.margin).problem
    grasp = next(i for i, w in enumerate(problem.waypoints) if w.role is Role.STOP and i)
    waypoints = list(problem.waypoints)
    waypoints[grasp] = replace(waypoints[grasp], tight=True)
    solved = _recording_solves(monkeypatch)
    plan = planner.plan(replace(problem, waypoints=tuple(waypoints)))
    assert plan.waypoints[grasp].tight and plan.waypoints[grasp].to_dict()["tight"] is True
    straight = leaning = 0
    for motion, solution in solved:
        at_tight = grasp in (motion.start, motion.end)
        for stop, tcp in _legs(arm, motion, solution):
            off = np.abs(tcp[:, :2] - stop[:2]).max()
            if at_tight:
                straight += 1
                assert off <= settings.tolerance_xy + 1e-7
                assert np.abs(tcp[:, 3] - stop[3]).max() <= 1e-6
            else:
                leaning += off > settings.tolerance_xy + 1e-4
    assert straight >= 2 and leaning
