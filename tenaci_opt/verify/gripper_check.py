"""The gripper's actions, judged on the world and the servo model rather than on what the plan
says of them: each timed action is of the kind the world replay finds (a grasp closes on the
object there, a release lets go of the one carried), of that object's width, ends where its
kind must (a grasp on the faces, a release clear of them), and the arm's hold covers the
action as the model runs it with the plan's own openings and profile. Also the fingers'
opening at every set-point while they move as the arm does (after a release, as they go on
opening), which the clearance check then checks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..plans.plan import Plan
from ..plans.verification import GripperActionCheck, GripperReport
from ..robot.gripper import FINGER_CLOSED_M, FINGER_OPEN_M
from ..servo import ProfileRegisters, ServoParams
from ..servo.gripper_motion import (
    GRASP,
    RELEASE,
    GripperMove,
    contact_opening,
    done_time,
    grasp_end,
    simulate_gripper,
)
from ..world.replay import Replay

WIDTH_TOLERANCE = 0.0005  # m between the plan's width of an object and the world's
RELEASE_GAP = 0.0005  # m the pads must have left a released object's faces by, at least
EXECUTOR_PERIOD = 0.01  # s: the executor's default; its pre-flight passes its own


@dataclass(frozen=True)
class FingerSweep:
    """Per stage, the fingers' opening (m) at its set-points while they move (with the
    opening where the stage starts first), or None where they stand at the replay's."""

    openings: tuple[np.ndarray | None, ...]


def check_gripper(plan: Plan, replayed: Replay, period: float = EXECUTOR_PERIOD,
                  params: ServoParams | None = None) -> tuple[GripperReport, FingerSweep]:
    from ..planners.gripper_schedule import LOOKAHEAD_CYCLES, io_delay, stream_lead

    events = {e.stage: e for e in replayed.events}
    lead_cycles = math.ceil(stream_lead(period, params) / period - 1e-9)
    io = io_delay(params)
    actions: list[GripperActionCheck] = []
    problems: list[str] = []
    sweeps: list[np.ndarray | None] = [None] * len(plan.stages)
    fingers = plan.waypoints[0].gripper if plan.waypoints else None
    for k, stage in enumerate(plan.stages):
        if not FINGER_CLOSED_M - 1e-9 <= stage.gripper <= FINGER_OPEN_M + 1e-9:
            problems.append(f"stage {k}: the gripper opening {stage.gripper:.5f} m is outside "
                            f"the fingers' travel, {FINGER_CLOSED_M}..{FINGER_OPEN_M} m")
        action = stage.gripper_action
        changed = fingers is None or abs(stage.gripper - fingers) > 1e-9
        start, fingers = fingers, stage.gripper
        if action is None:
            if changed and start is not None:
                actions.append(GripperActionCheck(stage=k, timed=False))
            continue
        event = events.get(k)
        kind = {"grasp": GRASP, "release": RELEASE}.get(event.kind if event else "", "move")
        width = event.width if event is not None and kind in (GRASP, RELEASE) else None
        row: dict[str, Any] = {"stage": k, "timed": True, "kind": action.kind,
                               "hold_s": action.hold_s}
        trouble = []
        if action.kind != kind:
            trouble.append(f"planned as a {action.kind}, the world makes it a {kind}")
        if (width is None) != (action.width is None) or (
                width is not None and action.width is not None
                and abs(width - action.width) > WIDTH_TOLERANCE):
            trouble.append(f"width {action.width} m, the object's is {width}")
        registers = ProfileRegisters(action.span_ms, action.acceleration_ms)
        move = GripperMove(start if start is not None else stage.gripper, stage.gripper,
                           registers, width)
        if kind == GRASP and abs(action.done - grasp_end(move)) > 1e-6:
            trouble.append(f"a grasp must end on the faces ({grasp_end(move):.5f} m), "
                           f"not {action.done:.5f} m")
        if kind == RELEASE and width is not None \
                and action.done < contact_opening(width + 2 * RELEASE_GAP) - 1e-9:
            trouble.append(f"the arm leaves with the pads {action.done:.5f} m open, not clear "
                           f"of the {width * 1000:.1f} mm object's faces")
        if start is None or not changed:
            trouble.append("times a command that changes nothing")
        if not trouble:
            seconds = done_time(kind, move, action.done, params)
            row["modelled_s"] = seconds
            allowed = action.hold_s - (LOOKAHEAD_CYCLES + lead_cycles) * period - io + 1e-6
            if seconds is None or seconds > allowed:
                trouble.append(f"the hold of {action.hold_s:.3f} s leaves the gripper "
                               f"{max(allowed, 0.0):.3f} s; the model takes "
                               + ("forever" if seconds is None else f"{seconds:.3f} s"))
            else:
                departure = action.hold_s - (LOOKAHEAD_CYCLES - 1 + lead_cycles) * period
                _sweep(plan, k, move, departure, sweeps, params)
        if trouble:
            row["problems"] = tuple(trouble)
            problems.append(f"stage {k}: {'; '.join(trouble)}")
        actions.append(GripperActionCheck(**row))
    report = GripperReport(passed=not problems, actions=tuple(actions),
                           problems=tuple(problems), period_s=period)
    return report, FingerSweep(tuple(sweeps))


def _sweep(plan: Plan, k: int, move: GripperMove, departure: float, sweeps, params):
    """The fingers' openings over the stages after stage k's command, the arm leaving
    `departure` s after it, until they stop or the next command."""
    response = simulate_gripper(move, params)
    start = departure
    for later in range(k + 1, len(plan.stages)):
        stage = plan.stages[later]
        times = start + np.concatenate([[0.0], stage.t])
        openings = response.opening_at(times)
        if np.ptp(openings) > 1e-6:
            sweeps[later] = openings
        start += stage.duration
        if start >= response.t[-1] or stage.gripper_action is not None:
            break
