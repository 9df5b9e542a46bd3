"""The built-in collision boxes against the official ROBOTIS meshes (where available)."""

import numpy as np
import pytest

from tenaci_opt.robot.arm import Arm
from tenaci_opt.robot.collision_bodies import body_frames, body_primitives
from tenaci_opt.robot.meshes import load_robotis_meshes

from ..conftest import REPO

MESHES = REPO.parent / "shared" / "reference" / "meshes"  # beside the checkout, not shipped
needs_meshes = pytest.mark.skipif(not MESHES.is_dir(), reason="official meshes not present")


def inside_any(points: np.ndarray, solids) -> np.ndarray:
    inside = np.zeros(len(points), dtype=bool)
    for solid in solids:
        inside |= solid.contains(points, tolerance=1e-4)
    return inside


@needs_meshes
@pytest.mark.parametrize("body", ["link2", "link3", "link4", "link5", "finger_left",
                                  "finger_right"])
def test_boxes_cover_the_official_mesh_without_being_grossly_larger(body):
    mesh = load_robotis_meshes(MESHES)[body]
    boxes = body_primitives()[body]
    covered = inside_any(mesh.vertices, boxes).mean()
    assert covered >= 0.99, f"{body}: only {covered:.1%} of the mesh vertices are inside"
    box_volume = sum(b.volume() for b in boxes)
    assert box_volume <= 1.6 * mesh.convex_hull.volume, body


def test_fingers_open_symmetrically(arm):
    frames = body_frames(arm, np.zeros((2, 4)), np.array([0.0, 0.01])).frames
    gap = frames["finger_left"][:, :3, 3] - frames["finger_right"][:, :3, 3]
    np.testing.assert_allclose(np.linalg.norm(gap, axis=1), [0.042, 0.062])


@needs_meshes
def test_the_finger_boxes_hold_every_point_of_the_mesh_and_the_pad_is_its_innermost_face():
    """Each finger box is its slab's extent on the mesh: every vertex and every point of the
    mesh's sections inside. Over the pad's strip the mesh's inner face is the pad's plane;
    around it, the finger stands back from that plane."""
    from tenaci_opt.robot.collision_bodies import (
        LEFT_FINGER_BOXES,
        PAD_FACE_Y,
        PAD_HALF_HEIGHT,
        PAD_X,
    )

    mesh = load_robotis_meshes(MESHES)["finger_left"]
    points = [mesh.vertices]
    for x in np.linspace(mesh.bounds[0, 0] + 1e-5, mesh.bounds[1, 0] - 1e-5, 200):
        section = mesh.section(plane_origin=[x, 0.0, 0.0], plane_normal=[1.0, 0.0, 0.0])
        if section is not None:
            points.append(np.vstack(section.discrete))
    assert inside_any(np.vstack(points), LEFT_FINGER_BOXES).all()
    pad = mesh.vertices[np.abs(mesh.vertices[:, 1] - PAD_FACE_Y) < 1e-5]
    np.testing.assert_allclose([pad[:, 0].min(), pad[:, 0].max()], PAD_X, atol=1e-6)
    np.testing.assert_allclose(np.abs(pad[:, 2]).max(), PAD_HALF_HEIGHT, atol=1e-6)
    beside = mesh.vertices[(mesh.vertices[:, 0] > PAD_X[0]) & (mesh.vertices[:, 0] < PAD_X[1])]
    assert beside[:, 1].min() >= PAD_FACE_Y - 1e-6


def test_the_pads_meet_an_object_where_the_jaw_gap_is_its_width():
    """The collision boxes' inner faces, the gripper's jaw gap and the grip's contact
    opening agree: closing on a 25 mm cube, the pads touch it at the opening whose jaw gap
    is 25 mm, and the boxes then just touch its faces."""
    from tenaci_opt.robot.collision_bodies import (
        LEFT_FINGER_BOXES,
        RIGHT_FINGER_BOXES,
        opening_touching,
    )
    from tenaci_opt.robot.gripper import Gripper

    opening = opening_touching(0.0125)
    assert Gripper.jaw_gap(opening) == pytest.approx(0.025, abs=1e-12)
    frames = body_frames(Arm.default(), np.zeros(4), opening).frames
    link5 = np.linalg.inv(frames["link5"])
    for finger, boxes, side in (("finger_left", LEFT_FINGER_BOXES, 1.0),
                                ("finger_right", RIGHT_FINGER_BOXES, -1.0)):
        inner = min(side * (link5 @ frames[finger] @ box.pose)[1, 3] - box.half_extents[1]
                    for box in boxes[2:])  # beyond the root, over the pad
        assert inner == pytest.approx(0.0125, abs=1e-9)


def test_link5_frame_puts_the_tcp_where_fk_does(arm):
    q = np.array([0.5, -0.3, 0.6, 0.4])
    link5 = body_frames(arm, q, 0.0).frames["link5"]
    np.testing.assert_allclose(link5[:3, :3] @ [0.126, 0, 0] + link5[:3, 3], arm.fk(q)[:3, 3],
                               atol=1e-12)
    # URDF convention: y is the joint axis pointing to the arm's left, z is "up" in the arm plane
    home = body_frames(arm, np.zeros(4), 0.0).frames
    for name in ("link3", "link4", "link5"):
        np.testing.assert_allclose(home[name][:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
                                   atol=1e-12)


@needs_meshes
def test_the_boxes_find_every_contact_the_official_meshes_find(planned, arm, monkeypatch):
    from tenaci_opt.verify import clearance_check
    from tenaci_opt.verify.clearance_check import check_clearance


    result = planned(REPO / "tasks" / "2c-demo-day.toml")
    meshes = load_robotis_meshes(MESHES)
    with_meshes = check_clearance(result.plan, arm, result.scene, robot_meshes=meshes)
    # FCL cannot tell a mesh touching the board from one in it: compare with the boxes'
    # contacts, touching included (at grasp sites too, where the margin is not asked for)
    monkeypatch.setattr(clearance_check, "SITE_RADIUS", -1.0)
    with_boxes = check_clearance(result.plan, arm, result.scene, margin=1e-6)
    assert with_meshes.robot_geometry == "meshes" and with_meshes.n_collisions > 0

    def pairs(report):
        return {(c.stage, c.body, c.object) for c in report.collisions if c.kind == "discrete"}

    assert pairs(with_meshes) <= pairs(with_boxes)
    assert (with_meshes.min_clearance.clearance_m
            >= with_boxes.min_clearance.clearance_m - 1e-9)


def test_mesh_folder_errors(tmp_path):
    from tenaci_opt.robot.meshes import MeshFolderError

    with pytest.raises(MeshFolderError, match="not a folder"):
        load_robotis_meshes(tmp_path / "none")
    (tmp_path / "link2.stl").write_text("not a mesh")
    with pytest.raises(MeshFolderError, match="cannot load the mesh"):
        load_robotis_meshes(tmp_path)


def test_a_cylinder_contains_what_is_within_its_radius_and_length():
    from tenaci_opt.core.shapes import Primitive, rot_x

    along_y = Primitive.cylinder(0.02, 0.05, rot_x(np.pi / 2))  # axis on y
    points = np.array([[0.0, 0.024, 0.0], [0.0, 0.026, 0.0], [0.014, 0.0, 0.014],
                       [0.015, 0.0, 0.015]])
    np.testing.assert_array_equal(along_y.contains(points), [True, False, True, False])
    assert along_y.volume() == pytest.approx(np.pi * 0.02**2 * 0.05)
