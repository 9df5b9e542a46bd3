"""One gripper command in progress, judged on what the gripper servo reports: its present
position and current. A timed action is done as `servo.gripper_motion` defines it (a grasp
once the fingers stand on the faces and the current shows the squeeze); an untimed command
once the fingers are within the tolerance of its goal, or stand still short of it. A grasp
whose fingers close past the faces holds nothing."""

from __future__ import annotations

from dataclasses import dataclass

from ...plans.plan import GripperAction
from ...robot.gripper import Gripper
from ...servo import ProfileRegisters
from ...servo.gripper_motion import (
    GRASP,
    GRIP_TICKS,
    GripperMove,
    action_done,
    contact_opening,
    opening_per_tick,
    squeeze_current,
)

DONE, WAITING, MISSED = "done", "waiting", "missed"


@dataclass
class GripperWatch:
    gripper: Gripper
    start: float  # m: the opening before the command
    goal: float  # m
    action: GripperAction | None
    commanded_at: float  # s on the executor's clock
    tolerance_ticks: int  # for an untimed command

    def __post_init__(self):
        self.goal_ticks = self.gripper.ticks(self.goal)
        self.late_since: float | None = None
        self.leave: int | None = None  # the stream's cycle at which the plan has the arm go
        if self.action is not None:
            self.move = GripperMove(self.start, self.goal, ProfileRegisters(
                self.action.span_ms, self.action.acceleration_ms), self.action.width)
            self.squeeze = squeeze_current(self.move) if self.action.kind == GRASP else 0.0

    @property
    def due(self) -> float:
        """s on the executor's clock by which the plan has the action done."""
        return self.commanded_at + (self.action.gripper_s if self.action else 0.0)

    def status(self, ticks: int, current: float, moving: bool) -> str:
        if self.action is None:
            there = abs(ticks - self.goal_ticks) <= self.tolerance_ticks
            return DONE if there or not moving else WAITING
        opening = self.gripper.opening_of_ticks(ticks)
        width = self.action.width
        if self.action.kind == GRASP and width is not None \
                and self.goal < contact_opening(width) and opening < contact_opening(width) \
                - GRIP_TICKS * opening_per_tick():
            return MISSED
        done = action_done(self.action.kind, self.move, self.action.done, opening, current,
                           self.squeeze)
        return DONE if bool(done) else WAITING
