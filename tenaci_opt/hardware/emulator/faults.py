"""Faults the bus emulator can inject, for tests and for users rehearsing a bad day.

Written `KIND:ID@T` or `KIND:ID@TxN` (T in seconds from the first Goal Position the bus
receives with torque on, that is from the start of the motion; N replies, default 1):

- `drop`: the servo does not answer its next N instructions; `crc`: its next N replies carry a
  wrong CRC; `late`: its next N replies come `LATE_S` late, after the host has stopped waiting
  (a stalled host or USB adapter); `vanish`: it never answers again (a cable pulled);
- `stall`: the joint stops where it is with torque on (blocked by something);
- a hardware error: `overload`, `overheating`, `voltage`, `encoder`, `electrical-shock`: the
  servo sets that Hardware Error Status bit and shuts down (torque off) until rebooted.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal, cast

from ...core.errors import InvalidInputError

HARDWARE_KINDS = {"voltage": 0x01, "overheating": 0x04, "encoder": 0x08,
                  "electrical-shock": 0x10, "overload": 0x20}
REPLY_KINDS = ("drop", "crc", "late", "vanish")
# later than the executor waits for a reply before it sends again (10 ms and 20 ms more)
LATE_S = 0.05
KINDS = (*REPLY_KINDS, "stall", *HARDWARE_KINDS)
FaultKind = Literal["drop", "crc", "late", "vanish", "stall", "voltage", "overheating", "encoder",
                    "electrical-shock", "overload"]
_SYNTAX = re.compile(r"^(?P<kind>[a-z-]+):(?P<id>\d+)@(?P<at>[0-9.]+)(?:x(?P<count>\d+))?$")


@dataclass
class Fault:
    kind: FaultKind
    servo: int
    at: float  # s from the start of the motion
    count: int = 1  # replies affected (drop, crc, late)

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InvalidInputError(f"fault kind {self.kind!r}: allowed {', '.join(KINDS)}")
        if not 0 <= self.servo <= 252:
            raise InvalidInputError(f"fault servo id {self.servo}: allowed 0..252")
        if not (math.isfinite(self.at) and self.at >= 0):
            raise InvalidInputError(f"fault time {self.at!r}: must be a time >= 0 s")
        if self.count < 1:
            raise InvalidInputError(f"fault count {self.count}: must be 1 or more")

    @property
    def hardware_bits(self) -> int:
        return HARDWARE_KINDS.get(self.kind, 0)

    @classmethod
    def parse(cls, text: str) -> Fault:
        match = _SYNTAX.match(text.strip())
        if not match:
            raise InvalidInputError(
                f"fault {text!r}: write KIND:ID@SECONDS or KIND:ID@SECONDSxCOUNT, e.g. "
                f"overload:12@2.5 or drop:13@1x3; kinds: {', '.join(KINDS)}")
        return cls(cast(FaultKind, match["kind"]), int(match["id"]), float(match["at"]),
                   int(match["count"] or 1))
