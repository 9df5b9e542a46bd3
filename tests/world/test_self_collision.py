"""Self-collision: the links that are not neighbours, on the shipped mesh surfaces."""

import fcl
import numpy as np
import pytest

from tenaci_opt.core.shapes import Primitive, translation
from tenaci_opt.robot.collision_bodies import body_frames
from tenaci_opt.robot.meshes import load_robotis_meshes
from tenaci_opt.task_planner.end_checks import _folded
from tenaci_opt.world.collision import Attachment
from tenaci_opt.world.scene import SceneObject
from tenaci_opt.world.self_collision import (
    SELF_PAIRS,
    SELF_TOLERANCE,
    SelfCollision,
    SurfacesFileError,
    _fold_table,
    elbow_fold_limit,
    link_surfaces,
)

from ..conftest import REPO
from ..robot.test_robot_geometry import MESHES, needs_meshes

HOME = np.zeros(4)
# The reference's stack (2c, baseline) rotating its first cube: the elbow folded to its limit
# and the shoulder back, the forearm in the shoulder bracket.
FOLDED = np.array([-1.571, -0.641, 1.537, -0.779])
OPEN = 0.01


@pytest.fixture(scope="module")
def check(arm):
    return SelfCollision(arm)


def test_the_arm_at_home_is_clear_of_itself(check):
    found = check.check(np.array([HOME]), OPEN)
    assert found.contacts == ()


def test_the_folded_elbow_puts_the_forearm_in_the_shoulder(check):
    found = check.check(np.array([FOLDED]), OPEN)
    pairs = {(c.body, c.other): c.distance for c in found.contacts}
    assert ("link2", "link4") in pairs
    assert pairs[("link2", "link4")] < -0.003


def test_a_fold_passed_over_between_set_points_is_found(check):
    # the elbow swung through the folded pose, 1 rad either side: both ends are clear, so
    # only the check between them can see it
    swing = np.array([0.0, 0.0, 1.0, 0.0])
    path = np.array([FOLDED - swing, FOLDED + swing])
    assert check.check(path, OPEN, between=False).contacts == ()
    found = {(c.body, c.other): c for c in check.check(path, OPEN).contacts}
    contact = found[("link2", "link4")]
    assert contact.sample == 0 and 0.0 < contact.fraction < 1.0
    assert contact.distance < -0.003


def test_a_carried_cube_pushed_into_the_forearm_is_a_contact(arm, check):
    cube = SceneObject("cube 1", "cube", np.eye(4),
                       (Primitive.box((-0.0125,) * 3, (0.0125,) * 3),))
    # held at the wrist's own axis, where the forearm's joint-4 servo is
    held = Attachment(cube, translation(0.0, 0.0, 0.0))
    found = check.check(np.array([HOME]), OPEN, held)
    assert ("carried cube 1", "link4") in {(c.body, c.other) for c in found.contacts}
    # held where the fingers hold it, it is clear of the links
    held = Attachment(cube, translation(0.126, 0.0, 0.0))
    assert check.check(np.array([HOME]), OPEN, held).contacts == ()


def test_a_damaged_surfaces_file_is_a_clear_error(tmp_path):
    broken = tmp_path / "link_surfaces.npz"
    broken.write_bytes(b"not a zip file")
    with pytest.raises(SurfacesFileError, match="link_surfaces.npz"):
        link_surfaces.__wrapped__(broken)


@needs_meshes
def test_the_distances_agree_with_fcl_on_the_meshes(arm, check):
    """On random configurations near the folds: where FCL finds the meshes themselves apart
    by more than a grid step, the check finds them apart; where it finds them crossing, the
    check finds them touching or deeper."""
    meshes = load_robotis_meshes(MESHES)
    objects = {}
    for body, mesh in meshes.items():
        model = fcl.BVHModel()
        model.beginModel(len(mesh.vertices), len(mesh.faces))
        model.addSubModel(mesh.vertices, mesh.faces)
        model.endModel()
        objects[body] = fcl.CollisionObject(model, fcl.Transform())
    rng = np.random.default_rng(7)
    q = FOLDED + rng.uniform(-0.5, 0.5, size=(150, 4)) * [0.0, 1.0, 0.3, 2.0]
    frames = body_frames(arm, q, OPEN).frames
    surfaces = link_surfaces()
    crossing = apart = 0
    for a, b in SELF_PAIRS:
        ours = check.distances(surfaces[a], surfaces[b], frames)
        for i in range(len(q)):
            for body in (a, b):
                T = frames[body][i]
                objects[body].setTransform(fcl.Transform(T[:3, :3], T[:3, 3]))
            result = fcl.CollisionResult()
            if fcl.collide(objects[a], objects[b], fcl.CollisionRequest(), result):
                crossing += 1
                assert ours[i] < 0.0005, (a, b, i, ours[i])
                continue
            exact = fcl.distance(objects[a], objects[b], fcl.DistanceRequest(),
                                 fcl.DistanceResult())
            if exact > 0.002:
                apart += 1
                assert ours[i] > 0.0, (a, b, i, exact, ours[i])
    assert crossing > 20 and apart > 20  # both kinds were tried


def test_the_references_stack_fails_verification_on_its_folded_elbow(planned):
    """The faithful baseline folds the forearm into the shoulder; the optimised plan of the
    same task keeps the elbow short of it."""
    reference = planned(REPO / "tasks" / "2c-demo-day.toml", "baseline").plan.verification
    own = [c for c in reference.report.clearance.collisions if c.kind == "self"]
    assert ("link2", "link4") in {(c.body, c.object) for c in own}
    assert min(c.distance_m for c in own) < -0.005
    assert "self-contacts" in reference.summary
    optimised = planned(REPO / "tasks" / "2c-demo-day.toml", "optimised").plan.verification
    assert not [c for c in optimised.report.clearance.collisions if c.kind == "self"]
    closest = optimised.report.clearance.self_collision.closest.distance_m
    assert closest is None or closest > -SELF_TOLERANCE


def test_the_elbow_fold_limit_is_where_the_forearm_meets_the_shoulder(arm, check):
    surfaces = link_surfaces()
    for q2 in (-1.0, 0.0, 1.0):
        limit = float(elbow_fold_limit(q2))
        q = np.array([[0.0, q2, limit - 0.01, 0.0], [0.0, q2, limit + 0.02, 0.0]])
        before, after = check.distances(surfaces["link2"], surfaces["link4"],
                                        body_frames(arm, q, OPEN).frames)
        assert before >= 0.0 > after, (q2, limit, before, after)


def test_a_surfaces_file_without_the_fold_table_is_a_clear_error(tmp_path):
    partial = tmp_path / "link_surfaces.npz"
    np.savez(partial, grid=np.array(0.001))
    with pytest.raises(SurfacesFileError, match="fold limits"):
        _fold_table.__wrapped__(partial)


def test_the_task_planner_refuses_legs_folded_past_the_elbows_limit():
    limit = float(elbow_fold_limit(0.0))
    legs = np.zeros((2, 3, 4))
    legs[:, :, 2] = limit - 0.05
    legs[1, 1, 2] = limit + 0.05  # one height of the second candidate folds too far
    folded = _folded(legs)
    assert set(folded) == {1}
    assert (folded[1].body, folded[1].obj) == ("link4", "link2")
    assert folded[1].distance < 0
