import pytest

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.program.faces import FACE_AFTER, rotations_between

PDPS, PSPD = "pick_down_place_straight", "pick_straight_place_down"


def test_the_two_rotations_are_inverse():
    for face, after in FACE_AFTER[PDPS].items():
        assert FACE_AFTER[PSPD][after] == face


@pytest.mark.parametrize(
    "start, goal, expected",
    [
        ("front", "up", [PDPS]),  # 2b: red front -> one pick-down/place-straight
        ("back", "up", [PSPD]),  # 2b: red back -> one pick-straight/place-down
        ("down", "up", [PDPS, PDPS]),  # 2b: red down -> two pick-down/place-straight
        ("up", "up", []),
        ("back", "front", [PDPS, PDPS]),  # 2c: rotate in place, then onto the stack
        ("down", "front", [PDPS]),  # 2c: one rotation onto the stack
        ("front", "front", []),
        ("up", "front", [PSPD]),
        ("up", "down", [PDPS, PDPS]),
    ],
)
def test_fewest_rotations(start, goal, expected):
    sequence = rotations_between(start, goal)
    assert sequence == expected
    face = start
    for rotation in sequence:
        face = FACE_AFTER[rotation][face]
    assert face == goal


def test_unknown_face():
    with pytest.raises(InvalidInputError, match="allowed: \\['front', 'back', 'up', 'down'\\]"):
        rotations_between("left", "up")
