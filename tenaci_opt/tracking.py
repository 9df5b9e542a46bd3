"""How well the arm, as the servo model predicts it, does what a plan meant: the pen tip's
deviation from the intended strokes while drawing, and the deviation and settling at stops.

Times: a `ServoResponse` runs on the stream's clock; `clock` maps plan times to it
(`StreamedPlan.stream_time`, which counts the transition and the holds at gripper commands);
by default the two are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .arm import Arm
from .errors import InvalidInputError
from .plan import Plan
from .polylines import nearest_on_segments
from .robot_geometry import body_frames
from .servo.model import ServoResponse
from .waypoint import Role

INKS = 0.0005  # m: a pen tip this close to the paper (or into it) leaves a mark
SETTLED = 0.0005  # m from the stop


@dataclass(frozen=True)
class DrawingAccuracy:
    rms_mm: float  # deviation from the strokes of what the pen tip marks on the paper
    max_mm: float
    drawing_time: float  # s from the first touch of the paper to the last
    samples: int


@dataclass(frozen=True)
class StopAccuracy:
    name: str
    deviation_mm: float  # TCP from the stop when the plan reaches it
    settling_time: float  # s until it comes within SETTLED of it (inf: not before the plan
    # moves on)


def _strokes(plan: Plan) -> list[np.ndarray]:
    """The intended strokes: (k, 2) xy polylines, from each pen-down stop through the
    pass-through points that follow it."""
    strokes, current = [], None
    for w in plan.waypoints:
        if w.role is Role.PASS_THROUGH:
            if current is None:
                current = []
            current.append((w.x, w.y))
        else:
            if current and len(current) > 1:
                strokes.append(np.array(current))
            current = [(w.x, w.y)] if w.role is Role.STOP else None
    if current and len(current) > 1:
        strokes.append(np.array(current))
    return strokes


def _distance_to_polylines(points: np.ndarray, polylines: list[np.ndarray]) -> np.ndarray:
    """(n,) distance from points (n, 2) to the nearest segment of any polyline."""
    starts = np.concatenate([p[:-1] for p in polylines])
    ends = np.concatenate([p[1:] for p in polylines])
    return np.linalg.norm(points - nearest_on_segments(starts, ends, points), axis=1)


def _pen_tip_in_link5(arm: Arm, plan: Plan) -> np.ndarray:
    """Where the pen tip sits in the link5 frame: under the TCP on the paper (z = 0) at the
    first drawing point."""
    first = next(w for w in plan.waypoints if w.role is Role.PASS_THROUGH)
    q = arm.ik_one(first.pose, name=first.name)
    link5 = body_frames(arm, q, 0.0).frames["link5"]
    return np.linalg.solve(link5, [first.x, first.y, 0.0, 1.0])


def _drawing_window(plan: Plan) -> tuple[float, float]:
    """Plan times at which it reaches the stop before its first drawing point and the stop
    after its last one."""
    roles = [w.role for w in plan.waypoints]
    passes = [i for i, r in enumerate(roles) if r is Role.PASS_THROUGH]
    before = max(i for i in range(passes[0]) if roles[i] is Role.STOP)
    after = min(i for i in range(passes[-1], len(roles)) if roles[i] is Role.STOP)
    reached = {s.waypoint: float(t) for s, t in zip(plan.stages, plan.stage_ends, strict=True)}
    return reached[before], reached[after]


def _same(t):
    return np.asarray(t, float)


def _ink(arm: Arm, plan: Plan, response: ServoResponse, clock, step: float):
    """Plan times (k,) at which the pen marks the paper, the mark's deviation from the strokes
    there (mm), and the drawing window (first, last)."""
    strokes = _strokes(plan)
    if not strokes:
        raise InvalidInputError("the plan draws nothing: it has no pass-through waypoints")
    first, last = _drawing_window(plan)
    # all the ink from the touch-down before the first stroke to the lift after the last
    # (a lagging arm may still be on the paper when the plan has lifted)
    t = np.arange(first, last + 0.5, step)
    tip_local = _pen_tip_in_link5(arm, plan)
    link5 = body_frames(arm, response.at(clock(t)), 0.0).frames["link5"]
    tips = link5 @ tip_local
    inked = tips[:, 2] <= INKS
    deviation = _distance_to_polylines(tips[inked, :2], strokes) * 1000 if inked.any() \
        else np.zeros(0)
    return t[inked], deviation, (first, last)


def _accuracy(deviation: np.ndarray, drawing_time: float) -> DrawingAccuracy:
    if deviation.size == 0:
        return DrawingAccuracy(float("nan"), float("nan"), drawing_time, 0)
    return DrawingAccuracy(float(np.sqrt(np.mean(deviation**2))), float(deviation.max()),
                           drawing_time, int(deviation.size))


def drawing_accuracy(arm: Arm, plan: Plan, response: ServoResponse, clock=_same,
                     step: float = 0.002) -> DrawingAccuracy:
    _, deviation, (first, last) = _ink(arm, plan, response, clock, step)
    return _accuracy(deviation, last - first)


def stroke_accuracy(arm: Arm, plan: Plan, response: ServoResponse, clock=_same,
                    step: float = 0.002) -> dict[str, DrawingAccuracy]:
    """The same per stage that ends on a drawing point (in an optimised plan, a stroke), by
    the stage's name; `drawing_time` is the stage's duration."""
    t, deviation, _ = _ink(arm, plan, response, clock, step)
    starts, ends = plan.stage_starts, plan.stage_ends
    out = {}
    for stage, start, end in zip(plan.stages, starts, ends, strict=True):
        if stage.waypoint < 0 or plan.waypoints[stage.waypoint].role is not Role.PASS_THROUGH:
            continue
        during = (t >= start) & (t < end)
        out[stage.name] = _accuracy(deviation[during], float(end - start))
    return out


def stop_accuracy(arm: Arm, plan: Plan, response: ServoResponse,
                  clock=_same) -> list[StopAccuracy]:
    """At each stop the plan reaches: the TCP's deviation then, and the time to settle."""
    out = []
    ends = plan.stage_ends
    for k, (stage, end) in enumerate(zip(plan.stages, ends, strict=True)):
        target = plan.waypoints[stage.waypoint] if stage.waypoint >= 0 else None
        if target is None or target.role is not Role.STOP:
            continue
        # until the plan moves on (its next stage ends), or the response ends
        until = ends[k + 1] if k + 1 < len(ends) else np.inf
        arrive, leave = clock(end), clock(until - 1e-9) if np.isfinite(until) else np.inf
        window = response.t[(response.t >= arrive) & (response.t <= leave)]
        if window.size == 0:
            continue
        error = np.linalg.norm(arm.pose(response.at(window))[:, :3] - target.pose[:3], axis=1)
        inside = np.flatnonzero(error <= SETTLED)
        settling = float(window[inside[0]] - window[0]) if inside.size else float("inf")
        out.append(StopAccuracy(target.name, float(error[0] * 1000), settling))
    return out
