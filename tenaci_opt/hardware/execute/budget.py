"""How much of a cycle the bus takes: the bytes of the goal write and the state read at the
baud rate, plus the USB adapter's latency per transaction. A cycle whose write and read fit in
`BUS_SHARE` of the period reads every cycle; one that fits only in `MAX_SHARE` reads every
other cycle (the cycle after gives the slack back); a period too short for both is refused:
goals that arrive late, or servos never read, are both worse than a longer period."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...robot.servo_params import BITS_PER_BYTE
from .errors import PlanRefused
from .servo_bus import STATE_LENGTH

BUS_SHARE = 0.6  # of each period; the rest is slack for the host's scheduling
MAX_SHARE = 0.9
USB_LATENCY_S = 0.001  # per transaction with the adapter's latency timer at 1 ms


@dataclass(frozen=True)
class CycleBudget:
    write_s: float  # one Sync Write of 4 goals
    read_s: float  # one Sync Read of Moving..Present Position from every servo
    read_every: int  # cycles between reads

    @classmethod
    def of(cls, period: float, baud_rate: int, joints: int = 4, servos: int = 5,
           read_every: int | None = None) -> CycleBudget:
        write_bytes = 14 + (1 + 4) * joints
        read_bytes = 14 + servos + (11 + STATE_LENGTH) * servos
        write_s = write_bytes * BITS_PER_BYTE / baud_rate + USB_LATENCY_S
        read_s = read_bytes * BITS_PER_BYTE / baud_rate + USB_LATENCY_S
        busy = write_s + read_s
        if busy > MAX_SHARE * period:
            shortest = math.ceil(busy / MAX_SHARE * 1000)
            raise PlanRefused(
                f"a {period * 1000:g} ms period is too short at {baud_rate} Bd: a goal write "
                f"and a state read take about {busy * 1000:.1f} ms; use --period "
                f"{shortest / 1000:g} or longer, or a faster bus")
        return cls(write_s, read_s, read_every or (1 if busy <= BUS_SHARE * period else 2))
