"""Verification catches what it should."""

import math
from dataclasses import replace

import numpy as np
import pytest

from tenaci_opt.planners import PlanningProblem, get_planner
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import build_program, task_scene
from tenaci_opt.verify import verify_plan
from tenaci_opt.world.replay import replay

from ..conftest import REPO

GRIPPER_SIDE = {"link5", "finger_left", "finger_right"}


def task(tmp_path, text):
    path = tmp_path / "task.toml"
    path.write_text(f'scene = "{REPO / "scenes" / "coursework.toml"}"\n' + text)
    return load_task(path)


def plan_of(arm, waypoints, period=0.05, planner="baseline"):
    return get_planner(planner).plan(PlanningProblem(arm, tuple(waypoints), period))


def contacts(verification, stages=None):
    found = verification.report.clearance.collisions
    return {(c.body, c.object) for c in found if stages is None or c.stage in stages}


def stage_ending_at(plan, name):
    index = [w.name for w in plan.waypoints].index(name)
    return [s.waypoint for s in plan.stages].index(index)


def test_rotation_near_the_floor_without_its_bounce_hits_the_floor(tmp_path, arm):
    t = task(tmp_path, 'kind = "rotate"\n[baseline]\navoidance_bounce = false\n'
                       '[[cubes]]\nstart = [0.0, 0.2]\nred = "front"\n')
    program = build_program(t, arm)
    scene = task_scene(t)
    reference = plan_of(arm, program.waypoints)
    # The same rotation straight from the grip to the place, near the floor: no lift, no
    # bounce, no above-finish waypoint.
    skipped = ("lift", "bounce", "above_finish")
    low = [w for w in program.waypoints if w.name.split()[-1] not in skipped]
    no_bounce = plan_of(arm, low)
    k_ref = stage_ending_at(reference, "cube 1 rotate place")
    k_low = stage_ending_at(no_bounce, "cube 1 rotate place")
    hits = contacts(verify_plan(no_bounce, arm, scene), {k_low})
    assert any(obj == "floor" and (body in GRIPPER_SIDE or body.startswith("carried"))
               for body, obj in hits), hits
    reference_hits = contacts(verify_plan(reference, arm, scene), {k_ref - 2, k_ref - 1, k_ref})
    assert not any(obj == "floor" for _, obj in reference_hits), reference_hits


def dragging_task(tmp_path):
    return task(tmp_path, 'kind = "move"\n[baseline]\navoidance_bounce = false\n'
                          '[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'
                          '[[cubes]]\nstart = [0.0, 0.15]\nfinish = [0.0, 0.23]\n')


def dragged(program, time=1.0):
    """Cube 1 carried at grip height straight across cube 2."""
    out = []
    for w in program.waypoints:
        if w.name in ("cube 1 lift", "cube 1 above_finish"):
            w = replace(w, z=0.037, time=time if w.name.endswith("above_finish") else w.time)
        out.append(w)
    return out


def test_carried_cube_dragged_through_another_cube(tmp_path, arm):
    t = dragging_task(tmp_path)
    program = build_program(t, arm)
    v = verify_plan(plan_of(arm, dragged(program)), arm, task_scene(t))
    assert ("carried cube 1", "cube 2") in contacts(v)
    assert not v.passed and "carried cube 1 with" in v.summary or "contacts" in v.summary
    # The program's own plan goes over cube 2, clear of it.
    clean = verify_plan(plan_of(arm, program.waypoints), arm, task_scene(t))
    assert ("carried cube 1", "cube 2") not in contacts(clean)


def test_continuous_check_catches_what_falls_between_samples(tmp_path, arm):
    t = dragging_task(tmp_path)
    program = build_program(t, arm)
    # 0.2 s at a 0.2 s period: the drag has set-points only on either side of cube 2 (every
    # time a multiple of the period, so that each stage ends on its waypoint)
    waypoints = [replace(w, time=0.2 if w.time else 0.0) for w in dragged(program, time=0.2)]
    plan = plan_of(arm, waypoints, period=0.2)
    scene = task_scene(t)
    k = stage_ending_at(plan, "cube 1 above_finish")
    assert plan.stages[k].t.tolist() == [0.0, 0.2]
    discrete = verify_plan(plan, arm, scene, continuous=False)
    continuous = verify_plan(plan, arm, scene)
    assert ("carried cube 1", "cube 2") not in contacts(discrete, {k})
    found = [c for c in continuous.report.clearance.collisions
             if c.stage == k and c.kind == "continuous"]
    assert any(c.body == "carried cube 1" and c.object in ("cube 2", "holder at cube 2 start")
               for c in found), found
    assert all(0.0 < c.time < 0.2 for c in found)


def test_joint_jump(planned, arm):
    result = planned(REPO / "tasks" / "2a-demo-day.toml", "optimised")
    assert result.plan.verification.passed, result.plan.verification.summary
    stages = list(result.plan.stages)
    k = max(range(len(stages)), key=lambda i: stages[i].t.size)
    q = stages[k].q.copy()
    middle = q.shape[0] // 2
    q[middle, 0] += math.pi - 0.2  # a branch flip of joint 1 for one set-point
    stages[k] = replace(stages[k], q=q)
    v = verify_plan(replace(result.plan, stages=tuple(stages)), arm, result.scene)
    jumps = v.report.limits.jumps
    assert not v.passed and jumps.count >= 1 and jumps.stage == k
    spike = max(abs(q[middle, 0] - q[middle - 1, 0]), abs(q[middle + 1, 0] - q[middle, 0]))
    assert jumps.max_rad == pytest.approx(spike, rel=1e-9)
    assert "joint jumps" in v.summary


def test_joint_limit_excess_is_reported(planned, arm):
    result = planned(REPO / "tasks" / "2a-demo-day.toml", "baseline-scaled")
    stages = list(result.plan.stages)
    q = stages[3].q.copy()
    q[:, 2] += arm.limits.upper[2] - q[:, 2].max() + 0.05  # shift joint 3 past its limit
    stages[3] = replace(stages[3], q=q)
    v = verify_plan(replace(result.plan, stages=tuple(stages)), arm, result.scene)
    position = v.report.limits.position
    # 0.05 at the set-points; the dense resample between them can peak a little higher
    assert 0.05 - 1e-9 <= position.excess_rad < 0.052 and position.joint == 3
    assert not v.passed and "past its limit" in v.summary


def test_replayed_world_matches_the_programs(planned, arm):
    result = planned(REPO / "tasks" / "2a-demo-day.toml")
    replayed = replay(result.plan, arm, result.scene)
    contexts, events = replayed.contexts, replayed.events
    assert [e.kind for e in events] == ["grasp", "release"] * 3
    final = {o.name: o for o in contexts[-1].objects}
    for name in ("cube 1", "cube 2", "cube 3"):
        expected = result.program.final.objects[name].position
        np.testing.assert_allclose(final[name].position, expected, atol=0.004)


def test_replayed_stack(tmp_path, arm):
    t = task(tmp_path, 'kind = "stack"\n'
                       '[[cubes]]\nstart = [0.1, 0.15]\nred = "front"\nfinish = [0.0, 0.22]\n'
                       '[[cubes]]\nstart = [-0.1, 0.15]\nred = "down"\n')
    program = build_program(t, arm)
    plan = plan_of(arm, program.waypoints)
    replayed = replay(plan, arm, task_scene(t))
    contexts, events = replayed.contexts, replayed.events
    assert [e.kind for e in events] == ["grasp", "release"] * 2
    final = {o.name: o for o in contexts[-1].objects}
    np.testing.assert_allclose(final["cube 2"].position[:2], final["cube 1"].position[:2],
                               atol=0.004)
    assert final["cube 2"].position[2] - final["cube 1"].position[2] == pytest.approx(0.025)


def test_side_approach_place_of_the_demo_day_stack_lands_off_the_stack(planned, arm):
    """What the reference really did: docs/baseline.md's side approach moves the straight place of
    the demo-day stack 25 mm towards the base and 4 cm up, so the first cube lands beside it."""
    result = planned(REPO / "tasks" / "2c-demo-day.toml")
    contexts = replay(result.plan, arm, result.scene).contexts
    cube1 = {o.name: o for o in contexts[-1].objects}["cube 1"]
    assert abs(cube1.position[0] - 0.15) > 0.0125  # off the finish by more than half a cube


def test_allowed_contacts_are_only_around_grasps(planned, arm):
    result = planned(REPO / "tasks" / "2a-demo-day.toml")
    replayed = replay(result.plan, arm, result.scene)
    contexts, events = replayed.contexts, replayed.events
    grasp = next(e.stage for e in events if e.kind == "grasp")
    assert ("finger_left", "cube 1") in contexts[grasp].touching
    assert ("finger_left", "holder at cube 1 start") in contexts[grasp + 1].touching
    assert not contexts[grasp + 3].touching or all(
        "cube 1" in obj or "holder" in obj for _, obj in contexts[grasp + 3].touching)
    assert contexts[0].touching == frozenset()


def test_the_margin_applies_in_transit_not_at_the_grasps(planned, arm, monkeypatch):
    from tenaci_opt.verify import clearance_check

    result = planned(REPO / "tasks" / "2b-every-face.toml", "optimised")
    plan, scene = result.plan, result.scene
    report = plan.verification.report
    assert report.clearance.margin_m == 0.005 and plan.verification.passed
    # At a grip the wrist passes a neighbouring holder closer than the margin: the task put
    # the cube there. On the way, the margin holds.
    assert report.min_clearance_m < 0.005 <= report.min_clearance_in_transit_m
    stricter = verify_plan(plan, arm, scene, margin=report.min_clearance_in_transit_m + 0.002)
    assert not stricter.passed
    monkeypatch.setattr(clearance_check, "SITE_RADIUS", -1.0)  # no grasp sites
    assert not verify_plan(plan, arm, scene, margin=0.005).passed


def test_a_pen_may_touch_the_paper_but_not_go_into_it(planned, arm):
    result = planned(REPO / "tasks" / "3-demo-day.toml", "optimised")
    plan, scene = result.plan, result.scene
    assert plan.verification.passed, plan.verification.summary
    transit = plan.verification.report.clearance.min_clearance_in_transit
    # the pen on the paper is no transit (the pen may pass near the base on its way)
    assert transit.clearance_m >= 0.005
    assert not (transit.body == "carried pen" and transit.object == "floor")
    # The pen's solid stops 3 mm short of its tip (the tip gives a little on the paper), so
    # it passes 2.5 mm above the board; the drawing 4 mm lower puts the pen into the board.
    k = stage_ending_at(plan, "draw lift off")
    stroke = plan.stages[k]
    poses = arm.pose(stroke.q) - [0.0, 0.0, 0.004, 0.0]
    lowered = np.array([arm.ik_nearest(p, q).q for p, q in zip(poses, stroke.q, strict=True)])
    stages = list(plan.stages)
    stages[k] = replace(stroke, q=lowered)
    v = verify_plan(replace(plan, stages=tuple(stages)), arm, scene, margin=0.005)
    assert ("carried pen", "floor") in contacts(v, {k}), contacts(v)
