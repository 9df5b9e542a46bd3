"""One row per problem: how its planning ended. Stored as a small JSON file per problem as it
finishes (so a batch killed midway keeps what it did, and a rerun skips it), gathered into
`summary.csv` at the end."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np

from ..core.atomic_io import write_text_atomic

STATUSES = ("ok", "verify-failed", "unreachable", "infeasible", "invalid-task", "error",
            "crash")


@dataclass(frozen=True)
class Row:
    problem: str
    kind: str
    planner: str
    status: str  # one of STATUSES
    duration_s: float | None = None  # the plan's motion time
    whole_s: float | None = None  # and its whole task: the motions and the gripper's holds
    min_clearance_m: float | None = None
    plan_seconds: float | None = None  # wall time of planning and verification
    error: str = ""
    plan_file: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"


COLUMNS = tuple(f.name for f in fields(Row))


def row_path(folder: Path, problem: str, planner: str) -> Path:
    return folder / "rows" / f"{problem}.{planner}.json"


def save_row(folder: Path, row: Row):
    write_text_atomic(row_path(folder, row.problem, row.planner), json.dumps(asdict(row)) + "\n")


def load_row(path: Path) -> Row | None:
    """A stored row, or None if it is missing or unreadable (then the problem is redone)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return Row(**{k: data[k] for k in COLUMNS})
    except (OSError, ValueError, KeyError, TypeError):
        return None


def write_summary(folder: Path, rows: list[Row]) -> Path:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in sorted(rows, key=lambda r: (r.problem, r.planner)):
        writer.writerow({k: ("" if v is None else v) for k, v in asdict(row).items()})
    return write_text_atomic(folder / "summary.csv", buffer.getvalue())


def read_summary(path: str | Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _quantiles(values: list[float], scale: float, unit: str) -> str:
    if not values:
        return "n/a"
    q = np.percentile(values, [0, 50, 90, 100]) * scale
    return f"min {q[0]:.2f}, median {q[1]:.2f}, p90 {q[2]:.2f}, max {q[3]:.2f} {unit}"


def summary_table(rows: list[Row]) -> str:
    """Success rate, and the distributions of motion and whole-task time and clearance, per
    planner."""
    lines = []
    for planner in sorted({r.planner for r in rows}):
        mine = [r for r in rows if r.planner == planner]
        ok = [r for r in mine if r.ok]
        statuses = {s: sum(r.status == s for r in mine) for s in STATUSES}
        lines.append(f"{planner}: {len(ok)} of {len(mine)} ok ({100 * len(ok) / len(mine):.0f}%)"
                     + "".join(f", {n} {s}" for s, n in statuses.items() if n and s != "ok"))
        lines.append("  motion time: " + _quantiles(
            [r.duration_s for r in ok if r.duration_s is not None], 1.0, "s"))
        lines.append("  whole task: " + _quantiles(
            [r.whole_s for r in ok if r.whole_s is not None], 1.0, "s"))
        lines.append("  min clearance: " + _quantiles(
            [r.min_clearance_m for r in ok if r.min_clearance_m is not None], 1000.0, "mm"))
        lines.append("  planning time: " + _quantiles(
            [r.plan_seconds for r in mine if r.plan_seconds is not None], 1.0, "s"))
    return "\n".join(lines)
