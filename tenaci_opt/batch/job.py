"""One problem planned: what a worker process (local or Dask) runs. Every failure becomes a
row with its kind and message. The worker only reads (the task and scene files); it returns
the row and the plan's JSON, and the batch writes them, so a worker on another machine needs
the task files but not the output folder."""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ConfigFileError, TenaciError, UnreachableError
from ..task_planner.search import TaskInfeasibleError
from .rows import Row


def problem_name(task_path: str | Path) -> str:
    return Path(task_path).stem


@dataclass(frozen=True)
class JobResult:
    row: Row
    plan_json: str | None  # the plan file's text (None when there is no plan)


def plan_file_name(problem: str, planner: str) -> str:
    return f"plans/{problem}.{planner}.json"


def plan_problem(task_path: str, planner: str, robot: str | None = None) -> JobResult:
    import json

    from ..pipeline import plan_task
    from ..plans.plan_file import plan_to_dict
    from ..program.task_file import load_task
    from ..robot.arm import Arm
    from ..robot.robot_file import load_robot

    name = problem_name(task_path)
    started = time.perf_counter()
    kind, plan_json = "?", None
    try:
        kind = load_task(task_path).kind
        arm = load_robot(robot) if robot else Arm.default()
        plan = plan_task(task_path, _one_core(planner), arm).plan
        plan_json = json.dumps(plan_to_dict(plan), indent=1, allow_nan=False) + "\n"
        report = plan.verification.report
        row = Row(name, kind, planner, "ok" if plan.verification.passed else "verify-failed",
                  duration_s=round(plan.duration, 6), whole_s=round(plan.whole_time, 6),
                  min_clearance_m=None if report is None
                  else report.clearance.min_clearance.clearance_m,
                  plan_seconds=round(time.perf_counter() - started, 3),
                  error="" if plan.verification.passed else plan.verification.summary,
                  plan_file=plan_file_name(name, planner))
    except UnreachableError as exc:
        row = _failed(name, kind, planner, "unreachable", exc, started)
    except TaskInfeasibleError as exc:
        row = _failed(name, kind, planner, "infeasible", exc, started)
    except ConfigFileError as exc:
        row = _failed(name, kind, planner, "invalid-task", exc, started)
    except TenaciError as exc:
        row = _failed(name, kind, planner, "error", exc, started)
    except Exception as exc:  # noqa: BLE001 (a bug must cost one row, not the batch)
        last = traceback.extract_tb(exc.__traceback__)[-1]
        row = _failed(name, kind, planner, "crash", exc, started,
                      f" (at {Path(last.filename).name}:{last.lineno})")
    return JobResult(row, plan_json)


def _failed(name, kind, planner, status, exc, started, where: str = "") -> Row:
    return Row(name, kind, planner, status, plan_seconds=round(time.perf_counter() - started, 3),
               error=f"{type(exc).__name__}: {exc}{where}")


def _one_core(planner: str):
    """The planner a batch job runs: the optimised one solving one motion at a time, as the
    batch already runs a job per core (the plans are the same either way)."""
    if planner != "optimised":
        return planner
    from ..planners.optimised.planner import OptimisedPlanner
    from ..planners.optimised.solve import OptimiserSettings

    return OptimisedPlanner(OptimiserSettings(threads=1))
