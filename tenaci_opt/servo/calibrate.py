"""Fitting the servo model to what the arm did: a log of the goals written (times, positions,
profile registers) and of the present positions read back, by least squares (scipy) on each
joint's loop gain and motor time constant, and one latency and backlash for the arm; under
gravity its stall torque too.

Every joint moves in any plan, so its own gain and time constant show in its log. The gears'
play shows only where a joint floats inside it (unloaded, or as its load changes sign), and the
motor's torque only through the sag of the joints gravity loads well (2 and 3): one value of
each for the four XM430s is what a log can tell.

The joints move on their own loops and the loads come from the poses read, so each joint's
residuals depend on its own values and the shared ones alone: the finite differences perturb
every joint's value of one parameter at once (`jac_sparsity`), so a fit per joint costs about
what one shared value did."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ..core.errors import InvalidInputError
from ..core.validation import finite_array, require_increasing
from ..robot.arm import Arm
from ..robot.servo_params import JOINT_P_GAIN, P_GAIN_MAX, ServoParams, is_p_gain
from .loads import LoadTimeline, joint_loads
from .model import CommandStream, simulate

FITTED = ("position_gain", "velocity_time_constant", "latency", "backlash")
PER_JOINT_FITTED = ("position_gain", "velocity_time_constant")
UNDER_GRAVITY = ("stall_torque",)  # fitted too when the arm is known: it sets the sag
# rad a joint's goals must span for its own gain and time constant to show in its readings;
# a joint that stood keeps its starting values
MOVED = 0.05
_BOUNDS = {"position_gain": (1.0, 500.0), "velocity_time_constant": (0.001, 0.3),
           "latency": (0.0, 0.05), "backlash": (0.0, 0.03), "stall_torque": (0.5, 20.0)}


@dataclass(frozen=True)
class ServoLog:
    """What the executor wrote and read: the command stream, and present positions
    `measured` (m, joints) read at times `measured_t` (m,), on servos at Position P Gain
    `p_gain`."""

    command: CommandStream
    measured_t: np.ndarray
    measured: np.ndarray
    p_gain: float = JOINT_P_GAIN

    def __post_init__(self):
        if not is_p_gain(self.p_gain):
            raise InvalidInputError(f"servo log: p_gain = {self.p_gain!r}: Position P Gain "
                                    f"is 1 to {P_GAIN_MAX}")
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
    fitted: tuple[str, ...] = FITTED  # the parameters it fitted (`PER_JOINT_FITTED` per joint)
    rms_rad_per_joint: tuple[float, ...] = ()  # the residual of each joint, after the fit
    stood: tuple[int, ...] = ()  # joints (1-based) that did not move: their own values kept


@dataclass(frozen=True)
class _Unknown:
    name: str
    joint: int | None  # 0-based; None: one value for every joint


def _unknowns(names, moved: np.ndarray) -> list[_Unknown]:
    per_joint = np.flatnonzero(moved).tolist()
    return [_Unknown(name, j) for name in names
            for j in (per_joint if name in PER_JOINT_FITTED else (None,))]


def _params_of(start: ServoParams, unknowns: list[_Unknown], x, joints: int) -> ServoParams:
    pairs = list(zip(unknowns, x, strict=True))
    per_joint = {u.name: list(start.joint_values(u.name, joints))
                 for u, _ in pairs if u.joint is not None}
    for u, value in pairs:
        if u.joint is not None:
            per_joint[u.name][u.joint] = float(value)
    values: dict[str, Any] = {u.name: float(value) for u, value in pairs if u.joint is None}
    values.update({name: tuple(v) for name, v in per_joint.items()})
    return replace(start, **values)


def _sparsity(unknowns: list[_Unknown], samples: int, joints: int) -> np.ndarray:
    """(samples x joints, unknowns): which residuals (read by read, joint by joint) each
    unknown moves."""
    row_joint = np.tile(np.arange(joints), samples)
    return np.column_stack([np.ones(row_joint.size, bool) if u.joint is None
                            else row_joint == u.joint for u in unknowns]).astype(int)


def _residuals(log: ServoLog, params: ServoParams, loads: LoadTimeline | None) -> np.ndarray:
    settle = max(0.0, float(log.measured_t[-1] - log.command.t[-1])) + 0.01
    # the encoder's ticks are in the readings already; modelled again, they would make the
    # residuals a staircase in the parameters, with no slope to follow
    response = simulate(log.command, replace(params, quantise=0), q0=log.measured[0],
                        settle=settle, loads=loads)
    return (response.at(log.measured_t) - log.measured).ravel()


def _at_p_gain(params: ServoParams, share: float) -> ServoParams:
    """`params` with the loop's gains times `share`: the loop's gain is in proportion to P."""
    if share == 1.0:
        return params
    return replace(params, position_gain=tuple(
        float(g) * share for g in params.joint_values("position_gain", 4)))


def fit_servo_model(log: ServoLog, start: ServoParams | None = None,
                    arm: Arm | None = None) -> CalibrationFit:
    """The parameters in `FITTED` (`PER_JOINT_FITTED` per joint, on the joints that moved)
    that best explain the log, the rest kept from `start`. Given the arm, gravity loads the
    joints at the poses read, and the stall torque, which sets how far they sag, is fitted as
    well. `start` and the fit's loop gains are those at the executor's P gain; a log whose
    servos ran at another is fitted at its own, and its gains converted."""
    share = log.p_gain / JOINT_P_GAIN
    start = _at_p_gain(start or ServoParams(), share)
    joints = log.measured.shape[1]
    names = FITTED + (UNDER_GRAVITY if arm is not None else ())
    loads = None if arm is None else LoadTimeline(
        log.measured_t, joint_loads(arm, log.measured, log.measured_t, start))
    moved = np.ptp(log.command.goals, axis=0) > MOVED
    unknowns = _unknowns(names, moved)
    x0 = np.array([start.joint_values(u.name, joints)[u.joint] if u.joint is not None
                   else start.mean(u.name) for u in unknowns], float)
    lower = np.array([_BOUNDS[u.name][0] for u in unknowns])
    upper = np.array([_BOUNDS[u.name][1] for u in unknowns])
    x0 = np.clip(x0, lower, upper)

    def residuals(x):
        return _residuals(log, _params_of(start, unknowns, x, joints), loads)

    before = residuals(x0)
    result = least_squares(residuals, x0, bounds=(lower, upper),
                           x_scale=np.maximum(np.abs(x0), 1e-3), diff_step=1e-3, max_nfev=60,
                           jac_sparsity=_sparsity(unknowns, log.measured_t.size, joints))
    per_joint = np.sqrt(np.mean(result.fun.reshape(-1, joints) ** 2, axis=0))
    return CalibrationFit(_at_p_gain(_params_of(start, unknowns, result.x, joints), 1 / share),
                          float(np.sqrt(np.mean(result.fun**2))),
                          float(np.sqrt(np.mean(before**2))), int(result.nfev), names,
                          tuple(float(v) for v in per_joint),
                          tuple(int(j) + 1 for j in np.flatnonzero(~moved)))
