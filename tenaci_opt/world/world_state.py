"""The world state a task program tracks: where each object is, where each cube's red face
points, and what the gripper holds."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..core.errors import InvalidInputError
from ..core.shapes import transform
from .scene import CUBE_SIZE, Scene, SceneObject, radial_yaw


@dataclass(frozen=True, eq=False)
class WorldState:
    scene: Scene
    objects: dict[str, SceneObject] = field(default_factory=dict)
    held: str | None = None

    @classmethod
    def initial(cls, scene: Scene) -> WorldState:
        return cls(scene, {o.name: o for o in scene.objects})

    def get(self, name: str) -> SceneObject:
        if name not in self.objects:
            raise InvalidInputError(f"no object {name!r}; the scene has {sorted(self.objects)}")
        return self.objects[name]

    def with_object(self, obj: SceneObject) -> WorldState:
        return replace(self, objects={**self.objects, obj.name: obj})

    def holding(self, name: str | None) -> WorldState:
        return replace(self, held=name)

    def cube_bottom(self, name: str) -> float:
        return float(self.get(name).position[2] - CUBE_SIZE / 2)

    def support_top(self, x: float, y: float, ignore: str | None = None) -> float:
        """Height of what a cube put down at (x, y) rests on: a cube's top, a holder's floor,
        or the board."""
        others = [o for o in self.objects.values() if o.name != ignore and o.kind != "prop"]
        return support_height(others, x, y, self.scene.holder.floor, self.scene.holder.inner)

    def cube_put_down(self, name: str, x: float, y: float, red: str) -> WorldState:
        """The cube `name` resting at (x, y), radially aligned, with its red face at `red`."""
        bottom = self.support_top(x, y, ignore=name)
        cube = self.get(name)
        moved = replace(cube, pose=transform((x, y, bottom + CUBE_SIZE / 2), radial_yaw(x, y)),
                        red=red)
        return self.with_object(moved).holding(None)


def support_height(objects, x: float, y: float, holder_floor: float, holder_inner: float,
                   below: float = np.inf) -> float:
    """The top of whatever is under (x, y) and not above `below`: a holder's floor inside it
    (its wall top on the rim), the top of a cube or prop, or the board (0)."""
    return support_under(objects, x, y, holder_floor, holder_inner, below)[0]


def support_under(objects, x: float, y: float, holder_floor: float, holder_inner: float,
                  below: float = np.inf) -> tuple[float, str]:
    """`support_height`, and the name of what it is the top of ("floor" for the board)."""
    top, name = 0.0, "floor"
    for obj in objects:
        if obj.kind == "base":
            continue
        local = np.linalg.inv(obj.pose) @ np.array([x, y, 0.0, 1.0])
        if obj.kind == "holder":
            if np.all(np.abs(local[:2]) < holder_inner / 2):
                candidate = holder_floor
            else:
                lo, hi = obj.aabb()
                inside = lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]
                candidate = float(hi[2]) if inside else 0.0
        elif obj.kind == "cube":  # level with its centre: a turned cube's axes are permuted
            level = np.linalg.inv(obj.pose) @ np.array([x, y, obj.position[2], 1.0])
            inside = np.all(np.abs(level[:3]) < CUBE_SIZE / 2)
            candidate = float(obj.position[2] + CUBE_SIZE / 2) if inside else 0.0
        else:
            lo, hi = obj.aabb()
            candidate = float(hi[2]) if lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1] else 0.0
        if candidate <= below and candidate > top:
            top, name = candidate, obj.name
    return top, name
