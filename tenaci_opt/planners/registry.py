"""The planners by name. Each is listed here, explicitly; a planner's module is imported only
when it is asked for, so that naming the planners stays cheap (the optimiser loads CasADi)."""

from __future__ import annotations

from collections.abc import Callable

from ..core.errors import InvalidInputError
from .base import Planner


def _baseline() -> Planner:
    from .baseline import BaselinePlanner

    return BaselinePlanner()


def _baseline_scaled() -> Planner:
    from .baseline_scaled import BaselineScaledPlanner

    return BaselineScaledPlanner()


def _optimised() -> Planner:
    from .optimised.planner import OptimisedPlanner

    return OptimisedPlanner()


PLANNERS: dict[str, Callable[[], Planner]] = {
    "baseline": _baseline,
    "baseline-scaled": _baseline_scaled,
    "optimised": _optimised,
}


def planner_names() -> list[str]:
    return sorted(PLANNERS)


def get_planner(name: str) -> Planner:
    """A new planner of this name, with its default settings."""
    if name not in PLANNERS:
        raise InvalidInputError(f"unknown planner {name!r}; allowed: {planner_names()}")
    return PLANNERS[name]()
