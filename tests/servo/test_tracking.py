"""Tracking metrics and the drawing trade-off."""

from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.pipeline import plan_task
from tenaci_opt.planners.optimised.motions import ends_stroke
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.plans.trajectory import PlanTrajectory
from tenaci_opt.plans.waypoint import Role
from tenaci_opt.program.params import BaselineParams
from tenaci_opt.robot.collision_bodies import body_frames
from tenaci_opt.servo import simulate
from tenaci_opt.servo.compensation import compensated
from tenaci_opt.servo.loads import plan_loads
from tenaci_opt.servo.model import ServoResponse
from tenaci_opt.servo.streaming import StreamSettings, stream_plan
from tenaci_opt.servo.tracking import (
    INKS,
    _distance_to_polylines,
    _ink,
    _shape_deviation,
    drawing_accuracy,
    pen_tip_in_link5,
    stop_accuracy,
    stroke_accuracy,
)
from tenaci_opt.studies.drawing_tradeoff import (
    TrackingBound,
    TrackingBoundError,
    baseline_point,
    coursework_scale,
    drawing_band,
    drawing_params,
    fastest_within,
    on_band,
    optimised_point,
    simulated_drawing,
)

from ..conftest import REPO

DRAWING = REPO / "tasks" / "3-demo-day.toml"


def ideal(plan) -> ServoResponse:
    """Servos that do exactly what the plan says."""
    trajectory = PlanTrajectory.of(plan)
    t = np.arange(0.0, trajectory.duration, 0.001)
    q = trajectory.state(t)[0]
    return ServoResponse(t, q, np.zeros_like(q), q)


def test_the_optimised_strokes_stay_within_their_tolerance(planned, arm):
    """Densely, not only at the drawing points: 0.5 mm corridor for the TCP, 2 mrad of pitch
    on a 78 mm pen."""
    plan = planned(DRAWING, "optimised").plan
    accuracy = drawing_accuracy(arm, plan, ideal(plan))
    assert accuracy.samples > 100
    assert accuracy.max_mm <= 0.5 + 78 * 0.002 + 0.01


def line_deviation_mm(arm, plan) -> float:
    """The largest distance (mm) of the planned pen tip from the demo-day pattern's lines AB,
    BC, CD while it draws them (away from the arc DE)."""
    lines = np.array([[-0.175, 0.100], [-0.175, 0.200], [-0.125, 0.150], [-0.175, 0.150]])
    drawing = [k for k, s in enumerate(plan.stages)
               if plan.waypoints[s.waypoint].role is Role.PASS_THROUGH]  # corner to corner
    t = np.arange(plan.stage_starts[drawing[0]], plan.stage_ends[drawing[-1]], 0.001)
    q = PlanTrajectory.of(plan).state(t)[0]
    tips = (body_frames(arm, q, 0.0).frames["link5"] @ pen_tip_in_link5(arm, plan))[:, :2]
    off_arc = np.abs(np.linalg.norm(tips - [-0.175, 0.175], axis=1) - 0.025) > 1.5e-3
    distance = _distance_to_polylines(tips, [lines])
    return float(distance[off_arc & (distance < 1e-3)].max()) * 1000


def test_slow_enough_the_lines_between_corners_are_drawn_exactly(planned, arm):
    """Where moving the set-points onto the lines keeps the limits (here at 0.3 of the pace),
    the pen draws the lines between the corners it stops at exactly; at full pace it uses
    its corridor."""
    fast = planned(DRAWING, "optimised").plan
    slow_planner = OptimisedPlanner(replace(OptimiserSettings(), drawing_pace=0.3))
    slow = plan_task(DRAWING, slow_planner, arm).plan
    assert slow.verification.passed, slow.verification.summary
    assert line_deviation_mm(arm, slow) < 0.005
    assert line_deviation_mm(arm, fast) > 0.1


# m: the legs' tolerance, which holds the pen's tip (not the TCP) on its vertical
STRAIGHT = OptimiserSettings().pen_leg_tolerance + 1e-6


def test_between_strokes_the_pen_lifts_straight_up_clear_of_the_paper_and_no_higher(
        planned, arm):
    """The reference lifts the pen 50 mm between strokes and stops up there; the optimiser
    rests on a stroke's last point, lifts the pen 2 mm straight up, and on its way to the next
    stroke takes the tip to the margin above the paper, then lands it straight down there
    without having stopped. The legs hold the tip, not the TCP: the pen tilts about its tip
    on them, more than a stroke's pitch tolerance allows, and the tip still goes straight."""
    plan = planned(REPO / "tasks" / "3-enjoy.toml", "optimised").plan
    assert plan.verification.passed, plan.verification.summary
    settings = OptimiserSettings()
    tip_local = pen_tip_in_link5(arm, plan)
    lifts = [after for before, after in zip(plan.stages, plan.stages[1:], strict=False)
             if ends_stroke(plan.waypoints, before.waypoint)]
    pen_downs = sum(w.name.endswith("pen down") for w in plan.waypoints)
    assert len(lifts) == pen_downs  # after every stroke: to the next one, or the last lift
    tilts = []
    for stage in lifts:
        tip = (body_frames(arm, stage.q, 0.0).frames["link5"] @ tip_local)[:, :3]
        on_leg = np.arange(len(tip)) < np.argmax(tip[:, 2] >= settings.pen_leg)
        tilts.append(np.abs(arm.pose(stage.q[on_leg])[:, 3] - arm.pose(stage.q[0])[3]).max())
        from_start = np.linalg.norm(tip[:, :2] - tip[0, :2], axis=1)
        inking = tip[:, 2] <= INKS
        leaving = np.arange(len(tip)) < np.argmax(~inking)
        assert from_start[leaving].max(initial=0.0) <= STRAIGHT  # up
        if plan.waypoints[stage.waypoint].name.endswith("pen down"):
            to_end = np.linalg.norm(tip[:, :2] - tip[-1, :2], axis=1)
            landing = np.arange(len(tip)) > len(tip) - 1 - np.argmax(~inking[::-1])
            assert to_end[landing].max(initial=0.0) <= STRAIGHT  # down
            travelling = (from_start > 1e-3) & (to_end > 1e-3)  # off the legs
            assert travelling.any() and tip[travelling, 2].min() >= settings.pen_leg
            assert settings.margin <= tip[:, 2].max() < BaselineParams().pen_lift / 2
    assert max(tilts) > 2 * settings.tolerance_pitch


def test_the_modelled_servos_draw_worse_than_the_plan_and_better_when_slower(planned, arm):
    fast, slow = (baseline_point(DRAWING, arm, period=0.05,
                                 scale=coursework_scale(DRAWING, arm, 0.05, seconds))
                  for seconds in (7.0, 27.0))  # as the coursework's bus took them
    assert slow.task_time == pytest.approx(27.0, rel=0.01)
    assert fast.task_time == pytest.approx(7.0, rel=0.05)  # set-points come in whole stages
    assert slow.nominal.shape_rms_mm < fast.nominal.shape_rms_mm / 1.5
    assert slow.nominal.shape_max_mm < fast.nominal.shape_max_mm / 2
    # gravity sags the whole drawing by millimetres, fast or slow
    assert min(fast.nominal.shift_mm, slow.nominal.shift_mm) > 2.0
    plan = planned(DRAWING, "baseline").plan  # the same set-points, followed exactly
    assert drawing_accuracy(arm, plan, ideal(plan)).rms_mm < fast.rms_mm / 10


def test_a_plan_without_drawing_has_no_drawing_accuracy(planned, arm):
    plan = planned(REPO / "tasks" / "2a-demo-day.toml", "optimised").plan
    with pytest.raises(InvalidInputError, match="draws nothing"):
        drawing_accuracy(arm, plan, ideal(plan))


def test_stops_report_deviation_and_settling(planned, arm):
    plan = planned(REPO / "tasks" / "2a-demo-day.toml", "optimised").plan
    streamed = stream_plan(plan, arm.limits)
    stops = stop_accuracy(arm, plan, simulate(streamed.command), streamed.stream_time)
    assert [s.name for s in stops] == [w.name for w in plan.waypoints
                                       if w.role.value == "stop" and w.name != "start"]
    # the stream holds at each grasp and release: the arm gets there, and settles
    assert all(s.deviation_mm < 20 and s.settling_time < 0.3 for s in stops), stops
    perfect = stop_accuracy(arm, plan, ideal(plan))
    assert max(s.deviation_mm for s in perfect) < 0.1


def test_each_stroke_has_its_own_accuracy(planned, arm):
    plan = planned(REPO / "tasks" / "3-enjoy.toml", "optimised").plan
    response = ideal(plan)
    strokes = stroke_accuracy(arm, plan, response)
    ends = [plan.waypoints[s.waypoint] for s in plan.stages]
    assert list(strokes) == [s.name for s, w in zip(plan.stages, ends, strict=True)
                             if w.role is Role.PASS_THROUGH]
    whole = drawing_accuracy(arm, plan, response)
    # the strokes' marks are the drawing's, less what the pen leaves landing and lifting
    assert 0.8 * whole.samples < sum(a.samples for a in strokes.values()) <= whole.samples
    assert max(a.max_mm for a in strokes.values()) <= whole.max_mm


def test_a_stroke_at_its_own_pace_is_slower_and_the_rest_unchanged(planned, arm):
    task = REPO / "tasks" / "3-demo-day.toml"
    default = planned(task, "optimised").plan
    strokes = [s for s in default.stages
               if default.waypoints[s.waypoint].role is Role.PASS_THROUGH]
    assert len(strokes) == 4  # three lines, corner to corner, and the arc
    stroke = strokes[-1]
    slow = OptimisedPlanner(replace(OptimiserSettings(), stroke_paces=((stroke.name, 0.5),)))
    plan = plan_task(task, slow, arm).plan
    assert plan.verification.passed, plan.verification.summary
    later = False
    for a, b in zip(default.stages, plan.stages, strict=True):
        if a.name == stroke.name:
            assert b.duration > 1.5 * a.duration
            later = True
        elif later and default.waypoints[a.waypoint].role is not Role.PASS_THROUGH:
            # solved the same, but starting later its set-points fall elsewhere on the
            # plan's grid, where its retiming (`squeeze`) reads them: 0.4% faster here
            assert b.duration == pytest.approx(a.duration, rel=0.01)
        else:
            assert b.duration == pytest.approx(a.duration, rel=1e-6)


def test_the_fastest_drawing_within_a_bound_keeps_it_slowing_only_what_it_must(arm):
    bound = TrackingBound(0.2, 0.55)  # compensated, at full speed: about 0.28 / 0.72 of shape
    best = fastest_within(DRAWING, arm, bound, rounds=3, compensate=True)
    assert bound.holds(best.band) and best.compensated
    assert "strokes at" in best.setting  # single strokes slowed down, not the whole drawing
    everything_slow = optimised_point(DRAWING, arm, 0.5, corridor_mm=1.0 / 3, compensate=True)
    assert best.task_time < everything_slow.task_time


def test_a_drawing_chosen_on_one_band_is_checked_on_another(arm):
    """`on_band` simulates the point's own plan again: on its own band it gives its own
    numbers, on another band that band's."""
    nominal = drawing_band(samples=1)
    point = optimised_point(DRAWING, arm, 1.0, nominal, compensate=True)
    assert on_band(arm, point, nominal).band == point.band
    other = drawing_band(samples=3, seed=1)
    fresh = on_band(arm, point, other)
    assert len(fresh.band) == 3 and fresh.band[0] == point.band[0]  # the same nominal set
    assert fresh.band[1:] == optimised_point(DRAWING, arm, 1.0, other, compensate=True).band[1:]
    with pytest.raises(InvalidInputError, match="keeps no plan"):
        on_band(arm, replace(point, plan=None), nominal)


def test_a_bound_no_speed_can_meet_is_refused(arm):
    with pytest.raises(InvalidInputError, match="max_mm"):
        TrackingBound(0.5, 0.0)
    with pytest.raises(TrackingBoundError, match="ask for at least"):
        fastest_within(DRAWING, arm, TrackingBound(1e-6, 1.5))  # the usual 0.5 mm corridor


def leg_speeds(arm, plan) -> tuple[np.ndarray, np.ndarray]:
    """m/s of the pen's tip between consecutive set-points on its legs onto the paper and off
    it: below the legs' top, straight above the stroke's start it lands on or end it
    leaves."""
    tip_local = pen_tip_in_link5(arm, plan)
    top = OptimiserSettings().pen_leg
    landing, lifting = [], []
    for stage in plan.stages:
        tip = (body_frames(arm, stage.q, 0.0).frames["link5"] @ tip_local)[:, :3]
        for end, legs in ((tip[-1], landing), (tip[0], lifting)):
            if end[2] > 1e-4:  # this end is not on the paper
                continue
            leg = (np.linalg.norm(tip[:, :2] - end[:2], axis=1) < 1e-4) & (tip[:, 2] < top)
            step = np.linalg.norm(np.diff(tip, axis=0), axis=1) / np.diff(stage.t)
            legs.append(step[leg[1:] & leg[:-1]])
    return np.concatenate(landing), np.concatenate(lifting)


def test_a_pens_legs_onto_and_off_the_paper_keep_to_their_speed(arm):
    """Held to 20 mm/s, the tip lands and lifts no faster, and the plan still verifies; left to
    the joints' bounds, it moves several times faster. A lift speed of its own holds
    the lifts to it and leaves the landings as they were."""
    straight = replace(OptimiserSettings(), pen_leg_tolerance=1e-5)
    held_plan = plan_task(DRAWING, OptimisedPlanner(replace(straight, pen_leg_speed=0.02)),
                          arm).plan
    free_plan = plan_task(DRAWING, OptimisedPlanner(straight), arm).plan
    assert held_plan.verification.passed, held_plan.verification.summary
    held, free = (np.concatenate(leg_speeds(arm, plan)) for plan in (held_plan, free_plan))
    assert held.size > 20 and held.max() <= 0.02 * (1 + 1e-3)
    assert free.max() > 3 * 0.02
    assert held_plan.settings["optimiser"]["fallbacks"] == 0
    lifted_plan = plan_task(DRAWING, OptimisedPlanner(replace(
        straight, pen_leg_speed=0.02, pen_lift_speed=0.04)), arm).plan
    assert lifted_plan.verification.passed, lifted_plan.verification.summary
    landing, lifting = leg_speeds(arm, lifted_plan)
    assert landing.size > 10 and landing.max() <= 0.02 * (1 + 1e-3)
    assert lifting.size > 5 and 0.03 < lifting.max() <= 0.04 * (1 + 1e-3)
    assert lifted_plan.settings["optimiser"]["pen_lift_speed_m_s"] == 0.04
    for bad in (0.0, -0.02, "fast"):
        with pytest.raises(InvalidInputError, match="pen leg speed"):
            OptimiserSettings(pen_leg_speed=bad)
        with pytest.raises(InvalidInputError, match="pen lift speed"):
            OptimiserSettings(pen_lift_speed=bad)


def compensated_shape_mm(arm, plan, params) -> tuple[np.ndarray, np.ndarray]:
    """The times (stream time) and shape errors (mm) of the pen's marks: the servos as
    `params` model them, the goals compensated for the nominal drawing model, as the
    trade-off streams them."""
    band = [drawing_params(), params]
    streamed = stream_plan(plan, arm.limits, StreamSettings.for_servos(band[0]))
    tip_local = pen_tip_in_link5(arm, plan)
    loads = [plan_loads(arm, plan, streamed.stream_time, p, tip_local) for p in band]
    command = compensated(streamed.command,
                          loads[0].at(streamed.command.t + streamed.arrival_lag), band[0])
    response = simulate(command, params, loads=loads[1])
    t, marks, strokes, _ = _ink(arm, plan, response, streamed.stream_time, 0.002)
    shape, _ = _shape_deviation(marks, strokes)
    return t, shape * 1000


def lift_mark_mm(arm, plan, params) -> float:
    """The largest shape error (mm) of the marks the pen leaves as the plan lifts it off the
    paper at the end (`compensated_shape_mm`)."""
    t, shape = compensated_shape_mm(arm, plan, params)
    lift = next(k for k, s in enumerate(plan.stages) if s.name.endswith("lift off"))
    return float(shape[t >= plan.stage_starts[lift]].max())


def test_a_pen_lifting_fast_leaves_the_paper_before_the_arm_springs_back(arm):
    """A set that drags the pen harder than the nominal model (the band's fifth of eight:
    0.39 N against 0.25) springs back when the tip leaves the paper. Lifting at 20 mm/s the
    tip still inks as it does; at 40 mm/s it is out of the ink sooner, and the mark is
    smaller (0.36 mm against 0.37: the executor's stiff loop leaves little spring-back)."""
    hard = drawing_band(samples=8)[4]
    assert hard.pen_drag > 0.35
    slow_strokes = replace(OptimiserSettings(), drawing_pace=0.2, pen_leg_tolerance=1e-5,
                           pen_leg_speed=0.02)
    marks = [lift_mark_mm(arm, plan_task(DRAWING, OptimisedPlanner(
        replace(slow_strokes, pen_lift_speed=speed)), arm).plan, hard) for speed in (None, 0.04)]
    assert marks[1] < marks[0] - 0.01


def landing_tail_mm(arm, plan, params) -> float:
    """The largest shape error (mm) of the marks the pen leaves in the first 0.1 s after the
    plan lands it on the first stroke, the servos trailing the plan
    (`compensated_shape_mm`)."""
    t, shape = compensated_shape_mm(arm, plan, params)
    landing = next(k for k, s in enumerate(plan.stages) if s.name.endswith("pen down"))
    landed = plan.stage_ends[landing]
    return float(shape[(t >= landed) & (t < landed + 0.1)].max())


def test_a_pen_landing_slowly_leaves_no_tail_where_the_servos_lag_unequally(arm):
    """Servos whose joints lag unequally (the band's fourth set: time constants of 12-35 ms)
    bend the pen's path as it lands at the joints' speed, and it marks a tail; at 20 mm/s the
    mark stays at the stroke's start."""
    unequal = drawing_band(samples=4)[3]
    assert np.ptp(unequal.joint_values("velocity_time_constant", 4)) > 0.02
    slow_strokes = replace(OptimiserSettings(), drawing_pace=0.2, pen_leg_tolerance=1e-5)
    tails = [landing_tail_mm(arm, plan_task(DRAWING, OptimisedPlanner(
        replace(slow_strokes, pen_leg_speed=speed)), arm).plan, unequal)
        for speed in (None, 0.02)]
    assert tails[0] > 0.8
    assert tails[1] < 0.25


def test_a_compensation_for_each_sets_own_model_differs_only_where_the_set_does(planned,
                                                                                arm):
    """Compensated for its own parameters, the nominal set draws as the nominal compensation
    has it; a set of other parameters draws otherwise."""
    plan = planned(DRAWING, "optimised").plan
    band = drawing_band(samples=2)
    streamed = stream_plan(plan, arm.limits, StreamSettings.for_servos(band[0]))
    nominal, _ = simulated_drawing(arm, plan, streamed.command, streamed.stream_time, band,
                                   True, streamed.arrival_lag)
    own, _ = simulated_drawing(arm, plan, streamed.command, streamed.stream_time, band, True,
                               streamed.arrival_lag, own_model=True)
    assert own[0] == nominal[0]
    assert own[1].shape_max_mm != nominal[1].shape_max_mm
