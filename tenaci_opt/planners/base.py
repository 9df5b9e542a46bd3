"""The planner interface: the problem every planner gets, and what it must offer."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from ..plans.plan import Plan
from ..plans.waypoint import Waypoint
from ..robot.arm import Arm
from ..world.scene import Scene


@dataclass(frozen=True, eq=False)
class PlanningProblem:
    """What every planner gets: the arm, the waypoints (start pose first) and settings that
    go into the plan (task and scene paths, sampling period, ...)."""

    arm: Arm
    waypoints: tuple[Waypoint, ...]
    period: float = 0.05
    settings: dict[str, Any] = field(default_factory=dict)
    scene: Scene | None = None  # the task's scene at its start (planners that avoid things)
    stops_searched: bool = False  # the stops come from the task planner, checked clear


class Planner(Protocol):
    name: str
    default_period: float  # s between set-points when the user names none
    default_margin: float  # m of clearance its plans are verified against by default

    def plan(self, problem: PlanningProblem) -> Plan: ...
