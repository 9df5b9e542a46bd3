"""The servo model's parameters: each named, with where its value comes from and the range a
real XM430-W350 on this arm may lie in (`RANGES`, what the band samples).

The model (docs/servo-model.md derives it):
- the time-based profile of the goals the servo is sent (`profile`);
- a P-only position loop (I = D = 0, no feed-forward; P = 1280, which the executor writes in
  place of the factory's 800) whose output is a PWM duty, on a position read by a 4096-tick
  encoder;
- a DC motor behind a 353:1 gearbox: its speed falls linearly from the no-load speed at no
  torque to zero at the stall torque, both in proportion to the supply voltage, and follows
  its command with a time constant, within a torque-limited acceleration;
- gear backlash between the motor and the joint, which the encoder on the output shaft sees;
- the load on the joint: gravity on joints 2-4 and the pen's drag on the paper (`loads`).

Goals reach the servos after the bus delay: the packet's bytes at the baud rate plus the
host's latency. Six parameters may differ per joint (`PER_JOINT`): give a list of four. The
ranges in the comments are what `band.RANGES` samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..core.errors import InvalidInputError

BITS_PER_BYTE = 10  # 8 data bits, a start and a stop bit
SYNC_WRITE_HEADER = 14  # bytes: header, id, length, instruction, address, data length, CRC
SYNC_WRITE_PER_SERVO = 5  # id and a 4-byte Goal Position
WRITE_PACKET = 16  # bytes: a Write of the 4-byte Goal Position to one servo
STATUS_PACKET = 11  # bytes: the servo's reply to it
RATED_VOLTAGE = 12.0  # V: the datasheet's no-load speed and stall torque are at 12 V
PWM_FULL_SCALE = 885  # Goal PWM's default limit: 100 % duty
P_GAIN_UNIT = 128  # Position P Gain is in 1/128 PWM per tick of error (e-Manual: KPP / 128)
TICKS_PER_TURN = 4096
TICK = 2 * math.pi / TICKS_PER_TURN  # rad
FACTORY_P_GAIN = 800  # the XM430's Position P Gain as shipped, which the coursework's lab kept
# What the executor writes to every servo: KPP = 10, the stiffest whole KPP at which the band's
# least damped unit (its fastest motor, its slowest time constant) keeps a damping ratio of
# 0.4 (docs/servo-model.md)
JOINT_P_GAIN = 1280
P_GAIN_MAX = 16383  # Position P Gain's range (e-Manual)


def is_p_gain(value) -> bool:
    """Whether `value` is a Position P Gain a servo takes (1 to `P_GAIN_MAX`)."""
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and 0 < value <= P_GAIN_MAX)


def loop_gain(p_gain: float = JOINT_P_GAIN, no_load_speed: float = 4.8) -> float:
    """The position loop's velocity gain (1/s) of Position P Gain `p_gain`: a tick of error
    gives p_gain / 128 PWM units of 885, and the motor runs that share of its no-load speed."""
    return no_load_speed * (p_gain / P_GAIN_UNIT) / PWM_FULL_SCALE / TICK


PER_JOINT = ("position_gain", "velocity_time_constant", "max_velocity", "max_acceleration",
             "stall_torque", "backlash")


@dataclass(frozen=True)
class ServoParams:
    # 1/s. The loop's velocity gain: P = 1280 at 4.8 rad/s no-load (`loop_gain`), 35.4 1/s;
    # 29.3-38.3 from the no-load speeds' and supplies' ranges.
    position_gain: float | tuple[float, ...] = round(loop_gain(), 2)
    # s. Motor and gearbox velocity response; a few tens of ms for a loaded joint (assumed:
    # 0.01-0.04).
    velocity_time_constant: float | tuple[float, ...] = 0.02
    # rad/s. No-load speed at 12 V: 46 rpm (XM430-W350 datasheet), 4.8 rad/s; units differ by
    # about a tenth: 4.3-5.2.
    max_velocity: float | tuple[float, ...] = 4.8
    # rad/s^2. Stall torque against the arm's inertia about the shoulder (0.02 to 0.05 kg m^2
    # with a cube): of the order of 80 rad/s^2 (assumed: 50-120).
    max_acceleration: float | tuple[float, ...] = 80.0
    # N m at 12 V: 4.1 (XM430-W350 datasheet; 3.8 at 11.1 V); units within a tenth: 3.7-4.5.
    stall_torque: float | tuple[float, ...] = 4.1
    # rad. Gear backlash: about 0.25 degrees for X-series gears (ROBOTIS); 0.1-0.35 degrees.
    backlash: float | tuple[float, ...] = 0.0044
    # V. The OpenMANIPULATOR-X's 12 V supply; 11.1 V on a 3-cell battery: 11.1-12.
    supply_voltage: float = 12.0
    # 1 to read positions in whole encoder ticks, as the servo does; 0 for a continuous one.
    quantise: int = 1
    # kg held at the TCP besides the gripper: a cube (25 mm of wood, about 10 g) or the pen in
    # its holder (10-30 g, assumed).
    payload: float = 0.0
    # N. The pen's drag on the paper, against its motion (a felt tip: 0.1 to 0.4 N, assumed).
    pen_drag: float = 0.0
    # s. From a write leaving the host to the goal taking effect, besides the packet's bytes:
    # the USB serial adapter's latency timer (1 ms as ROBOTIS recommends; 16 ms by default)
    # and the servo's processing: 0.5-2 ms with the timer at 1 ms.
    latency: float = 0.001
    # Bd. The bus rate: 1 Mbps is the ROBOTIS default; the lab robots ran at 115200.
    baud_rate: int = 1_000_000
    # s. Integration step of the simulation.
    step: float = 0.001

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in PER_JOINT and isinstance(value, (list, tuple)):
                if len(value) != 4:
                    raise InvalidInputError(f"servo model {f.name} = {list(value)!r}: give one "
                                            "number, or a list of 4 (one per joint)")
                object.__setattr__(self, f.name, tuple(float(v) for v in value))
                for v in value:
                    self._check(f.name, v)
            else:
                self._check(f.name, value)
        if self.step > 0.005:
            raise InvalidInputError(
                f"servo model step = {self.step} s: at most 0.005 s (the motor's time constant "
                "needs a few steps)")
        if self.quantise not in (0, 1):
            raise InvalidInputError(f"servo model quantise = {self.quantise!r}: 0 or 1")

    @staticmethod
    def _check(name: str, value):
        may_be_zero = name in ("latency", "backlash", "quantise", "payload", "pen_drag")
        number = isinstance(value, (int, float)) and not isinstance(value, bool) \
            and math.isfinite(value)
        if not number or value < 0 or (value == 0 and not may_be_zero):
            raise InvalidInputError(
                f"servo model {name} = {value!r}: must be a positive number"
                + (" (or 0)" if may_be_zero else ""))

    def joint_values(self, name: str, joints: int) -> np.ndarray:
        """A per-joint parameter as (joints,) (one value repeated, or the list's first
        `joints`; servos past the fourth, such as the gripper, take the fourth's)."""
        value = getattr(self, name)
        if not isinstance(value, tuple):
            return np.full(joints, float(value))
        return np.array([value[min(j, len(value) - 1)] for j in range(joints)])

    def mean(self, name: str) -> float:
        return float(np.mean(self.joint_values(name, 4)))

    @property
    def voltage_share(self) -> float:
        """The supply against the datasheet's 12 V: speed and stall torque scale with it."""
        return self.supply_voltage / RATED_VOLTAGE

    def stiffness(self, joints: int = 4) -> np.ndarray:
        """N m/rad the P loop resists a steady deflection with: the loop's duty per rad of
        error (gain / no-load speed) times the stall torque."""
        return (self.joint_values("position_gain", joints)
                * self.joint_values("stall_torque", joints)
                / self.joint_values("max_velocity", joints))

    def for_joint(self, joint: int) -> ServoParams:
        """The parameters of one joint's servo (for one servo on its own, as the emulator's)."""
        values: dict[str, Any] = {name: float(self.joint_values(name, joint + 1)[joint])
                                  for name in PER_JOINT}
        return replace(self, **values)

    def write_delay(self) -> float:
        """Seconds from one servo's Write of its goal leaving the host to the servo acting on
        it."""
        return WRITE_PACKET * BITS_PER_BYTE / self.baud_rate + self.latency

    def bus_delay(self, servos: int = 4) -> float:
        """Seconds from writing one SyncWrite of goals to the servos acting on it."""
        packet = SYNC_WRITE_HEADER + SYNC_WRITE_PER_SERVO * servos
        return packet * BITS_PER_BYTE / self.baud_rate + self.latency
