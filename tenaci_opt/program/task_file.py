"""Task files: what to do (move, rotate, stack, draw, breakfast) on which scene.

```toml
kind = "move"   # move (2a), rotate (2b: red up), stack (2c: red away), draw (3), breakfast (4),
                # calibrate (tool poses visited in turn, for a log to fit the servo model to)
scene = "../scenes/coursework.toml"   # relative to the task file, or absolute
[baseline]
avoidance_bounce = true
[[cubes]]
start = [0.175, 0.175]
red = "back"             # front | back | down | up
finish = [0.0, 0.225]
goal = "up"              # optional: the red face wanted at the finish
[[strokes]]
points = [[-0.175, 0.100], [-0.175, 0.200]]
[[strokes]]
arc = { start = [-0.175, 0.150], center = [-0.175, 0.175], angle = 270 }
```
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, cast

from ..core.errors import ConfigFileError
from ..core.toml_fields import TomlTable
from ..world.scene import CUBE_SIZE, RED_FACES
from .strokes import Arc, Line, Stroke

TaskKind = Literal["move", "rotate", "stack", "draw", "breakfast", "calibrate"]
TASK_KINDS: tuple[TaskKind, ...] = ("move", "rotate", "stack", "draw", "breakfast", "calibrate")
MAX_POSES = 100


class TaskFileError(ConfigFileError):
    """A task file is invalid."""


@dataclass(frozen=True)
class CubeTask:
    name: str
    start: tuple[float, float]
    red: str
    finish: tuple[float, float] | None
    goal: str | None
    field: str  # e.g. "cubes[1]", for messages


@dataclass(frozen=True)
class Task:
    path: Path
    kind: TaskKind
    scene_path: Path
    avoidance_bounce: bool
    cubes: tuple[CubeTask, ...]
    strokes: tuple[Stroke, ...]
    text: str  # what breakfast writes, or a draw task without strokes
    # tool poses (x, y, z, pitch in m and rad) a calibrate task visits in turn, resting at each
    poses: tuple[tuple[float, ...], ...] = ()


def _stroke(table: TomlTable) -> Stroke:
    table.only("points", "arc")
    if table.has("points") == table.has("arc"):
        table.fail(None, "a stroke has either 'points' (a polyline) or 'arc', not both or none")
    if table.has("points"):
        raw = table.data["points"]
        if not isinstance(raw, list) or len(raw) < 2:
            table.fail("points", f"must be a list of at least 2 [x, y] points, got {raw!r}")
        points = []
        for i in range(len(raw)):
            points.append(TomlTable({"p": raw[i]}, table.path, table.field_name("points"),
                                    TaskFileError).vector("p", 2, required=True))
        return Line(tuple(points))
    arc = table.table("arc", required=True)
    assert arc is not None  # required: a missing table has failed
    arc.only("start", "center", "angle")
    start = arc.vector("start", 2, required=True)
    center = arc.vector("center", 2, required=True)
    angle = arc.number("angle", required=True, low=-360.0, high=360.0)
    if angle == 0:
        arc.fail("angle", "must not be 0 (degrees, positive = counter-clockwise from above)")
    if math.dist(start, center) < 0.002:
        arc.fail("center", f"radius {math.dist(start, center):.4f} m is too small (>= 0.002)")
    return Arc(start, center, angle)


def _check_sites(path: Path, kind: str, cubes: list[CubeTask]) -> None:
    """Cubes whose sites overlap (centres nearer than a cube's side): two starts; two cubes
    sent to one place (a stack's cubes go to one on purpose); or a place another cube still
    stands on when the cube is put there (the cubes are done in the task's order)."""
    def clash(field: str, at, message: str):
        raise TaskFileError(path, field, f"{list(at)} {message}")

    def near(a, b) -> bool:
        return math.dist(a, b) < CUBE_SIZE

    for i, a in enumerate(cubes):
        for b in cubes[i + 1:]:
            if near(a.start, b.start):
                clash(f"{b.field}.start", b.start, f"overlaps {a.name!r} starting at "
                      f"{list(a.start)} ({a.field}.start); sites must be 25 mm apart")
    ends = [cubes[0].finish if kind == "stack" else (c.finish or c.start) for c in cubes]
    for i, a in enumerate(cubes):
        for j in range(i + 1, len(cubes)):
            b = cubes[j]
            if kind != "stack" and near(ends[i], ends[j]):
                clash(f"{b.field}.finish", ends[j], f"is where {a.name!r} is sent too "
                      f"({a.field}.finish); two cubes cannot stand in one place")
            if near(ends[i], b.start) and not near(a.start, b.start):
                field = f"{cubes[0].field}.finish" if kind == "stack" else f"{a.field}.finish"
                clash(field, ends[i], f"is where {b.name!r} still stands ({b.field}.start) "
                      f"when {a.name!r} is put there; move {b.name!r} first, or choose "
                      "another place")


def load_task(path: str | Path) -> Task:
    root = TomlTable.load(path, TaskFileError)
    root.only("kind", "scene", "baseline", "cubes", "strokes", "text", "poses")
    kind = root.string("kind", required=True, choices=TASK_KINDS)
    scene_value = root.string("scene", required=True)
    scene_path = Path(scene_value)
    if not scene_path.is_absolute():
        scene_path = (root.path.parent / scene_path).resolve()
    if not scene_path.is_file():
        root.fail("scene", f"no scene file at {scene_path}")
    baseline = root.table("baseline") or TomlTable({}, root.path, "baseline", TaskFileError)
    baseline.only("avoidance_bounce")
    cubes = []
    for i, t in enumerate(root.tables("cubes")):
        t.only("name", "start", "red", "finish", "goal")
        needs_finish = kind in ("move", "stack") and (kind == "move" or i == 0)
        finish = t.vector("finish", 2, required=needs_finish) if (needs_finish or t.has(
            "finish")) else None
        goal = t.string("goal", choices=RED_FACES) if t.has("goal") else None
        cubes.append(CubeTask(
            name=t.string("name", f"cube {i + 1}"),
            start=t.vector("start", 2, required=True),
            red=t.string("red", required=kind in ("rotate", "stack"), default="up",
                         choices=RED_FACES),
            finish=finish,
            goal=goal,
            field=t.where,
        ))
    if kind in ("move", "rotate", "stack") and not cubes:
        root.fail("cubes", f"a {kind!r} task needs at least one [[cubes]] entry")
    _check_sites(root.path, kind, cubes)
    strokes = tuple(_stroke(t) for t in root.tables("strokes"))
    if kind == "draw" and not strokes and "text" not in root.data:
        root.fail("strokes", "a 'draw' task needs at least one [[strokes]] entry, or a text")
    poses = _poses(root) if kind == "calibrate" or root.has("poses") else ()
    return Task(
        path=root.path,
        kind=cast(TaskKind, kind),
        scene_path=scene_path,
        avoidance_bounce=baseline.boolean("avoidance_bounce", True),
        cubes=tuple(cubes),
        strokes=strokes,
        text=root.string("text", default="ENJOY!"),
        poses=poses,
    )


def _poses(root: TomlTable) -> tuple[tuple[float, ...], ...]:
    """A calibrate task's poses: 2 to `MAX_POSES` lists of [x, y, z, pitch]."""
    value = root.data.get("poses")
    if root.data.get("kind") != "calibrate":
        root.fail("poses", "only a 'calibrate' task visits poses")
    if not isinstance(value, list) or not 2 <= len(value) <= MAX_POSES:
        root.fail("poses", f"must be a list of 2 to {MAX_POSES} poses [x, y, z, pitch] (m, "
                           f"rad), got {value!r:.80}")
    for k, entry in enumerate(value):
        if not isinstance(entry, list) or len(entry) != 4 or any(
                isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v)
                for v in entry):
            root.fail("poses", f"poses[{k}] = {entry!r:.80}: must be [x, y, z, pitch], four "
                               "finite numbers (m, rad)")
    return tuple(tuple(float(v) for v in entry) for entry in value)
