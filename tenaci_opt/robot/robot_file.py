"""Robot files: one physical arm's limits, servo ids and calibration, in TOML.

```toml
name = "lab-robot-3"
[limits]
preset = "measured"          # or "urdf": the position limits to start from
lower = [-3.19, -2.09, -2.07, -2.0]   # optional overrides (rad)
upper = [3.19, 1.92, 1.54, 2.15]
velocity = 4.8               # rad/s: one number for every joint, or a list of 4
acceleration = 30.0          # rad/s^2
jerk = 600.0                 # rad/s^3
[servos]
ids = [11, 12, 13, 14]
offsets = [0.0, 0.0, 0.0, 0.0]        # rad, calibration of this robot
[gripper]
id = 15
[servo_model]                # the servo model's parameters (`tenaci_opt.robot.servo_params`)
position_gain = 35.4         # 1/s, and velocity_time_constant, max_velocity, ...
backlash = [0.0044, 0.0044, 0.0044, 0.0044]   # rad: one number, or one per joint
```
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

from ..core.errors import InvalidInputError, RobotFileError
from ..core.toml_fields import TomlTable
from .arm import Arm
from .gripper import Gripper
from .limits import (
    DEFAULT_ACCELERATION,
    DEFAULT_JERK,
    DEFAULT_VELOCITY,
    POSITION_PRESETS,
    JointLimits,
)
from .servo_map import ServoMap
from .servo_params import PER_JOINT, ServoParams

# Far beyond what the arm's XM430 servos do (4.8 rad/s no-load): a value past these is a typo.
_MOST_LIMITS = {"velocity": 20.0, "acceleration": 2000.0, "jerk": 1e5}
_MOST_SERVO = {"position_gain": 1e4, "velocity_time_constant": 10.0, "max_velocity": 50.0,
               "max_acceleration": 1e5, "latency": 1.0, "step": 0.1, "stall_torque": 50.0,
               "backlash": 0.1, "supply_voltage": 16.0, "payload": 1.0, "pen_drag": 10.0}


def load_robot(path: str | Path) -> Arm:
    """Read and validate a robot file; every error names the file and the field."""
    root = TomlTable.load(path, RobotFileError)
    root.only("name", "limits", "servos", "gripper", "servo_model")
    name = root.string("name", default="openmanipulator-x")

    limits_table = root.table("limits") or TomlTable({}, root.path, "limits", RobotFileError)
    limits_table.only("preset", "lower", "upper", "velocity", "acceleration", "jerk")
    preset = limits_table.string("preset", default="measured", choices=tuple(POSITION_PRESETS))
    lower, upper = POSITION_PRESETS[preset]
    try:
        limits = JointLimits(
            lower=limits_table.vector("lower", 4, default=list(lower)),
            upper=limits_table.vector("upper", 4, default=list(upper)),
            velocity=limits_table.number_or_vector("velocity", 4, DEFAULT_VELOCITY),
            acceleration=limits_table.number_or_vector("acceleration", 4, DEFAULT_ACCELERATION),
            jerk=limits_table.number_or_vector("jerk", 4, DEFAULT_JERK),
        )
    except InvalidInputError as exc:
        raise RobotFileError(root.path, "limits", str(exc)) from None
    for key, most in _MOST_LIMITS.items():
        if max(getattr(limits, key)) > most:
            limits_table.fail(key, f"{list(getattr(limits, key))} is beyond what a joint of this "
                                   f"arm could do (at most {most:g})")

    servos_table = root.table("servos") or TomlTable({}, root.path, "servos", RobotFileError)
    servos_table.only("ids", "offsets")
    try:
        servos = ServoMap(
            joint_ids=servos_table.integers("ids", 4, default=[11, 12, 13, 14]),
            offsets=servos_table.vector("offsets", 4, default=[0.0] * 4),
        )
    except InvalidInputError as exc:
        raise RobotFileError(root.path, "servos", str(exc)) from None

    gripper_table = root.table("gripper") or TomlTable({}, root.path, "gripper", RobotFileError)
    gripper_table.only("id")
    gripper_id = gripper_table.integer("id", default=15)
    if gripper_id in servos.joint_ids or not 0 <= gripper_id <= 252:
        gripper_table.fail("id", f"{gripper_id} must be in 0..252 and differ from the joint ids")
    return Arm(limits=limits, servos=servos, gripper=Gripper(servo_id=gripper_id), name=name)


def load_servo_model(path: str | Path) -> ServoParams:
    """The [servo_model] table of a robot file (the defaults where it is silent)."""
    root = TomlTable.load(path, RobotFileError)
    table = root.table("servo_model") or TomlTable({}, root.path, "servo_model",
                                                      RobotFileError)
    names = [f.name for f in fields(ServoParams)]
    table.only(*names)
    values: dict[str, Any] = {}
    for name in names:
        if not table.has(name):
            continue
        if name in ("baud_rate", "quantise"):
            values[name] = table.integer(name, 0)
        elif name in PER_JOINT and isinstance(table.data.get(name), list):
            values[name] = table.vector(name, 4)
            if max(values[name]) > _MOST_SERVO[name]:
                table.fail(name, f"values {list(values[name])} past {_MOST_SERVO[name]}")
        else:
            values[name] = table.number(name, required=True, high=_MOST_SERVO.get(name))
    try:
        return ServoParams(**values)
    except InvalidInputError as exc:
        raise RobotFileError(root.path, "servo_model", str(exc)) from None
