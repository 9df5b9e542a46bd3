import numpy as np
import pytest

from tenaci_opt import Arm, load_robot
from tenaci_opt.core.errors import RobotFileError

from ..conftest import REPO


def write(tmp_path, text):
    path = tmp_path / "robot.toml"
    path.write_text(text)
    return path


def test_shipped_robot_file_loads_to_the_default_arm():
    arm = load_robot(REPO / "robots" / "lab-default.toml")
    assert arm.limits == Arm.default().limits
    assert arm.servos.joint_ids == (11, 12, 13, 14) and arm.gripper.servo_id == 15


def test_overrides_and_presets(tmp_path):
    path = write(
        tmp_path,
        """
name = "lab 3"
[limits]
preset = "urdf"
upper = [3.0, 1.5, 1.4, 1.9]
acceleration = [20, 25, 30, 35]
[servos]
offsets = [0.01, -0.02, 0.0, 0.06]
""",
    )
    arm = load_robot(path)
    assert arm.name == "lab 3"
    assert arm.limits.lower == (-np.pi, -1.5, -1.5, -1.7)
    assert arm.limits.upper == (3.0, 1.5, 1.4, 1.9)
    assert arm.limits.acceleration == (20, 25, 30, 35)
    assert arm.servos.offsets == (0.01, -0.02, 0.0, 0.06)


@pytest.mark.parametrize(
    "text, field, words",
    [
        ("colour = 'red'", "colour", "allowed keys here"),
        ("[limits]\nspeed = 3", "limits.speed", "allowed keys here"),
        (
            "[limits]\nlower = [0, 2.0, 0, 0]\nupper = [1, 1.0, 1, 1]",
            "limits",
            "joint 2: lower limit 2.0 must be below upper limit 1.0",
        ),
        ("[limits]\npreset = 'ros1'", "limits.preset", "allowed: ['measured', 'urdf']"),
        ("[limits]\nvelocity = [1, 2]", "limits.velocity", "list of 4 finite numbers"),
        ("[limits]\njerk = -1", "limits", "jerk bounds must be positive"),
        ("[limits]\nlower = [0, 'a', 0, 0]", "limits.lower", "list of 4 finite numbers"),
        ("[limits]\nacceleration = nan", "limits.acceleration", "finite number"),
        ("[servos]\nids = [11, 11, 13, 14]", "servos", "distinct"),
        ("[servos]\noffsets = [0, 0, 0, 2.0]", "servos", "within +-0.5 rad"),
        ("[gripper]\nid = 12", "gripper.id", "differ from the joint ids"),
        ("limits = 3", "limits", "must be a table"),
        ("name = = 3", None, "not valid TOML"),
        ("[limits]\nvelocity = 1e308", "limits.velocity", "beyond what a joint"),
    ],
)
def test_bad_robot_files_name_file_field_and_rule(tmp_path, text, field, words):
    path = write(tmp_path, text)
    with pytest.raises(RobotFileError) as info:
        load_robot(path)
    message = str(info.value)
    assert str(path) in message
    if field:
        assert f": {field}:" in message
    assert words in message


def test_missing_robot_file(tmp_path):
    with pytest.raises(RobotFileError, match="cannot read the file"):
        load_robot(tmp_path / "absent.toml")


def test_the_servo_model_is_configured_in_the_robot_file(tmp_path):
    from tenaci_opt.robot.robot_file import load_servo_model
    from tenaci_opt.servo import ServoParams

    shipped = load_servo_model(REPO / "robots" / "lab-default.toml")
    assert shipped.baud_rate == 115_200 and shipped.position_gain == 35.4  # P = 1280
    assert shipped.stall_torque == 4.1 and shipped.backlash == 0.0044
    path = tmp_path / "robot.toml"
    path.write_text("[servo_model]\nposition_gain = 40.0\n")
    assert load_servo_model(path) == ServoParams(position_gain=40.0)
    path.write_text("[servo_model]\nposition_gian = 40.0\n")
    with pytest.raises(RobotFileError, match="position_gian"):
        load_servo_model(path)
    path.write_text("[servo_model]\nlatency = -0.001\n")
    with pytest.raises(RobotFileError, match="servo_model.*latency"):
        load_servo_model(path)


def test_a_servo_model_past_what_a_servo_could_be_is_refused(tmp_path):
    from tenaci_opt.robot.robot_file import load_servo_model

    path = write(tmp_path, "[servo_model]\nposition_gain = 1e308\n")
    with pytest.raises(RobotFileError, match=r"servo_model.position_gain: .*at most 10000"):
        load_servo_model(path)
