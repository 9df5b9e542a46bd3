"""Run logs: what the executor wrote and read, one JSON object a line, flushed to the OS as it
goes so that a crash of the program loses nothing (forced to disk, `fsync`, at the header, at
a fault and at the end: an fsync can take milliseconds, too long inside a 10 ms cycle).

Lines: a `header` (plan, port, baud, period, profile registers, ids, calibration), then per
cycle a `cycle` (t: s since the run began, on the monotonic clock; goal: rad; present and
velocity when read, with their read time), `event`s (gripper commands, retries, faults, the
brake and the hold), and a `summary` when the run ends. `load_run_log` reads one back, and
`RunLog.servo_log()` is what `tenaci-opt calibrate` fits the servo model to.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...core.atomic_io import OutputError
from ...core.errors import ConfigFileError
from ...robot.servo_params import FACTORY_P_GAIN, P_GAIN_MAX, is_p_gain
from ...servo import CommandStream, ProfileRegisters
from ...servo.calibrate import ServoLog

RUN_LOG_SCHEMA = 1


class RunLogError(ConfigFileError):
    """A run log that cannot be read back (not a run log, damaged, no motion in it)."""


def free_log_path(path: str | Path) -> Path:
    """`path`, or `stem-2.log`, `stem-3.log`... if it exists: a run never overwrites
    another's log."""
    path = Path(path)
    candidate, n = path, 2
    while candidate.exists():
        candidate = path.with_name(f"{path.stem}-{n}{path.suffix}")
        n += 1
    return candidate


class RunLogWriter:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "x", encoding="utf-8")  # never overwrite a log
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write the run log ({exc.strerror})") \
                from None

    def write(self, record: dict[str, Any], sync: bool = False):
        self._file.write(json.dumps(record, allow_nan=False, separators=(",", ":")) + "\n")
        self._file.flush()
        if sync:
            os.fsync(self._file.fileno())

    def header(self, **fields):
        self.write({"type": "header", "schema": RUN_LOG_SCHEMA, **fields}, sync=True)

    def cycle(self, **fields):
        self.write({"type": "cycle", **fields})

    def event(self, t: float, event: str, sync: bool = False, **fields):
        self.write({"type": "event", "t": round(t, 6), "event": event, **fields}, sync=sync)

    def close(self, summary: dict[str, Any] | None = None):
        if self._file.closed:
            return
        if summary is not None:
            self.write({"type": "summary", **summary}, sync=True)
        os.fsync(self._file.fileno())
        self._file.close()


@dataclass(frozen=True)
class RunLog:
    path: Path
    header: dict[str, Any]
    cycles: tuple[dict[str, Any], ...]
    events: tuple[dict[str, Any], ...]
    summary: dict[str, Any] | None

    @property
    def registers(self) -> ProfileRegisters:
        span, acceleration = self.header["registers"]
        return ProfileRegisters(int(span), int(acceleration))

    def servo_log(self) -> ServoLog:
        """The goals written and the present positions read, for the servo model's fit."""
        written = [c for c in self.cycles if c.get("written", True)]
        if len(written) < 2:
            raise RunLogError(self.path, None, "holds fewer than 2 goal writes: nothing to fit "
                                               "(a dry run writes no goals)")
        read = [c for c in self.cycles if c.get("present") is not None]
        if len(read) < 2:
            raise RunLogError(self.path, None, "holds fewer than 2 present-position reads")
        command = CommandStream(np.array([c["t"] for c in written]),
                                np.array([c["goal"] for c in written]), self.registers)
        t = np.array([c["read_t"] for c in read])
        keep = (t >= command.t[0]) & np.concatenate([[True], np.diff(t) > 0])
        # logs from before the executor wrote its P gain ran at the factory's
        p_gain = self.header.get("p_gain", FACTORY_P_GAIN)
        if not is_p_gain(p_gain):
            raise RunLogError(self.path, "header.p_gain",
                              f"{p_gain!r}: Position P Gain is 1 to {P_GAIN_MAX}")
        return ServoLog(command, t[keep], np.array([c["present"] for c in read])[keep], p_gain)


def load_run_log(path: str | Path) -> RunLog:
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise RunLogError(path, None, f"cannot read the file ({exc.strerror})") from None
    records: list[dict] = []
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if not records:
                raise RunLogError(path, None, "not a tenaci-opt run log (its first line is "
                                              "not a JSON header)") from None
            if number == len(lines):  # a run killed mid-line: the lines before are good
                break
            raise RunLogError(path, f"line {number}", "not valid JSON (damaged?)") from None
        if not isinstance(record, dict) or "type" not in record:
            raise RunLogError(path, f"line {number}", "not a run-log record (no 'type')")
        records.append(record)
    if not records or records[0]["type"] != "header":
        raise RunLogError(path, None, "not a tenaci-opt run log (no header line)")
    header = records[0]
    if header.get("schema") != RUN_LOG_SCHEMA:
        raise RunLogError(path, "schema", f"version {header.get('schema')!r} is not supported; "
                                          f"this tenaci-opt reads {RUN_LOG_SCHEMA}")
    for key in ("registers", "period"):
        if key not in header:
            raise RunLogError(path, f"header.{key}", "missing")
    summaries = [r for r in records if r["type"] == "summary"]
    return RunLog(path, header,
                  tuple(r for r in records if r["type"] == "cycle"),
                  tuple(r for r in records if r["type"] == "event"),
                  summaries[-1] if summaries else None)
