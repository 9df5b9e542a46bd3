"""One emulated XM430-W350: its control table in memory and its motion from the servo model.

Goal Position writes re-plan the servo model's profile (`servo.ServoDynamics`) with the
registers the servo holds: the time-based profile when Drive Mode bit 2 is set, otherwise the
velocity-based one, emulated as the trapezoid of its velocity and acceleration. The loop runs
at the Position P Gain the servo holds: the factory's until the executor writes its own. The
present values (position, velocity, Moving) are the model's, refreshed before every read.
"""

from __future__ import annotations

import math

from ...robot.servo_map import CENTER_TICK, TICKS_PER_TURN
from ...servo import ServoDynamics, ServoParams
from ...servo.gripper_motion import CURRENT_UNIT, TORQUE_PER_AMP
from ...servo.profile import MAX_REGISTER, ProfileRegisters
from .. import control_table as table
from ..packets import ERROR_ACCESS, ERROR_DATA_LENGTH, ERROR_DATA_RANGE

RAD_PER_TICK = 2 * math.pi / TICKS_PER_TURN
RAD_S2_PER_ACCELERATION_UNIT = 214.577 * 2 * math.pi / 3600  # 214.577 rev/min^2
_EEPROM_END = 64  # addresses below Torque Enable are EEPROM
CURRENT_LIMIT = 1193  # Present Current's range: the XM430-W350's Current Limit default
P_GAIN_ADDRESS = table.item("position_p_gain").address


def _velocity_based(distance: float, velocity_units: int, acceleration_units: int
                    ) -> ProfileRegisters:
    """The time-based registers of the trapezoid a velocity-based profile would run."""
    v = velocity_units * table.RAD_S_PER_VELOCITY_UNIT
    a = acceleration_units * RAD_S2_PER_ACCELERATION_UNIT
    if v == 0:  # Profile Velocity 0: as fast as the motor goes
        return ProfileRegisters(0, 0)
    if a == 0:
        return ProfileRegisters(min(MAX_REGISTER, round(1000 * distance / v)), 0)
    if distance < v * v / a:  # never reaches v: a triangle
        span = 2 * math.sqrt(distance / a)
        return ProfileRegisters(min(MAX_REGISTER, round(1000 * span)), round(500 * span))
    return ProfileRegisters(min(MAX_REGISTER, round(1000 * (distance / v + v / a))),
                            min(MAX_REGISTER, round(1000 * v / a)))


class EmulatedServo:
    def __init__(self, servo_id: int, t0: float, position_tick: int = CENTER_TICK,
                 params: ServoParams | None = None):
        self.memory = bytearray(table.CONTROL_TABLE_SIZE)
        for entry in table.ITEMS:
            self._store(entry, entry.default)
        self._store(table.item("id"), servo_id)
        self.dynamics = ServoDynamics(t0, [self._angle(position_tick)],
                                      ProfileRegisters(0, 0), params)
        self.dynamics.hold(0)  # torque is off at power-on
        self.dynamics.set_p_gain(self.value("position_p_gain"))
        self.stalled = False
        self._store(table.item("goal_position"), position_tick)
        self.refresh(t0)

    # -- memory --------------------------------------------------------------------------

    @property
    def id(self) -> int:
        return self.memory[7]

    def _store(self, entry: table.Item, value: int):
        self.memory[entry.address:entry.address + entry.size] = int(value).to_bytes(
            entry.size, "little", signed=entry.signed)

    def value(self, name: str) -> int:
        entry = table.item(name)
        return int.from_bytes(self.memory[entry.address:entry.address + entry.size], "little",
                              signed=entry.signed)

    @property
    def torque_on(self) -> bool:
        return self.memory[64] == 1

    @property
    def hardware_error(self) -> int:
        return self.memory[70]

    # -- motion --------------------------------------------------------------------------

    @staticmethod
    def _angle(tick: int) -> float:
        return (tick - CENTER_TICK) * RAD_PER_TICK

    def _registers(self, goal: float) -> ProfileRegisters:
        velocity, acceleration = self.value("profile_velocity"), self.value(
            "profile_acceleration")
        if self.value("drive_mode") & table.TIME_BASED_PROFILE:
            return ProfileRegisters(min(velocity, MAX_REGISTER), min(acceleration, MAX_REGISTER))
        return _velocity_based(abs(goal - self.dynamics.x[0]), velocity, acceleration)

    def _follows_goals(self) -> bool:
        return (self.torque_on and not self.hardware_error and not self.stalled
                and self.value("operating_mode") in table.POSITION_MODES)

    def refresh(self, t: float):
        """Advance the motion to t and update the present values."""
        self.dynamics.advance(t)
        x, v = float(self.dynamics.x[0]), float(self.dynamics.v[0])
        self._store(table.item("present_position"), round(CENTER_TICK + x / RAD_PER_TICK))
        self._store(table.item("present_velocity"), round(v / table.RAD_S_PER_VELOCITY_UNIT))
        current = float(self.dynamics.torque()[0]) / TORQUE_PER_AMP / CURRENT_UNIT
        self._store(table.item("present_current"),
                    max(-CURRENT_LIMIT, min(CURRENT_LIMIT, round(current))))
        profile = self.dynamics.profile
        ongoing = self._follows_goals() and t < profile.t0 + profile.span
        moving = ongoing or abs(v) > self.value("moving_threshold") * table.RAD_S_PER_VELOCITY_UNIT
        self.memory[122] = int(moving)
        in_position = abs(self.value("goal_position") - self.value("present_position")) <= 10
        self.memory[123] = int(in_position) | (int(ongoing) << 1)
        self._store(table.item("position_trajectory"),
                    round(CENTER_TICK + float(self.dynamics.reference()[0]) / RAD_PER_TICK))

    def _torque(self, t: float, on: bool):
        self.memory[64] = int(on)
        if on:  # the servo holds where it is: the goal becomes the present position
            self._store(table.item("goal_position"), self.value("present_position"))
            self.dynamics.profile = self.dynamics.profile.at_rest(t, self.dynamics.x,
                                                                  ProfileRegisters(0, 0))
        self.dynamics.hold(0, not self._follows_goals())

    def read(self, t: float, address: int, length: int) -> tuple[int, bytes]:
        """(error number, data) of a read."""
        if length < 1 or address + length > table.CONTROL_TABLE_SIZE:
            return ERROR_DATA_RANGE, b""
        self.refresh(t)
        return 0, bytes(self.memory[address:address + length])

    def write(self, t: float, address: int, data: bytes) -> int:
        """Write data at address; the error number (0 when written)."""
        if not data:
            return ERROR_DATA_LENGTH
        if address + len(data) > table.CONTROL_TABLE_SIZE:
            return ERROR_DATA_RANGE
        touched = [e for e in table.ITEMS
                   if e.address < address + len(data) and address < e.address + e.size]
        if any(not e.writable for e in touched):
            return ERROR_ACCESS
        if self.torque_on and address < _EEPROM_END:  # EEPROM only with torque off
            return ERROR_ACCESS
        if address <= 64 < address + len(data) and self.hardware_error and data[64 - address]:
            return ERROR_ACCESS  # torque stays off until a reboot
        self.refresh(t)
        before_mode = self.memory[11]
        self.memory[address:address + len(data)] = data
        if self.memory[11] != before_mode:  # a new mode resets both profile registers
            self._store(table.item("profile_acceleration"), 0)
            self._store(table.item("profile_velocity"), 0)
        if address <= 64 < address + len(data):
            self._torque(t, data[64 - address] == 1)
        if address < P_GAIN_ADDRESS + 2 and P_GAIN_ADDRESS < address + len(data):
            self.dynamics.set_p_gain(self.value("position_p_gain"))
        if address < 120 and address + len(data) > 116 and self._follows_goals():
            goal = self._angle(self.value("goal_position"))
            self.dynamics.retarget(t, [goal], self._registers(goal))
        return 0

    # -- faults --------------------------------------------------------------------------

    def raise_hardware_error(self, t: float, bits: int):
        """The servo shuts down: the error bits set, torque off."""
        self.refresh(t)
        self.memory[70] |= bits
        self.memory[64] = 0
        self.dynamics.hold(0)

    def stall(self, t: float):
        """Something blocks the joint: it stops where it is, torque still on."""
        self.refresh(t)
        self.stalled = True
        self.dynamics.hold(0)

    def reboot(self, t: float):
        """Power-cycle: RAM back to its defaults (torque off), the error cleared, the position
        kept."""
        self.refresh(t)
        present = self.value("present_position")
        for entry in table.ITEMS:
            if entry.area == "RAM":
                self._store(entry, entry.default)
        self.stalled = False
        self._store(table.item("goal_position"), present)
        self.dynamics.set_p_gain(self.value("position_p_gain"))
        self.dynamics.hold(0)
        self.refresh(t)
