"""How well the arm, as the servo model predicts it, does what a plan meant: the pen tip's
deviation from the intended strokes while drawing, and the deviation and settling at stops.

Times: a `ServoResponse` runs on the stream's clock; `clock` maps plan times to it
(`StreamedPlan.stream_time`, which counts the transition and the holds at gripper commands);
by default the two are the same.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import InvalidInputError
from ..core.polylines import nearest_on_segments
from ..plans.plan import Plan
from ..plans.waypoint import Role
from ..robot.arm import Arm
from ..robot.collision_bodies import body_frames
from .loads import INKS
from .model import ServoResponse

SETTLED = 0.0005  # m from the stop


@dataclass(frozen=True)
class DrawingAccuracy:
    rms_mm: float  # deviation from the strokes of what the pen tip marks on the paper
    max_mm: float
    drawing_time: float  # s from the first touch of the paper to the last (on the clock)
    samples: int
    # the same once the whole drawing is shifted onto the strokes as well as it goes (the
    # shape's error, which the eye judges; a uniform sag moves the drawing, not its shape)
    shape_rms_mm: float = float("nan")
    shape_max_mm: float = float("nan")
    shift_mm: float = float("nan")  # that shift's length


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
            current = [(w.x, w.y)] if w.role is Role.STOP else []
    if current and len(current) > 1:
        strokes.append(np.array(current))
    return strokes


def _offsets_to_polylines(points: np.ndarray, polylines: list[np.ndarray]) -> np.ndarray:
    """(n, 2) from points (n, 2) to the nearest point on any polyline."""
    starts = np.concatenate([p[:-1] for p in polylines])
    ends = np.concatenate([p[1:] for p in polylines])
    return nearest_on_segments(starts, ends, points) - points


def _distance_to_polylines(points: np.ndarray, polylines: list[np.ndarray]) -> np.ndarray:
    """(n,) distance from points (n, 2) to the nearest segment of any polyline."""
    return np.linalg.norm(_offsets_to_polylines(points, polylines), axis=1)


SHIFT_ROUNDS = 10  # of moving the marks by their mean offset to the strokes


def _shape_deviation(points: np.ndarray, polylines: list[np.ndarray]):
    """(n,) distance of the marks from the strokes once all are shifted by the one vector
    that brings them closest (iterated nearest points), and that vector."""
    shift = np.zeros(2)
    for _ in range(SHIFT_ROUNDS):
        shift += _offsets_to_polylines(points + shift, polylines).mean(axis=0)
    return _distance_to_polylines(points + shift, polylines), shift


def draws(plan: Plan) -> bool:
    """Whether the plan draws: it passes through drawing points."""
    return any(w.role is Role.PASS_THROUGH for w in plan.waypoints)


def pen_tip_in_link5(arm: Arm, plan: Plan) -> np.ndarray:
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
    """Plan times (k,) at which the pen marks the paper, the marks (k, 2) m, the intended
    strokes, and the drawing window (first, last)."""
    strokes = _strokes(plan)
    if not strokes:
        raise InvalidInputError("the plan draws nothing: it has no pass-through waypoints")
    first, last = _drawing_window(plan)
    # all the ink from the touch-down before the first stroke to the lift after the last
    # (a lagging arm may still be on the paper when the plan has lifted)
    t = np.arange(first, last + 0.5, step)
    tip_local = pen_tip_in_link5(arm, plan)
    link5 = body_frames(arm, response.at(clock(t)), 0.0).frames["link5"]
    tips = link5 @ tip_local
    inked = tips[:, 2] <= INKS
    return t[inked], tips[inked, :2], strokes, (first, last)


def _accuracy(deviation: np.ndarray, drawing_time: float,
              shape: np.ndarray | None = None, shift: np.ndarray | None = None
              ) -> DrawingAccuracy:
    if deviation.size == 0:
        return DrawingAccuracy(float("nan"), float("nan"), drawing_time, 0)
    accuracy = DrawingAccuracy(float(np.sqrt(np.mean(deviation**2))), float(deviation.max()),
                               drawing_time, int(deviation.size))
    if shape is None or shift is None:
        return accuracy
    return replace(accuracy, shape_rms_mm=float(np.sqrt(np.mean(shape**2))),
                   shape_max_mm=float(shape.max()), shift_mm=float(np.linalg.norm(shift)))


def _deviations(marks: np.ndarray, strokes: list[np.ndarray]):
    """The marks' deviation (mm) on the sheet and in shape, and the shape's shift (mm)."""
    if not marks.size:
        return np.zeros(0), np.zeros(0), np.zeros(2)
    shape, shift = _shape_deviation(marks, strokes)
    return _distance_to_polylines(marks, strokes) * 1000, shape * 1000, shift * 1000


def drawing_accuracy(arm: Arm, plan: Plan, response: ServoResponse, clock=_same,
                     step: float = 0.002) -> DrawingAccuracy:
    _, marks, strokes, (first, last) = _ink(arm, plan, response, clock, step)
    deviation, shape, shift = _deviations(marks, strokes)
    drawing_time = float(np.ravel(clock(last))[0] - np.ravel(clock(first))[0])
    return _accuracy(deviation, drawing_time, shape, shift)


def stroke_accuracy(arm: Arm, plan: Plan, response: ServoResponse, clock=_same,
                    step: float = 0.002) -> dict[str, DrawingAccuracy]:
    """The same per stage that ends on a drawing point (in an optimised plan, a stroke), by
    the stage's name; `drawing_time` is the stage's duration. The shape's error is each
    stroke's once the whole drawing is shifted."""
    t, marks, strokes, _ = _ink(arm, plan, response, clock, step)
    deviation, shape, shift = _deviations(marks, strokes)
    starts, ends = plan.stage_starts, plan.stage_ends
    out = {}
    for stage, start, end in zip(plan.stages, starts, ends, strict=True):
        if stage.waypoint < 0 or plan.waypoints[stage.waypoint].role is not Role.PASS_THROUGH:
            continue
        during = (t >= start) & (t < end)
        out[stage.name] = _accuracy(deviation[during], float(end - start), shape[during],
                                    shift)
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
