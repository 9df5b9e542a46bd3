"""One transfer: a cube grasped where it stands and let go where it goes next, turned by a
quarter turn about the fingers' axis or not at all; and the world around it.

A cube may be let go tilted by a little about the fingers' axis (`MAX_TILT`), its lowest edge
`RELEASE_GAP` above its support: it lands on that edge and falls flat about it, onto its place.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..core.shapes import transform
from ..program.faces import Rotation
from ..world.scene import CUBE_SIZE, SceneObject, radial_yaw

# The turn about the fingers' axis (rad, as the pitch rises) of each rotation action.
TURN: dict[Rotation, float] = {"pick_down_place_straight": math.pi / 2,
                               "pick_straight_place_down": -math.pi / 2}
RELEASE_GAP = 0.0005  # m between the cube and its support when the fingers let go
MAX_TILT = 0.1  # rad a cube may lean as it is let go


@dataclass(frozen=True, eq=False)
class Transfer:
    """`cube` (its task field `field`) from `pick` to `place` (where it comes to rest),
    turned by `turn` rad (0 or a quarter turn), its red face then `red_after`. `before`: the
    world's objects before the grasp (the cube among them); `supports_pick` and
    `supports_place`: what the cube rests on at either end (names, "floor" for the board)."""

    cube: str
    field: str
    action: str  # "move", "rotate in place", "rotate at a free site", "stack"
    turn: float
    pick: SceneObject
    place: SceneObject
    red_after: str
    before: tuple[SceneObject, ...]
    supports_pick: frozenset[str]
    supports_place: frozenset[str]
    tilt: float = 0.0  # rad the cube leans as it is let go (positive: as the pitch rises)

    @functools.cached_property  # the transfer never changes; its checks ask again and again
    def released(self) -> SceneObject:
        """The cube as the fingers let it go: `place` (where it comes to rest) turned by
        `tilt` about its tangential axis on the bottom edge it will land on, and raised
        `RELEASE_GAP` above the support. Falling flat about that edge, it comes to rest on
        `place` exactly."""
        half = CUBE_SIZE / 2
        c, s = math.cos(self.tilt), math.sin(self.tilt)
        lean = np.array([[c, 0.0, -s, 0.0], [0.0, 1.0, 0.0, 0.0], [s, 0.0, c, 0.0],
                         [0.0, 0.0, 0.0, 1.0]])
        edge = transform((-math.copysign(half, s), 0.0, -half))  # the lowest, once leaning
        pose = self.place.pose @ edge @ lean @ np.linalg.inv(edge)
        return self.place.moved_to(transform((0.0, 0.0, RELEASE_GAP)) @ pose)

    @functools.cached_property
    def during(self) -> tuple[SceneObject, ...]:
        """The world while the cube is carried (without it)."""
        return tuple(o for o in self.before if o.name != self.cube)

    @functools.cached_property
    def after(self) -> tuple[SceneObject, ...]:
        """The world once the cube is let go at its place."""
        return (*self.during, self.place)



def cube_resting(cube: SceneObject, x: float, y: float, bottom: float, red: str) -> SceneObject:
    """The cube standing upright at (x, y) with its bottom at `bottom`, radially aligned."""
    pose = transform((x, y, bottom + CUBE_SIZE / 2), radial_yaw(x, y))
    return SceneObject(cube.name, cube.kind, pose, cube.primitives, cube.graspable, red,
                       cube.grip_height, cube.tip)


def radial_frame(centre: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(unit radial direction (2,), r, z) of a point."""
    r = math.hypot(centre[0], centre[1])
    return np.array([centre[0], centre[1]]) / max(r, 1e-12), r, float(centre[2])
