"""Fitting the servo model to what the arm did: a log of the goals written (times, positions,
profile registers) and of the present positions read back, by least squares (scipy) on the
loop gain, the motor's time constant, the latency and the gears' backlash (one value for
every joint), and under gravity the stall torque."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import least_squares

from ..core.errors import InvalidInputError
from ..core.validation import finite_array, require_increasing
from ..robot.arm import Arm
from ..robot.servo_params import ServoParams
from .loads import LoadTimeline, joint_loads
from .model import CommandStream, simulate

FITTED = ("position_gain", "velocity_time_constant", "latency", "backlash")
UNDER_GRAVITY = ("stall_torque",)  # fitted too when the arm is known: it sets the sag
_BOUNDS = {"position_gain": (1.0, 500.0), "velocity_time_constant": (0.001, 0.3),
           "latency": (0.0, 0.05), "backlash": (0.0, 0.03), "stall_torque": (0.5, 20.0)}


@dataclass(frozen=True)
class ServoLog:
    """What the executor wrote and read: the command stream, and present positions
    `measured` (m, joints) read at times `measured_t` (m,)."""

    command: CommandStream
    measured_t: np.ndarray
    measured: np.ndarray

    def __post_init__(self):
        t = finite_array(self.measured_t, "servo log: measured times")
        q = finite_array(self.measured, "servo log: measured positions")
        joints = self.command.goals.shape[1]
        if t.ndim != 1 or t.size < 2:
            raise InvalidInputError(f"servo log: measured_t must hold 2 or more times, got "
                                    f"shape {t.shape}")
        if q.shape != (t.size, joints):
            raise InvalidInputError(
                f"servo log: measured positions must be ({t.size}, {joints}) like the goals "
                f"(a column per joint), got {q.shape}")
        require_increasing(t, "servo log: measured times")
        object.__setattr__(self, "measured_t", t)
        object.__setattr__(self, "measured", q)


@dataclass(frozen=True)
class CalibrationFit:
    params: ServoParams
    rms_rad: float  # residual of present positions, after the fit
    rms_rad_before: float  # with the starting parameters
    iterations: int
    fitted: tuple[str, ...] = FITTED  # the parameters it fitted


def _residuals(log: ServoLog, params: ServoParams, loads: LoadTimeline | None) -> np.ndarray:
    settle = max(0.0, float(log.measured_t[-1] - log.command.t[-1])) + 0.01
    # the encoder's ticks are in the readings already; modelled again, they would make the
    # residuals a staircase in the parameters, with no slope to follow
    response = simulate(log.command, replace(params, quantise=0), q0=log.measured[0],
                        settle=settle, loads=loads)
    return (response.at(log.measured_t) - log.measured).ravel()


def fit_servo_model(log: ServoLog, start: ServoParams | None = None,
                    arm: Arm | None = None) -> CalibrationFit:
    """The parameters in `FITTED` that best explain the log (the rest kept from `start`).
    Given the arm, gravity loads the joints at the poses read, and the stall torque, which
    sets how far they sag, is fitted as well."""
    start = start or ServoParams()
    names = FITTED + (UNDER_GRAVITY if arm is not None else ())
    loads = None if arm is None else LoadTimeline(
        log.measured_t, joint_loads(arm, log.measured, log.measured_t, start))
    x0 = np.array([start.mean(name) for name in names], float)
    lower = np.array([_BOUNDS[n][0] for n in names])
    upper = np.array([_BOUNDS[n][1] for n in names])
    x0 = np.clip(x0, lower, upper)

    def params_of(x):
        return replace(start, **{name: float(v) for name, v in zip(names, x, strict=True)})

    before = _residuals(log, params_of(x0), loads)
    result = least_squares(lambda x: _residuals(log, params_of(x), loads), x0,
                           bounds=(lower, upper), x_scale=np.maximum(np.abs(x0), 1e-3),
                           diff_step=1e-3, max_nfev=60)
    return CalibrationFit(params_of(result.x), float(np.sqrt(np.mean(result.fun**2))),
                          float(np.sqrt(np.mean(before**2))), int(result.nfev), names)
