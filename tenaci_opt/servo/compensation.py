"""Goals that pre-compensate what the servo model knows, so the joints land where the plan
means rather than where the loop leaves them.

- Sag: a P loop holds a joint under a load `load / stiffness` off its goal, so the goal is
  moved that much the other way.
- Backlash: when a joint's output changes the side of the gears' play it rests on (an
  unloaded joint reversing, or its load changing sign), the motor must cross the play while
  the output stands still or falls across it. A pulse of one play, decaying with the loop's
  time constant (1 / gain), drives the motor that extra distance and then fades, since the
  encoder on the output shaft would otherwise hold the joint off by it.
- Lag: the loop trails a moving goal by v / gain; the stream's lead (`StreamSettings`) covers
  it already.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..core.errors import InvalidInputError
from ..plans.plan import Plan
from ..robot.arm import Arm
from ..robot.servo_params import ServoParams
from .loads import LoadTimeline, plan_loads, with_pen
from .model import LASH_TORQUE, CommandStream
from .tracking import draws, pen_tip_in_link5

REVERSAL_SPEED = 1e-3  # rad/s: slower goals are standing, not reversing
EASE_IN = 0.3  # s over which a plan's compensation comes in from the start, where the arm rests


def sag(loads: np.ndarray, params: ServoParams) -> np.ndarray:
    """(n, joints) rad each joint is held off its goal under `loads` (n, joints) N m."""
    loads = np.atleast_2d(loads)
    return loads / params.stiffness(loads.shape[1])


def lash_sides(t: np.ndarray, goals: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """(n, joints) which side of its play each joint's output rests on (+1: ahead of the
    motor): the load's side where it is loaded, else behind its motion; 0 before it moves."""
    velocity = np.gradient(goals, t, axis=0) if t.size > 1 else np.zeros_like(goals)
    behind = np.where(np.abs(velocity) > REVERSAL_SPEED, -np.sign(velocity), 0.0)
    sides = np.where(np.abs(loads) > LASH_TORQUE, np.sign(loads), behind)
    # standing keeps the side it had: each sample takes the latest side that was not 0
    latest = np.maximum.accumulate(np.where(sides != 0, np.arange(t.size)[:, None], 0), axis=0)
    return np.take_along_axis(sides, latest, axis=0)


def backlash_pulses(t: np.ndarray, goals: np.ndarray, loads: np.ndarray,
                    params: ServoParams) -> np.ndarray:
    """(n, joints) the take-up pulses at each change of a joint's side of its play."""
    joints = goals.shape[1]
    play = params.joint_values("backlash", joints)
    decay = 1.0 / params.joint_values("position_gain", joints)
    sides = lash_sides(t, goals, loads)
    pulses = np.zeros_like(goals)
    for j in range(joints):
        changes = np.flatnonzero((np.diff(sides[:, j]) != 0) & (sides[:-1, j] != 0)) + 1
        for k in changes:
            # the motor must cross the play the other way from the side's change
            amplitude = -(sides[k, j] - sides[k - 1, j]) / 2 * play[j]
            after = t[k:] - t[k]
            pulses[k:, j] += amplitude * np.exp(-after / decay[j])
    return pulses


def compensated(command: CommandStream, loads, params: ServoParams) -> CommandStream:
    """`command` with its goals moved against the modelled sag and the backlash."""
    loads = np.asarray(loads, float)
    if loads.shape != command.goals.shape:
        raise InvalidInputError(f"loads must be {command.goals.shape} like the goals, got "
                                f"{loads.shape}")
    goals = (command.goals - sag(loads, params)
             + backlash_pulses(command.t, command.goals, loads, params))
    return replace(command, goals=goals)


def modelled_loads(arm: Arm, plan: Plan, clock,
                   params: ServoParams) -> tuple[LoadTimeline, ServoParams]:
    """The loads along `plan` (`loads.plan_loads`), and the parameters they were worked out
    with: where the plan draws, those carry the pen's weight and drag (`loads.with_pen`), at
    its tip."""
    if not draws(plan):
        return plan_loads(arm, plan, clock, params), params
    params = with_pen(params)
    return plan_loads(arm, plan, clock, params, pen_tip_in_link5(arm, plan)), params


def plan_compensated(arm: Arm, plan: Plan, command: CommandStream, clock, lead: float,
                     params: ServoParams) -> CommandStream:
    """`command`, streamed from `plan`, moved against the sag and backlash the model predicts
    along it (`modelled_loads`): each goal for the load where the arm is meant to be `lead` s
    after it is written (`clock` maps plan times to the stream's), eased in over the first
    `EASE_IN` s."""
    loads, params = modelled_loads(arm, plan, clock, params)
    return eased_in(command, loads, lead, params)


def eased_in(command: CommandStream, loads: LoadTimeline, lead: float,
             params: ServoParams) -> CommandStream:
    """`command` compensated for `loads` (each goal for the load `lead` s after it is
    written), the compensation eased in over the first `EASE_IN` s."""
    moved = compensated(command, loads.at(command.t + lead), params).goals - command.goals
    share = np.clip((command.t - command.t[0]) / EASE_IN, 0.0, 1.0)
    ease = share * share * (3 - 2 * share)
    return replace(command, goals=command.goals + moved * ease[:, None])
