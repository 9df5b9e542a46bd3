import numpy as np
import pytest

from tenaci_opt.world.scene import SceneFileError, load_scene

from ..conftest import REPO

SCENES = sorted((REPO / "scenes").glob("*.toml"))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.name)
def test_shipped_scenes_load(path):
    scene = load_scene(path)
    assert scene.object("base").kind == "base"


def test_coursework_board():
    scene = load_scene(REPO / "scenes" / "coursework.toml")
    assert scene.holder.height == pytest.approx(0.0198) and scene.holder.floor == 0.005
    assert scene.sheet is not None and scene.sheet.contains(np.array([[-0.175, 0.15]]))[0]


def test_kitchen_has_the_breakfast_props():
    scene = load_scene(REPO / "scenes" / "kitchen.toml")
    pot = scene.object("coffee_pot")
    assert pot.graspable and len(pot.primitives) == 2  # pot + adaptor
    assert scene.object("toast").position[2] == pytest.approx(0.015)  # on the toaster


def write(tmp_path, text):
    path = tmp_path / "scene.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    "text, field, words",
    [
        ("colour = 1", "colour", "allowed keys here"),
        ("[board]\nx = [0.2, -0.2]", "board.x", "low < high"),
        ("[holder]\ninner = 0.01", "holder.inner", "outside the allowed range"),
        ("[[cubes]]\nposition = [0.1, 0.15]\nred = 'left'", "cubes[0].red",
         "allowed: ['front', 'back', 'up', 'down']"),
        ("[[cubes]]\nposition = [0.4, 0.15]", "cubes[0].position", "off the board"),
        ("[[cubes]]\nposition = [0.0, 0.0]", "cubes[0].position", "inside the robot's base"),
        ("[[cubes]]\nposition = [0.1, 0.15]\n[[cubes]]\nposition = [0.11, 0.16]",
         "cubes[1].position", "overlaps"),
        ("[[props]]\nname = 'cup'\nshape = 'sphere'\nposition = [0.1, 0.1]", "props[0].shape",
         "allowed: ['box', 'cylinder']"),
        ("[[props]]\nname = 'cup'\nshape = 'box'\nposition = [0.1, 0.1]\nsize = [0.1, 0, 0.1]",
         "props[0].size", "must be positive"),
        ("[[props]]\nname = 'cup'\nshape = 'cylinder'\nposition = [0.1, 0.1]\nradius = 0.02",
         "props[0].height", "missing"),
        ("[[props]]\nshape = 'box'\nposition = [0.1, 0.1]\nsize = [0.1, 0.1, 0.1]",
         "props[0].name", "missing"),
        ("[pen]\nposition = 'here'", "pen.position", "list of 2 finite numbers"),
        ("[[props]]\nname = 'box'\nshape = 'box'\nposition = [0.1, 0.15]\nsize = [0.05, 0.05, 0.05]"
         "\n[[props]]\nname = 'box'\nshape = 'box'\nposition = [-0.1, 0.15]\n"
         "size = [0.05, 0.05, 0.05]", "box", "two objects are named 'box'"),
    ],
)
def test_bad_scenes_name_the_file_the_field_and_the_rule(tmp_path, text, field, words):
    path = write(tmp_path, text)
    with pytest.raises(SceneFileError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(str(path)) and f": {field}:" in message and words in message


def test_cube_resting_in_its_holder_is_not_an_overlap(tmp_path):
    scene = load_scene(write(tmp_path, "[[cubes]]\nposition = [0.1, 0.15]\nred = 'up'"))
    cube = scene.object("scene cube 1")
    assert cube.position[2] == pytest.approx(0.005 + 0.0125)
