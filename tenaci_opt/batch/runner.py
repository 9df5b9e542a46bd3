"""Running a batch: the problems not done yet, on local worker processes (one per core by
default) or on a Dask distributed cluster, with a progress bar; `summary.csv` at the end.

Both engines run the same `plan_problem` on the same files, so the same seed gives the same
rows wherever it runs. A rerun reads the rows already stored and skips those problems.
"""

from __future__ import annotations

import logging
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

from ..core.atomic_io import OutputError, write_text_atomic
from ..core.errors import InvalidInputError, TenaciError
from .job import JobResult, plan_problem, problem_name
from .rows import Row, load_row, row_path, save_row, write_summary

log = logging.getLogger(__name__)

CONNECT_TIMEOUT_S = 10


class SchedulerError(TenaciError):
    """The Dask scheduler cannot be reached."""


@dataclass(frozen=True)
class BatchResult:
    rows: list[Row]
    skipped: int  # problems done by an earlier run
    summary_path: Path


def _check_output(folder: Path):
    try:
        write_text_atomic(folder / ".writable", "")
        (folder / ".writable").unlink()
    except (OutputError, OSError) as exc:
        raise OutputError(f"output folder {folder} cannot be written: {exc}") from None


def _crashed(job, why: str) -> JobResult:
    task, planner = job[0], job[1]
    return JobResult(Row(problem_name(task), "?", planner, "crash", error=why), None)


def _local(jobs, workers: int, function=plan_problem):
    """Results as they finish. A worker that dies (a crash in native code, the OOM killer)
    breaks the whole pool: the jobs it took down are run again one pool each, so only the
    one that kills its worker twice becomes a crash row."""
    # spawn: each worker imports afresh (forking a process with threads can deadlock)
    context = get_context("spawn")
    rounds = [(list(jobs), workers)]
    while rounds:
        batch, size = rounds.pop(0)
        with ProcessPoolExecutor(max_workers=size, mp_context=context) as pool:
            futures = {pool.submit(function, *job): job for job in batch}
            for future in as_completed(futures):
                job = futures[future]
                try:
                    yield future.result()
                except BrokenProcessPool:
                    if size == 1 and len(batch) == 1:
                        yield _crashed(job, "the worker process died planning it (twice)")
                    else:
                        rounds.append(([job], 1))


def _dask(jobs, address: str, timeout: float):
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - distributed is a dependency
        raise SchedulerError("--scheduler needs dask.distributed (pip install distributed)") \
            from None
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SchedulerError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    from distributed import as_completed as dask_completed

    try:
        futures = {client.submit(plan_problem, *job, pure=False): job for job in jobs}
        for future in dask_completed(futures):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 (a worker killed on it, say: one row)
                yield _crashed(futures[future], f"{type(exc).__name__}: {exc}")
    finally:
        client.close()


def _store(folder: Path, result: JobResult) -> Row:
    """The plan file, then the row: a row on disk means its plan is there too."""
    if result.plan_json is not None:
        write_text_atomic(folder / result.row.plan_file, result.plan_json)
    save_row(folder, result.row)
    log.info("%s (%s): %s", result.row.problem, result.row.planner, result.row.status)
    return result.row


def run_batch(tasks: list[str | Path], planner: str, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, robot: str | None = None,
              progress: bool = False, connect_timeout: float = CONNECT_TIMEOUT_S
              ) -> BatchResult:
    from tqdm import tqdm

    from ..planners import planner_names

    if planner not in planner_names():
        raise InvalidInputError(f"planner {planner!r}: allowed {', '.join(planner_names())}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise InvalidInputError(f"--workers {workers!r}: a whole number, 1 or more")
    if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://")):
        raise SchedulerError(f"--scheduler {scheduler!r}: an address like tcp://HOST:8786")
    folder = Path(out)
    _check_output(folder)
    names = [problem_name(t) for t in tasks]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise InvalidInputError(f"two task files share the name {twice[0]!r}: each problem's "
                                "files are named after its task file")
    done, jobs = [], []
    for task in tasks:
        row = load_row(row_path(folder, problem_name(task), planner))
        if row is not None:
            done.append(row)
        else:
            jobs.append((str(Path(task).resolve()), planner, robot))
    rows = list(done)
    if jobs:
        engine = _dask(jobs, scheduler, connect_timeout) if scheduler else _local(
            jobs, min(workers or os.cpu_count() or 1, len(jobs)))
        bar = tqdm(total=len(jobs), desc=f"planning ({planner})", unit="problem",
                   file=sys.stderr, disable=not progress)
        for result in engine:
            rows.append(_store(folder, result))
            bar.update(1)
        bar.close()
    return BatchResult(rows, len(done), write_summary(folder, rows))
