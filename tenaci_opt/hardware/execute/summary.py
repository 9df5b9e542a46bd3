"""What an execution reports at its end (also the run log's last line)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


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
            text.append(f"the plan ran {self.plan_s:.2f} s, from its first goal to its last")
        if self.final_error_rad is not None:
            text.append(f"final position off the plan's end: {self.final_error_rad:.4f} rad")
        text.append(f"retries: {self.retries}; events: {len(self.events)}")
        text += [f"  {e}" for e in self.events]
        if self.fault:
            text.append(f"fault: {self.fault}")
        text.append(f"log: {self.log_path}")
        return text
