"""How well the real arm draws against how long it takes, as the servo model predicts it over
its parameter band (`servo.band`): each drawing is simulated under every parameter set, with
gravity and the pen's drag on the joints, and reported as its median and its worst case.

- The baseline's knobs: its set-point period and a uniform time scale, streamed as the
  coursework did (`coursework_stream`: four acknowledged writes per set-point at 115200 Bd,
  then 25 ms), so its time is the time the lab's arm really took.
- The optimiser's minimum-time drawing under a tracking bound, the pen landing and lifting at
  `PEN_LEG_SPEED` and `PEN_LIFT_SPEED`: solve, stream with ruckig
  (10 ms, 30/10 ms profile, 1 Mbps), optionally pre-compensate the goals
  (`servo.compensation`), simulate over the band, and find each stroke's own pace
  (`stroke_paces`) by halving, a bounded number of rounds, keeping the bound in the band's
  worst case.

The bound is on the drawing's shape (`DrawingAccuracy.shape_max_mm`): a uniform sag moves the
whole drawing on the sheet, which the report gives apart (`shift_mm`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..core.errors import InvalidInputError
from ..pipeline import plan_task
from ..planners.optimised.planner import OptimisedPlanner
from ..planners.optimised.solve import USUAL_TOLERANCE_XY, OptimiserSettings
from ..plans.plan import Plan
from ..program.params import BaselineParams
from ..robot.arm import Arm
from ..robot.servo_params import FACTORY_P_GAIN, JOINT_P_GAIN, ServoParams, loop_gain
from ..servo.band import BAND_SAMPLES, band_params
from ..servo.compensation import eased_in, modelled_loads
from ..servo.coursework_stream import COURSEWORK_BAUD, coursework_stream
from ..servo.loads import with_pen
from ..servo.model import CommandStream, simulate
from ..servo.streaming import StreamSettings, stream_plan
from ..servo.tracking import DrawingAccuracy, drawing_accuracy, stroke_accuracy

REFERENCE_BAUD = COURSEWORK_BAUD
SLOWEST_PACE = 0.1  # strokes ten times slower than the optimiser's fastest
MIN_CORRIDOR_MM = 0.1  # narrower stroke corridors take minutes to plan (0.03 mm: 140 s)
PEN_LEG_TOLERANCE = 0.00001  # m: the pen comes down onto its stroke and leaves it straight
# m/s the pen comes down onto the paper and leaves it: landing at the joints' speed, the servos'
# unequal lags mark a tail of up to 1.4 mm in the band's worst case (benchmarks/RESULTS.md)
PEN_LEG_SPEED = 0.02
# m/s it leaves the paper: as the tip lifts, the arm springs back from the drag it carried, and
# a faster lift takes the tip out of the ink before the spring-back marks (benchmarks/RESULTS.md)
PEN_LIFT_SPEED = 0.04
SCALE_ROUNDS = 14  # of bisecting the baseline's time scale for a time on the arm: within 0.1%
PACE_STEPS = 6  # halvings (in log scale) of a stroke's pace between 0.1 and 1: within 4%
# m from the TCP to the pen tip (the TCP's height while drawing): a pitch error moves the tip
# this much
PEN_LENGTH = BaselineParams.pen_z


def drawing_params(base: ServoParams | None = None) -> ServoParams:
    """The nominal servo model while drawing: `base` with the pen's weight and drag."""
    return with_pen(base or ServoParams())


def drawing_band(base: ServoParams | None = None, samples: int = BAND_SAMPLES,
                 seed: int = 0, p_gain: float = JOINT_P_GAIN) -> list[ServoParams]:
    """The band's parameter sets for a drawing (the first is the nominal one), on servos at
    Position P Gain `p_gain` (default: what the executor writes)."""
    return band_params(drawing_params(base), samples, seed, p_gain=p_gain)


def coursework_params() -> ServoParams:
    """The nominal model of the coursework's arm: its bus, and the factory's P gain."""
    return drawing_params(ServoParams(baud_rate=REFERENCE_BAUD,
                                      position_gain=round(loop_gain(FACTORY_P_GAIN), 2)))


def coursework_band(samples: int = BAND_SAMPLES, seed: int = 0) -> list[ServoParams]:
    """The band of the coursework's arm, which the reference's drawings ran on."""
    return drawing_band(coursework_params(), samples, seed, FACTORY_P_GAIN)


class TrackingBoundError(InvalidInputError):
    """No pace the optimiser tries draws within the bound."""


@dataclass(frozen=True)
class TrackingBound:
    """At most `rms_mm` and `max_mm` of the drawing's shape error, in every parameter set."""

    rms_mm: float
    max_mm: float

    def __post_init__(self):
        for name in ("rms_mm", "max_mm"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not value > 0:
                raise InvalidInputError(f"tracking bound {name} = {value!r}: must be > 0 mm")

    def holds(self, accuracies) -> bool:
        """Whether every accuracy (one, or one per parameter set) keeps the bound."""
        if isinstance(accuracies, DrawingAccuracy):
            accuracies = (accuracies,)
        return all(a.samples > 0 and a.shape_rms_mm <= self.rms_mm
                   and a.shape_max_mm <= self.max_mm for a in accuracies)


VISIBLE = TrackingBound(0.5, 0.5)  # mm: a pen line is about 0.5 mm wide


@dataclass(frozen=True)
class TradeoffPoint:
    planner: str
    setting: str  # the knob's value, in words
    task_time: float  # s the arm moves for (gripper actions aside, for every planner)
    drawing_time: float  # s, first touch of the paper to the last
    band: tuple[DrawingAccuracy, ...]  # one per parameter set; the first is the nominal
    compensated: bool = False
    plan: Plan | None = field(default=None, repr=False, compare=False)  # the optimised one

    @property
    def nominal(self) -> DrawingAccuracy:
        return self.band[0]

    def worst(self, measure: str) -> float:
        """The largest of one `DrawingAccuracy` measure over the band."""
        return float(max(getattr(a, measure) for a in self.band))

    def median(self, measure: str) -> float:
        return float(np.median([getattr(a, measure) for a in self.band]))

    @property
    def rms_mm(self) -> float:
        return self.nominal.rms_mm

    @property
    def max_mm(self) -> float:
        return self.nominal.max_mm


def simulated_drawing(arm: Arm, plan: Plan, command: CommandStream, clock,
                      band: list[ServoParams], compensate: bool, lead: float = 0.0,
                      own_model: bool = False) -> tuple[list[DrawingAccuracy], list[dict]]:
    """The drawing's accuracy, and each stroke's, under every parameter set of the band;
    compensated for the nominal (first) set's loads, if asked: each goal for the load where
    the arm is meant to be `lead` s after it is written. With `own_model`, each set is
    compensated for its own parameters instead, as a perfect calibration would."""
    # each set's loads, as the executor's compensation has them (`modelled_loads`)
    modelled = [modelled_loads(arm, plan, clock, params) for params in band]
    nominal_loads, nominal_params = modelled[0]
    nominal = eased_in(command, nominal_loads, lead, nominal_params) if compensate else command
    whole, strokes = [], []
    for load, params in modelled:
        goals = eased_in(command, load, lead, params) if own_model else nominal
        response = simulate(goals, params, loads=load)
        whole.append(drawing_accuracy(arm, plan, response, clock))
        strokes.append(stroke_accuracy(arm, plan, response, clock))
    return whole, strokes


def _baseline_streamed(task: str | Path, arm: Arm, period: float, scale: float,
                       verify: bool = True):
    """The baseline with its trajectory times x `scale`, sampled every `period`, and its
    goals as the coursework streamed them."""
    plan = plan_task(task, "baseline", arm, period=period / scale, verify=verify).plan
    plan = replace(plan, stages=tuple(s.retimed(scale) for s in plan.stages))
    return plan, coursework_stream(plan)


def coursework_scale(task: str | Path, arm: Arm, period: float, seconds: float) -> float:
    """The time scale at which the baseline takes `seconds` on the coursework's bus (set-points
    fall on each stage's own grid, so the time is only nearly proportional to the scale)."""
    def miss(scale):
        return _baseline_streamed(task, arm, period, scale, verify=False)[1].duration - seconds

    low, high = 0.05, 20.0  # the time grows with the scale, by steps: bisect, keep the nearest
    best, best_miss = min(((s, miss(s)) for s in (low, high)), key=lambda e: abs(e[1]))
    for _ in range(SCALE_ROUNDS):
        middle = np.sqrt(low * high)
        off = miss(middle)
        if abs(off) < abs(best_miss):
            best, best_miss = middle, off
        low, high = (middle, high) if off < 0 else (low, middle)
    return float(best)


def baseline_point(task: str | Path, arm: Arm, period: float, scale: float,
                   band: list[ServoParams] | None = None) -> TradeoffPoint:
    """The baseline with its trajectory times x `scale`, sampled every `period`, streamed as
    the coursework did (`coursework_scale` finds the scale for a time on the arm)."""
    band = band or [coursework_params()]
    band = [replace(p, baud_rate=REFERENCE_BAUD) for p in band]
    plan, stream = _baseline_streamed(task, arm, period, scale)
    whole, _ = simulated_drawing(arm, plan, stream.command, stream.stream_time, band, False)
    return TradeoffPoint("baseline", f"period {period:g} s, plan {plan.duration:.1f} s",
                         stream.duration, whole[0].drawing_time, tuple(whole))


def optimised_point(task: str | Path, arm: Arm, pace: float = 1.0,
                    band: list[ServoParams] | None = None,
                    stream: StreamSettings | None = None,
                    corridor_mm: float | None = None,
                    stroke_paces: dict[str, float] | None = None,
                    compensate: bool = False) -> TradeoffPoint:
    """The optimised drawing at `pace` (single strokes at `stroke_paces`, by the name of the
    drawing point each ends on), its strokes planned within `corridor_mm` of their lines
    (default: the optimiser's 0.5 mm), streamed and simulated over the band."""
    return _optimised(task, arm, pace, band, stream, corridor_mm, stroke_paces, compensate)[0]


def own_model_point(task: str | Path, arm: Arm, pace: float,
                    band: list[ServoParams]) -> TradeoffPoint:
    """The optimised drawing at `pace` with each parameter set's goals compensated for that
    set's own parameters: what the compensation leaves on an arm calibrated perfectly."""
    return _optimised(task, arm, pace, band, None, None, None, True, own_model=True)[0]


def _optimised(task: str | Path, arm: Arm, pace: float, band: list[ServoParams] | None,
               stream: StreamSettings | None, corridor_mm: float | None,
               stroke_paces: dict[str, float] | None, compensate: bool, own_model: bool = False
               ) -> tuple[TradeoffPoint, dict[str, list[DrawingAccuracy]]]:
    """The point, and each stroke's accuracy over the band (`stroke_accuracy`)."""
    band = band or [drawing_params()]
    stroke_paces = dict(stroke_paces or {})
    settings = replace(OptimiserSettings(), drawing_pace=pace,
                       stroke_paces=tuple(sorted(stroke_paces.items())),
                       pen_leg_tolerance=PEN_LEG_TOLERANCE, pen_leg_speed=PEN_LEG_SPEED,
                       pen_lift_speed=PEN_LIFT_SPEED)
    if corridor_mm is not None:
        settings = replace(settings, tolerance_xy=corridor_mm / 1000,
                           tolerance_pitch=min(settings.tolerance_pitch,
                                               corridor_mm / 1000 / PEN_LENGTH))
    plan = plan_task(task, OptimisedPlanner(settings), arm).plan
    streamed = stream_plan(plan, arm.limits, stream or StreamSettings.for_servos(band[0]))
    whole, strokes = simulated_drawing(arm, plan, streamed.command, streamed.stream_time, band,
                                       compensate, streamed.arrival_lag, own_model)
    setting = f"pace {pace:.3f}"
    if stroke_paces:
        setting += (f", {len(stroke_paces)} strokes at {min(stroke_paces.values()):.2f}-"
                    f"{max(stroke_paces.values()):.2f}")
    if compensate:
        setting += ", compensated" + (" for each set's own model" if own_model else "")
    point = TradeoffPoint("optimised", setting, plan.duration,
                          whole[0].drawing_time, tuple(whole), compensate, plan)
    by_stroke = {name: [s[name] for s in strokes] for name in strokes[0]}
    return point, by_stroke


def on_band(arm: Arm, point: TradeoffPoint, band: list[ServoParams]) -> TradeoffPoint:
    """An optimised `point`'s own plan simulated over another band: a choice made on one
    sample of the band, checked on a fresh one."""
    if point.plan is None:
        raise InvalidInputError(f"the point {point.setting!r} keeps no plan to simulate")
    streamed = stream_plan(point.plan, arm.limits, StreamSettings.for_servos(band[0]))
    whole, _ = simulated_drawing(arm, point.plan, streamed.command, streamed.stream_time, band,
                                 point.compensated, streamed.arrival_lag)
    return replace(point, band=tuple(whole))


def fastest_within(task: str | Path, arm: Arm, bound: TrackingBound,
                   band: list[ServoParams] | None = None, rounds: int = PACE_STEPS,
                   compensate: bool = False) -> TradeoffPoint:
    """The fastest optimised drawing whose simulated pen tip keeps `bound` in every parameter
    set of the band that these rounds find. The strokes are planned within a third of the
    bound's max (0.1 to 0.5 mm; below 0.1 mm the NLP keeps its usual 0.5 mm). First one pace
    for the whole drawing, halved in log scale between the slowest that kept the bound and
    the fastest that did not. Then each stroke (from corner to corner: the pen rests at each)
    gets its own pace: one the band draws within the bound at full pace keeps it; for the
    others, round by round, all in one plan, each pace is halved the same way, from the whole
    drawing's pace up. Every stroke within the bound puts the whole drawing within it, but
    for the pen's landings and lifts."""
    usual = USUAL_TOLERANCE_XY * 1000
    corridor = bound.max_mm / 3
    corridor = usual if corridor < MIN_CORRIDOR_MM else min(corridor, usual)

    def solve(pace, paces):
        return _optimised(task, arm, pace, band, None, corridor, paces, compensate)

    point, strokes = solve(1.0, None)
    if bound.holds(point.band):
        return point
    best, _ = solve(SLOWEST_PACE, None)
    if not bound.holds(best.band):
        raise TrackingBoundError(
            f"no pace meets the tracking bound rms <= {bound.rms_mm} mm, max <= "
            f"{bound.max_mm} mm of the shape in every parameter set: even at pace "
            f"{SLOWEST_PACE} the worst draws with rms {best.worst('shape_rms_mm'):.3f} mm, "
            f"max {best.worst('shape_max_mm'):.3f} mm (strokes planned within "
            f"{corridor:.2f} mm); ask for at least that")
    kept, missed = SLOWEST_PACE, 1.0
    for _ in range(rounds):
        pace = float(np.sqrt(kept * missed))
        uniform, _ = solve(pace, None)
        if bound.holds(uniform.band):
            kept, best = pace, uniform
        else:
            missed = pace
    drawn = {name: a for name, a in strokes.items() if all(x.samples for x in a)}
    keeps = {name: 1.0 if bound.holds(a) else kept for name, a in drawn.items()}
    misses = dict.fromkeys(keeps, 1.0)
    for _ in range(rounds):
        paces = {name: float(np.sqrt(keeps[name] * misses[name])) if keeps[name] < 1 else 1.0
                 for name in keeps}
        point, strokes = solve(1.0, paces)
        if bound.holds(point.band) and point.task_time < best.task_time:
            best = point
        for name, pace in paces.items():
            if pace == 1.0:
                continue
            if name in strokes and bound.holds(strokes[name]):
                keeps[name] = pace
            else:
                misses[name] = pace
    point, _ = solve(1.0, keeps)
    if bound.holds(point.band) and point.task_time < best.task_time:
        best = point
    return best
