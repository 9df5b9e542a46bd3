"""The world-aware task planner: grips, releases that land the cube where the task says,
rotation sites, the ranking, and refusals that name the nearest miss."""

import math

import numpy as np
import pytest

from tenaci_opt.planners.optimised import OptimiserReport
from tenaci_opt.program.faces import FACE_AFTER, ROTATIONS
from tenaci_opt.program.task_file import load_task
from tenaci_opt.task_planner.grip import face_cover, holds, tcp_for_centre
from tenaci_opt.task_planner.placement import placement_error, released_pose
from tenaci_opt.task_planner.search import TaskInfeasibleError, choose_stops, rotation_sequences
from tenaci_opt.task_planner.transfer import MAX_TILT, RELEASE_GAP

from ..conftest import REPO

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
    """Facing down the reference's TCP is 19.5 mm above the centre: the rubber pads, 15 mm
    wide, reach to 0.6 mm above it, over 7 of the 15 sampled rows of the face. Facing straight
    it is 11.5 mm above, and the pads cover the face's whole width over its top 8.5 mm."""
    assert face_cover(-math.pi / 2, 0.0195, 0.0) == pytest.approx(7 * 9 / 225)
    assert face_cover(0.0, 0.0, -0.0115) == pytest.approx(5 * 15 / 225)
    assert holds(-math.pi / 2, 0.0195, 0.0) and holds(0.0, 0.0, -0.0115)
    assert not holds(-math.pi / 2, 0.03, 0.0)  # the pads barely reach the cube


@pytest.mark.parametrize("name", CUBE_TASKS)
def test_every_release_lands_the_cube_upright_on_its_place(arm, searched, name):
    """Held as grasped and let go at the release, each cube is where the transfer lets it go
    (to a micron): over its place, upright or leaning at most MAX_TILT, its lowest edge
    0.5 mm above its support, with the red face the transfer says; where the reference's own
    stop is taken, within the placement tolerances."""
    stops = searched(name)
    assert stops.steps
    for step, taken in zip(stops.steps, stops.chosen, strict=True):
        t = step.transfer
        released = released_pose(arm, t.pick.pose, taken.q_pick, taken.q_place)
        assert placement_error(t, released) is None
        if not taken.reference:
            np.testing.assert_allclose(released[:3, 3], t.released.position, atol=1e-6)
            lean = math.acos(min(1.0, abs(released[2, :3]).max()))
            assert lean == pytest.approx(abs(t.tilt), abs=1e-6) and abs(t.tilt) <= MAX_TILT
            assert t.released.aabb()[0][2] == pytest.approx(t.place.aabb()[0][2] + RELEASE_GAP,
                                                            abs=1e-12)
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
    meeting the board: it is rotated at a free site, clear of every holder and cube, and
    carried back, red up."""
    stops = searched("2b-demo-day")
    first = [s.transfer for s in stops.steps if s.transfer.cube == "cube 1"]
    assert all(t.action != "rotate" for t in first)
    rotations = [t for t in first if t.action == "rotate at a free site"]
    assert len(rotations) == 1 and first[-1].action == "move"
    site = rotations[0].place.position
    assert "floor" in rotations[0].supports_place
    for obj in rotations[0].before:
        if obj.kind in ("holder", "cube") and obj.name != "cube 1":
            lo, hi = obj.aabb()
            gap = np.maximum(np.maximum(lo[:2] - site[:2], site[:2] - hi[:2]), 0.0)
            assert np.linalg.norm(gap) >= 0.06
    np.testing.assert_allclose(first[-1].place.position[:2], first[0].pick.position[:2])
    assert first[-1].red_after == "up"


def test_the_ranking_takes_the_fastest_chain(arm, searched, monkeypatch):
    """With no preference for the reference's stops, the dynamic programme's chain is the
    fastest of every combination of the steps' clear candidates, rest to rest from home."""
    import itertools

    from tenaci_opt.robot.arm import HOME_POSE
    from tenaci_opt.task_planner import ranking
    from tenaci_opt.task_planner.estimate import rest_to_rest

    monkeypatch.setattr(ranking, "REFERENCE_PREFERENCE", 0.0)
    steps = list(searched("2b-every-face").steps)
    chosen, estimate = ranking.ranked(arm, steps)
    home = arm.ik_one(np.array(HOME_POSE))

    def chain_time(chain):
        ends = [home] + [c.q_place for c in chain]
        return sum(rest_to_rest(arm.limits, q, c.q_pick) + c.seconds
                   for q, c in zip(ends, chain, strict=False))

    chains = list(itertools.product(*(s.checked.clear for s in steps)))
    assert len(chains) > 20
    best = min(chain_time(chain) for chain in chains)
    assert estimate == pytest.approx(best, abs=1e-9)
    assert chain_time(chosen) == pytest.approx(best, abs=1e-9)


def test_a_release_off_its_place_is_named(arm, searched):
    """Where a release would leave the cube off its place, leaning, dropped or sunk into its
    support, the reason says which and by how much."""
    from tenaci_opt.core.shapes import transform

    t = searched("2a-demo-day").steps[0].transfer
    place = t.place.pose
    assert placement_error(t, place) is None
    lean = np.array([[math.cos(0.2), 0, -math.sin(0.2), 0], [0, 1, 0, 0],
                     [math.sin(0.2), 0, math.cos(0.2), 0], [0, 0, 0, 1.0]])
    for pose, words in ((transform((0.003, 0.0, 0.0)) @ place, "3.0 mm from its place"),
                        (place @ lean, "tilted 11.5 degrees"),
                        (transform((0.0, 0.0, 0.002)) @ place, "2.0 mm above its support"),
                        (transform((0.0, 0.0, -0.002)) @ place, "2.0 mm inside its support")):
        problem = placement_error(t, pose)
        assert problem is not None and words in problem and problem.startswith("lets cube 1")


def test_the_plan_records_the_choice_and_the_reference_s_fate(planned):
    """Each transfer says why the reference's stop was or was not taken; in 2a-video the
    reference's grasps put the fingers into the holder walls, and the note says how deep."""
    result = planned(REPO / "tasks" / "2a-video.toml", "optimised")
    report = result.plan.settings["task_planner"]
    assert report["order"] == ["cube 1", "cube 2", "cube 3"]
    rows = report["transfers"]
    assert len(rows) == 3 and all(row["clear"] >= 1 for row in rows)
    reasons = ("taken", "lets", "not clear", "legs", "differently", "faster", "not checked")
    assert all(any(word in row["reference"] for word in reasons) for row in rows)
    walls = [row["reference"] for row in rows if row["reference"].startswith("not clear")]
    assert walls and all("holder" in note and "mm into it" in note for note in walls)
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


def test_a_boxed_in_cube_is_refused_with_its_nearest_miss(arm):
    """Tall walls 4 mm outside its holder: the open fingers cannot reach the cube."""
    with pytest.raises(TaskInfeasibleError) as caught:
        choose_stops(load_task(REPO / "tests" / "data" / "boxed-in.toml"), arm)
    message = str(caught.value)
    assert "\n" not in message
    assert "'trapped' (cubes[0])" in message and "nearest miss" in message
    assert "wall" in message  # what touched


def released_cubes(plan, arm, scene):
    """(cube name, pose (4, 4) as the fingers let it go, the world then) per release."""
    from tenaci_opt.robot.collision_bodies import link5_frame
    from tenaci_opt.world.replay import replay

    replayed = replay(plan, arm, scene)
    contexts, events = replayed.contexts, replayed.events
    out = []
    for event in events:
        if event.kind == "release":
            k = event.stage
            carried = contexts[k].attachment
            link5 = link5_frame(arm, plan.stages[k].q[-1])
            out.append((event.obj, link5 @ carried.T_link5_object, contexts[k].objects))
    return out, contexts


def test_the_demo_day_stack_is_built(arm, planned):
    """2c with the optimiser: each cube is let go over the stack's place within 2 mm, at most
    1.2 mm above what it lands on, leaning 0.1 rad at most; the stack stands three high with
    every red face away from the robot."""
    from tenaci_opt.world.scene import CUBE_SIZE
    from tenaci_opt.world.world_state import support_height

    result = planned(REPO / "tasks" / "2c-demo-day.toml", "optimised")
    plan, scene = result.plan, result.scene
    assert plan.verification.passed, plan.verification.summary
    assert OptimiserReport.of(plan).fallbacks == 0
    releases, contexts = released_cubes(plan, arm, scene)
    place = np.array([0.15, 0.0])
    on_stack = [r for r in releases if np.linalg.norm(r[1][:2, 3] - place) < 0.002]
    assert [name for name, _, _ in on_stack] == ["cube 1", "cube 2", "cube 3"]
    for level, (name, pose, world) in enumerate(on_stack):
        others = [o for o in world if o.name != name]
        top = support_height(others, *pose[:2, 3], scene.holder.floor, scene.holder.inner)
        assert top == pytest.approx(scene.holder.floor + level * CUBE_SIZE, abs=1e-6)
        half = CUBE_SIZE / 2
        corners = np.array([[x, y, z, 1] for x in (-half, half) for y in (-half, half)
                            for z in (-half, half)])
        lowest = (pose @ corners.T)[2].min()
        assert 0 <= lowest - top <= 0.0012
        assert math.acos(min(1.0, abs(pose[2, :3]).max())) <= MAX_TILT + 1e-9
    final = {o.name: o for o in contexts[-1].objects}
    faces = red_faces(plan, arm, scene)
    for level, name in enumerate(["cube 1", "cube 2", "cube 3"]):
        cube = final[name]
        np.testing.assert_allclose(cube.position[:2], place, atol=0.002)
        assert cube.position[2] == pytest.approx(scene.holder.floor + (level + 0.5) * CUBE_SIZE,
                                                 abs=1e-6)
        assert faces[name] == "front"


def red_faces(plan, arm, scene) -> dict[str, str]:
    """Where each cube's red face points at the end, followed through the plan's grasps and
    releases (the cube turns with link5 in between)."""
    from tenaci_opt.robot.collision_bodies import link5_frame
    from tenaci_opt.world.replay import replay

    normals = {"front": [1, 0, 0], "back": [-1, 0, 0], "up": [0, 0, 1], "down": [0, 0, -1]}
    red = {o.name: o.pose[:3, :3] @ np.array(normals[o.red], float)
           for o in scene.objects if o.kind == "cube"}
    events = replay(plan, arm, scene).events
    held = {}
    for event in events:
        link5 = link5_frame(arm, plan.stages[event.stage].q[-1])[:3, :3]
        if event.kind == "grasp":
            held[event.obj] = link5.T @ red[event.obj]
        elif event.kind == "release":
            red[event.obj] = link5 @ held.pop(event.obj)
    final = {o.name: o for o in replay(plan, arm, scene).final}
    out = {}
    for name, normal in red.items():
        radial = np.append(final[name].position[:2] / np.linalg.norm(final[name].position[:2]),
                           0.0)
        directions = {"front": radial, "back": -radial, "up": np.array([0, 0, 1.0]),
                      "down": np.array([0, 0, -1.0])}
        out[name] = max(directions, key=lambda face: float(directions[face] @ normal))
    return out


def bare_board_task(folder, name: str):
    """A task file's copy whose cubes stand on the bare board (no holders), in `folder`."""
    scene = folder / "bare.toml"
    scene.write_text((REPO / "scenes" / "coursework.toml").read_text().replace(
        "auto_holders = true", "auto_holders = false"))
    path = folder / f"{name}.toml"
    text = (REPO / "tasks" / f"{name}.toml").read_text()
    path.write_text(text.replace('scene = "../scenes/coursework.toml"', f'scene = "{scene}"'))
    return path


def test_a_rotation_with_a_finish_turns_on_the_way(arm, tmp_path):
    """A rotate task whose cube has a finish: its one rotation is the move there (cubes on
    the bare board: in the coursework's holders the fingers cannot both grasp low enough to
    turn the cube and keep out of the walls)."""
    scene = bare_board_task(tmp_path, "2b-demo-day").parent / "bare.toml"
    task = tmp_path / "rotate.toml"
    task.write_text(f'kind = "rotate"\nscene = "{scene}"\n'
                    '[[cubes]]\nstart = [0.15, 0.1]\nred = "back"\nfinish = [-0.1, 0.15]\n')
    stops = choose_stops(load_task(task), arm)
    (step,) = stops.steps
    assert step.transfer.action == "rotate on the way" and step.transfer.red_after == "up"
    np.testing.assert_allclose(step.transfer.place.position[:2], [-0.1, 0.15], atol=1e-12)


@pytest.mark.parametrize("name", ["2b-demo-day", "move-with-goal-faces"])
def test_the_optimised_plan_leaves_every_cube_as_the_task_asks(arm, planned, name):
    """Followed through the plan itself: each cube at its finish, red face as asked."""
    result = planned(REPO / "tasks" / f"{name}.toml", "optimised")
    assert result.plan.verification.passed, result.plan.verification.summary
    task = load_task(REPO / "tasks" / f"{name}.toml")
    faces = red_faces(result.plan, arm, result.scene)
    _, contexts = released_cubes(result.plan, arm, result.scene)
    final = {o.name: o for o in contexts[-1].objects}
    for cube in task.cubes:
        np.testing.assert_allclose(final[cube.name].position[:2], cube.finish or cube.start,
                                   atol=0.002)
        assert faces[cube.name] == (cube.goal or ("up" if task.kind == "rotate" else cube.red))


def test_the_floor_is_measured_as_fcl_measures_it(arm):
    """The candidates' board check (each solid's lowest point, in numpy) gives FCL's distances
    to the board on random configurations, to FCL's own micron (FCL's board is a 5 cm slab:
    a solid buried deeper than half of it may leave through its underside, so those samples
    are left out of the comparison)."""
    import collections

    from tenaci_opt.robot.collision_bodies import BODY_NAMES
    from tenaci_opt.task_planner.contacts import _floor_contacts, floor_checked, world_of
    from tenaci_opt.world.collision import CollisionWorld

    rng = np.random.default_rng(1)
    q = rng.uniform(arm.limits.lower_array * 0.8, arm.limits.upper_array * 0.8, (3000, 4))
    _, poses = world_of(arm, ()).world.solid_poses(q, 0.0, None)
    mine = _floor_contacts(np.stack(poses, axis=1), floor_checked(frozenset()), 0.002,
                           np.arange(len(poses))).rows()
    everything_but_the_floor = frozenset((body, "base") for body in BODY_NAMES)
    theirs = CollisionWorld(arm, (), near=0.003).clearance(
        q, 0.0, None, everything_but_the_floor, contact_below=0.002).contacts
    deep = {k for k, _, _, d in mine if d < -0.025}
    assert len(deep) < len(q) / 2
    ours = collections.defaultdict(list)
    fcl_ones = collections.defaultdict(list)
    for k, body, _, d in mine:
        if k not in deep:
            ours[k, body].append(d)
    for k, body, obj, d in theirs:
        if obj == "floor" and k not in deep:
            fcl_ones[k, body].append(d)
    assert ours.keys() == fcl_ones.keys() and len(ours) > 100
    for key, found in ours.items():
        assert sorted(found) == pytest.approx(sorted(fcl_ones[key]), abs=1e-6)


HARD = sorted((REPO / "tests" / "data").glob("hard-*.toml"))


@pytest.mark.parametrize("path", HARD, ids=[p.stem for p in HARD])
def test_a_hard_generated_layout_plans_clean(arm, path):
    """Layouts from the benchmark's draws that the reference program's stops could not do
    (or the first search could not): planned, verified with no fallback, every cube at its
    finish with its red face as asked."""
    from tenaci_opt.pipeline import plan_task

    task = load_task(path)
    result = plan_task(path, "optimised", arm)
    plan = result.plan
    assert plan.verification.passed, plan.verification.summary
    assert OptimiserReport.of(plan).fallbacks == 0
    faces = red_faces(plan, arm, result.scene)
    _, contexts = released_cubes(plan, arm, result.scene)
    final = {o.name: o for o in contexts[-1].objects}
    goal = {"rotate": "up", "stack": "front"}
    for cube in task.cubes:
        finish = task.cubes[0].finish if task.kind == "stack" else (cube.finish or cube.start)
        np.testing.assert_allclose(final[cube.name].position[:2], finish, atol=0.002)
        assert faces[cube.name] == (cube.goal or goal.get(task.kind, cube.red))


def test_a_layout_the_holders_rule_out_is_refused_with_what_touches(arm):
    """A stack on holders 28 mm deep: a cube stands 2 mm above their walls, so no grasp holds
    it without the fingers in the walls. Refused in every order, in one line naming the cube
    and the fingers in its holder."""
    with pytest.raises(TaskInfeasibleError) as caught:
        choose_stops(load_task(REPO / "tests" / "data" / "refused-deep-holders.toml"), arm)
    message = str(caught.value)
    assert "\n" not in message and "'cube 1' (cubes[0])" in message
    assert "nearest miss" in message and "finger" in message and "holder" in message


def test_a_stack_whose_order_is_blocked_is_built_in_another(arm, monkeypatch):
    """The stack's orders are searched: with the task's first cube made impossible to put at
    the bottom (standing in for a layout where its place there touches), another order is
    taken and the stack still gets all three."""
    from tenaci_opt.task_planner import search

    path = REPO / "tests" / "data" / "hard-stack-34-48.toml"
    searched = search._Search.cube_steps

    def blocked_at_the_bottom(self, objects, intent, earlier):
        if intent.cube.name == "cube 1" and not earlier:
            raise TaskInfeasibleError("cube 'cube 1': blocked at the bottom of the stack")
        return searched(self, objects, intent, earlier)

    monkeypatch.setattr(search._Search, "cube_steps", blocked_at_the_bottom)
    stops = choose_stops(load_task(path), arm)
    assert stops.order[0] != "cube 1" and sorted(stops.order) == ["cube 1", "cube 2", "cube 3"]
    place = load_task(path).cubes[0].finish
    levels = sorted(o.position[2] for o in stops.final if o.kind == "cube"
                    and np.linalg.norm(o.position[:2] - place) < 1e-9)
    assert len(levels) == 3 and np.allclose(np.diff(levels), 0.025)


def test_the_candidates_contacts_are_the_verification_s(arm):
    """Below 2 mm, the checks find the contacts the verification's collision world finds with
    every pair measured (the separating-axis test only skips pairs that are farther), with
    the same distances, on random configurations over the demo-day board."""
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.contacts import (
        arm_poses,
        checked_pairs,
        contacts_at,
        floor_checked,
        world_of,
    )
    from tenaci_opt.world.collision import CollisionWorld

    objects = task_scene(load_task(REPO / "tasks" / "2c-demo-day.toml")).objects
    rng = np.random.default_rng(4)
    q = rng.uniform(arm.limits.lower_array * 0.7, arm.limits.upper_array * 0.7, (1500, 4))
    opening = arm.gripper.opening("open")
    around = world_of(arm, objects)
    pairs = checked_pairs(around.owners, frozenset())
    poses = arm_poses(around, q, opening)
    found: dict[int, float] = {}
    for k, _, _, d in contacts_at(around, poses, np.broadcast_to(pairs, (len(q), *pairs.shape)),
                                  np.broadcast_to(floor_checked(frozenset()), poses.shape[:2]),
                                  0.002).rows():
        found[k] = min(found.get(k, np.inf), d)
    theirs = CollisionWorld(arm, objects, near=0.003).clearance(q, opening, None,
                                                                contact_below=0.002)
    worst: dict[int, float] = {}
    for k, _, obj, d in theirs.contacts:
        if obj != "floor" or d > -0.025:  # FCL's board is a 5 cm slab: see the test above
            worst[k] = min(worst.get(k, np.inf), d)
    deep = {k for k, d in found.items() if d <= -0.025}
    assert len(worst) > 100
    assert set(found) - deep == set(worst) - deep
    for k in set(worst) - deep:
        assert found[k] == pytest.approx(worst[k], abs=1e-6)


def test_a_refusal_with_nothing_in_reach_says_so():
    """When no candidate reached the grasp and the release at all, the refusal says that
    instead of naming a contact."""
    from tenaci_opt.program.goals import CubeGoal
    from tenaci_opt.program.task_file import CubeTask
    from tenaci_opt.task_planner.search import _refusal

    cube = CubeTask("far", (0.2, 0.1), "up", (0.0, 0.2), None, "cubes[2]")
    message = _refusal(CubeGoal(cube, (0.0, 0.2), 0, "up", "move"), [])
    assert message.startswith("cube 'far' (cubes[2]): no grasp and release can move it")
    assert message.endswith("no configuration of the arm reaches the grasp and the release")


@pytest.mark.parametrize("name", CUBE_TASKS + ["2c-demo-day"])
def test_no_finger_reaches_below_the_cube_it_holds(arm, searched, name):
    """At every grasp and release taken, the fingers (the boxes the verification checks,
    placed by forward kinematics) stay above the held cube's bottom, less the millimetre of
    tolerance: lower, they would be pressing into what the cube stands on."""
    from tenaci_opt.robot.collision_bodies import (
        FINGER_SLIDER,
        LEFT_FINGER_BOXES,
        RIGHT_FINGER_BOXES,
        body_frames,
    )
    from tenaci_opt.task_planner.grip import BELOW_BOTTOM
    from tenaci_opt.world.scene import CUBE_SIZE

    stops = searched(name)
    corners = np.array([(x, y, z, 1.0) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    held = arm.gripper.opening("hold_cube")
    for step, taken in zip(stops.steps, stops.chosen, strict=True):
        for q, cube in ((taken.q_pick, step.transfer.pick), (taken.q_place,
                                                             step.transfer.released)):
            frames = body_frames(arm, q, held).frames
            bottom = cube.position[2] - CUBE_SIZE / 2
            for finger, boxes in (("finger_left", LEFT_FINGER_BOXES),
                                  ("finger_right", RIGHT_FINGER_BOXES)):
                for box in boxes[FINGER_SLIDER:]:
                    points = frames[finger] @ box.pose @ (corners * [*box.half_extents, 1.0]).T
                    assert points[2].min() >= bottom - BELOW_BOTTOM - 1e-6, (
                        name, step.transfer.action)


def test_what_the_grasps_learn_is_what_checking_afresh_finds(arm, tmp_path):
    """The grasp's verdicts kept between transfers of one cube from one world state give each
    transfer the candidates it gets when checked on its own (2b's cubes on the bare board)."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.checks import Grasps, clear_candidates
    from tenaci_opt.task_planner.search import _Search

    task = load_task(bare_board_task(tmp_path, "2b-demo-day"))
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    objects = {o.name: o for o in scene.objects}
    intent = task_goals(task)[0]
    shared = Grasps()
    sites = [intent.finish, (0.2, 0.075), (0.225, 0.05), (0.15, -0.1)]
    compared = 0
    for site in sites:
        for turn in (0.0, math.pi / 2, -math.pi / 2):
            transfer = search.transfer(objects, intent, site, turn, objects[intent.cube.name].red,
                                       "rotate")
            kept = clear_candidates(arm, transfer, (), shared)
            fresh = clear_candidates(arm, transfer, (), Grasps())
            assert [(c.pitch_pick, c.grip) for c in kept.clear] == [
                (c.pitch_pick, c.grip) for c in fresh.clear]
            assert (kept.nearest is None) == (fresh.nearest is None)
            compared += bool(fresh.clear)
    assert len(shared.verdicts) == 1 and compared >= 3


def test_cubes_in_like_holders_share_the_prescreen_and_it_is_what_each_finds(arm):
    """The prescreen's misses kept by the held solids' shape serve every cube of 2b-demo-day
    in its holder: one entry for the three grasps, and each cube's misses (the object by its
    own name, the depth) are those its own prescreen finds. Which finger is named may differ
    where both are as deep: the holder is symmetric about the gripper's plane."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.candidates import enumerate_candidates
    from tenaci_opt.task_planner.contacts import TOOL_BODIES
    from tenaci_opt.task_planner.end_checks import Screens, phases, prescreen
    from tenaci_opt.task_planner.search import _Search

    task = load_task(REPO / "tasks" / "2b-demo-day.toml")
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    objects = {o.name: o for o in scene.objects}
    shared, ruled_out = Screens(), 0
    for intent in task_goals(task):
        here = tuple(float(v) for v in objects[intent.cube.name].position[:2])
        transfer = search.transfer(objects, intent, here, math.pi / 2,
                                   objects[intent.cube.name].red, "rotate")
        pool, checks = enumerate_candidates(arm, transfer), phases(arm, transfer, "pick")
        kept = shared.of(checks, pool.table, 0.0, pool.rows, pool.legs_pick)
        own = prescreen(checks, pool.legs_pick)
        assert [(m.obj, round(m.distance, 9)) if m else None for m in kept] == [
            (m.obj, round(m.distance, 9)) if m else None for m in own]
        assert {m.body for m in kept if m} <= set(TOOL_BODIES)
        holder = f"holder at {intent.cube.name} start"
        assert {m.obj for m in own if m} <= {intent.cube.name, holder, "floor"}
        ruled_out += sum(m is not None for m in own)
    assert len(shared.kept) == 1 and ruled_out > 0


@pytest.mark.parametrize("name, end, turn", [
    ("2b-demo-day", "pick", 0.0),  # cubes in their holders
    ("2a-demo-day", "place", 0.0),  # let go into a holder
    ("2c-demo-day", "place", 0.0),  # let go on the cube below
    ("2c-demo-day", "place", -math.pi / 2),  # let go turned
])
def test_what_the_prescreen_rules_out_the_full_check_rules_out_at_the_stop(arm, name, end,
                                                                            turn):
    """Every candidate the prescreen rules out fails the full check's first phase (the stop,
    the fingers holding), at least as deeply. In each case some are ruled out and some pass."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.candidates import enumerate_candidates
    from tenaci_opt.task_planner.end_checks import check, phases, prescreen
    from tenaci_opt.task_planner.search import _Search

    task = load_task(REPO / "tasks" / f"{name}.toml")
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    objects = {o.name: o for o in scene.objects}
    ruled_out = passed = 0
    for intent in task_goals(task):
        cube = objects[intent.cube.name]
        transfer = search.transfer(objects, intent, intent.finish, turn, cube.red, "move")
        pool = enumerate_candidates(arm, transfer)
        checks = phases(arm, transfer, end)
        legs = pool.legs_pick if end == "pick" else pool.legs_place
        screened, full = prescreen(checks, legs), check(checks, legs)
        for bound, verdict in zip(screened, full, strict=True):
            if bound is None:
                passed += 1
                continue
            ruled_out += 1
            assert verdict.miss is not None and verdict.miss.where == checks.phases[0].where
            assert verdict.miss.shortfall >= bound.shortfall - 1e-9
        objects = {**objects, cube.name: transfer.place}
    assert ruled_out > 0 and passed > 0


def test_a_cube_lowered_into_another_rules_the_transfer_out(arm):
    """A release 20 mm beside another cube would lower the carried cube into it: the transfer
    has nothing clear, and its miss names that cube."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.checks import Grasps, clear_candidates
    from tenaci_opt.task_planner.search import _Search

    task = load_task(REPO / "tasks" / "2a-demo-day.toml")
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    objects = {o.name: o for o in scene.objects}
    mine, other = list(task_goals(task))[:2]
    beside = objects[other.cube.name].position[:2] + np.array([0.02, 0.0])
    transfer = search.transfer(objects, mine, tuple(beside), 0.0, objects[mine.cube.name].red,
                               "move")
    checked = clear_candidates(arm, transfer, (), Grasps())
    assert not checked.clear
    assert checked.nearest.where == "as it is lowered" and checked.nearest.obj == other.cube.name
    assert checked.nearest.distance < -0.005


def test_a_grasp_nothing_can_take_where_the_cube_stands_fails_at_every_site(arm):
    """The search skips the free sites of a rotation whose grasps `any_grasp_clear` finds all
    touching where the cube stands (2b's cubes in their holders): checked on their own, the
    transfers to each of those sites have nothing clear, and where it finds a grasp clear,
    some site or the cube's own place takes it."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.checks import Grasps, any_grasp_clear, clear_candidates
    from tenaci_opt.task_planner.search import TILTS, _Search
    from tenaci_opt.task_planner.sites import free_sites
    from tenaci_opt.task_planner.transfer import TURN

    task = load_task(REPO / "tasks" / "2b-demo-day.toml")
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    objects = {o.name: o for o in scene.objects}
    outcomes = set()
    for intent in task_goals(task):
        here = tuple(float(v) for v in objects[intent.cube.name].position[:2])
        sites = [here, *free_sites(arm, scene, objects.values(), search.reserved, here,
                                   intent.finish)]
        for rotation, turn in TURN.items():
            red = FACE_AFTER[rotation][objects[intent.cube.name].red]
            for tilt in TILTS:
                taken = any_grasp_clear(arm, search.transfer(objects, intent, here, turn, red,
                                                             "rotate", tilt), Grasps())
                found = [bool(clear_candidates(arm, search.transfer(
                    objects, intent, site, turn, red, "rotate", tilt), (), Grasps()).clear)
                    for site in sites]
                if not taken:
                    assert not any(found), (intent.cube.name, rotation, tilt)
                outcomes.add((taken, any(found)))
    assert (False, False) in outcomes and (True, True) in outcomes


def test_a_cube_resting_on_the_board_does_not_touch_it_deeper_than_it_is(arm):
    """FCL reports a box resting face down on the board's slab as more than a metre deep in
    it; the carried cube's check measures the board as a plane: a cube standing on it, at any
    yaw, touches it at 0, one pushed 2 mm in is 2 mm deep, and where the board is not its
    support, even touching it is a miss."""
    from tenaci_opt.task_planner.contacts import LEG_BUFFER, path_miss
    from tenaci_opt.world.scene import make_cube

    for yaw in (0.0, 0.11, 1.46, math.pi / 2 + 1e-12):
        cube = make_cube("c", 0.025, 0.225, 0.0, "up", yaw=yaw)
        assert path_miss([cube], (), frozenset({"floor"}), "here") is None
        sunk = make_cube("c", 0.025, 0.225, -0.002, "up", yaw=yaw)
        miss = path_miss([sunk], (), frozenset({"floor"}), "here")
        assert miss is not None and miss.obj == "floor"
        assert miss.distance == pytest.approx(-0.002, abs=1e-9)
        miss = path_miss([cube], (), frozenset(), "here")
        assert miss is not None and miss.required == LEG_BUFFER
        assert miss.distance == pytest.approx(0.0, abs=1e-9)


def test_the_carried_cube_s_path_check_finds_what_measuring_every_pair_finds():
    """`path_miss` measures box pairs on their separating axes and leaves to FCL only those
    the axes do not part by enough: its worst miss is the one that measuring every near pair
    with `solids_distance` finds, for cubes lowered into holders off centre, beside another
    cube, and leaning."""
    from fcl import DistanceRequest

    from tenaci_opt.core.shapes import transform
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.contacts import (
        CONTACT_TOLERANCE,
        LEG_BUFFER,
        _object_height,
        path_miss,
    )
    from tenaci_opt.world.collision import solids_distance, static_solids
    from tenaci_opt.world.scene import make_cube

    def every_pair(poses, objects, supports):
        worst = None
        request = DistanceRequest(enable_signed_distance=True)
        for obj in poses:
            height = _object_height(obj)
            floor = -CONTACT_TOLERANCE if "floor" in supports else LEG_BUFFER
            misses = [(floor - height, "floor", height)] if height < floor else []
            for other in static_solids([o for o in objects if o.name != obj.name]):
                needed = -CONTACT_TOLERANCE if other.owner in supports else LEG_BUFFER
                for own in static_solids([obj]):
                    distance = solids_distance(own, other, request)
                    if distance < needed:
                        misses.append((needed - distance, other.owner, distance))
            for miss in misses:
                if worst is None or miss[0] > worst[0]:
                    worst = miss
        return worst

    scene = task_scene(load_task(REPO / "tasks" / "2c-demo-day.toml"))
    holder = next(o for o in scene.objects if o.kind == "holder")
    floor = scene.holder.floor
    x, y = holder.pose[:2, 3]
    rng = np.random.default_rng(3)
    missed = []
    for _ in range(60):
        dx, dy = rng.uniform(-0.0023, 0.0023, 2)
        bottom = floor + rng.uniform(-0.0013, 0.001)
        yaw = math.atan2(y, x) + rng.uniform(-0.03, 0.03)
        cube = make_cube("carried", x + dx, y + dy, bottom, "up", yaw=yaw)
        apart = 0.025 + rng.uniform(0.0, 0.0015)  # centre to centre, along a face's normal
        beside = make_cube("beside", x + dx + apart * math.cos(yaw),
                           y + dy + apart * math.sin(yaw), bottom, "up", yaw=yaw)
        objects = [*(o for o in scene.objects if o.kind != "cube"), beside]
        poses = [cube.moved_to(transform((0.0, 0.0, h)) @ cube.pose)
                 for h in (0.0, 0.015, 0.03)]
        supports = frozenset({holder.name})
        found = path_miss(poses, objects, supports, "here")
        expected = every_pair(poses, objects, supports)
        assert (found is None) == (expected is None)
        if found is not None:
            assert (found.obj, found.distance) == pytest.approx((expected[1], expected[2]),
                                                                abs=1e-12)
            missed.append(found.obj)
    assert 10 < len(missed) < 50 and len(set(missed)) > 1


@pytest.mark.parametrize("tilt", [MAX_TILT, -MAX_TILT])
def test_a_leaning_release_falls_flat_onto_its_place(arm, tilt):
    """Let go leaning, the cube lands on its lowest edge and the replay lets it fall flat
    about it: it comes to rest on the transfer's place exactly, into its holder."""
    from tenaci_opt.program.goals import task_goals
    from tenaci_opt.program.tasks import task_scene
    from tenaci_opt.task_planner.search import _Search
    from tenaci_opt.world.replay import let_go

    task = load_task(REPO / "tasks" / "2a-demo-day.toml")
    scene = task_scene(task)
    search = _Search(task, arm, scene, None)
    intent = next(iter(task_goals(task)))
    objects = {o.name: o for o in scene.objects}
    transfer = search.transfer(objects, intent, intent.finish, 0.0,
                               objects[intent.cube.name].red, "move", tilt)
    released = transfer.released
    lean = math.acos(min(1.0, float(np.abs(released.pose[2, :3]).max())))
    assert lean == pytest.approx(abs(tilt), abs=1e-9)
    assert released.aabb()[0][2] == pytest.approx(transfer.place.aabb()[0][2] + RELEASE_GAP,
                                                  abs=1e-12)
    placed, _, faults = let_go(released, released.pose, transfer.during, scene)
    assert not faults
    np.testing.assert_allclose(placed.pose, transfer.place.pose, atol=1e-9)
