"""Free sites: spots on the board where a cube can be put down to be rotated, clear of every
holder and cube with room for the open fingers; first those where the arm reaches a cube on
the board both facing down and facing straight (a rotation needs something like the one at
its grasp and the other at its release)."""

from __future__ import annotations

import functools
import math

import numpy as np

from ..program.params import FACING_DOWN, FACING_STRAIGHT
from ..robot.arm import Arm
from ..world.scene import Scene

GRID = 0.025  # m: the plate's holes
REACH = (0.12, 0.26)  # m from joint 1
ROOM = 0.06  # m from a free site's centre to any object's box: the open fingers' half span
NEAREST = 6  # free sites tried per rotation
SPREAD = 0.05  # m at least between the free sites tried
# A cube taken facing straight has the gripper and the wrist on the line towards joint 1:
# this far in from the cube's centre (m), and this far to either side of that line.
CORRIDOR = (0.02, 0.14)
CORRIDOR_HALF_WIDTH = 0.03
_ON_THE_BOARD = -0.005  # m: the reference's grasp heights are for a cube in a holder


@functools.lru_cache(maxsize=16)
def _grid_cells(arm: Arm, board_x: tuple[float, float], board_y: tuple[float, float]
                ) -> tuple[np.ndarray, np.ndarray]:
    """The board's grid cells within REACH (n, 2), and whether the arm reaches a cube on each
    both facing down and facing straight (n,)."""
    xs = np.arange(math.ceil(board_x[0] / GRID), math.floor(board_x[1] / GRID) + 1)
    ys = np.arange(math.ceil(board_y[0] / GRID), math.floor(board_y[1] / GRID) + 1)
    cells = GRID * np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    radius = np.hypot(cells[:, 0], cells[:, 1])
    cells = cells[(radius >= REACH[0]) & (radius <= REACH[1])]
    both = np.ones(len(cells), dtype=bool)
    for approach in (FACING_DOWN, FACING_STRAIGHT):
        poses = np.column_stack([cells, np.full(len(cells), approach.grip_z + _ON_THE_BOARD),
                                 np.full(len(cells), approach.pitch)])
        both &= arm.ik_first_valid(poses).valid if len(cells) else both
    return cells, both


def free_sites(arm: Arm, scene: Scene, objects, reserved, near: tuple[float, float],
               towards: tuple[float, float]) -> list[tuple[float, float]]:
    """Up to NEAREST free grid cells, ordered by the detour through them from `near` to
    `towards`; `reserved` (x, y) sites (other cubes' starts and finishes) are kept clear."""
    cells, both = _grid_cells(arm, tuple(scene.board_x), tuple(scene.board_y))
    keep = _nearest_object(cells, objects) >= ROOM
    for x, y in reserved:
        keep &= np.hypot(cells[:, 0] - x, cells[:, 1] - y) >= ROOM + 0.0145
    cells, both = cells[keep], both[keep]
    detour = (np.hypot(cells[:, 0] - near[0], cells[:, 1] - near[1])
              + np.hypot(cells[:, 0] - towards[0], cells[:, 1] - towards[1]))
    # where both grips reach first, then where a straight grasp's wrist meets nothing, then
    # the shortest detour
    order = np.lexsort((detour, _corridor_blocked(cells, objects), ~both))
    chosen: list[np.ndarray] = []
    for cell in cells[order]:  # spread out: neighbouring cells fail alike
        if all(np.hypot(*(cell - other)) >= SPREAD - 1e-9 for other in chosen):
            chosen.append(cell)
        if len(chosen) == NEAREST:
            break
    return [(float(x), float(y)) for x, y in chosen]


def _corridor_blocked(cells: np.ndarray, objects) -> np.ndarray:
    """(n,) whether an object's box comes within `CORRIDOR_HALF_WIDTH` of the line from each
    cell (n, 2) towards joint 1, over the `CORRIDOR` where a straight grasp's gripper and wrist
    are."""
    radius = np.maximum(np.hypot(cells[:, 0], cells[:, 1]), 1e-9)
    inward = -cells / radius[:, None]
    steps = np.arange(CORRIDOR[0], CORRIDOR[1] + 1e-9, 0.01)
    points = cells[:, None, :] + steps[None, :, None] * inward[:, None, :]  # (n, steps, 2)
    return np.asarray((_nearest_object(points, objects) < CORRIDOR_HALF_WIDTH).any(axis=1))


def _nearest_object(points: np.ndarray, objects) -> np.ndarray:
    """(...,) how far each point (..., 2) on the board is from the nearest object's box, seen
    from above (the robot's base left out)."""
    nearest = np.full(points.shape[:-1], np.inf)
    for obj in objects:
        if obj.kind == "base":
            continue
        lo, hi = obj.aabb()
        gap = np.maximum(np.maximum(lo[:2] - points, points - hi[:2]), 0.0)
        nearest = np.minimum(nearest, np.linalg.norm(gap, axis=-1))
    return nearest
