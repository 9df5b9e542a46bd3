import json
import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from tenaci_opt import Arm

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parent.parent


# the tests that run in real time, against the bus emulator: all on one worker, one after
# another (`--dist loadgroup`), so that each has the other, CPU-bound worker beside it and
# never another real-time test (docs/testing.md)
REAL_TIME = ("hardware/", "test_cli_execute.py", "test_gripper_timing.py", "test_notebooks.py")
# the tests that start planning processes of their own go on that worker too: beside a
# real-time test they would take both cores from it
OWN_PROCESSES = ("batch/",)


# the priority (nice) of the tests outside that group, on two workers: the servos the
# emulator stands in for are never starved by the host, so their emulator must not be either
CPU_BOUND_NICENESS = 10


def pytest_collection_modifyitems(items):
    for item in items:
        where = item.path.relative_to(Path(__file__).parent).as_posix()
        if where.startswith(REAL_TIME + OWN_PROCESSES):
            item.add_marker(pytest.mark.xdist_group("real-time"))


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """On two workers, before a test's fixtures (a module's whole emulated run among them):
    every thread of the worker at `CPU_BOUND_NICENESS` for a CPU-bound test, at the usual
    priority for a real-time one. A worker not allowed to raise its priority again keeps the
    lower."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        return
    niceness = 0 if item.get_closest_marker("xdist_group") is not None else CPU_BOUND_NICENESS
    # Linux keeps a priority per thread: the solvers' pools started earlier are set too
    threads = [int(t) for t in os.listdir("/proc/self/task")] if os.path.isdir(
        "/proc/self/task") else [0]
    for thread in threads:
        try:
            os.setpriority(os.PRIO_PROCESS, thread, niceness)
        except (PermissionError, ProcessLookupError):
            pass


@pytest.fixture(scope="session")
def arm() -> Arm:
    return Arm.default()


@pytest.fixture(scope="session")
def vectors() -> dict:
    return json.loads((DATA / "vectors.json").read_text())


TASKS = sorted((REPO / "tasks").glob("*.toml"))
# the coursework's own tasks, whose times are the reference team's: calibrate.toml is the
# project's, with times of its own
COURSEWORK_TASKS = [p for p in TASKS if p.stem != "calibrate"]
_PLANNED: dict = {}


@pytest.fixture(scope="session")
def planned():
    """plan_task(path, planner) with the default arm, computed once per session."""
    from tenaci_opt.pipeline import plan_task

    def get(path, planner="baseline"):
        key = (str(path), planner)
        if key not in _PLANNED:
            _PLANNED[key] = plan_task(path, planner, Arm.default())
        return _PLANNED[key]

    return get
