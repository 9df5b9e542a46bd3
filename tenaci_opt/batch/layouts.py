"""Random coursework layouts, as a lab sets up the board: three cubes on the plate's 25 mm
grid, each start and finish in reach (the reference program finds a grasp for every cube) and
at least `SPACING` from the others, red faces at random, the kind one of move, rotate, stack.
Nothing else is filtered: a layout the planners cannot do is a failure row, with its reason.

Problem i of seed S depends on (S, i) only, so a batch of 10 is the first 10 of a batch of 100,
and every machine generates the same files.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..core.atomic_io import write_text_atomic
from ..core.errors import InvalidInputError, UnreachableError
from ..program.task_file import load_task
from ..program.tasks import build_program
from ..robot.arm import Arm

GRID = 0.025  # m, the plate's holes
X_RANGE = (-0.2, 0.2)
Y_RANGE = (-0.075, 0.275)
RADIUS = (0.14, 0.25)  # m from joint 1: the coursework's nearest location is (0.1, 0.1)
SPACING = 0.075  # m between locations: a holder, the open fingers and the next holder
KINDS = ("move", "rotate", "stack")
START_FACES = ("front", "back", "down")  # as the coursework started them (docs/robot.md)
ATTEMPTS = 200
# the coursework board of this checkout (tenaci-opt is installed from it, `pip install -e .`)
SCENE = Path(__file__).resolve().parents[2] / "scenes" / "coursework.toml"


def _cells() -> np.ndarray:
    xs = np.arange(round(X_RANGE[0] / GRID), round(X_RANGE[1] / GRID) + 1) * GRID
    ys = np.arange(round(Y_RANGE[0] / GRID), round(Y_RANGE[1] / GRID) + 1) * GRID
    cells = np.array([(x, y) for x in xs for y in ys])
    radius = np.hypot(cells[:, 0], cells[:, 1])
    return cells[(radius >= RADIUS[0]) & (radius <= RADIUS[1])]


def _spread(rng: np.random.Generator, cells: np.ndarray, count: int) -> list[tuple]:
    """`count` cells at least SPACING apart."""
    for _ in range(ATTEMPTS):
        chosen = cells[rng.choice(len(cells), size=count, replace=False)]
        gaps = [math.dist(a, b) for i, a in enumerate(chosen) for b in chosen[i + 1:]]
        if min(gaps, default=1.0) >= SPACING - 1e-9:
            return [(round(float(x), 3), round(float(y), 3)) for x, y in chosen]
    raise InvalidInputError(f"no {count} grid cells {SPACING} m apart were found")


def layout_text(kind: str, starts, reds, finishes, note: str, scene: Path = SCENE) -> str:
    lines = [f"# {note}", f'kind = "{kind}"', f'scene = "{scene}"', ""]
    for i, (start, red) in enumerate(zip(starts, reds, strict=True)):
        lines += ["[[cubes]]", f"start = [{start[0]}, {start[1]}]", f'red = "{red}"']
        if kind == "move" or (kind == "stack" and i == 0):
            lines.append(f"finish = [{finishes[i][0]}, {finishes[i][1]}]")
        lines.append("")
    return "\n".join(lines)


def generate_layouts(count: int, seed: int, folder: str | Path, arm: Arm | None = None,
                     scene: str | Path = SCENE, kind: str | None = None) -> list[Path]:
    """Write `count` reachable layouts on `scene` as task files in `folder` (all of `kind`,
    or each of a kind drawn at random); their paths."""
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise InvalidInputError(f"--generate {count!r}: the number of layouts, 1 or more")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInputError(f"--seed {seed!r}: a whole number >= 0")
    if kind is not None and kind not in KINDS:
        raise InvalidInputError(f"layout kind {kind!r}; allowed: {list(KINDS)}")
    arm = arm or Arm.default()
    folder = Path(folder)
    cells = _cells()
    paths = []
    for i in range(count):
        rng = np.random.default_rng([seed, i])
        drawn = KINDS[rng.integers(len(KINDS))]
        this_kind = kind or drawn
        path = folder / (f"layout-{seed}-{i:04d}.toml" if kind is None
                         else f"layout-{kind}-{seed}-{i:04d}.toml")
        for _ in range(ATTEMPTS):
            places = _spread(rng, cells, 6)
            starts, finishes = places[:3], places[3:]
            faces = START_FACES if this_kind != "move" else (*START_FACES, "up")
            reds = [faces[rng.integers(len(faces))] for _ in range(3)]
            text = layout_text(this_kind, starts, reds, finishes,
                               f"generated layout {i} of seed {seed}: {this_kind}",
                               Path(scene).resolve())
            write_text_atomic(path, text)
            try:  # reachable: the task program finds a grasp for every cube
                build_program(load_task(path), arm)
                break
            except UnreachableError:
                continue
        else:
            raise InvalidInputError(f"layout {i} of seed {seed}: no reachable layout found")
        paths.append(path)
    return paths
