"""The world-aware task planner: grips, releases that land the cube where the task says,
rotation sites, the ranking, and refusals that name the nearest miss."""

import math

import numpy as np
import pytest

from tenaci_opt.program.faces import FACE_AFTER, ROTATIONS
from tenaci_opt.program.task_file import load_task
from tenaci_opt.task_planner.grip import face_cover, holds, tcp_for_centre
from tenaci_opt.task_planner.placement import placement_error, released_pose
from tenaci_opt.task_planner.search import TaskInfeasibleError, choose_stops, rotation_sequences

from .conftest import REPO

CUBE_TASKS = ["2a-demo-day", "2a-video", "2b-demo-day", "2b-every-face", "move-with-goal-faces"]


@pytest.fixture(scope="module")
def searched(arm):
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = choose_stops(load_task(REPO / "tasks" / f"{name}.toml"), arm)
        return cache[name]

    return get


def test_a_grip_holds_the_cube_centre_where_it_says_at_any_pitch():
    rng = np.random.default_rng(3)
    for _ in range(50):
        pitch, along, up = rng.uniform(-2.2, 0.6), rng.uniform(0, 0.03), rng.uniform(-0.015,
                                                                                     0.015)
        centre = rng.uniform([0.1, 0.0], [0.25, 0.08])
        tcp = tcp_for_centre(centre, pitch, along, up)
        d = np.array([math.cos(pitch), math.sin(pitch)])
        u = np.array([-math.sin(pitch), math.cos(pitch)])
        np.testing.assert_allclose(tcp + along * d + up * u, centre, atol=1e-12)


def test_the_reference_grips_cover_the_faces_they_hold():
    """Facing down the reference's TCP is 19.5 mm above the centre: the pads reach 1.2 mm
    past it, over 14 of the face's 25 mm; facing straight it is 11.5 mm above."""
    assert face_cover(-math.pi / 2, 0.0195, 0.0) == pytest.approx(5 / 9)
    assert face_cover(0.0, 0.0, -0.0115) == pytest.approx(7 / 9)
    assert not holds(-math.pi / 2, 0.03, 0.0)  # the pads barely reach the cube


@pytest.mark.parametrize("name", CUBE_TASKS)
def test_every_release_lands_the_cube_upright_on_its_place(arm, searched, name):
    """Held as grasped and let go at the release, each cube is at its place (to a micron),
    upright, 0.5 mm above its support, with the red face the transfer says; where the
    reference's own stop is taken, within the placement tolerances."""
    stops = searched(name)
    assert stops.steps
    for step, taken in zip(stops.steps, stops.chosen, strict=True):
        t = step.transfer
        released = released_pose(arm, t.pick.pose, taken.q_pick, taken.q_place)
        assert placement_error(t, released) is None
        if not taken.reference:
            np.testing.assert_allclose(released[:3, 3], t.place.position, atol=1e-6)
        assert abs(abs(released[2, :3]).max() - 1.0) < 1e-9  # one cube axis stays vertical
        if t.turn == 0:
            assert t.red_after == t.pick.red
        else:
            rotation = "pick_down_place_straight" if t.turn > 0 else "pick_straight_place_down"
            assert abs(abs(t.turn) - math.pi / 2) < 1e-12
            assert t.red_after == FACE_AFTER[rotation][t.pick.red]


@pytest.mark.parametrize("name", CUBE_TASKS)
def test_the_task_is_done_at_the_end(searched, name):
    """Every cube ends at its finish with the red face the task asks for."""
    task = load_task(REPO / "tasks" / f"{name}.toml")
    final = {o.name: o for o in searched(name).final}
    goal_of_kind = {"rotate": "up"}
    for cube in task.cubes:
        finish = cube.finish or cube.start
        np.testing.assert_allclose(final[cube.name].position[:2], finish, atol=1e-9)
        assert final[cube.name].red == (cube.goal or goal_of_kind.get(task.kind, cube.red))


def test_a_rotation_blocked_in_place_is_made_at_a_free_site(searched):
    """2b's first cube, in the far corner, cannot be turned in its holder without the arm
    meeting the board: it is rotated at a free site and carried back, red up."""
    stops = searched("2b-demo-day")
    first = [s.transfer for s in stops.steps if s.transfer.cube == "cube 1"]
    assert [t.action for t in first] == ["rotate at a free site", "move"]
    site = first[0].place.position
    assert "floor" in first[0].supports_place
    for obj in first[0].before:
        if obj.kind in ("holder", "cube") and obj.name != "cube 1":
            lo, hi = obj.aabb()
            gap = np.maximum(np.maximum(lo[:2] - site[:2], site[:2] - hi[:2]), 0.0)
            assert np.linalg.norm(gap) >= 0.06
    np.testing.assert_allclose(first[1].place.position[:2], first[0].pick.position[:2])


def test_the_chain_is_no_slower_than_any_candidate_s_own_time(searched):
    """The ranking's total holds each transfer at one of its clear candidates, and the
    candidates it keeps are the fastest of those checked."""
    stops = searched("2a-demo-day")
    own = sum(c.seconds for c in stops.chosen)
    assert stops.estimate >= own - 1e-6
    for step, taken in zip(stops.steps, stops.chosen, strict=True):
        assert taken in step.checked.clear
        ranks = [c.rank for c in step.checked.clear]
        assert ranks == sorted(ranks)


def test_the_plan_records_the_choice_and_the_reference_s_fate(planned):
    result = planned(REPO / "tasks" / "2a-demo-day.toml", "optimised")
    report = result.plan.settings["task_planner"]
    assert report["order"] == ["cube 1", "cube 2", "cube 3"]
    rows = report["transfers"]
    assert len(rows) == 3 and all(row["clear"] >= 1 for row in rows)
    assert all(row["reference"] for row in rows)
    assert any(row["reference"].startswith("taken") for row in rows)
    assert any("tilted" in row["reference"] for row in rows)  # the reference's own release
    assert result.plan.verification.passed, result.plan.verification.summary


def test_every_shortest_rotation_sequence_is_found():
    for start in ("up", "down", "front", "back"):
        for goal in ("up", "down", "front", "back"):
            sequences = rotation_sequences(start, goal)
            lengths = {len(s) for s in sequences}
            assert len(lengths) == 1
            for sequence in sequences:
                face = start
                for rotation in sequence:
                    assert rotation in ROTATIONS
                    face = FACE_AFTER[rotation][face]
                assert face == goal
    assert len(rotation_sequences("down", "up")) == 2


BOXED_SCENE = """
[board]
x = [-0.25, 0.25]
y = [-0.10, 0.30]
[[props]]
name = "left wall"
shape = "box"
position = [0.15, 0.13]
size = [0.05, 0.008, 0.08]
[[props]]
name = "right wall"
shape = "box"
position = [0.15, 0.07]
size = [0.05, 0.008, 0.08]
[[props]]
name = "far wall"
shape = "box"
position = [0.18, 0.1]
size = [0.008, 0.05, 0.08]
[[props]]
name = "near wall"
shape = "box"
position = [0.12, 0.1]
size = [0.008, 0.05, 0.08]
"""


def test_a_boxed_in_cube_is_refused_with_its_nearest_miss(arm, tmp_path):
    """Tall walls 4 mm outside its holder: the open fingers cannot reach the cube."""
    (tmp_path / "boxed.toml").write_text(BOXED_SCENE)
    task = tmp_path / "task.toml"
    task.write_text('kind = "move"\nscene = "boxed.toml"\n[[cubes]]\nname = "trapped"\n'
                    'start = [0.15, 0.1]\nfinish = [0.0, 0.2]\n')
    with pytest.raises(TaskInfeasibleError) as caught:
        choose_stops(load_task(task), arm)
    message = str(caught.value)
    assert "\n" not in message
    assert "'trapped' (cubes[0])" in message and "nearest miss" in message
    assert "wall" in message  # what touched
