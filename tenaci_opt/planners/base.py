"""The planner interface and the registry of planners by name."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from ..arm import Arm
from ..errors import InvalidInputError
from ..plan import Plan
from ..scene import Scene
from ..waypoint import Waypoint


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


_REGISTRY: dict[str, Callable[[], Planner]] = {}


def register(name: str):
    def decorate(factory):
        _REGISTRY[name] = factory
        return factory

    return decorate


def planner_names() -> list[str]:
    from . import baseline, baseline_scaled, optimised  # noqa: F401  (they register themselves)

    return sorted(_REGISTRY)


def get_planner(name: str) -> Planner:
    names = planner_names()
    if name not in _REGISTRY:
        raise InvalidInputError(f"unknown planner {name!r}; allowed: {names}")
    return _REGISTRY[name]()
