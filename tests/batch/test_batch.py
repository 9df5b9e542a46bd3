"""Batch planning: generated layouts, local workers and a Dask cluster started here giving the
same rows, failures as rows, resuming, and bad input."""

import csv

import pytest

from tenaci_opt.batch.layouts import SPACING, generate_layouts
from tenaci_opt.batch.rows import COLUMNS, read_summary
from tenaci_opt.batch.runner import SchedulerError, run_batch
from tenaci_opt.cli import main
from tenaci_opt.core.atomic_io import OutputError
from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import build_program

from ..conftest import REPO

PLANNER = "baseline-scaled"  # fast: these tests are about the batch, not the planner


@pytest.fixture(scope="module")
def layouts(tmp_path_factory):
    return generate_layouts(4, seed=7, folder=tmp_path_factory.mktemp("layouts"))


def test_generated_layouts_are_reachable_spread_and_reproducible(layouts, arm, tmp_path):
    kinds = set()
    for path in layouts:
        task = load_task(path)
        kinds.add(task.kind)
        places = [c.start for c in task.cubes] + [c.finish for c in task.cubes if c.finish]
        assert len(task.cubes) == 3
        for i, a in enumerate(places):
            assert all(round(v / 0.025, 6).is_integer() for v in a)  # on the grid
            for b in places[i + 1:]:
                assert ((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 >= SPACING - 1e-9
        build_program(task, arm)  # every cube reachable
    again = generate_layouts(2, seed=7, folder=tmp_path)
    assert [p.read_text() for p in again] == [p.read_text() for p in layouts[:2]]
    assert generate_layouts(1, seed=8, folder=tmp_path)[0].read_text() != layouts[0].read_text()


def test_layouts_of_one_kind_draw_the_same_places(tmp_path):
    """Forcing the kind keeps each layout's places: layout i of a seed is the same board."""
    mixed = load_task(generate_layouts(3, seed=7, folder=tmp_path / "mixed")[2])
    stacks = load_task(generate_layouts(3, seed=7, folder=tmp_path / "stacks", kind="stack")[2])
    assert stacks.kind == "stack"
    if mixed.kind == "stack":
        assert [c.start for c in mixed.cubes] == [c.start for c in stacks.cubes]
    with pytest.raises(InvalidInputError, match="allowed"):
        generate_layouts(1, seed=7, folder=tmp_path, kind="juggle")


def rows_by_problem(result):
    return {r.problem: (r.status, r.duration_s, r.min_clearance_m) for r in result.rows}


@pytest.fixture(scope="module")
def local_run(layouts, tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    bad = out.parent / "broken.toml"
    bad.write_text('kind = "juggle"\n')
    result = run_batch([*layouts, bad], PLANNER, out, workers=2)
    return out, result


def test_a_local_batch_writes_a_plan_and_a_row_per_problem(local_run, layouts):
    out, result = local_run
    rows = read_summary(out / "summary.csv")
    assert tuple(rows[0]) == COLUMNS and len(rows) == len(layouts) + 1
    planned = 0
    for row in rows:
        if row["problem"] == "broken":
            continue
        # the baseline fails some layouts (a bounce past a joint limit): a row, like the rest
        assert row["status"] in ("ok", "verify-failed", "unreachable"), row["error"]
        if row["status"] != "unreachable":
            planned += 1
            assert (out / row["plan_file"]).is_file() and float(row["duration_s"]) > 0
    assert planned >= 2


def test_an_invalid_task_is_a_failed_row_and_the_others_finish(local_run):
    _, result = local_run
    (broken,) = [r for r in result.rows if r.problem == "broken"]
    assert broken.status == "invalid-task" and "juggle" in broken.error
    others = [r for r in result.rows if r.problem != "broken"]
    assert len(others) == 4 and all(r.status != "crash" for r in others)


def test_a_rerun_resumes(local_run, layouts):
    out, first = local_run
    (out / "rows" / f"{layouts[0].stem}.{PLANNER}.json").unlink()  # as if killed before it
    again = run_batch([*layouts, out.parent / "broken.toml"], PLANNER, out, workers=1)
    assert again.skipped == len(layouts)  # only the missing one was planned
    assert rows_by_problem(again) == rows_by_problem(first)


def plan_or_die(task_path, planner, robot=None):
    """A worker job that takes its process down on one problem (as a native crash would)."""
    import os

    from tenaci_opt.batch.job import plan_problem

    if "0001" in task_path:
        os._exit(1)
    return plan_problem(task_path, planner, robot)


def test_a_worker_that_dies_costs_one_row(layouts):
    from tenaci_opt.batch.runner import _local

    jobs = [(str(p), PLANNER, None) for p in layouts]
    rows = {r.row.problem: r.row for r in _local(jobs, 2, function=plan_or_die)}
    assert set(rows) == {p.stem for p in layouts}
    assert rows[layouts[1].stem].status == "crash" and "died" in rows[layouts[1].stem].error
    assert all(r.status != "crash" for name, r in rows.items() if name != layouts[1].stem)


def test_a_dask_cluster_gives_the_same_rows(local_run, layouts, tmp_path):
    from distributed import LocalCluster

    _, local = local_run
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        result = run_batch([*layouts, local_run[0].parent / "broken.toml"], PLANNER, tmp_path,
                           scheduler=cluster.scheduler_address)
    assert rows_by_problem(result) == rows_by_problem(local)
    with open(tmp_path / "summary.csv", newline="") as handle:
        assert len(list(csv.DictReader(handle))) == len(layouts) + 1


def test_an_unreachable_scheduler_is_a_clear_error(layouts, tmp_path):
    with pytest.raises(SchedulerError, match="cannot reach the Dask scheduler at tcp://"):
        run_batch(layouts[:1], PLANNER, tmp_path, scheduler="tcp://127.0.0.1:9",
                  connect_timeout=2)
    with pytest.raises(SchedulerError, match="an address like"):
        run_batch(layouts[:1], PLANNER, tmp_path, scheduler="localhost:8786")


def test_an_output_folder_that_cannot_be_written(layouts, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(OutputError, match="cannot be written"):
        run_batch(layouts[:1], PLANNER, blocker / "out")


def test_the_batch_command(tmp_path, capsys):
    code = main(["batch", str(REPO / "tasks" / "2a-demo-day.toml"), "--generate", "1",
                 "--seed", "3", "--planner", PLANNER, "--out", str(tmp_path), "--workers",
                 "1"])
    out = capsys.readouterr().out
    assert code == 0 and "2 problems (0 done before, skipped)" in out
    assert f"{PLANNER}: " in out and "motion time" in out
    assert len(read_summary(tmp_path / "summary.csv")) == 2
