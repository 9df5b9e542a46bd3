"""Joint limits of a plan: positions, velocity, acceleration and jerk on the set-points and
on a dense resample, and jumps between consecutive set-points."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..plans.derivatives import dense_positions, stage_derivatives
from ..plans.plan import Plan
from ..plans.verification import ORDERS, JumpCheck, LimitsReport, OrderCheck, PositionCheck
from ..robot.limits import JointLimits

# Jerk is judged on the set-points only, what the servos are sent: the dense resample's cubic
# spline rings at every jerk switch (RESULTS.md), so its jerk is reported as `ratio_dense`.
DENSE_JERK = "reported"
# A jump: a step over `jump` rad, `JUMP_CONTRAST` times its smaller neighbour and past the
# velocity limit (a branch flip, a spike); or a gap over `stage_gap` rad between stages.
DEFAULT_JUMP = 0.2
JUMP_CONTRAST = 4.0
DEFAULT_STAGE_GAP = 0.1
ROUNDING = 1e-9  # a ratio of 1 + 1e-9 is a limit met with equality, to floating point


def jump_steps(steps: np.ndarray, allowed: np.ndarray, jump: float) -> np.ndarray:
    """Indices of the steps (n,) that are jumps (see above); `allowed` (n,) is the largest
    step the velocity limit permits in each interval."""
    if steps.size == 0:
        return np.zeros(0, dtype=int)
    padded = np.concatenate([[np.inf], steps, [np.inf]])
    neighbour = np.minimum(padded[:-2], padded[2:])  # the smaller step beside each one
    neighbour[~np.isfinite(neighbour)] = 0.0  # a stage of one step has none
    return np.flatnonzero((steps > jump) & (steps > JUMP_CONTRAST * neighbour)
                          & (steps > allowed))


def check_limits(plan: Plan, limits: JointLimits, jump: float = DEFAULT_JUMP,
                 stage_gap: float = DEFAULT_STAGE_GAP) -> LimitsReport:
    """A report per check: worst ratio to the limit (<= 1 passes), and where it is."""
    report: dict[str, dict] = {}
    bounds = {"velocity": np.array(limits.velocity), "acceleration": np.array(limits.acceleration),
              "jerk": np.array(limits.jerk)}
    for name in ORDERS:
        report[name] = {"ratio": 0.0, "ratio_setpoints": 0.0, "ratio_dense": 0.0, "stage": None,
                        "time": None, "joint": None}
    position: dict[str, Any] = {"excess_rad": 0.0, "stage": None, "time": None, "joint": None}
    jumps: dict[str, Any] = {"max_rad": 0.0, "count": 0, "threshold_rad": jump,
                             "stage_gap_rad": stage_gap, "stage": None, "time": None}
    lower, upper = limits.lower_array, limits.upper_array
    previous_q = None
    for k, stage in enumerate(plan.stages):
        d = stage_derivatives(stage)
        for order, name in enumerate(ORDERS):
            entry = report[name]
            for measure, peaks, times in (("setpoints", d.setpoint_peaks, d.setpoint_times),
                                          ("dense", d.dense_peaks, d.dense_times)):
                ratios = peaks[order] / bounds[name]
                j = int(np.argmax(ratios))
                entry[f"ratio_{measure}"] = max(entry[f"ratio_{measure}"], float(ratios[j]))
                if measure == "dense" and name == "jerk":
                    continue  # reported, not judged: see DENSE_JERK
                if ratios[j] > entry["ratio"]:
                    entry.update(ratio=float(ratios[j]), stage=k, time=float(times[order, j]),
                                 joint=j + 1)
        t_dense, q_dense = dense_positions(stage)
        for times, q in ((stage.t, stage.q), (t_dense, q_dense)):
            excess = np.maximum(q - upper, lower - q)
            at, joint = (int(v) for v in np.unravel_index(int(np.argmax(excess)), excess.shape))
            if excess[at, joint] > position["excess_rad"]:
                position.update(excess_rad=float(excess[at, joint]), stage=k,
                                time=float(times[at]), joint=joint + 1)
        delta = np.abs(np.diff(stage.q, axis=0))
        steps = delta.max(axis=1) if stage.t.size > 1 else np.zeros(0)
        allowed = (np.diff(stage.t)[:, None] * bounds["velocity"]).min(axis=1)
        gaps = [(float(steps[i]), k, float(stage.t[i + 1]))
                for i in jump_steps(steps, allowed, jump)]
        if previous_q is not None:
            across = float(np.abs(stage.q[0] - previous_q).max())
            if across > stage_gap:
                gaps.append((across, k, 0.0))
        for size, stage_index, time in gaps:
            jumps["count"] += 1
            if size > jumps["max_rad"]:
                jumps.update(max_rad=size, stage=stage_index, time=time)
        previous_q = stage.q[-1]
    orders = {name: OrderCheck(**report[name], passed=report[name]["ratio"] <= 1.0 + ROUNDING)
              for name in ORDERS}
    return LimitsReport(**orders,
                        position=PositionCheck(**position,
                                               passed=position["excess_rad"] <= 0.0),
                        jumps=JumpCheck(**jumps, passed=jumps["count"] == 0))
