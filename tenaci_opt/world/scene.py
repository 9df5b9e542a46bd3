"""Scenes: the board, the robot's base, cube holders, cubes, the drawing sheet, the pen and
props, loaded from TOML and validated.

Every object is a `SceneObject`: a name, a kind, a world pose and solid primitives in its own
frame. Cubes and holders are radially aligned with the base (the coursework's layout), so a
cube's red face is named relative to the base: front (away), back (towards), up, down.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import numpy as np

from ..core.errors import ConfigFileError
from ..core.shapes import Primitive, transform
from ..core.toml_fields import TomlTable

ObjectKind = Literal["base", "cube", "holder", "pen", "prop"]
RED_FACES = ("front", "back", "up", "down")
CUBE_SIZE = 0.025
# m: the TCP's height gripping the pen holder facing down, the reference's
PEN_GRIP_Z = 0.015


class SceneFileError(ConfigFileError):
    """A scene file (or the objects a task adds to it) is invalid."""


def radial_yaw(x: float, y: float) -> float:
    """Yaw that points an object's +x away from the base (radially)."""
    return math.atan2(y, x)


@dataclass(frozen=True, eq=False)
class SceneObject:
    """A rigid object. `pose` is T_world_object; `primitives` are in the object frame.

    graspable objects can be picked (cubes, the pen holder, tool adaptors); `grip_height` is the
    TCP height above the object frame's origin for a grip facing down; `tip` is a pen's
    writing point (object frame).
    """

    name: str
    kind: ObjectKind
    pose: np.ndarray
    primitives: tuple[Primitive, ...]
    graspable: bool = False
    red: str | None = None
    grip_height: float = 0.0
    tip: tuple[float, float, float] | None = None

    @property
    def position(self) -> np.ndarray:
        return self.pose[:3, 3]

    def moved_to(self, pose: np.ndarray) -> SceneObject:
        return replace(self, pose=np.array(pose, dtype=float))

    def world_primitives(self) -> list[Primitive]:
        return [p.moved(self.pose) for p in self.primitives]

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = self._bounds
        return lo.copy(), hi.copy()

    @functools.cached_property
    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        # an object never moves (moved_to makes a new one), so its box is worked out once
        los, his = [], []
        for p in self.world_primitives():
            reach = np.abs(p.pose[:3, :3]) @ p.half_extents
            los.append(p.pose[:3, 3] - reach)
            his.append(p.pose[:3, 3] + reach)
        return np.min(los, axis=0), np.max(his, axis=0)


@dataclass(frozen=True)
class HolderSpec:
    """A shallow square tray: inner side, wall thickness, wall top height, floor thickness."""

    inner: float = 0.029
    wall: float = 0.003
    height: float = 0.0198
    floor: float = 0.005

    def primitives(self) -> tuple[Primitive, ...]:
        outer = self.inner / 2 + self.wall
        inner = self.inner / 2
        return (
            Primitive.box((-outer, -outer, 0.0), (outer, outer, self.floor)),
            Primitive.box((inner, -outer, 0.0), (outer, outer, self.height)),
            Primitive.box((-outer, -outer, 0.0), (-inner, outer, self.height)),
            Primitive.box((-inner, inner, 0.0), (inner, outer, self.height)),
            Primitive.box((-inner, -outer, 0.0), (inner, -inner, self.height)),
        )


@dataclass(frozen=True)
class Sheet:
    """The drawing sheet: a rectangle on the board (paper: drawn, not a collision body)."""

    x: tuple[float, float]
    y: tuple[float, float]

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.atleast_2d(points)
        return ((points[:, 0] >= self.x[0]) & (points[:, 0] <= self.x[1])
                & (points[:, 1] >= self.y[0]) & (points[:, 1] <= self.y[1]))


@dataclass(frozen=True, eq=False)
class Scene:
    """The board (top at z = 0), the keep-out around the base, and the objects."""

    path: Path
    board_x: tuple[float, float]
    board_y: tuple[float, float]
    base_keepout: tuple[tuple[float, float], tuple[float, float]]  # (x range, y range)
    holder: HolderSpec
    objects: tuple[SceneObject, ...] = ()
    sheet: Sheet | None = None
    auto_holders: bool = True

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)

    def with_objects(self, objects) -> Scene:
        return replace(self, objects=tuple(objects))

    def names(self) -> list[str]:
        return [o.name for o in self.objects]


# -- building objects ---------------------------------------------------------------------


def make_base() -> SceneObject:
    """The fixed base servo and bracket (link 1), from the ROBOTIS mesh extents."""
    box = Primitive.box((-0.0142, -0.0352, 0.0), (0.0142, 0.0112, 0.0404))
    return SceneObject("base", "base", np.eye(4), (box,))


def make_holder(name: str, x: float, y: float, spec: HolderSpec, yaw: float | None = None):
    return SceneObject(name, "holder", transform((x, y, 0.0), radial_yaw(x, y) if yaw is None
                                                 else yaw), spec.primitives())


def make_cube(name: str, x: float, y: float, z_bottom: float, red: str,
              yaw: float | None = None) -> SceneObject:
    half = CUBE_SIZE / 2
    pose = transform((x, y, z_bottom + half), radial_yaw(x, y) if yaw is None else yaw)
    return SceneObject(name, "cube", pose, (Primitive.box((-half,) * 3, (half,) * 3),),
                       graspable=True, red=red, grip_height=0.037 - 0.005 - half)


def make_pen(x: float, y: float, tip_offset: float, grip_z: float) -> SceneObject:
    """The pen holder block lying on the board, gripped facing down at TCP z `grip_z`, with
    the pen pointing towards the base. The shaft stops 3 mm short of the tip, which is meant
    to touch the paper."""
    block_height = 0.02
    half = CUBE_SIZE / 2
    frame = transform((x, y, block_height / 2), radial_yaw(x, y))
    block = Primitive.box((-half, -half, -block_height / 2), (half, half, block_height / 2))
    shaft_length = tip_offset - half - 0.003
    shaft_pose = transform((-half - shaft_length / 2, 0.0, grip_z - block_height / 2)) @ np.array(
        [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 1.0]])
    shaft = Primitive.cylinder(0.005, shaft_length, shaft_pose)
    return SceneObject("pen", "pen", frame, (block, shaft), graspable=True,
                       grip_height=grip_z - block_height / 2,
                       tip=(-tip_offset, 0.0, grip_z - block_height / 2))


def make_prop(name: str, shape: str, x: float, y: float, size, yaw: float,
              graspable: bool, adaptor: bool, z: float = 0.0) -> SceneObject:
    """A box (size sx, sy, sz) or cylinder (radius, height) standing at height z (on the
    board, or on another prop); `adaptor` puts a cube-shaped adaptor on top, gripped like a
    cube."""
    if shape == "box":
        sx, sy, sz = size
        body = Primitive.box((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, sz))
        top = sz
    else:
        radius, top = size
        body = Primitive.cylinder(radius, top, transform((0, 0, top / 2)))
    primitives = [body]
    grip_height = top - 0.005  # a plain graspable prop is gripped 5 mm below its top
    if adaptor:
        half = CUBE_SIZE / 2
        primitives.append(Primitive.box((-half, -half, top), (half, half, top + CUBE_SIZE)))
        grip_height = top + CUBE_SIZE / 2 + 0.0195  # as a cube: TCP 19.5 mm above its centre
    return SceneObject(name, "prop", transform((x, y, z), yaw), tuple(primitives),
                       graspable=graspable or adaptor, grip_height=grip_height)


# -- validation -------------------------------------------------------------------------

Blame = dict[str, tuple[Path, str]]  # object name -> (file, field) that put it there


def _rests_in(inner: SceneObject, outer: SceneObject, spec: HolderSpec) -> bool:
    """A cube standing inside a holder (or on another cube, in a stack) is not an overlap."""
    offset = np.linalg.inv(outer.pose) @ np.append(inner.position, 1.0)
    if outer.kind == "holder":
        return bool(np.all(np.abs(offset[:2]) < spec.inner / 2))
    if outer.kind == "cube":
        return bool(np.all(np.abs(offset[:2]) < 0.003) and offset[2] > CUBE_SIZE * 0.9)
    return False


def validate_layout(scene: Scene, blame: Blame | None = None) -> None:
    """Objects on the board, outside the base's keep-out, and not overlapping each other."""
    import fcl

    blame = blame or {}

    def fail(obj: SceneObject, message: str):
        path, where = blame.get(obj.name, (scene.path, obj.name))
        raise SceneFileError(path, where, message)

    (kx, ky) = scene.base_keepout
    for obj in scene.objects:
        if obj.kind == "base":
            continue
        lo, hi = obj.aabb()
        if lo[0] < scene.board_x[0] or hi[0] > scene.board_x[1] or lo[1] < scene.board_y[0] or \
                hi[1] > scene.board_y[1]:
            fail(obj, f"{obj.name!r} at ({obj.position[0]:.3f}, {obj.position[1]:.3f}) reaches "
                      f"off the board x {list(scene.board_x)}, y {list(scene.board_y)}")
        if lo[0] < kx[1] and hi[0] > kx[0] and lo[1] < ky[1] and hi[1] > ky[0]:
            fail(obj, f"{obj.name!r} at ({obj.position[0]:.3f}, {obj.position[1]:.3f}) is inside "
                      f"the robot's base (keep-out x {list(kx)}, y {list(ky)})")

    shrink = 0.0005  # touching is fine; overlapping by more than this is not
    solids = []
    for obj in scene.objects:
        if obj.kind == "base":
            continue
        for p in obj.world_primitives():
            size = tuple(max(v - 2 * shrink, 1e-4) for v in p.size)
            geometry = (fcl.Box(*size) if p.kind == "box" else fcl.Cylinder(size[0], size[1]))
            solids.append((obj, fcl.CollisionObject(
                geometry, fcl.Transform(p.pose[:3, :3], p.pose[:3, 3]))))
    request = fcl.CollisionRequest()
    for i, (a, ga) in enumerate(solids):
        for b, gb in solids[i + 1:]:
            if a is b or _rests_in(a, b, scene.holder) or _rests_in(b, a, scene.holder):
                continue
            if fcl.collide(ga, gb, request, fcl.CollisionResult()):
                fail(b, f"{b.name!r} at ({b.position[0]:.3f}, {b.position[1]:.3f}) overlaps "
                        f"{a.name!r} at ({a.position[0]:.3f}, {a.position[1]:.3f})")
    names = [o.name for o in scene.objects]
    for name in names:
        if names.count(name) > 1:
            raise SceneFileError(scene.path, name, f"two objects are named {name!r}")


# -- loading ----------------------------------------------------------------------------


def _range(table: TomlTable, key: str, default) -> tuple[float, float]:
    lo, hi = table.vector(key, 2, default=default)
    if lo >= hi:
        table.fail(key, f"must be [low, high] with low < high, got {[lo, hi]}")
    return lo, hi


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    root = TomlTable.load(path, SceneFileError)
    root.only("board", "base", "holder", "auto_holders", "holders", "cubes", "sheet", "pen",
              "props")
    board = root.table("board") or TomlTable({}, root.path, "board", SceneFileError)
    board.only("x", "y")
    base = root.table("base") or TomlTable({}, root.path, "base", SceneFileError)
    base.only("keepout_x", "keepout_y")
    holder_table = root.table("holder") or TomlTable({}, root.path, "holder", SceneFileError)
    holder_table.only("inner", "wall", "height", "floor")
    spec = HolderSpec(
        inner=holder_table.number("inner", 0.029, low=CUBE_SIZE, high=0.05),
        wall=holder_table.number("wall", 0.003, low=0.0005, high=0.02),
        height=holder_table.number("height", 0.0198, low=0.001, high=0.1),
        floor=holder_table.number("floor", 0.005, low=0.0, high=0.02),
    )
    if spec.floor >= spec.height:
        holder_table.fail("floor", f"{spec.floor} must be below the wall height {spec.height}")

    objects: list[SceneObject] = [make_base()]
    blame: Blame = {}

    def add(obj: SceneObject, table: TomlTable, key: str = "position"):
        objects.append(obj)
        blame[obj.name] = (root.path, table.field_name(key))

    for i, t in enumerate(root.tables("holders")):
        t.only("name", "position", "yaw")
        x, y = t.vector("position", 2, required=True)
        yaw = math.radians(t.number("yaw")) if t.has("yaw") else None
        add(make_holder(t.string("name", f"holder{i + 1}"), x, y, spec, yaw), t)
    for i, t in enumerate(root.tables("cubes")):
        t.only("name", "position", "red", "in_holder")
        x, y = t.vector("position", 2, required=True)
        in_holder = t.boolean("in_holder", True)
        name = t.string("name", f"scene cube {i + 1}")
        if in_holder:
            add(make_holder(f"holder of {name}", x, y, spec), t)
        add(make_cube(name, x, y, spec.floor if in_holder else 0.0,
                      t.string("red", "up", choices=RED_FACES)), t)
    sheet = None
    if (sheet_table := root.table("sheet")) is not None:
        sheet_table.only("x", "y")
        sheet = Sheet(_range(sheet_table, "x", None), _range(sheet_table, "y", None))
    if (pen := root.table("pen")) is not None:
        pen.only("position", "grip_z", "tip_offset")
        x, y = pen.vector("position", 2, required=True)
        tip_offset = pen.number("tip_offset", 0.078, low=0.03, high=0.2)
        add(make_pen(x, y, tip_offset, pen.number("grip_z", PEN_GRIP_Z, low=0.005, high=0.02)),
            pen)
    for t in root.tables("props"):
        t.only("name", "shape", "position", "z", "size", "radius", "height", "yaw", "graspable",
               "adaptor")
        name = t.string("name", required=True)
        shape = t.string("shape", required=True, choices=("box", "cylinder"))
        x, y = t.vector("position", 2, required=True)
        if shape == "box":
            size = t.vector("size", 3, required=True)
            if min(size) <= 0:
                t.fail("size", f"must be positive, got {list(size)}")
        else:
            size = (t.number("radius", required=True, low=0.001, high=0.2),
                    t.number("height", required=True, low=0.001, high=0.4))
        add(make_prop(name, shape, x, y, size, math.radians(t.number("yaw", 0.0)),
                      t.boolean("graspable", False), t.boolean("adaptor", False),
                      t.number("z", 0.0, low=0.0, high=0.3)), t)
    scene = Scene(
        path=root.path,
        board_x=_range(board, "x", [-0.25, 0.25]),
        board_y=_range(board, "y", [-0.10, 0.30]),
        base_keepout=(_range(base, "keepout_x", [-0.02, 0.02]),
                      _range(base, "keepout_y", [-0.04, 0.016])),
        holder=spec,
        objects=tuple(objects),
        sheet=sheet,
        auto_holders=root.boolean("auto_holders", True),
    )
    validate_layout(scene, blame)
    return scene
