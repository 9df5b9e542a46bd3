"""The gripper's actions in a plan: each command's opening, profile and timing, and the arm's
hold on the stop for it (docs/gripper.md).

Two styles:
- "reference" (`baseline` and `baseline-scaled`, which keep the reference's program): the
  program's openings, full travel under the coursework's profile, the arm waiting until the
  fingers are there.
- "fast" (the optimised planner): a grasp closes from just wider than the cube and its play;
  a release opens only until the pads clear the cube, and the fingers go on opening, as the
  arm leaves, to what the next grasp needs. Each profile is as fast as the servo follows.

Either way the hold covers the stream's lag (the command goes out when the arm is on the
stop) and the modelled action, in whole periods: what the executor will take.
"""

from __future__ import annotations

import math
from dataclasses import replace

from ..core.errors import InvalidInputError, TenaciError
from ..plans.plan import GripperAction, Plan, Verification
from ..robot.arm import Arm
from ..robot.collision_bodies import GRIPPER_BODIES
from ..robot.gripper import FINGER_CLOSED_M, FINGER_OPEN_M
from ..robot.servo_params import BITS_PER_BYTE, STATUS_PACKET
from ..servo import ServoParams
from ..servo.gripper_motion import (
    GRASP,
    GRIPPER_TOLERANCE_TICKS,
    MOVE,
    RELEASE,
    GripperMove,
    contact_opening,
    done_time,
    fast_registers,
    grasp_end,
    opening_per_tick,
)
from ..servo.streaming import REFERENCE_REGISTERS, StreamSettings
from ..world.scene import Scene

PREGRASP_CLEARANCE = 0.003  # m each side of a cube: the holder's 2 mm of play and 1 to spare
RELEASE_CLEARANCE = 0.001  # m each side the pads leave a released cube before the arm goes
# m per finger a fast grasp's goal lies past the faces: the servo squeezes the cube with the
# loop's stiffness times that (about 1.6 N m), far more than a 10 g cube needs, and a release
# starts its profile that much from the faces
SQUEEZE = 0.001
STYLES = ("reference", "fast")
# cycles of a hold the gripper cannot use: the stream's goals leave the stop one cycle before
# the plan's clock does (ruckig aims a period ahead), and the executor decides on the last
# cycle's read whether they may
LOOKAHEAD_CYCLES = 2


class GripperTimingError(TenaciError):
    """A gripper action the servo model never sees finish."""


def stream_lead(period: float, params: ServoParams | None = None) -> float:
    """s the executor's stream trails its goals by: the lag its gripper commands wait out."""
    params = params or ServoParams()
    return StreamSettings.for_servos(params, period=period).lead_time


def hold_for(gripper_s: float, period: float, lead: float,
             params: ServoParams | None = None) -> float:
    """The arm's hold (s) for an action taking `gripper_s` from its command's arrival: the
    cycles until the arm is on the stop (the stream's `lead`), when the command goes out;
    those of the action and the bus's round trips (`io_delay`); and `LOOKAHEAD_CYCLES`."""
    cycles = LOOKAHEAD_CYCLES + math.ceil(lead / period - 1e-9) + math.ceil(
        (gripper_s + io_delay(params)) / period)
    return round(cycles * period, 9)


def io_delay(params: ServoParams | None = None) -> float:
    """s the bus adds between a gripper command and seeing it done: the round trips of the
    command's write and of the state read that finds it done (packet, reply and the
    adapter's latency each way)."""
    params = params or ServoParams()
    round_trip = params.write_delay() + STATUS_PACKET * BITS_PER_BYTE / params.baud_rate \
        + params.latency
    return 2 * round_trip


def timed_action(kind: str, move: GripperMove, done: float, period: float, lead: float,
                 params: ServoParams | None = None) -> GripperAction:
    seconds = done_time(kind, move, done, params)
    if seconds is None:
        raise GripperTimingError(f"a gripper {kind} from {move.start * 1000:.1f} to "
                                 f"{move.goal * 1000:.1f} mm never finishes")
    return GripperAction(kind, round(done, 7), move.width, move.registers.span_ms,
                         move.registers.acceleration_ms, round(seconds, 4),
                         hold_for(seconds, period, lead, params))


def schedule_gripper(plan: Plan, arm: Arm, scene: Scene, style: str = "fast",
                     period: float = 0.01, params: ServoParams | None = None,
                     wide: frozenset[int] = frozenset()) -> Plan:
    """`plan` with each gripper command timed (and, in the "fast" style, its openings set as
    the module says), for an executor streaming at `period`. Between a release and the next
    grasp the fingers keep one opening: the program's in the stretches `wide` names (by the
    stage of the release that starts them; -1: from the start), the narrow one elsewhere."""
    from ..world.replay import replay

    if style not in STYLES:
        raise InvalidInputError(f"gripper style {style!r}: allowed {list(STYLES)}")
    events = replay(plan, arm, scene).events
    return _scheduled(plan, arm, events, style, set(wide), period, stream_lead(period, params),
                      params)


def stretches_touching(plan: Plan, arm: Arm, scene: Scene, verification: Verification
                       ) -> frozenset[int]:
    """The narrow stretches of a "fast" `plan` in which its `verification` found the
    fingers touching something: those to give the program's opening."""
    from ..world.replay import replay

    events = replay(plan, arm, scene).events
    stretches = _stretches(plan, events)
    contacts = verification.report.clearance.collisions if verification.report else ()
    kept = set(plan.settings.get("gripper", {}).get("program_openings", ()))
    return frozenset(stretches[c.stage] for c in contacts
                     if c.body in GRIPPER_BODIES and not _carrying(events, c.stage)) - kept


def narrowed_waypoints(waypoints, scheduled: Plan, arm: Arm, scene: Scene,
                       stretches: frozenset[int]):
    """`waypoints` (a plan's, before its schedule) with the openings the "fast" `scheduled`
    plan gives the fingers in `stretches`: planned again so, the optimiser keeps the narrow
    fingers, not the program's wide ones, clear of what is around them."""
    from ..world.replay import replay

    stretch_of = _stretches(scheduled, replay(scheduled, arm, scene).events)
    out = list(waypoints)
    for m, stretch in enumerate(stretch_of):
        if stretch not in stretches:
            continue
        # the fingers keep, through stage m, what the end of the stage before commanded
        if m == 0:
            out[0] = replace(out[0], gripper=scheduled.waypoints[0].gripper)
        else:
            before = scheduled.stages[m - 1]
            out[before.waypoint] = replace(out[before.waypoint], gripper=before.gripper)
    return tuple(out)


def _carrying(events, k: int) -> bool:
    """Whether stage k carries an object: the fingers on its faces, not at an opening."""
    carried = False
    for e in sorted(events, key=lambda e: e.stage):
        if e.stage >= k:
            break
        carried = e.kind == "grasp"
    return carried


def _stretches(plan: Plan, events) -> list[int]:
    """Per stage, the stage of the release its fingers' opening was set at (-1: the start)."""
    releases = {e.stage for e in events if e.kind == "release"}
    out, last = [], -1
    for k in range(len(plan.stages)):
        out.append(last)
        if k in releases:
            last = k
    return out


def _scheduled(plan: Plan, arm: Arm, events, style: str, wide: set[int], period: float,
               lead: float, params: ServoParams | None) -> Plan:
    """The plan with its commands timed; in the "fast" style narrow, except in the stretches
    after the releases in `wide` (-1: from the start), where the fingers open to the
    program's opening before the arm leaves."""
    by_stage = {e.stage: e for e in events}
    grasp_widths = [(e.stage, e.width) for e in events if e.kind == "grasp"]

    def next_width(after: int) -> float | None:
        return next((w for k, w in grasp_widths if k > after), None)

    first = plan.waypoints[0].gripper if plan.waypoints else arm.gripper.opening("open")
    fingers = first
    if style == "fast" and -1 not in wide and (width := next_width(-1)) is not None:
        fingers = pregrasp_opening(width)
    waypoints = (replace(plan.waypoints[0], gripper=fingers), *plan.waypoints[1:]) \
        if plan.waypoints else ()
    stages, asked = [], first
    for k, stage in enumerate(plan.stages):
        if abs(stage.gripper - asked) <= 1e-9:
            stages.append(replace(stage, gripper=fingers, gripper_action=None))
            continue
        asked = stage.gripper
        event = by_stage.get(k)
        kind = {"grasp": GRASP, "release": RELEASE}.get(event.kind if event else "", MOVE)
        width = event.width if event is not None and kind in (GRASP, RELEASE) else None
        goal, done = stage.gripper, stage.gripper
        if style == "fast":
            if kind == RELEASE:
                assert width is not None  # the world's releases know what they let go of
                ahead = next_width(k) or width
                if k in wide:  # the arm leaves once the fingers are all the way open
                    done = goal - GRIPPER_TOLERANCE_TICKS * opening_per_tick()
                else:
                    goal = max(pregrasp_opening(ahead), clear_opening(width))
                    done = clear_opening(width)
            elif kind == GRASP:
                assert width is not None  # the world's grasps know what they close on
                goal = max(contact_opening(width) - SQUEEZE, FINGER_CLOSED_M)
            elif kind == MOVE and goal > fingers and (ahead := next_width(k)) is not None \
                    and k not in wide:
                goal = done = pregrasp_opening(ahead)
            registers = fast_registers(fingers, goal, params)
        else:
            registers = REFERENCE_REGISTERS
            if goal > fingers:  # an opening: the arm waits until the fingers are there
                done = goal - GRIPPER_TOLERANCE_TICKS * opening_per_tick()
        move = GripperMove(fingers, goal, registers, width)
        if kind == GRASP:
            done = grasp_end(move)
        action = timed_action(kind, move, done, period, lead, params)
        stages.append(replace(stage, gripper=goal, gripper_action=action))
        fingers = goal
    return replace(plan, waypoints=waypoints, stages=tuple(stages),
                   settings={**plan.settings, "gripper": {
                       "style": style, "period": period, "lead_s": round(lead, 6),
                       "program_openings": sorted(wide)}})


def pregrasp_opening(width: float) -> float:
    """The opening a grasp of an object `width` m across closes from (at most fully open)."""
    return min(contact_opening(width + 2 * PREGRASP_CLEARANCE), FINGER_OPEN_M)


def clear_opening(width: float) -> float:
    """The opening at which the pads have left the faces of a released object (at most fully
    open)."""
    return min(contact_opening(width + 2 * RELEASE_CLEARANCE), FINGER_OPEN_M)
