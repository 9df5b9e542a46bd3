"""What an execution reports at its end (also the run log's last line)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class RunSummary:
    completed: bool
    log_path: Path
    duration_s: float
    cycles: int
    reads: int
    worst_tracking_rad: float
    worst_tracking_servo: int | None
    jitter_p50_ms: float
    jitter_p99_ms: float
    late_cycles: int  # writes more than half a period late
    retries: int
    final_error_rad: float | None  # present vs the plan's end, after settling
    events: tuple[str, ...]
    fault: str | None = None
    fault_kind: str | None = None
    dry_run: bool = False
    plan_s: float | None = None  # s from the plan's first goal to its last: the whole task
    # s of plan_s the schedule moved on past the host's stalls (a write a period late or more):
    # the computer's time, not the plan's
    host_stall_s: float = 0.0

    def lines(self) -> list[str]:
        status = "completed" if self.completed else f"STOPPED ({self.fault_kind})"
        text = [f"run {status}{' (dry run: nothing moved)' if self.dry_run else ''}: "
                f"{self.duration_s:.2f} s, {self.cycles} cycles, {self.reads} reads",
                f"clock jitter of the goal writes: p50 {self.jitter_p50_ms:.2f} ms, p99 "
                f"{self.jitter_p99_ms:.2f} ms, {self.late_cycles} late",
                "worst tracking error: " + (
                    f"{self.worst_tracking_rad:.4f} rad (servo {self.worst_tracking_servo})"
                    if self.worst_tracking_servo is not None else "n/a")]
        if self.plan_s is not None:
            stalled = (f", {self.host_stall_s:.2f} s of it the host stalled"
                       if self.host_stall_s > 0 else "")
            text.append(f"the plan ran {self.plan_s:.2f} s, from its first goal to its last"
                        + stalled)
        if self.final_error_rad is not None:
            text.append(f"final position off the plan's end: {self.final_error_rad:.4f} rad")
        text.append(f"retries: {self.retries}; events: {len(self.events)}")
        text += [f"  {e}" for e in self.events]
        if self.fault:
            text.append(f"fault: {self.fault}")
        text.append(f"log: {self.log_path}")
        return text


@dataclass
class RunStats:
    """What a run counts as it goes, for its summary."""

    jitter: list[float] = field(default_factory=list)  # s each write came after its time
    worst: float = 0.0  # rad: the worst tracking error read
    worst_servo: int | None = None
    reads: int = 0
    cycles: int = 0
    written: dict[str, list[float]] = field(default_factory=dict)  # segment: first, last
    stalled: dict[str, float] = field(default_factory=dict)  # segment: s its schedule slipped

    def plan_seconds(self, period: float) -> float | None:
        """s from the plan's first goal written to its last, and the period that one takes:
        the whole task as the arm runs it (it trails its goals alike at both ends)."""
        span = self.written.get("plan")
        return None if span is None else span[1] - span[0] + period

    def summary(self, log_path: Path, duration_s: float, period: float, retries: int,
                final_error_rad: float | None, events: tuple[str, ...],
                fault: tuple[str, str] | None, dry_run: bool) -> RunSummary:
        """The run's summary; `fault` is (kind, message) when it stopped on one."""
        jitter = np.abs(np.array(self.jitter or [0.0])) * 1000
        return RunSummary(
            completed=fault is None, log_path=log_path, duration_s=duration_s,
            cycles=self.cycles, reads=self.reads, worst_tracking_rad=self.worst,
            worst_tracking_servo=self.worst_servo,
            jitter_p50_ms=float(np.percentile(jitter, 50)),
            jitter_p99_ms=float(np.percentile(jitter, 99)),
            late_cycles=int(np.sum(jitter > 500 * period)), retries=retries,
            final_error_rad=final_error_rad, events=events,
            plan_s=self.plan_seconds(period), host_stall_s=self.stalled.get("plan", 0.0),
            fault=None if fault is None else fault[1],
            fault_kind=None if fault is None else fault[0], dry_run=dry_run)
