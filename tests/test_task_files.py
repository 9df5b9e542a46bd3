"""One test per shipped task file, for both baseline planners."""

import numpy as np
import pytest

from tenaci_opt.planners.optimised import OptimiserReport
from tenaci_opt.plans.derivatives import stage_derivatives
from tenaci_opt.plans.plan_file import load_plan, save_plan

from .conftest import COURSEWORK_TASKS, TASKS


@pytest.mark.parametrize("planner", ["baseline", "baseline-scaled"])
@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.stem)
def test_task_file_plans_and_verifies(planned, path, planner, tmp_path, arm):
    result = planned(path, planner)
    plan = result.plan
    assert plan.planner == planner and plan.stages
    assert plan.waypoints[0].name == "start"
    for stage in plan.stages:
        assert arm.within_limits(stage.q[[0, -1]]).all() or stage.interpolation == "joint"
    v = plan.verification
    assert v.report is not None and v.report.min_clearance_m is not None
    # The gripper events the verification replays match what the program grasped (a
    # calibrate task only visits poses, and grasps nothing).
    grasped = [e.object for e in v.report.clearance.events if e.event == "grasp"]
    assert bool(grasped) == (result.program.task.kind != "calibrate")
    assert all(g in result.program.initial.objects for g in grasped)
    loaded = load_plan(save_plan(plan, tmp_path / "plan.json"))
    assert loaded.verification.passed == v.passed and loaded.verification.report == v.report
    np.testing.assert_array_equal(loaded.stages[-1].q, plan.stages[-1].q)


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.stem)
def test_scaled_baseline_keeps_velocity_and_acceleration(planned, path):
    limits = planned(path, "baseline-scaled").plan.verification.report.limits
    assert limits.velocity.passed and limits.acceleration.passed
    # One of the two is met with equality in every stage: the time is the shortest.
    reference = planned(path, "baseline").plan
    scaled = planned(path, "baseline-scaled").plan
    assert len(scaled.stages) == len(reference.stages)
    v_max, a_max = np.array(scaled.limits.velocity), np.array(scaled.limits.acceleration)
    for a, b in zip(reference.stages, scaled.stages, strict=True):
        np.testing.assert_array_equal(a.q, b.q)
        if np.ptp(b.q, axis=0).max() < 1e-9:
            continue  # a dwell: nothing to scale
        d = stage_derivatives(b)
        peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
        tightest = max((peaks[0] / v_max).max(), (peaks[1] / a_max).max())
        assert tightest == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("path", COURSEWORK_TASKS, ids=lambda p: p.stem)
def test_reference_times_break_the_servo_limits(planned, path):
    """What the reference really did: its hand-tuned times exceed the velocity limit."""
    limits = planned(path, "baseline").plan.verification.report.limits
    assert limits.velocity.ratio > 1.0
    assert not planned(path, "baseline").plan.verification.passed


@pytest.mark.parametrize("path", TASKS, ids=lambda p: p.stem)
def test_task_file_plans_with_the_optimiser(planned, path, arm):
    """Every task file gets an optimised plan that verifies; each motion is optimised within
    every limit and clear by the margin, or falls back to baseline-scaled with its reason."""
    plan = planned(path, "optimised").plan
    assert plan.verification.passed, plan.verification.summary
    report = OptimiserReport.of(plan)
    assert len(report.motions) > 0 and plan.verification.report.clearance.passed
    v_max, a_max, j_max = (np.array(arm.limits.velocity), np.array(arm.limits.acceleration),
                           np.array(arm.limits.jerk))
    for motion in report.motions:
        if motion.status == "fallback":
            assert motion.reason
        elif motion.status == "optimised":
            assert motion.min_clearance_m >= 0.005 - 1e-9
    for stage in plan.stages:
        if stage.interpolation != "optimised":
            continue
        d = stage_derivatives(stage)
        peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
        assert (peaks[0] <= v_max + 1e-9).all() and (peaks[1] <= a_max * (1 + 1e-9)).all()
        assert (d.setpoint_peaks[2] <= j_max * (1 + 1e-6)).all()  # jerk: set-points
        target = plan.waypoints[stage.waypoint]
        assert np.linalg.norm(arm.pose(stage.q[-1])[:3] - target.pose[:3]) < 1e-4
