"""What the optimised planner says of its plan: one entry per motion (optimised, a dwell, or
a fallback to `baseline-scaled` with its reason), kept in the plan's `settings.optimiser`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from ...plans.plan import Plan
from ...plans.report import Report


@dataclass(frozen=True)
class MotionReport(Report):
    """One motion between stops, as solved."""

    KEYS: ClassVar[dict[str, str]] = {"start": "from", "end": "to"}
    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset(
        {"duration", "seed_duration", "solve_s", "iterations", "rounds", "min_clearance_m",
         "sphere_growth_m", "solver", "squeeze", "reason"})

    start: str  # the waypoint it leaves
    end: str  # the waypoint it reaches
    status: str  # "optimised", "dwell" or "fallback"
    duration: float | None = None  # s
    seed_duration: float | None = None  # s: the seed's, from the reference's timing
    solve_s: float | None = None
    iterations: dict[str, int] | None = None  # per solver
    rounds: int | None = None  # solved again with grown spheres where FCL found less
    min_clearance_m: float | None = None  # FCL's, along the solution
    sphere_growth_m: float | None = None
    solver: str | None = None  # the one that solved it
    squeeze: float | None = None  # the time scale the retiming kept
    reason: str | None = None  # why it fell back


@dataclass(frozen=True)
class OptimiserReport(Report):
    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset({"pen_leg_speed_m_s",
                                                           "pen_lift_speed_m_s"})

    margin_m: float
    smoothness: float
    rise_m: tuple[float, ...]  # the legs' lowest and usual rise
    motions: tuple[MotionReport, ...]
    fallbacks: int
    stops_turned: tuple[dict[str, Any], ...]  # stops whose pitch was turned, and why
    pen_leg_speed_m_s: float | None = None  # the pen's legs onto and off the paper held to it
    pen_lift_speed_m_s: float | None = None  # ... and those off it, where it differs

    @classmethod
    def of(cls, plan: Plan) -> OptimiserReport | None:
        """The report of an optimised plan (None for another planner's)."""
        data = plan.settings.get("optimiser")
        return None if data is None else cls.from_dict(data)
