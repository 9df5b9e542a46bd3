"""Drawing accuracy against time, as the servo model predicts it.

- The baseline's knobs: its set-point period and a uniform time scale, streamed the
  coursework's way (every set-point a goal, Profile Velocity 200 ms, Profile Acceleration
  50 ms, at 115200 Bd as the lab robots ran).
- The optimiser's minimum-time drawing under a tracking bound: solve, stream with ruckig
  (10 ms, 30/10 ms profile, 1 Mbps), simulate, and find each stroke's own pace
  (`stroke_paces`) by halving, a bounded number of rounds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .arm import Arm
from .errors import InvalidInputError
from .optimise.solve import USUAL_TOLERANCE_XY, OptimiserSettings
from .pipeline import plan_task
from .planners.optimised import OptimisedPlanner
from .program.params import BaselineParams
from .servo.model import simulate
from .servo.params import ServoParams
from .streaming import StreamSettings, reference_stream, stream_plan
from .tracking import DrawingAccuracy, drawing_accuracy, stroke_accuracy

REFERENCE_BAUD = 115_200
SLOWEST_PACE = 0.1  # strokes ten times slower than the optimiser's fastest
MIN_CORRIDOR_MM = 0.1  # narrower stroke corridors take minutes to plan (0.03 mm: 140 s)
PEN_LEG_TOLERANCE = 0.00001  # m: the pen comes down onto its stroke and leaves it straight
PACE_STEPS = 6  # halvings (in log scale) of a stroke's pace between 0.1 and 1: within 4%
# m from the TCP to the pen tip (the TCP's height while drawing): a pitch error moves the tip
# this much
PEN_LENGTH = BaselineParams.pen_z


class TrackingBoundError(InvalidInputError):
    """No pace the optimiser tries draws within the bound."""


@dataclass(frozen=True)
class TrackingBound:
    rms_mm: float
    max_mm: float

    def __post_init__(self):
        for name in ("rms_mm", "max_mm"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not value > 0:
                raise InvalidInputError(f"tracking bound {name} = {value!r}: must be > 0 mm")

    def holds(self, rms_mm: float, max_mm: float) -> bool:
        return rms_mm <= self.rms_mm and max_mm <= self.max_mm


@dataclass(frozen=True)
class TradeoffPoint:
    planner: str
    setting: str  # the knob's value, in words
    task_time: float  # s, the whole plan
    drawing_time: float  # s, first touch of the paper to the last
    rms_mm: float
    max_mm: float


def baseline_point(task: str | Path, arm: Arm, period: float, scale: float,
                   params: ServoParams | None = None) -> TradeoffPoint:
    params = params or ServoParams(baud_rate=REFERENCE_BAUD)
    plan = plan_task(task, "baseline", arm, period=period).plan
    plan = replace(plan, stages=tuple(s.retimed(scale) for s in plan.stages))
    response = simulate(reference_stream(plan), params)
    accuracy = drawing_accuracy(arm, plan, response)
    return TradeoffPoint("baseline", f"period {period:g} s, time x{scale:.2f}", plan.duration,
                         accuracy.drawing_time, accuracy.rms_mm, accuracy.max_mm)


def optimised_point(task: str | Path, arm: Arm, pace: float = 1.0,
                    params: ServoParams | None = None,
                    stream: StreamSettings | None = None,
                    corridor_mm: float | None = None,
                    stroke_paces: dict[str, float] | None = None) -> TradeoffPoint:
    """The optimised drawing at `pace` (single strokes at `stroke_paces`, by the name of the
    drawing point each ends on), its strokes planned within `corridor_mm` of their lines
    (default: the optimiser's 0.5 mm), streamed and simulated."""
    return _optimised(task, arm, pace, params, stream, corridor_mm, stroke_paces)[0]


def _optimised(task: str | Path, arm: Arm, pace: float, params: ServoParams | None,
               stream: StreamSettings | None, corridor_mm: float | None,
               stroke_paces: dict[str, float] | None
               ) -> tuple[TradeoffPoint, dict[str, DrawingAccuracy]]:
    """The point, and the accuracy of each stroke (`stroke_accuracy`)."""
    params = params or ServoParams()
    stroke_paces = dict(stroke_paces or {})
    settings = replace(OptimiserSettings(), drawing_pace=pace,
                       stroke_paces=tuple(sorted(stroke_paces.items())),
                       pen_leg_tolerance=PEN_LEG_TOLERANCE)
    if corridor_mm is not None:
        settings = replace(settings, tolerance_xy=corridor_mm / 1000,
                           tolerance_pitch=min(settings.tolerance_pitch,
                                               corridor_mm / 1000 / PEN_LENGTH))
    planner = OptimisedPlanner(settings)
    plan = plan_task(task, planner, arm).plan
    streamed = stream_plan(plan, arm.limits, stream or StreamSettings.for_servos(params))
    response = simulate(streamed.command, params)
    accuracy = drawing_accuracy(arm, plan, response, streamed.stream_time)
    setting = f"pace {pace:.3f}"
    if stroke_paces:
        setting += (f", {len(stroke_paces)} strokes at {min(stroke_paces.values()):.2f}-"
                    f"{max(stroke_paces.values()):.2f}")
    point = TradeoffPoint("optimised", setting, plan.duration, accuracy.drawing_time,
                          accuracy.rms_mm, accuracy.max_mm)
    return point, stroke_accuracy(arm, plan, response, streamed.stream_time)


def fastest_within(task: str | Path, arm: Arm, bound: TrackingBound,
                   params: ServoParams | None = None, rounds: int = PACE_STEPS) -> TradeoffPoint:
    """The fastest optimised drawing whose simulated pen tip keeps `bound` that these rounds
    find. The strokes are planned within a third of the bound's max (0.1 to 0.5 mm; below
    0.1 mm only the strokes put onto their lines can keep it, and the NLP keeps its usual 0.5
    mm). Each stroke (from corner to corner: the pen rests at each) gets its own pace: one the
    model draws within the bound at full pace keeps it; for the others, round by round, all
    in one plan, each pace is halved in log scale between the slowest that kept the bound on
    that stroke (its own rms and max) and the fastest that did not. Every stroke within the
    bound puts the whole drawing within it, but for the pen's landings and lifts."""
    usual = USUAL_TOLERANCE_XY * 1000
    corridor = bound.max_mm / 3
    corridor = usual if corridor < MIN_CORRIDOR_MM else min(corridor, usual)
    point, strokes = _optimised(task, arm, 1.0, params, None, corridor, None)
    if bound.holds(point.rms_mm, point.max_mm):
        return point
    best = optimised_point(task, arm, SLOWEST_PACE, params, corridor_mm=corridor)
    if not bound.holds(best.rms_mm, best.max_mm):
        raise TrackingBoundError(
            f"no pace meets the tracking bound rms <= {bound.rms_mm} mm, max <= "
            f"{bound.max_mm} mm: even at pace {SLOWEST_PACE} the model draws with rms "
            f"{best.rms_mm:.3f} mm, max {best.max_mm:.3f} mm (strokes planned within "
            f"{corridor:.2f} mm); ask for at least that")
    drawn = {name: a for name, a in strokes.items() if a.samples}
    keeps = {name: 1.0 if _within(bound, a) else SLOWEST_PACE for name, a in drawn.items()}
    misses = dict.fromkeys(keeps, 1.0)
    for _ in range(rounds):
        paces = {name: float(np.sqrt(keeps[name] * misses[name])) if keeps[name] < 1 else 1.0
                 for name in keeps}
        point, strokes = _optimised(task, arm, 1.0, params, None, corridor, paces)
        if bound.holds(point.rms_mm, point.max_mm) and point.task_time < best.task_time:
            best = point
        for name, pace in paces.items():
            if pace == 1.0:
                continue
            if name in strokes and _within(bound, strokes[name]):
                keeps[name] = pace
            else:
                misses[name] = pace
    point = optimised_point(task, arm, 1.0, params, corridor_mm=corridor, stroke_paces=keeps)
    if bound.holds(point.rms_mm, point.max_mm) and point.task_time < best.task_time:
        best = point
    return best


def _within(bound: TrackingBound, accuracy: DrawingAccuracy) -> bool:
    return accuracy.samples > 0 and bound.holds(accuracy.rms_mm, accuracy.max_mm)
