"""Joint position, velocity, acceleration and jerk bounds of the four arm joints.

Defaults (per joint, rad, rad/s, rad/s^2, rad/s^3):

- Position: the limits the reference team measured on the physical robot (``measured``);
  the ROBOTIS ROS 2 URDF limits are the named alternative ``urdf``.
- Velocity 4.8 rad/s: the URDF value, the XM430-W350-T's 46 rpm no-load speed at 12 V.
- Acceleration 30 rad/s^2. The XM430-W350 stalls at 4.1 N*m; holding the outstretched arm
  against gravity takes about 0.9 N*m at joint 2 and the links beyond it have an inertia of
  roughly 0.025 kg*m^2 about that axis (0.4 kg at 0.15-0.3 m), plus the reflected rotor
  inertia through the 353.5:1 gearbox. Keeping half the stall torque as reserve for the
  position loop and a carried cube leaves about 1 N*m, i.e. 30-40 rad/s^2: 30 is the
  conservative end, and the same for every joint so that plans are easy to compare.
- Jerk 600 rad/s^3: acceleration builds up to its limit in 50 ms, the acceleration time the
  reference team used in the servos' time-based profile and several periods of the servos'
  position loop, so commanded accelerations are ramps the servo can follow instead of steps
  that excite the flexible plastic links.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..core.errors import InvalidInputError

N_JOINTS = 4

LimitPreset = Literal["measured", "urdf"]

POSITION_PRESETS: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "measured": (
        (-math.pi - 0.05, -2.09, -2.07, -2.00),
        (math.pi + 0.05, 1.92, 1.54, 2.15),
    ),
    "urdf": (
        (-math.pi, -1.5, -1.5, -1.7),
        (math.pi, 1.5, 1.4, 1.97),
    ),
}

DEFAULT_VELOCITY = 4.8
DEFAULT_ACCELERATION = 30.0
DEFAULT_JERK = 600.0


def _vector(value, name: str) -> tuple[float, ...]:
    """A scalar (same for every joint) or a 4-list, as a tuple of finite floats."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{name} must be numeric, got {value!r}") from exc
    if array.ndim == 0:
        array = np.full(N_JOINTS, float(array))
    if array.shape != (N_JOINTS,):
        raise InvalidInputError(
            f"{name} must be a number or a list of {N_JOINTS} numbers, got {value!r}"
        )
    if not np.all(np.isfinite(array)):
        raise InvalidInputError(f"{name} must be finite, got {array.tolist()}")
    return tuple(float(v) for v in array)


@dataclass(frozen=True)
class JointLimits:
    """Bounds for joints 1-4, each a 4-tuple. Validated on construction."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...] = (DEFAULT_VELOCITY,) * N_JOINTS
    acceleration: tuple[float, ...] = (DEFAULT_ACCELERATION,) * N_JOINTS
    jerk: tuple[float, ...] = (DEFAULT_JERK,) * N_JOINTS

    def __post_init__(self):
        for name in ("lower", "upper", "velocity", "acceleration", "jerk"):
            object.__setattr__(self, name, _vector(getattr(self, name), name))
        for j, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            if lo >= hi:
                raise InvalidInputError(
                    f"joint {j + 1}: lower limit {lo} must be below upper limit {hi}"
                )
        for name in ("velocity", "acceleration", "jerk"):
            values = getattr(self, name)
            if any(v <= 0 for v in values):
                raise InvalidInputError(f"{name} bounds must be positive, got {list(values)}")

    @classmethod
    def preset(cls, name: str, **bounds) -> JointLimits:
        """Position limits from a named preset (``measured`` or ``urdf``) plus default bounds."""
        if name not in POSITION_PRESETS:
            raise InvalidInputError(
                f"unknown joint-limit preset {name!r}; allowed: {sorted(POSITION_PRESETS)}"
            )
        lower, upper = POSITION_PRESETS[name]
        return cls(lower=lower, upper=upper, **bounds)

    @property
    def lower_array(self) -> np.ndarray:
        return np.array(self.lower)

    @property
    def upper_array(self) -> np.ndarray:
        return np.array(self.upper)

    def to_dict(self) -> dict[str, list[float]]:
        return {
            "lower": list(self.lower),
            "upper": list(self.upper),
            "velocity": list(self.velocity),
            "acceleration": list(self.acceleration),
            "jerk": list(self.jerk),
        }
