"""Where a cube's red face ends up after each rotation action, and the search for the
fewest rotations between two faces."""

from __future__ import annotations

from collections import deque
from typing import Literal

from ..core.errors import InvalidInputError
from ..world.scene import RED_FACES

Rotation = Literal["pick_down_place_straight", "pick_straight_place_down"]
ROTATIONS: tuple[Rotation, ...] = ("pick_down_place_straight", "pick_straight_place_down")

# Each action turns the cube 90 degrees about the tangential axis (docs/baseline.md).
FACE_AFTER: dict[Rotation, dict[str, str]] = {
    "pick_down_place_straight": {"up": "back", "front": "up", "down": "front", "back": "down"},
    "pick_straight_place_down": {"back": "up", "up": "front", "front": "down", "down": "back"},
}


def check_face(face: str, what: str = "red face") -> str:
    if face not in RED_FACES:
        raise InvalidInputError(f"unknown {what} {face!r}; allowed: {list(RED_FACES)}")
    return face


def rotations_between(start: str, goal: str) -> list[Rotation]:
    """The shortest sequence of rotation actions taking the red face from start to goal
    (breadth first; on a tie, pick-down/place-straight first, as the reference)."""
    check_face(start)
    check_face(goal, "goal face")
    previous: dict[str, tuple[str, Rotation] | None] = {start: None}
    queue = deque([start])
    while queue:
        face = queue.popleft()
        if face == goal:
            break
        for rotation in ROTATIONS:
            following = FACE_AFTER[rotation][face]
            if following not in previous:
                previous[following] = (face, rotation)
                queue.append(following)
    sequence: list[Rotation] = []
    face = goal
    while (step := previous[face]) is not None:
        face, rotation = step
        sequence.append(rotation)
    return sequence[::-1]
