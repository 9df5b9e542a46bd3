"""Every file a user gives, mutated at random (wrong types, NaN and inf, missing and extra
keys, huge arrays, truncated text, other schema versions): each loads, or ends in a
TenaciError with a one-line message, never in a traceback from deep inside."""

import json
import re

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tenaci_opt.core.errors import TenaciError
from tenaci_opt.plans.plan_file import load_plan, save_plan
from tenaci_opt.program.task_file import load_task
from tenaci_opt.program.tasks import task_scene
from tenaci_opt.robot.robot_file import load_robot, load_servo_model
from tenaci_opt.world.scene import load_scene

from .conftest import REPO

JUNK = ['"text"', "nan", "inf", "-inf", "-1e308", "1e308", "0", "-1", "true", "[]", "{}",
        "[nan, inf]", "[" + ", ".join(["1e300"] * 5000) + "]", '[["a"]]', '"\\u0000"',
        "[0.1, 0.2, 0.3, 0.4, 0.5]", "{ x = 1 }"]
FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])


@st.composite
def mutated_toml(draw, text: str) -> str:
    """The file with one line's value replaced, the line dropped, a key added, or the whole
    text cut short."""
    lines = text.splitlines()
    assigned = [i for i, line in enumerate(lines) if re.match(r"\s*[\w\"]+\s*=", line)]
    how = draw(st.sampled_from(["value", "drop", "extra", "cut"]))
    if how == "cut":
        return text[:draw(st.integers(0, len(text)))]
    i = draw(st.sampled_from(assigned))
    if how == "value":
        key = lines[i].split("=", 1)[0]
        lines[i] = f"{key}= {draw(st.sampled_from(JUNK))}"
    elif how == "drop":
        del lines[i]
    else:
        lines.insert(i, f"bogus_{draw(st.integers(0, 9))} = {draw(st.sampled_from(JUNK))}")
    return "\n".join(lines) + "\n"


def _one_line_error(load, path):
    try:
        load(path)
    except TenaciError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        assert "Traceback" not in message


def _with_absolute_scene(text: str) -> str:
    return text.replace('scene = "../scenes/', f'scene = "{REPO}/scenes/')


@FUZZ
@given(data=st.data())
def test_a_mutated_task_file_loads_or_says_what_is_wrong(tmp_path, data):
    source = _with_absolute_scene((REPO / "tasks" / "2b-demo-day.toml").read_text())
    path = tmp_path / "task.toml"
    path.write_text(data.draw(mutated_toml(source)))
    _one_line_error(lambda p: task_scene(load_task(p)), path)


@FUZZ
@given(data=st.data())
def test_a_mutated_scene_file_loads_or_says_what_is_wrong(tmp_path, data):
    path = tmp_path / "scene.toml"
    path.write_text(data.draw(mutated_toml((REPO / "scenes" / "kitchen.toml").read_text())))
    _one_line_error(load_scene, path)


@FUZZ
@given(data=st.data())
def test_a_mutated_robot_file_loads_or_says_what_is_wrong(tmp_path, data):
    path = tmp_path / "robot.toml"
    path.write_text(data.draw(mutated_toml((REPO / "robots" / "lab-default.toml").read_text())))
    _one_line_error(lambda p: (load_robot(p), load_servo_model(p)), path)


@pytest.fixture(scope="module")
def plan_json(planned, tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "plan.json"
    save_plan(planned(REPO / "tasks" / "2a-video.toml", "optimised").plan, path)
    return json.loads(path.read_text())


def _paths(node, prefix=()):
    """Every (path, value) in a JSON tree, lists sampled (their first two and last items)."""
    yield prefix, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for index in sorted({0, 1, len(node) - 1} & set(range(len(node)))):
            yield from _paths(node[index], (*prefix, index))


JSON_JUNK = [None, "text", float("nan"), float("inf"), -1.0, 0, True, [], {}, [[1.0] * 4] * 3,
             [1e300] * 20000, {"schema": 99}]


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_mutated_plan_file_loads_or_says_what_is_wrong(tmp_path, plan_json, data):
    tree = json.loads(json.dumps(plan_json))
    places = [p for p, _ in _paths(tree) if p]
    how = data.draw(st.sampled_from(["value", "drop", "extra", "cut", "schema"]))
    text = None
    if how == "schema":
        tree["schema"] = data.draw(st.sampled_from([0, 2, "1", None, 1.5]))
    elif how == "cut":
        whole = json.dumps(tree)
        text = whole[:data.draw(st.integers(0, len(whole) - 1))]
    else:
        path = data.draw(st.sampled_from(places))
        parent = tree
        for key in path[:-1]:
            parent = parent[key]
        if how == "value":
            parent[path[-1]] = data.draw(st.sampled_from(JSON_JUNK))
        elif how == "drop":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[f"bogus_{data.draw(st.integers(0, 9))}"] = 1
        else:
            parent.append(data.draw(st.sampled_from(JSON_JUNK)))
    file = tmp_path / "plan.json"
    file.write_text(text if text is not None else json.dumps(tree))
    _one_line_error(load_plan, file)


def test_the_executor_refuses_a_cut_plan_with_nothing_sent(planned, tmp_path, capsys):
    """A plan file cut short is refused by `execute` before any port is opened."""
    from tenaci_opt.cli import main

    path = tmp_path / "plan.json"
    save_plan(planned(REPO / "tasks" / "2a-video.toml", "optimised").plan, path)
    text = path.read_text()
    path.write_text(text[: len(text) // 2])
    code = main(["execute", str(path), "--port", str(tmp_path / "no-such-port")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(path) in err
    assert "no-such-port" not in err  # refused at the plan, before the port
