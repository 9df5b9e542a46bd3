"""Before anything moves: the servos checked (present, the right model, no hardware error
standing) and configured (time-based profile, position modes, the loop's P gain, profile
registers, torque on)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from ...robot.servo_params import JOINT_P_GAIN
from ...servo import ProfileRegisters
from .. import control_table as table
from .errors import ArmRefused, HardwareError
from .servo_bus import ServoBus

JOINT_MODE = 3  # position control
GRIPPER_MODE = 5  # current-based position: the fingers squeeze without stalling hot


def check_servos(bus: ServoBus, ids: Sequence[int], where: str):
    """ArmRefused unless every servo answers, is an XM430-W350 and has no hardware error."""
    for servo_id in ids:
        model = bus.ping(servo_id)
        if model is None:
            raise ArmRefused(f"{bus.name(servo_id)} does not answer a ping at {where} (is it "
                             "powered and wired, and is this its baud rate and id?); nothing "
                             "was moved")
        if model != table.XM430_W350:
            raise ArmRefused(f"{bus.name(servo_id)} is a {table.model_name(model)} (model "
                             f"number {model}); this arm needs an XM430-W350 "
                             f"({table.XM430_W350}); nothing was moved")
    for servo_id in ids:
        try:
            bits = bus.read(servo_id, "hardware_error_status")
        except HardwareError as exc:  # the reply's alert bit says the same
            bits = exc.bits
        if bits:
            raise ArmRefused(f"{bus.name(servo_id)} has a hardware error standing: "
                             f"{table.describe_hardware_error(bits)}; fix the cause and reboot "
                             "the servo (power-cycle the arm); nothing was moved")


def configure_servos(bus: ServoBus, joint_ids: Sequence[int], gripper_id: int,
                     registers: ProfileRegisters, gripper_registers: ProfileRegisters,
                     event: Callable[[str, str], None]):
    """Drive Mode, Operating Mode and Return Delay Time written with torque off only where
    they differ (torque off lets the arm sag), then the P gain the servo model assumes
    (`JOINT_P_GAIN`, stiffer than the factory's), the profile registers, torque on."""
    for servo_id in (*joint_ids, gripper_id):
        drive = bus.read(servo_id, "drive_mode")
        wanted = {"drive_mode": (drive & 0x01) | table.TIME_BASED_PROFILE,  # keep bit 0
                  "operating_mode": GRIPPER_MODE if servo_id == gripper_id else JOINT_MODE,
                  # replies at once (the factory's 500 us each would fill the cycle)
                  "return_delay_time": 0}
        current = {"drive_mode": drive, "operating_mode": bus.read(servo_id, "operating_mode"),
                   "return_delay_time": bus.read(servo_id, "return_delay_time")}
        differing = {name: value for name, value in wanted.items() if current[name] != value}
        if differing:
            if bus.read(servo_id, "torque_enable"):
                event("torque_off", f"torque off on {bus.name(servo_id)} to write "
                                    f"{', '.join(differing)} (EEPROM)")
                bus.write(servo_id, "torque_enable", 0)
            for name, value in differing.items():
                bus.write(servo_id, name, value)
        bus.write(servo_id, "position_p_gain", JOINT_P_GAIN)
        own = gripper_registers if servo_id == gripper_id else registers
        bus.write(servo_id, "profile_acceleration", own.acceleration_ms)
        bus.write(servo_id, "profile_velocity", own.span_ms)
        bus.write(servo_id, "torque_enable", 1)
