"""Drawing accuracy against time, as the servo model predicts it.

- The baseline's knobs: its set-point period and a uniform time scale, streamed the
  coursework's way (every set-point a goal, Profile Velocity 200 ms, Profile Acceleration
  50 ms, at 115200 Bd as the lab robots ran).
- The optimiser's minimum-time drawing under a tracking bound: solve, stream with ruckig
  (10 ms, 30/10 ms profile, 1 Mbps), simulate, and slow down the strokes the simulated pen
  tip draws outside the bound (`stroke_paces`), a bounded number of rounds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .arm import Arm
from .errors import InvalidInputError
from .optimise.solve import OptimiserSettings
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
PACE_STEPS = 5  # halvings (in log scale) of the whole drawing's pace: within 4% of the best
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
                       stroke_paces=tuple(sorted(stroke_paces.items())))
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
                   params: ServoParams | None = None, rounds: int = 6) -> TradeoffPoint:
    """The fastest optimised drawing whose simulated pen tip keeps `bound` that these rounds
    find. The strokes are planned within a third of the bound's max (0.1 to 0.5 mm; below
    0.1 mm only the strokes put onto their lines can keep it, and the NLP keeps its usual 0.5
    mm). Then two searches, the faster answer kept: the whole drawing's pace, halved in
    log-scale steps between the slowest that keeps the bound and the fastest that does not;
    and, round by round from full pace, each stroke the model draws outside the bound slowed
    down by what it misses by (the servos' error grows about as the square of a stroke's
    speed: the pull of its curves, the lag at its corners), the others left as fast as they
    are."""
    corridor = bound.max_mm / 3
    corridor = 0.5 if corridor < MIN_CORRIDOR_MM else min(corridor, 0.5)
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
    keeps, misses = SLOWEST_PACE, 1.0
    for _ in range(PACE_STEPS):
        pace = float(np.sqrt(keeps * misses))
        tried = optimised_point(task, arm, pace, params, corridor_mm=corridor)
        if bound.holds(tried.rms_mm, tried.max_mm):
            keeps, best = pace, tried
        else:
            misses = pace
    paces: dict[str, float] = {}
    for _ in range(rounds):
        for name, factor in _tightening(bound, point, strokes).items():
            paces[name] = max(SLOWEST_PACE, paces.get(name, 1.0) * factor)
        point, strokes = _optimised(task, arm, 1.0, params, None, corridor, paces)
        if bound.holds(point.rms_mm, point.max_mm):
            return point if point.task_time < best.task_time else best
    return best


def _tightening(bound: TrackingBound, point: TradeoffPoint,
                strokes: dict[str, DrawingAccuracy]) -> dict[str, float]:
    """By how much to slow down which strokes: each whose own max is over the bound's, and,
    when the whole drawing's rms is over, each whose rms is; by the square root of what it
    misses by (error about as speed squared), a little more for luck. If no stroke is to
    blame (the landings, the mix), all of them a little."""
    factors = {}
    for name, a in strokes.items():
        if not a.samples:
            continue
        short = 1.0
        if a.max_mm > bound.max_mm:
            short = bound.max_mm / a.max_mm
        if point.rms_mm > bound.rms_mm and a.rms_mm > bound.rms_mm:
            short = min(short, bound.rms_mm / point.rms_mm)
        if short < 1.0:
            factors[name] = float(np.clip(0.97 * np.sqrt(short), 0.5, 0.97))
    return factors or {name: 0.95 for name, a in strokes.items() if a.samples}
