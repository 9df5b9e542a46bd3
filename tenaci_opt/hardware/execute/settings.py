"""What an execution is told: the port and bus, the period, the bounds that stop it, the
overrides of its refusals."""

from __future__ import annotations

from dataclasses import dataclass

from ...core.errors import InvalidInputError
from ...servo import ProfileRegisters
from .port import check_baud_rate

MAX_RETRIES = 10  # per transaction: with the wait for a late reply, about 0.3 s of silence


@dataclass(frozen=True)
class ExecutorSettings:
    port: str
    baud_rate: int = 1_000_000
    period: float = 0.01  # s between goal writes
    read_every: int | None = None  # cycles between state reads (None: as the bus allows)
    max_tracking_error: float = 0.15  # rad between where a joint is and where it should be
    start_tolerance: float = 0.05  # rad the arm may be off the plan's start
    move_to_start: bool = False
    approach_speed: float = 0.2  # of the limits, for the move to the start
    dry_run: bool = False
    retries: int = 3  # per transaction, before a communication fault
    gripper_registers: ProfileRegisters = ProfileRegisters(300, 100)
    gripper_timeout: float = 3.0  # s the gripper may take to finish
    gripper_tolerance: int = 20  # ticks from its goal that count as there
    settle_timeout: float = 1.0  # s to wait for the joints to stop at the end
    compensate: bool = True  # goals moved against the modelled sag and backlash
    allow_unverified: bool = False
    allow_other_robot: bool = False
    progress: bool = False

    def __post_init__(self):
        check_baud_rate(self.baud_rate)
        for name in ("period", "max_tracking_error", "start_tolerance", "gripper_timeout",
                     "settle_timeout"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0 < value < 1e6:
                raise InvalidInputError(f"executor {name} = {value!r}: must be above 0")
        if isinstance(self.retries, bool) or not isinstance(self.retries, int) \
                or not 0 <= self.retries <= MAX_RETRIES:
            raise InvalidInputError(f"executor retries = {self.retries!r}: allowed 0 to "
                                    f"{MAX_RETRIES}")
