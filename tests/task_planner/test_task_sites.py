"""Task files whose cube sites clash are refused, naming both cubes and their fields; a plan
that carries a cube into another's place fails its verification, naming the cube."""

import pytest

from tenaci_opt.program.task_file import TaskFileError, load_task

from ..conftest import REPO

HEAD = f'kind = "{{kind}}"\nscene = "{REPO / "scenes" / "coursework.toml"}"\n'


def write(tmp_path, kind, cubes):
    text = HEAD.format(kind=kind)
    for start, finish in cubes:
        text += f"[[cubes]]\nstart = {list(start)}\nred = \"front\"\n"
        if finish is not None:
            text += f"finish = {list(finish)}\n"
    path = tmp_path / "task.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("kind", "cubes", "field", "names"), [
    ("move", [((0.1, 0.15), (0.0, 0.2)), ((-0.1, 0.15), (0.0, 0.2))],
     "cubes[1].finish", ("cube 1", "cubes[0].finish")),
    ("move", [((0.1, 0.15), (-0.1, 0.15)), ((-0.1, 0.15), (0.0, 0.22))],
     "cubes[0].finish", ("cube 2", "cubes[1].start")),
    ("rotate", [((0.1, 0.15), None), ((0.11, 0.16), None)],
     "cubes[1].start", ("cube 1", "cubes[0].start")),
    ("stack", [((0.1, 0.15), (0.0, 0.2)), ((0.0, 0.2), None)],
     "cubes[0].finish", ("cube 2", "cubes[1].start")),
])
def test_clashing_sites_are_refused_naming_both_cubes(tmp_path, kind, cubes, field, names):
    path = write(tmp_path, kind, cubes)
    with pytest.raises(TaskFileError) as caught:
        load_task(path)
    message = str(caught.value)
    assert "\n" not in message and f"{path}: {field}:" in message
    assert all(name in message for name in names)


def test_sites_apart_and_a_stack_s_shared_place_load(tmp_path):
    load_task(write(tmp_path, "move", [((0.1, 0.15), (-0.1, 0.15)), ((0.0, 0.22), (0.1, 0.1))]))
    # the first cube moves away before the second is put where it stood
    load_task(write(tmp_path, "move", [((0.1, 0.15), (0.0, 0.22)), ((-0.1, 0.15), (0.1, 0.15))]))
    load_task(write(tmp_path, "stack", [((0.1, 0.15), (0.0, 0.2)), ((-0.1, 0.15), None)]))


def test_a_cube_carried_into_another_s_place_fails_verification(tmp_path, arm):
    """A one-cube plan checked against a task where a second cube stands at its finish: the
    carried cube goes into the other one, and the verification says so."""
    from tenaci_opt.pipeline import plan_task
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.verify import verify_plan

    alone = write(tmp_path, "move", [((0.1, 0.15), (-0.1, 0.15))])
    plan = plan_task(alone, "optimised", arm).plan
    assert plan.verification.passed, plan.verification.summary
    crowded = tmp_path / "crowded.toml"
    crowded.write_text(alone.read_text() + '[[cubes]]\nstart = [-0.1, 0.15]\nred = "up"\n'
                       'finish = [0.1, 0.1]\n')
    with pytest.raises(TaskFileError):
        load_task(crowded)  # as a task, it is refused outright
    # the scene with the second cube standing there, as a world the plan might meet
    other = tmp_path / "other.toml"
    other.write_text(HEAD.format(kind="move") + '[[cubes]]\nstart = [0.1, 0.15]\n'
                     'red = "front"\nfinish = [0.1, 0.1]\n[[cubes]]\nstart = [-0.1, 0.15]\n'
                     'red = "up"\nfinish = [0.0, 0.22]\n')
    task = load_task(other)
    verdict = verify_plan(plan, arm, task_scene(task), task=task)
    assert not verdict.passed
    assert "cube 1" in verdict.summary and "cube 2" in verdict.summary


@pytest.mark.parametrize(("poses", "words"), [
    ("[[0.0, 0.2, 0.15, 0.0]]", "list of 2 to 100 poses"),
    ("[[0.0, 0.2, 0.15], [0.1, 0.2, 0.1, 0.0]]", "poses[0]"),
    ('[[0.0, 0.2, 0.15, "up"], [0.1, 0.2, 0.1, 0.0]]', "four finite numbers"),
    ("[[0.0, 0.2, 0.15, nan], [0.1, 0.2, 0.1, 0.0]]", "poses[0]"),
])
def test_a_calibrate_tasks_poses_are_checked(tmp_path, poses, words):
    path = tmp_path / "task.toml"
    path.write_text(HEAD.format(kind="calibrate") + f"poses = {poses}\n")
    with pytest.raises(TaskFileError, match="poses") as caught:
        load_task(path)
    assert words in str(caught.value) and str(path) in str(caught.value)
    path.write_text(HEAD.format(kind="move") + "poses = [[0, 0.2, 0.1, 0], [0, 0.2, 0.1, 0]]\n"
                    "[[cubes]]\nstart = [0.1, 0.15]\nfinish = [0.0, 0.2]\n")
    with pytest.raises(TaskFileError, match="only a 'calibrate' task visits poses"):
        load_task(path)


def test_the_shipped_calibrate_task_visits_its_poses():
    task = load_task(REPO / "tasks" / "calibrate.toml")
    assert task.kind == "calibrate" and len(task.poses) >= 6 and not task.cubes
