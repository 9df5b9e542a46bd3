"""Make `tenaci_opt/data/link_surfaces.npz`: the official ROBOTIS meshes as the self-collision
check (`tenaci_opt.world.self_collision`) uses them.

Run once, from the repository, with the meshes' folder (open_manipulator_x_description/meshes)
and libigl installed (`pip install libigl`, for its signed distances):

    python tools/sample_meshes.py MESH_FOLDER

For every body it stores points on the mesh's surface (its vertices, and points spread evenly
over it, `SPACING` apart), and, where the mesh is closed, its signed distance on a grid
(`GRID` apart, reaching `REACH` beyond the mesh). Both are in metres, in the body frames of
`tenaci_opt.robot.collision_bodies`. It then tabulates how far the elbow may fold before the forearm
meets the shoulder, for the planners. The seed is fixed, so the file is made the same each
time.
"""

from __future__ import annotations

import argparse
import io
import time
from pathlib import Path

import numpy as np
import trimesh

from tenaci_opt import Arm
from tenaci_opt.core import write_bytes_atomic
from tenaci_opt.robot import body_frames, load_robotis_meshes
from tenaci_opt.world.self_collision import (
    FOLD_STEP,
    GRID,
    REACH,
    SPACING,
    SURFACES_FILE,
    SelfCollision,
    link_surfaces,
)

SEED = 1


def surface_points(mesh: trimesh.Trimesh) -> np.ndarray:
    count = int(np.ceil(mesh.area / SPACING**2))
    spread, _ = trimesh.sample.sample_surface_even(mesh, count, radius=SPACING / 2, seed=SEED)
    return np.unique(np.vstack([mesh.vertices, spread]).round(7), axis=0)


def distance_grid(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """(origin (3,), signed distances (nx, ny, nz), positive outside)."""
    lo, hi = mesh.bounds[0] - REACH, mesh.bounds[1] + REACH
    axes = [np.arange(a, b + GRID, GRID) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)
    import igl

    # inside by the generalised winding number: robust where a mesh's parts overlap
    values, *_ = igl.signed_distance(grid.reshape(-1, 3), np.asarray(mesh.vertices),
                                     np.asarray(mesh.faces, dtype=np.int64),
                                     sign_type=igl.SIGNED_DISTANCE_TYPE_WINDING_NUMBER)
    return lo, values.reshape(grid.shape[:3])


def elbow_folds(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Per shoulder angle q2, the most the elbow (q3) may fold before the forearm meets the
    shoulder bracket, to `FOLD_STEP`; neither depends on q1 or q4."""
    surfaces = link_surfaces.__wrapped__(path)
    limits = Arm.default().limits
    q2 = np.arange(limits.lower[1], limits.upper[1] + 0.1, 0.1)
    q3 = np.arange(0.0, limits.upper[2] + 0.1, FOLD_STEP)
    grid = np.zeros((len(q2), len(q3), 4))
    grid[..., 1], grid[..., 2] = q2[:, None], q3[None, :]
    frames = body_frames(Arm.default(), grid.reshape(-1, 4), 0.0).frames
    apart = SelfCollision.distances(surfaces["link2"], surfaces["link4"], frames) >= 0
    apart = apart.reshape(grid.shape[:2])
    first_touch = np.where(apart.all(axis=1), len(q3), np.argmin(apart, axis=1))
    return q2, q3[np.maximum(first_touch - 1, 0)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("meshes", help="folder with the official ROBOTIS STL meshes")
    parser.add_argument("--out", default=str(SURFACES_FILE))
    args = parser.parse_args()
    arrays: dict[str, np.ndarray] = {"spacing": np.array(SPACING), "grid": np.array(GRID)}
    for body, mesh in load_robotis_meshes(args.meshes).items():
        start = time.perf_counter()
        arrays[f"{body}/points"] = surface_points(mesh).astype(np.float32)
        if mesh.is_watertight:
            origin, values = distance_grid(mesh)
            arrays[f"{body}/origin"] = origin
            arrays[f"{body}/distance"] = values.astype(np.float16)
        print(f"{body}: {len(arrays[f'{body}/points'])} points"
              f"{'' if mesh.is_watertight else ', no grid (the mesh is not closed)'}"
              f" in {time.perf_counter() - start:.0f} s")
    _write(args.out, arrays)
    arrays["fold/q2"], arrays["fold/q3"] = elbow_folds(Path(args.out))
    _write(args.out, arrays)
    print(f"wrote {args.out}")


def _write(path: str, arrays: dict[str, np.ndarray]) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes_atomic(Path(path), buffer.getvalue())


if __name__ == "__main__":
    main()
