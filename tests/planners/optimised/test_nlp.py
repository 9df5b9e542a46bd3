"""The optimiser's NLP: its gradients, its collision proxies and its limits between knots."""

from dataclasses import replace

import casadi as ca
import numpy as np
import pytest

from tenaci_opt.core.shapes import Primitive, translation
from tenaci_opt.planners import PlanningProblem
from tenaci_opt.planners.optimised.knot_functions import (
    CONTROL_UNITS,
    GLOBALS,
    STATE_UNITS,
    box_distance_expr,
    dynamics_function,
    held_expr,
    link5_expr,
    tcp_expr,
)
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.transcription import POSITION_INSET
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import build_program, task_scene
from tenaci_opt.robot.collision_bodies import body_frames
from tenaci_opt.verify import verify_plan

from ...conftest import REPO

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'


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


def test_near_a_stop_a_pair_needs_no_more_clearance_than_the_stop_has():
    from tenaci_opt.planners.optimised.proxies import RELIEVED, Boxes, Spheres, near_pairs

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
    from tenaci_opt.planners.optimised.proxies import RELIEVED, Boxes, Spheres, near_pairs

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
    from tenaci_opt.planners.optimised.proxies import RELIEVED, Spheres, floor_relief, floor_rows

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
    from tenaci_opt.planners.optimised.proxies import RELIEVED, floor_rows, solid_relief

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
    from tenaci_opt.planners.optimised.between_knots import cubics_leave_limits, near_limits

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
    from tenaci_opt.planners.optimised import solve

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
    from tenaci_opt.planners.optimised.proxies import _covering_spheres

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
    from ...conftest import DATA

    t = load_task(DATA / "stack-near-joint-limit.toml")  # the reference program's stops
    scene, planner = task_scene(t), OptimisedPlanner()
    plan = planner.plan(PlanningProblem(arm, build_program(t, arm).waypoints,
                                        planner.default_period, scene=scene))
    plan = replace(plan, verification=verify_plan(plan, arm, scene, margin=planner.default_margin))
    position = plan.verification.report.limits.position
    assert position.passed and position.excess_rad == 0.0
    ends = [stage.q[-1] for stage in plan.stages]
    assert max(q[2] for q in ends) > arm.limits.upper[2] - POSITION_INSET  # within the inset
