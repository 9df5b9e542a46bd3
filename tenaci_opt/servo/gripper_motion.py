"""The gripper servo's motion, by the same servo model as the joints: how an opening or a
closing runs under a time-based profile, where the fingers stop on a cube, and when the arm
may go on. The plans' gripper timing, its verification and the bus emulator's gripper all
come from here (docs/gripper.md).

- A grasp closes onto an object: the fingers stop on its faces and the servo squeezes it.
  The grip holds once the fingers stand on the faces and the servo's current has risen to
  `GRIP_SHARE` of the squeeze's.
- A release, or any opening, is done once the fingers reach the action's `done` opening: for
  a release, clear of the object's faces; they go on opening as the arm leaves.
- Any other closing is done within `GRIPPER_TOLERANCE_TICKS` of its goal.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from ..core.errors import InvalidInputError
from ..robot.gripper import (
    FINGER_CLOSED_M,
    FINGER_OPEN_M,
    opening_from_servo_angle,
    servo_angle_from_opening,
)
from ..robot.servo_params import TICK, ServoParams
from .model import ServoDynamics
from .profile import MAX_REGISTER, ProfileRegisters

TORQUE_PER_AMP = 4.1 / 2.3  # N m/A: the XM430-W350's stall torque over its stall current, 12 V
CURRENT_UNIT = 0.00269  # A per unit of Present Current (e-Manual)
GRIP_SHARE = 0.5  # of the steady squeeze's current that shows the grip holds
GRIP_TICKS = 15  # ticks from the object's faces at which the fingers count as on them
GRIPPER_TOLERANCE_TICKS = 20  # ticks from its goal at which a free closing counts as done
# rad/s^2: with only the fingers to move, the motor reaches its speed in about its own time
# constant, 0.02 s (assumed)
GRIPPER_ACCELERATION = 200.0
PROFILE_SPEED_SHARE = 0.8  # of the servo's no-load speed a fast profile cruises at
MAX_SIMULATED_S = 3.0  # s: an action not done by then never is (the executor's timeout)
SETTLE_S = 0.3  # s simulated past a profile's end: the loop's lag has died away by then

GRASP, RELEASE, MOVE = "grasp", "release", "move"
KINDS = (GRASP, RELEASE, MOVE)


@dataclass(frozen=True)
class GripperMove:
    """One gripper command: from the opening `start` to `goal` (m per finger) under the
    profile `registers`, onto an object `width` m across between the pads (None: nothing)."""

    start: float
    goal: float
    registers: ProfileRegisters
    width: float | None = None


@dataclass(frozen=True)
class GripperResponse:
    """The fingers after a command, from its arrival at the servo: times t (n,) s, the
    opening (n,) m per finger and the servo's current (n,) in Present Current units."""

    t: np.ndarray
    opening: np.ndarray
    current: np.ndarray

    def opening_at(self, t) -> np.ndarray:
        return np.interp(t, self.t, self.opening)


def contact_opening(width: float) -> float:
    """The opening (m per finger) at which the pads meet the faces of an object `width` m
    across."""
    from ..robot.collision_bodies import opening_touching

    return opening_touching(width / 2)


def gripper_params(params: ServoParams) -> ServoParams:
    """The gripper servo's own parameters: the fourth joint's, unloaded, without play (the
    fingers' rack takes it up), and quicker to accelerate, moving only the fingers."""
    return replace(params.for_joint(3), backlash=0.0, payload=0.0, pen_drag=0.0,
                   max_acceleration=GRIPPER_ACCELERATION)


@functools.lru_cache(maxsize=512)
def simulate_gripper(move: GripperMove, params: ServoParams | None = None,
                     duration: float | None = None) -> GripperResponse:
    """The fingers' response to `move` for `duration` s from the command's arrival (default:
    the profile's span and `SETTLE_S` more, capped at `MAX_SIMULATED_S`)."""
    params = gripper_params(params or ServoParams())
    if duration is None:
        duration = min(move.registers.span + SETTLE_S, MAX_SIMULATED_S)
    start, goal = (servo_angle_from_opening(o) for o in (move.start, move.goal))
    # the profile starts from the last goal; squeezing, the fingers stand on the faces
    dynamics = ServoDynamics(0.0, [start], move.registers, params)
    if move.width is not None:
        dynamics.stop_above[0] = servo_angle_from_opening(contact_opening(move.width))
        dynamics.x = np.minimum(dynamics.x, dynamics.stop_above)
        dynamics.motor = dynamics.x.copy()
    dynamics.retarget(0.0, [goal], move.registers)
    steps = int(round(duration / params.step)) + 1
    angle, current = np.empty(steps), np.empty(steps)
    for i in range(steps):
        angle[i], current[i] = dynamics.x[0], dynamics.torque()[0]
        dynamics.step()
    t = np.arange(steps) * params.step
    return GripperResponse(t, opening_from_servo_angle(angle),
                           current / TORQUE_PER_AMP / CURRENT_UNIT)


def grasp_end(move: GripperMove) -> float:
    """The opening at which a grasp ends: on the object's faces, or at a goal short of them."""
    assert move.width is not None  # a grasp closes on an object
    return max(contact_opening(move.width), move.goal)


def squeeze_current(move: GripperMove, params: ServoParams | None = None) -> float:
    """The current (Present Current units) the servo settles to, squeezing `move`'s object:
    at rest on its faces, the loop's duty for the error to the goal, times the stall torque."""
    if move.width is None or move.goal >= contact_opening(move.width):
        return 0.0
    p = gripper_params(params or ServoParams())
    on_faces = servo_angle_from_opening(contact_opening(move.width))
    if p.quantise:
        on_faces = round(on_faces / TICK) * TICK
    error = servo_angle_from_opening(move.goal) - on_faces
    speed = p.mean("max_velocity") * p.voltage_share
    duty = min(max(p.mean("position_gain") * error / speed, -1.0), 1.0)
    return duty * p.mean("stall_torque") * p.voltage_share / TORQUE_PER_AMP / CURRENT_UNIT


def fast_registers(start: float, goal: float, params: ServoParams | None = None
                   ) -> ProfileRegisters:
    """The quickest time-based profile the gripper servo follows from `start` to `goal`
    (m per finger): cruising at `PROFILE_SPEED_SHARE` of its speed on the supply, within its
    acceleration."""
    p = gripper_params(params or ServoParams())
    distance = abs(servo_angle_from_opening(goal) - servo_angle_from_opening(start))
    speed = PROFILE_SPEED_SHARE * p.mean("max_velocity") * p.voltage_share
    ramp = speed / p.mean("max_acceleration")
    if distance < speed * ramp:  # never reaches the cruise: a triangle
        ramp = math.sqrt(distance / p.mean("max_acceleration"))
        span = 2 * ramp
    else:
        span = distance / speed + ramp
    return ProfileRegisters(min(MAX_REGISTER, max(1, math.ceil(1000 * span))),
                            min(MAX_REGISTER, max(1, math.ceil(1000 * ramp))))


def done_time(kind: str, move: GripperMove, done: float, params: ServoParams | None = None
              ) -> float | None:
    """Seconds from the command's arrival until the arm may go on (`kind`: grasp, release or
    move; `done` the opening that ends a release or a move), or None if never within
    `MAX_SIMULATED_S`."""
    if kind not in KINDS:
        raise InvalidInputError(f"gripper action kind {kind!r}: allowed {list(KINDS)}")
    response = simulate_gripper(move, params)
    reached = action_done(kind, move, done, response.opening, response.current,
                          squeeze_current(move, params))
    hits = np.flatnonzero(reached)
    return float(response.t[hits[0]]) if hits.size else None


def action_done(kind: str, move: GripperMove, done: float, opening, current,
                squeeze: float) -> np.ndarray:
    """Whether the action is done at fingers' openings `opening` with the servo's `current`
    (arrays alike): the test the executor applies to what it reads, and the model to itself."""
    opening, current = np.asarray(opening, float), np.asarray(current, float)
    tick = opening_per_tick()
    if kind == GRASP:
        if move.width is None:
            raise InvalidInputError("a grasp needs the width of what it closes on")
        if move.goal < contact_opening(move.width):  # the fingers stop on the faces, squeezing
            on_faces = np.abs(opening - contact_opening(move.width)) <= GRIP_TICKS * tick
            return on_faces & (current >= GRIP_SHARE * squeeze)
        # a goal short of the faces: the fingers close to it and touch nothing, as modelled
    if move.goal >= move.start:  # opening: past `done`
        return opening >= done - 1e-9
    return opening <= done + GRIPPER_TOLERANCE_TICKS * tick + 1e-9


def opening_per_tick() -> float:
    """m of opening per finger for one tick of the gripper servo."""
    span = servo_angle_from_opening(FINGER_CLOSED_M) - servo_angle_from_opening(FINGER_OPEN_M)
    return (FINGER_OPEN_M - FINGER_CLOSED_M) / span * 2 * math.pi / 4096

