"""The gripper: openings in metres, named states, and the mapping to servo ticks.

Plans speak in metres: the ROBOTIS finger joint, -0.010 (closed) .. 0.019 (open) per finger;
the jaw gap is about 2 * (0.021 + opening). The servo (id 15) is driven in ticks; ROBOTIS maps
servo -1.52 rad to +0.019 m and +0.92 rad to -0.010 m, linearly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np

from ..core.errors import InvalidInputError
from .servo_map import CENTER_TICK, TICKS_PER_TURN

FINGER_CLOSED_M = -0.010
FINGER_OPEN_M = 0.019
_SERVO_AT_OPEN_RAD = -1.52
_SERVO_AT_CLOSED_RAD = 0.92
JAW_HALF_WIDTH_M = 0.021

# The ticks the reference team commanded; the named states are these, converted to metres.
REFERENCE_TICKS = {"open": 1700, "hold_cube": 2600, "hold_pen": 2350, "closed": 2647}


Angle = TypeVar("Angle", float, np.ndarray)  # one angle, or an array of them


def opening_from_servo_angle(angle: Angle) -> Angle:
    slope = (FINGER_CLOSED_M - FINGER_OPEN_M) / (_SERVO_AT_CLOSED_RAD - _SERVO_AT_OPEN_RAD)
    return FINGER_OPEN_M + (angle - _SERVO_AT_OPEN_RAD) * slope


def servo_angle_from_opening(opening: float) -> float:
    slope = (_SERVO_AT_CLOSED_RAD - _SERVO_AT_OPEN_RAD) / (FINGER_CLOSED_M - FINGER_OPEN_M)
    return _SERVO_AT_OPEN_RAD + (opening - FINGER_OPEN_M) * slope


def _ticks_to_angle(ticks: float) -> float:
    return (ticks - CENTER_TICK) * 2 * math.pi / TICKS_PER_TURN


def _reference_states() -> dict[str, float]:
    return {
        name: round(opening_from_servo_angle(_ticks_to_angle(t)), 6)
        for name, t in REFERENCE_TICKS.items()
    }


@dataclass(frozen=True)
class Gripper:
    """Servo id and named openings (metres per finger)."""

    servo_id: int = 15
    states: dict[str, float] = field(default_factory=_reference_states)

    def __post_init__(self):
        for name, value in self.states.items():
            if not FINGER_CLOSED_M <= value <= FINGER_OPEN_M:
                raise InvalidInputError(
                    f"gripper state {name!r} = {value} m is outside the finger range "
                    f"{FINGER_CLOSED_M}..{FINGER_OPEN_M} m"
                )

    def __hash__(self):
        return hash((self.servo_id, tuple(sorted(self.states.items()))))

    def opening(self, command: float | str) -> float:
        """A command (a state name or metres) as metres per finger, validated."""
        if isinstance(command, str):
            if command not in self.states:
                raise InvalidInputError(
                    f"unknown gripper state {command!r}; allowed: {sorted(self.states)} "
                    f"or an opening in metres {FINGER_CLOSED_M}..{FINGER_OPEN_M}"
                )
            return self.states[command]
        value = float(command)
        if not (math.isfinite(value) and FINGER_CLOSED_M <= value <= FINGER_OPEN_M):
            raise InvalidInputError(
                f"gripper opening {command!r} m is outside {FINGER_CLOSED_M}..{FINGER_OPEN_M} m"
            )
        return value

    def ticks(self, opening: float) -> int:
        """Goal Position ticks of the gripper servo for an opening in metres."""
        angle = servo_angle_from_opening(self.opening(opening))
        return int(round(CENTER_TICK + angle * TICKS_PER_TURN / (2 * math.pi)))

    @staticmethod
    def opening_of_ticks(ticks: float) -> float:
        """The opening (m per finger) at Present Position `ticks` of the gripper servo."""
        return opening_from_servo_angle(_ticks_to_angle(ticks))

    @staticmethod
    def jaw_gap(opening: float) -> float:
        """Distance between the finger pads (m)."""
        return 2 * (JAW_HALF_WIDTH_M + opening)
