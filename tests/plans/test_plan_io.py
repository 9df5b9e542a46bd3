import json

import numpy as np
import pytest

from tenaci_opt.core.errors import InvalidInputError, PlanFileError
from tenaci_opt.plans.plan import Plan, Stage, Verification
from tenaci_opt.plans.plan_file import PLAN_SCHEMA, load_plan, save_plan
from tenaci_opt.plans.waypoint import Role, Waypoint
from tenaci_opt.robot.limits import JointLimits

from ..conftest import REPO


@pytest.fixture
def plan():
    waypoints = (
        Waypoint(0.0, 0.274, 0.2048, 0.0, gripper=0.007, name="start"),
        Waypoint(0.1, 0.15, 0.07, -1.5, gripper=0.007, time=0.3, name="above", role=Role.VIA),
        Waypoint(0.1, 0.15, 0.04, -1.5, gripper=0.007, time=0.3, name="grip", tight=True),
    )
    stage = Stage(
        t=[0.0, 0.05, 0.1], q=np.arange(12.0).reshape(3, 4) / 10, gripper=0.007, name="above"
    )
    return Plan(
        planner="baseline",
        limits=JointLimits.preset("measured"),
        waypoints=waypoints,
        stages=(stage,),
        verification=Verification(passed=False, summary="not verified"),
        settings={"period": 0.05},
    )


def test_round_trip(tmp_path, plan):
    path = save_plan(plan, tmp_path / "plan.json")
    loaded = load_plan(path)
    assert loaded.planner == "baseline"
    assert loaded.limits == plan.limits
    assert loaded.waypoints == plan.waypoints
    np.testing.assert_array_equal(loaded.stages[0].q, plan.stages[0].q)
    np.testing.assert_array_equal(loaded.stages[0].t, plan.stages[0].t)
    assert [s.waypoint for s in loaded.stages] == [s.waypoint for s in plan.stages]
    assert loaded.verification == plan.verification and loaded.verification.report is None
    assert loaded.settings == {"period": 0.05}


def test_json_follows_the_documented_contract(tmp_path, plan):
    data = json.loads(save_plan(plan, tmp_path / "plan.json").read_text())
    assert data["schema"] == PLAN_SCHEMA and data["planner"] == "baseline"
    assert set(data["limits"]) == {"lower", "upper", "velocity", "acceleration", "jerk"}
    assert set(data["waypoints"][0]) >= {
        "x",
        "y",
        "z",
        "pitch",
        "gripper",
        "group_to_previous",
        "time",
        "name",
        "role",
    }
    assert data["waypoints"][1]["role"] == "via"
    # "tight" is written only where it is true
    assert "tight" not in data["waypoints"][0] and data["waypoints"][2]["tight"] is True
    stage = data["stages"][0]
    assert stage["t"] == [0.0, 0.05, 0.1] and len(stage["q"][0]) == 4 and "gripper" in stage
    assert data["verification"] == {"passed": False, "summary": "not verified"}


def test_write_is_atomic_and_leaves_no_temporary(tmp_path, plan):
    target = tmp_path / "plan.json"
    target.write_text("old")
    save_plan(plan, target)
    assert [p.name for p in tmp_path.iterdir()] == ["plan.json"]


def test_other_schema_version(tmp_path, plan):
    path = save_plan(plan, tmp_path / "plan.json")
    data = json.loads(path.read_text())
    data["schema"] = 99
    path.write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match="version 99 is not supported; this tenaci-opt reads 1"):
        load_plan(path)


@pytest.mark.parametrize(
    "content, words",
    [
        ('{"schema": 1, "plann', "not valid JSON"),
        ('{"hello": "world"}', "not a tenaci-opt plan"),
        ("[1, 2]", "not a tenaci-opt plan"),
    ],
)
def test_foreign_or_damaged_files(tmp_path, content, words):
    path = tmp_path / "plan.json"
    path.write_text(content)
    with pytest.raises(PlanFileError, match=words):
        load_plan(path)


def test_damaged_stage_names_the_field(tmp_path, plan):
    path = save_plan(plan, tmp_path / "plan.json")
    data = json.loads(path.read_text())
    data["stages"][0]["q"][1] = [0.0, 0.0]
    path.write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match="stages\\[0\\]: invalid"):
        load_plan(path)


def test_a_waypoint_s_tight_must_be_true_or_false():
    with pytest.raises(InvalidInputError, match="tight must be true or false, got 'yes'"):
        Waypoint(0.1, 0.15, 0.04, -1.5, gripper=0.007, name="grip", tight="yes")


def test_stage_validation():
    with pytest.raises(ValueError, match="increase strictly"):
        Stage(t=[0.0, 0.0], q=np.zeros((2, 4)), gripper=0.0)
    with pytest.raises(ValueError, match="shape \\(2, 4\\)"):
        Stage(t=[0.0, 0.1], q=np.zeros((3, 4)), gripper=0.0)


def test_entities_are_frozen(plan):
    with pytest.raises(AttributeError):
        plan.planner = "other"
    with pytest.raises(ValueError):
        plan.stages[0].q[0, 0] = 1.0  # read-only array
    with pytest.raises(ValueError, match="unknown role 'bounce'"):
        Waypoint(0, 0, 0, 0, gripper=0, role="bounce")
    with pytest.raises(ValueError, match="time must be >= 0"):
        Waypoint(0, 0, 0, 0, gripper=0, time=-1)
    with pytest.raises(ValueError, match="x must be finite"):
        Waypoint(float("nan"), 0, 0, 0, gripper=0)


def test_written_file_is_readable_by_others_like_a_plain_file(tmp_path, plan):
    import os

    umask = os.umask(0o022)
    try:
        path = save_plan(plan, tmp_path / "plan.json")
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_a_stage_waypoint_outside_the_waypoints_is_refused(tmp_path, plan):
    path = save_plan(plan, tmp_path / "plan.json")
    data = json.loads(path.read_text())
    data["stages"][0]["waypoint"] = len(data["waypoints"])
    path.write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match=r"stages\[0\]\.waypoint"):
        load_plan(path)


def test_a_damaged_verification_report_names_the_file_and_the_field(tmp_path, planned):
    verified = planned(REPO / "tasks" / "2a-demo-day.toml", "baseline").plan
    data = json.loads(save_plan(verified, tmp_path / "plan.json").read_text())
    assert load_plan(tmp_path / "plan.json").verification.report == verified.verification.report
    del data["verification"]["clearance"]["min_clearance"]
    (tmp_path / "damaged.json").write_text(json.dumps(data))
    with pytest.raises(PlanFileError, match=r"damaged.json.*verification.*min_clearance"):
        load_plan(tmp_path / "damaged.json")
