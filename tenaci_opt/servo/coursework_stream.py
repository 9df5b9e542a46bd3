"""The goals as the coursework's code really sent them (docs/robot.md, "How the coursework
streamed"): for each set-point in turn, a Write of Goal Position to each of the four servos,
each waiting for its reply, then a 25 ms pause.

So the arm's clock is set by the bus, not by the plan: each write's round trip is the packet
and its reply at the baud rate, the servo's return delay and the USB adapter's latency timer
(16 ms by default), and joint 4 gets its goal three round trips after joint 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plans.plan import Plan
from ..robot.servo_params import BITS_PER_BYTE, STATUS_PACKET, WRITE_PACKET
from .model import CommandStream
from .streaming import REFERENCE_REGISTERS, reference_stream

COURSEWORK_BAUD = 115_200
COURSEWORK_PAUSE = 0.025  # s slept after the four writes
LATENCY_TIMER = 0.016  # s: the FTDI adapter's default, which the lab did not change
RETURN_DELAY = 0.0005  # s: the servo's default Return Delay Time (250 x 2 us)


def write_round_trip(baud_rate: int = COURSEWORK_BAUD,
                     latency_timer: float = LATENCY_TIMER) -> float:
    """Seconds from one servo's Write leaving the host to its reply read back."""
    wire = (WRITE_PACKET + STATUS_PACKET) * BITS_PER_BYTE / baud_rate
    return wire + RETURN_DELAY + latency_timer


@dataclass(frozen=True)
class CourseworkStream:
    """The goals with the times they were really written, and the plan time of each."""

    command: CommandStream
    plan_t: np.ndarray  # (n,) the plan's time of each set-point

    @property
    def duration(self) -> float:
        """s from the first write to the last set-point's pause."""
        return float(self.command.t[-1] - self.command.t[0]) + self.cycle

    @property
    def cycle(self) -> float:
        t = self.command.t
        return float(t[1] - t[0]) if t.size > 1 else 0.0

    def stream_time(self, t) -> np.ndarray:
        """When the arm is sent to where the plan is at plan times t (the first joint's
        write)."""
        return np.interp(np.asarray(t, float), self.plan_t, self.command.t)


def coursework_stream(plan: Plan, baud_rate: int = COURSEWORK_BAUD,
                      latency_timer: float = LATENCY_TIMER,
                      pause: float = COURSEWORK_PAUSE) -> CourseworkStream:
    planned = reference_stream(plan, REFERENCE_REGISTERS)
    trip = write_round_trip(baud_rate, latency_timer)
    joints = planned.goals.shape[1]
    cycle = joints * trip + pause
    t = planned.t[0] + cycle * np.arange(planned.t.size)
    command = CommandStream(t, planned.goals, planned.registers,
                            joint_offsets=trip * np.arange(joints))
    return CourseworkStream(command, planned.t)
