"""Joint velocity, acceleration and jerk of a stage, as the servos are asked to follow it.

Two measures, both scaling exactly as 1/s, 1/s^2, 1/s^3 when a stage's times are multiplied
by s (so a uniform time scale can be solved for in closed form):

- set-points: finite differences of the set-points, with the arm at rest one sample before
  the first and after the last (every stage starts and ends at rest: the executor waits for
  the gripper between stages). A trajectory that leaves rest at speed shows up here.
- dense: the cubic spline through the set-points, clamped to rest at the stage's ends,
  sampled `dense_factor` times per set-point interval (limits between samples). Its jerk is
  piecewise constant and rings at jerk switches, so verification only reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from ..robot.limits import JointLimits
from .plan import Stage


@dataclass(frozen=True)
class StageDerivatives:
    """Peak |v|, |a|, |j| per joint (4,) of one stage, for each measure, and where the peak
    of each (measure, order) is (time in s from the stage start)."""

    setpoint_peaks: np.ndarray  # (3, 4): velocity, acceleration, jerk
    dense_peaks: np.ndarray  # (3, 4)
    setpoint_times: np.ndarray  # (3, 4)
    dense_times: np.ndarray  # (3, 4)


def _padded(stage: Stage) -> tuple[np.ndarray, np.ndarray]:
    t, q = stage.t, stage.q
    step = t[1] - t[0] if t.size > 1 else 0.05
    return (np.concatenate([[t[0] - step], t, [t[-1] + step]]),
            np.concatenate([q[:1], q, q[-1:]]))


def finite_differences(stage: Stage) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(times, values)] for velocity, acceleration and jerk by finite differences: k! times
    the k-th divided difference of the set-points, which is exact on a polynomial of degree
    k whatever the spacing (the set-points of a stage need not be evenly spaced), at the
    middle of the samples it spans."""
    samples, q = _padded(stage)
    out = []
    values, t = q, samples
    for order in range(1, 4):
        span = (samples[order:] - samples[:-order]) / order
        values = np.diff(values, axis=0) / span[:, None]
        t = (t[1:] + t[:-1]) / 2
        out.append((t, values))
    return out


def stage_derivatives(stage: Stage, dense_factor: int = 10) -> StageDerivatives:
    sp_peaks = np.zeros((3, 4))
    sp_times = np.zeros((3, 4))
    dense_peaks = np.zeros((3, 4))
    dense_times = np.zeros((3, 4))
    if stage.t.size < 2:
        return StageDerivatives(sp_peaks, dense_peaks, sp_times, dense_times)
    for order, (times, values) in enumerate(finite_differences(stage)):
        index = np.argmax(np.abs(values), axis=0)
        sp_peaks[order] = np.abs(values[index, range(4)])
        sp_times[order] = np.clip(times[index], 0.0, stage.duration)
    spline = CubicSpline(stage.t, stage.q, axis=0, bc_type="clamped")
    fine = np.linspace(stage.t[0], stage.t[-1], (stage.t.size - 1) * dense_factor + 1)
    for order in range(3):
        values = spline(fine, order + 1)
        index = np.argmax(np.abs(values), axis=0)
        dense_peaks[order] = np.abs(values[index, range(4)])
        dense_times[order] = fine[index]
    return StageDerivatives(sp_peaks, dense_peaks, sp_times, dense_times)


def dense_positions(stage: Stage, dense_factor: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """(times, q) of the clamped spline through the set-points, sampled densely."""
    if stage.t.size < 2:
        return stage.t, stage.q
    spline = CubicSpline(stage.t, stage.q, axis=0, bc_type="clamped")
    fine = np.linspace(stage.t[0], stage.t[-1], (stage.t.size - 1) * dense_factor + 1)
    return fine, spline(fine)


def limit_excess(stage: Stage, limits: JointLimits, shares=(1.0, 1.0, 1.0)) -> float:
    """The factor on the stage's durations that brings its tightest measure to its share
    (velocity, acceleration, jerk) of the bound, as the verification judges them (velocity and
    acceleration on the set-points and the dense resample, jerk on the set-points): a velocity
    scales as 1 / s, an acceleration as 1 / s^2, a jerk as 1 / s^3. At most 1: within them."""
    d = stage_derivatives(stage)
    peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
    peaks[2] = d.setpoint_peaks[2]
    bounds = (limits.velocity, limits.acceleration, limits.jerk)
    return max(float(np.max(peaks[order] / (np.array(bound) * share))) ** (1 / (order + 1))
               for order, (bound, share) in enumerate(zip(bounds, shares, strict=True)))
