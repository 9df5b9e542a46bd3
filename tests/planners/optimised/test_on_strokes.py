"""Strokes drawn onto their lines: the chords of an arc rounded at their joints, and a slow
drawing's pen tip on its strokes to a few micrometres."""

from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners.optimised.on_strokes import FILLET_POINTS, FILLETS, filleted
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.robot.collision_bodies import body_frames
from tenaci_opt.servo.tracking import _distance_to_polylines, _strokes, pen_tip_in_link5

from ...conftest import REPO


def distance_to_chords(points, corners):
    return _distance_to_polylines(points[:, :2], [corners[:, :2]])


@pytest.mark.parametrize("turn_degrees", [5.7, 45.0, 90.0])
def test_a_fillet_strays_at_most_its_deviation_and_turns_smoothly(turn_degrees):
    turn = np.radians(turn_degrees)
    corners = np.array([[0.0, 0.0, 0.1], [0.0025, 0.0, 0.1],
                        [0.0025 + 0.0025 * np.cos(turn), 0.0025 * np.sin(turn), 0.1]])
    deviation = 1e-5
    curve = filleted(corners, deviation)
    np.testing.assert_array_equal(curve[[0, -1]], corners[[0, -1]])
    assert np.all(curve[:, 2] == 0.1)
    strays = distance_to_chords(curve, corners)
    # as close to the corner as allowed, no closer (the fillet's own chords cut 0.5% inside)
    assert 0.999 * deviation <= strays.max() <= 1.005 * deviation
    steps = np.diff(curve, axis=0)
    steps = steps[np.linalg.norm(steps, axis=1) > 1e-12]
    headings = np.arctan2(steps[:, 1], steps[:, 0])
    assert np.max(np.abs(np.diff(headings))) <= turn / (FILLET_POINTS - 1) + 1e-9


def test_a_fillet_on_short_chords_takes_at_most_half_of_each():
    corners = np.array([[0.0, 0.0, 0.0], [1e-4, 0.0, 0.0], [1e-4, 1e-4, 0.0]])
    curve = filleted(corners, 1e-3)  # would need 2.4 mm of each chord
    strays = distance_to_chords(curve, corners)
    assert strays.max() < 1e-3
    np.testing.assert_allclose(curve[1], [5e-5, 0.0, 0.0], atol=1e-12)  # half the first


def test_a_slow_drawing_puts_the_pen_on_its_strokes(arm):
    settings = replace(OptimiserSettings(), drawing_pace=0.2, pen_leg_tolerance=1e-5)
    plan = plan_task(REPO / "tasks" / "3-demo-day.toml", OptimisedPlanner(settings), arm).plan
    assert plan.verification.passed, plan.verification.summary
    tip = pen_tip_in_link5(arm, plan)
    q = np.concatenate([s.q for s in plan.stages])
    tips = body_frames(arm, q, 0.0).frames["link5"] @ tip
    inked = tips[:, 2] <= 0.0005
    off = _distance_to_polylines(tips[inked, :2], _strokes(plan))
    # the arc's chords rounded by one of the fillets, the lines exact, the legs within 10 um
    # (the NLP alone keeps its 0.5 mm corridor)
    assert off.max() <= max(FILLETS) + 1e-6
