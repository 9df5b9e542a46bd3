"""`baseline-scaled`: the reference's path with each stage's time scaled uniformly to the
shortest that keeps the arm's velocity and acceleration limits (the fair yardstick).

Under a time scale s, velocities scale as 1/s and accelerations as 1/s^2 in both measures of
`tenaci_opt.plans.derivatives`, so s = max(peak_v / v_max, sqrt(peak_a / a_max)) over the joints is
exact: the scaled stage meets the tighter of the two limits with equality.
"""

from __future__ import annotations

import numpy as np

from ..plans.derivatives import stage_derivatives
from ..plans.plan import Plan, Stage
from .base import PlanningProblem
from .baseline import BaselinePlanner


def velocity_acceleration_scale(stage: Stage, velocity, acceleration) -> float:
    d = stage_derivatives(stage)
    peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
    scale = max(float(np.max(peaks[0] / np.asarray(velocity))),
                float(np.sqrt(np.max(peaks[1] / np.asarray(acceleration)))))
    return scale if scale > 0 else 1.0


class BaselineScaledPlanner:
    name = "baseline-scaled"
    default_period = BaselinePlanner.default_period
    default_margin = BaselinePlanner.default_margin
    gripper_style = BaselinePlanner.gripper_style  # the reference's program, its gripper too

    def plan(self, problem: PlanningProblem) -> Plan:
        reference = BaselinePlanner().plan(problem)
        limits = problem.arm.limits
        scales = [velocity_acceleration_scale(s, limits.velocity, limits.acceleration)
                  for s in reference.stages]
        stages = tuple(s.retimed(k) for s, k in zip(reference.stages, scales, strict=True))
        return Plan(planner=self.name, limits=limits, waypoints=reference.waypoints,
                    stages=stages, settings={**reference.settings,
                                             "time_scales": [round(k, 6) for k in scales]})
