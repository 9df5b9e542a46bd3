"""The first optimised plan on a machine: solved with CasADi's own functions, while a process
in the background compiles them for the next run.

Compiling the knot functions takes tens of seconds, once per machine (`compiled`). A user's
first `tenaci-opt plan` should not wait for it. Until a warm-up has finished for this code and
this CasADi, the command line plans with the functions uncompiled (the same plan, slower to
solve; docs/optimiser.md). Once the plan is written, it starts a detached process at low
priority that plans the same task with compiling on, so that ccache keeps the objects, and
then leaves a marker in the cache folder.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import casadi as ca

from ...core.atomic_io import write_text_atomic
from . import compiled

OFF = "TENACI_OPT_COMPILE"


def code_key() -> str:
    """What the compiled functions depend on: CasADi's version and the source that builds them."""
    digest = hashlib.sha256(str(ca.__version__).encode())  # type: ignore[attr-defined]
    package = Path(__file__).resolve().parents[2]
    sources = sorted((package / "planners" / "optimised").glob("*.py"))
    for path in [*sources, package / "robot" / "fk_symbolic.py", package / "robot" / "dh.py"]:
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def marker() -> Path:
    return compiled.cache_dir() / f"compiled-{code_key()}"


def warm_up_log() -> Path:
    return compiled.cache_dir() / "warm-up.log"


def is_warm() -> bool:
    return marker().exists()


def solve_uncompiled_until_warm() -> bool:
    """Turn compiling (and expanding) off for this process if nothing has been compiled for
    this code yet and the user has not chosen; True if it did. Must run before the first
    function is built."""
    if OFF in os.environ or compiled.compiler() is None or is_warm():
        return False
    compiled.interpret_only()
    return True


def warming_up() -> bool:
    """Whether a warm-up this user started is still running."""
    try:
        os.kill(int(_pid_file().read_text()), 0)
    except (OSError, ValueError):
        return False
    return True


def start_warm_up(task: str | Path, robot: str | Path | None) -> subprocess.Popen | None:
    """Plan `task` again in a detached process with compiling on, at low priority, unless one
    is running already; it writes the marker when it is done. Its output goes to
    `warm_up_log()`."""
    if warming_up():
        return None
    environment = {key: value for key, value in os.environ.items() if key != OFF}
    command = [sys.executable, "-m", __name__, str(Path(task).resolve())]
    if robot:
        command.append(str(Path(robot).resolve()))
    log = warm_up_log()
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as out:
        process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=out,
                                   stderr=subprocess.STDOUT, env=environment,
                                   start_new_session=True)
    _pid_file().write_text(str(process.pid))
    return process


def _pid_file() -> Path:
    return compiled.cache_dir() / "warm-up.pid"


def warm_up(task: str, robot: str | None) -> None:
    from ...program.task_file import load_task
    from ...robot import Arm, load_robot
    from ..task_problem import task_problem
    from .planner import OptimisedPlanner
    from .solve import OptimiserSettings

    os.nice(10)  # the user's own work comes first
    arm = load_robot(robot) if robot else Arm.default()
    # one thread: ccache gets each function once, and the machine keeps a core
    planner = OptimisedPlanner(OptimiserSettings(threads=1))
    posed = task_problem(load_task(task), planner, arm, planner.default_period,
                         planner.default_margin)
    planner.plan(posed.problem)
    write_text_atomic(marker(), f"compiled by a warm-up on {task}\n")
    print(f"warm: {marker()}")


if __name__ == "__main__":
    warm_up(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
