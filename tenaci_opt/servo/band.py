"""The servo model's parameter band: the range each parameter of a real arm may lie in, and a
seeded sample of parameter sets drawn from it, so that a prediction is a band (its median and
its worst case) rather than one number.

Each range is the datasheet's or the e-Manual's value with the spread that units, supplies and
loads give (docs/servo-model.md says where each comes from). Every joint draws its own value.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..core.errors import InvalidInputError
from ..robot.servo_params import JOINT_P_GAIN, PER_JOINT, RATED_VOLTAGE, ServoParams, loop_gain

# (low, high) of each parameter that the band varies
RANGES: dict[str, tuple[float, float]] = {
    "velocity_time_constant": (0.01, 0.04),
    "max_velocity": (4.3, 5.2),  # no-load at 12 V: units differ by about 10 %
    "max_acceleration": (50.0, 120.0),
    "stall_torque": (3.7, 4.5),  # 4.1 N m at 12 V, within about 10 %
    "backlash": (0.0017, 0.0061),  # 0.1 to 0.35 degrees
    "supply_voltage": (11.1, 12.0),  # a 3-cell battery to the 12 V supply
    "latency": (0.0005, 0.002),
    "payload": (0.01, 0.03),  # the pen in its holder
    "pen_drag": (0.1, 0.4),
}
# parameter sets in a band: 8 missed too much of the worst case (benchmarks/RESULTS.md, "The
# executor's P gain")
BAND_SAMPLES = 24
DEFAULT_SEED = 0


@dataclass(frozen=True)
class Band:
    """Values of one measure over the band's parameter sets."""

    values: tuple[float, ...]

    @property
    def median(self) -> float:
        return float(np.median(self.values))

    @property
    def worst(self) -> float:
        return float(np.max(self.values))

    @property
    def best(self) -> float:
        return float(np.min(self.values))


def band_params(base: ServoParams | None = None, samples: int = BAND_SAMPLES,
                seed: int = DEFAULT_SEED, joints: int = 4, p_gain: float = JOINT_P_GAIN
                ) -> list[ServoParams]:
    """`samples` parameter sets, each parameter drawn uniformly from its range (per joint for
    the per-joint ones) by a seeded generator, the loop gain derived from Position P Gain
    `p_gain` (default: the executor's) and the drawn speed and supply; the rest as in `base`.
    The first set is `base` itself, so the band always holds the nominal model."""
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 1000:
        raise InvalidInputError(f"band samples = {samples!r}: allowed 1 to 1000")
    base = base or ServoParams()
    rng = np.random.default_rng(seed)
    out = [base]
    for _ in range(samples - 1):
        values: dict[str, Any] = {}
        for name, (low, high) in RANGES.items():
            drawn = rng.uniform(low, high, joints if name in PER_JOINT else None)
            values[name] = tuple(float(v) for v in drawn) if name in PER_JOINT \
                else float(drawn)
        # the loop's gain follows from the P gain, this unit's no-load speed and the supply
        share = values["supply_voltage"] / RATED_VOLTAGE
        values["position_gain"] = tuple(loop_gain(p_gain, v * share)
                                        for v in values["max_velocity"])
        out.append(replace(base, **values))
    return out
