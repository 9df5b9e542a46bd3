"""The XM430-W350's control table (Protocol 2.0), as the e-Manual lists it: address, size,
area, access and factory default of each item the executor and the emulator use.

EEPROM items keep their value through power cycles and can be written only with torque off;
RAM items are lost at power-off. Addresses and defaults are the e-Manual's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

XM430_W350 = 1020  # Model Number
MODEL_NAMES = {1020: "XM430-W350", 1030: "XM430-W210", 1060: "XL430-W250", 1120: "XM540-W270",
               1000: "XH430-W350", 1200: "XL330-M288", 1190: "XL330-M077"}
CONTROL_TABLE_SIZE = 147

# Baud Rate (8): register value -> bit rate
BAUD_RATES = {0: 9600, 1: 57600, 2: 115200, 3: 1_000_000, 4: 2_000_000, 5: 3_000_000,
              6: 4_000_000, 7: 4_500_000}

# Hardware Error Status (70): bit -> what it means
HARDWARE_ERROR_BITS = {0: "input voltage", 2: "overheating", 3: "motor encoder",
                       4: "electrical shock", 5: "overload"}

# Operating Mode (11) values that follow Goal Position
POSITION_MODES = {3: "position", 4: "extended position", 5: "current-based position"}
TIME_BASED_PROFILE = 0x04  # Drive Mode bit 2

Area = Literal["EEPROM", "RAM"]


@dataclass(frozen=True)
class Item:
    name: str
    address: int
    size: int  # bytes, little-endian
    area: Area
    writable: bool = True
    default: int = 0
    signed: bool = False


ITEMS = (
    Item("model_number", 0, 2, "EEPROM", False, XM430_W350),
    Item("model_information", 2, 4, "EEPROM", False),
    Item("firmware_version", 6, 1, "EEPROM", False, 48),
    Item("id", 7, 1, "EEPROM", True, 1),
    Item("baud_rate", 8, 1, "EEPROM", True, 1),
    Item("return_delay_time", 9, 1, "EEPROM", True, 250),  # x 2 us
    Item("drive_mode", 10, 1, "EEPROM"),
    Item("operating_mode", 11, 1, "EEPROM", True, 3),
    Item("secondary_id", 12, 1, "EEPROM", True, 255),
    Item("protocol_type", 13, 1, "EEPROM", True, 2),
    Item("homing_offset", 20, 4, "EEPROM", True, 0, True),
    Item("moving_threshold", 24, 4, "EEPROM", True, 10),  # x 0.229 rpm
    Item("temperature_limit", 31, 1, "EEPROM", True, 80),
    Item("max_voltage_limit", 32, 2, "EEPROM", True, 160),
    Item("min_voltage_limit", 34, 2, "EEPROM", True, 95),
    Item("pwm_limit", 36, 2, "EEPROM", True, 885),
    Item("current_limit", 38, 2, "EEPROM", True, 1193),
    Item("velocity_limit", 44, 4, "EEPROM", True, 200),
    Item("max_position_limit", 48, 4, "EEPROM", True, 4095),
    Item("min_position_limit", 52, 4, "EEPROM", True, 0),
    Item("shutdown", 63, 1, "EEPROM", True, 52),
    Item("torque_enable", 64, 1, "RAM"),
    Item("led", 65, 1, "RAM"),
    Item("status_return_level", 68, 1, "RAM", True, 2),
    Item("registered_instruction", 69, 1, "RAM", False),
    Item("hardware_error_status", 70, 1, "RAM", False),
    Item("velocity_i_gain", 76, 2, "RAM", True, 1920),
    Item("velocity_p_gain", 78, 2, "RAM", True, 100),
    Item("position_d_gain", 80, 2, "RAM"),
    Item("position_i_gain", 82, 2, "RAM"),
    Item("position_p_gain", 84, 2, "RAM", True, 800),
    Item("feedforward_2nd_gain", 88, 2, "RAM"),
    Item("feedforward_1st_gain", 90, 2, "RAM"),
    Item("bus_watchdog", 98, 1, "RAM"),
    Item("goal_pwm", 100, 2, "RAM", True, 885, True),
    Item("goal_current", 102, 2, "RAM", True, 1193, True),
    Item("goal_velocity", 104, 4, "RAM", True, 0, True),
    Item("profile_acceleration", 108, 4, "RAM"),
    Item("profile_velocity", 112, 4, "RAM"),
    Item("goal_position", 116, 4, "RAM", True, 0, True),
    Item("realtime_tick", 120, 2, "RAM", False),
    Item("moving", 122, 1, "RAM", False),
    Item("moving_status", 123, 1, "RAM", False),
    Item("present_pwm", 124, 2, "RAM", False, 0, True),
    Item("present_current", 126, 2, "RAM", False, 0, True),
    Item("present_velocity", 128, 4, "RAM", False, 0, True),  # x 0.229 rpm
    Item("present_position", 132, 4, "RAM", False, 0, True),
    Item("velocity_trajectory", 136, 4, "RAM", False, 0, True),
    Item("position_trajectory", 140, 4, "RAM", False, 0, True),
    Item("present_input_voltage", 144, 2, "RAM", False, 120),  # x 0.1 V
    Item("present_temperature", 146, 1, "RAM", False, 30),  # deg C
)

BY_NAME = {item.name: item for item in ITEMS}
RPM_PER_UNIT = 0.229  # Present Velocity, Velocity Limit, Moving Threshold
RAD_S_PER_VELOCITY_UNIT = RPM_PER_UNIT * 2 * math.pi / 60


def item(name: str) -> Item:
    return BY_NAME[name]


def describe_hardware_error(bits: int) -> str:
    """'overload, overheating' for a Hardware Error Status value."""
    names = [name for bit, name in HARDWARE_ERROR_BITS.items() if bits & (1 << bit)]
    return ", ".join(names) if names else f"unknown bits 0x{bits:02x}"


def model_name(number: int) -> str:
    return MODEL_NAMES.get(number, f"unknown model {number}")
