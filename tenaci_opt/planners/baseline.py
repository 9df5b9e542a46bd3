"""`baseline`: the reference team's planner, with the plan times as it wrote them."""

from __future__ import annotations

from ..plans.plan import Plan
from .base import PlanningProblem
from .staging import waypoints_to_stages


class BaselinePlanner:
    name = "baseline"
    default_period = 0.05  # the reference's
    default_margin = 0.0  # it never promised one
    gripper_style = "reference"  # full travel under the coursework's profile, waited for

    def plan(self, problem: PlanningProblem) -> Plan:
        stages = waypoints_to_stages(problem.arm, problem.waypoints, problem.period)
        return Plan(planner=self.name, limits=problem.arm.limits, waypoints=problem.waypoints,
                    stages=tuple(stages), settings={**problem.settings, "period": problem.period})
