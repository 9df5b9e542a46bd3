"""Self-collision: the arm's bodies that are not neighbours, against each other, and a carried
object against the links, on the official ROBOTIS meshes themselves.

Each body is stored (`data/link_surfaces.npz`, made by `tools/sample_meshes.py`) as points on
its mesh's surface and, where the mesh is closed, its signed distance on a grid. Two bodies'
distance is the least signed distance of either's surface points in the other's field: where
they overlap, the depth of the deepest point. A carried object's field is its solids' own.
`docs/verification.md` says how closely this follows the meshes. Neighbours meet at their
joints and are not checked; the base (link1) is in the collision world, with the scene.

A path is checked at its set-points and, where two bodies come near, between them, down to
`SWEEP_STEP` of relative motion.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from scipy.ndimage import map_coordinates

from ..core.errors import TenaciError
from ..core.shapes import Primitive
from ..robot.arm import Arm
from ..robot.collision_bodies import BODY_NAMES, body_frames
from .collision import CONTACT_TOLERANCE, LEVER, Attachment, opening_between

SURFACES_FILE = Path(__file__).parents[1] / "data" / "link_surfaces.npz"
SPACING = 0.0015  # m between the points spread over a mesh's surface
GRID = 0.001  # m between the nodes of a distance grid
REACH = 0.006  # m a grid reaches beyond its mesh: a point outside is at least this far
SELF_PAIRS = (
    ("link2", "link4"), ("link2", "link5"), ("link2", "finger_left"), ("link2", "finger_right"),
    ("link3", "link5"), ("link3", "finger_left"), ("link3", "finger_right"),
    ("link4", "finger_left"), ("link4", "finger_right"),
)
CARRIED_AGAINST = ("link2", "link3", "link4")  # link5 holds it; the fingers touch it
# Two bodies may overlap this deep before it is a contact, as a grasped cube may the fingers.
SELF_TOLERANCE = CONTACT_TOLERANCE
# where each body sits on the chain: joints CHAIN[a] .. CHAIN[b] - 1 (0-based) move b about a
CHAIN = {"link2": 1, "link3": 2, "link4": 3, "link5": 4, "finger_left": 4, "finger_right": 4}
SWEEP_STEP = 0.001  # m of relative motion: the finest the check between set-points splits
SPLIT = 8  # pieces a segment is split in at each round of the check between set-points
CHUNK = 256  # configurations measured at once (memory: their points near the other body)
FOLD_STEP = 0.005  # rad: the resolution of the elbow's fold limit
CELL = 0.008  # m: the cubes a body's points are grouped in, to skip those far from the other

DistanceFunction = Callable[[np.ndarray], np.ndarray]  # (m, 3) in the body frame -> (m,)


class SurfacesFileError(TenaciError):
    """The shipped mesh surfaces are missing or damaged: the installation is broken."""


@dataclass(frozen=True, eq=False)
class DistanceGrid:
    """A body's signed distance (m, positive outside) on a grid in its frame."""

    origin: np.ndarray  # (3,) the first node
    spacing: float
    values: np.ndarray  # (nx, ny, nz)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The distance at points (m, 3); off the grid, a lower bound of it: the grid reaches
        `REACH` beyond the mesh, so a point off it is that much farther than from the grid."""
        index = (points - self.origin) / self.spacing
        top = np.array(self.values.shape) - 1
        outside = np.linalg.norm(np.maximum(-index, 0) + np.maximum(index - top, 0), axis=1)
        out = REACH + outside * self.spacing
        on_grid = outside == 0
        if on_grid.any():
            out[on_grid] = map_coordinates(self.values, index[on_grid].T, order=1)
        return out


@dataclass(frozen=True, eq=False)
class SolidsDistance:
    """The signed distance to a set of boxes and cylinders (the least over them)."""

    solids: tuple[Primitive, ...]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        out = np.full(len(points), np.inf)
        for solid in self.solids:
            local = (points - solid.pose[:3, 3]) @ solid.pose[:3, :3]
            if solid.kind == "box":
                excess = np.abs(local) - solid.half_extents
            else:
                radius, height = solid.size
                excess = np.stack([np.hypot(local[:, 0], local[:, 1]) - radius,
                                   np.abs(local[:, 2]) - height / 2], axis=1)
            outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
            out = np.minimum(out, outside + np.minimum(excess.max(axis=1), 0.0))
        return out


@dataclass(frozen=True, eq=False)
class BodySurface:
    """One body: points on its surface and its signed distance (None: its mesh is not
    closed, so only its points are used), in the frame it rides on."""

    frame: str
    points: np.ndarray  # (n, 3), grouped by cell
    distance: DistanceFunction | None
    centre: np.ndarray  # (3,) and radius: a sphere holding every point
    radius: float
    cell_centres: np.ndarray  # (cells, 3): spheres holding the points of each `CELL` cube
    cell_radii: np.ndarray  # (cells,)
    cell_starts: np.ndarray  # (cells + 1,) where each cell's points begin in `points`

    @classmethod
    def of(cls, frame: str, points: np.ndarray, distance: DistanceFunction | None):
        points = np.asarray(points, dtype=float)
        cube = np.floor(points / CELL).astype(int)
        _, cell, counts = np.unique(cube, axis=0, return_inverse=True, return_counts=True)
        order = np.argsort(cell.ravel(), kind="stable")
        points, cell = points[order], cell.ravel()[order]
        starts = np.concatenate([[0], np.cumsum(counts)])
        lo = np.minimum.reduceat(points, starts[:-1])
        hi = np.maximum.reduceat(points, starts[:-1])
        centres = (lo + hi) / 2
        radii = np.zeros(len(counts))
        np.maximum.at(radii, cell, np.linalg.norm(points - centres[cell], axis=1))
        centre = (points.min(axis=0) + points.max(axis=0)) / 2
        return cls(frame, points, distance, centre,
                   float(np.linalg.norm(points - centre, axis=1).max()), centres, radii, starts)


@dataclass(frozen=True)
class SelfContact:
    """Two bodies deeper in each other than `SELF_TOLERANCE`, first seen between set-points
    `sample` and `sample + 1` at `fraction` of the way (0: at `sample`); `distance` is the
    deepest seen (negative)."""

    sample: int
    fraction: float
    body: str
    other: str
    distance: float


@dataclass(frozen=True)
class SelfCheck:
    contacts: tuple[SelfContact, ...]
    closest: float  # m, the least distance of any pair at a set-point (capped at REACH)
    closest_pair: tuple[str, str] | None
    closest_sample: int | None


@lru_cache(maxsize=1)
def link_surfaces(path: Path = SURFACES_FILE) -> dict[str, BodySurface]:
    """body name -> its surface and distance grid, loaded once."""
    try:
        with np.load(path) as data:
            spacing = float(data["grid"])
            bodies = {}
            for body in BODY_NAMES:
                grid = None
                if f"{body}/distance" in data:
                    grid = DistanceGrid(data[f"{body}/origin"], spacing,
                                        data[f"{body}/distance"].astype(float))
                bodies[body] = BodySurface.of(body, data[f"{body}/points"], grid)
    except (OSError, KeyError, ValueError) as exc:
        raise SurfacesFileError(f"{path}: cannot read the arm's mesh surfaces ({exc}); "
                                "reinstall tenaci-opt") from None
    return bodies


@lru_cache(maxsize=1)
def _fold_table(path: Path = SURFACES_FILE) -> tuple[np.ndarray, np.ndarray]:
    try:
        with np.load(path) as data:
            return data["fold/q2"], data["fold/q3"]
    except (OSError, KeyError, ValueError) as exc:
        raise SurfacesFileError(f"{path}: cannot read the elbow's fold limits ({exc}); "
                                "reinstall tenaci-opt") from None


def elbow_fold_limit(q2) -> np.ndarray:
    """The most the elbow (q3, rad) may fold at shoulder angles q2 before the forearm (link4)
    meets the shoulder bracket (link2), from the meshes: for the planners, which keep their
    paths this side of it (the verification checks every pair)."""
    table_q2, table_q3 = _fold_table()
    return np.interp(q2, table_q2, table_q3)


def carried_surface(attachment: Attachment) -> BodySurface:
    """A carried object on the link5 frame: its solids, with points on their faces."""
    solids = tuple(p.moved(attachment.T_link5_object) for p in attachment.obj.primitives)
    points = []
    for solid in solids:
        mesh = solid.mesh()
        count = int(np.ceil(mesh.area / SPACING**2))
        points += [mesh.vertices, mesh.sample(count, seed=0)]
    return BodySurface.of("link5", np.vstack(points), SolidsDistance(solids))


def _joints_between(a: str, b: str) -> slice:
    """The joints (0-based) that move body b relative to body a."""
    ia, ib = sorted((CHAIN.get(a, CHAIN["link5"]), CHAIN.get(b, CHAIN["link5"])))
    return slice(ia, ib)


class SelfCollision:
    """The self-collision check of one arm; a carried object comes with each path."""

    def __init__(self, arm: Arm, surfaces: dict[str, BodySurface] | None = None):
        self.arm = arm
        self.surfaces = surfaces if surfaces is not None else link_surfaces()

    def check(self, q: np.ndarray, opening, attachment: Attachment | None = None,
              between: bool = True) -> SelfCheck:
        """Contacts along the joint path q (n, 4), at its set-points and, `between` them, with
        the joints moving linearly from one to the next (as the servos do over a short step);
        `opening` one for all, or one per set-point (n,)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        bodies = dict(self.surfaces)
        pairs = list(SELF_PAIRS)
        if attachment is not None:
            bodies[attachment.body] = carried_surface(attachment)
            pairs += [(attachment.body, link) for link in CARRIED_AGAINST]
        frames = body_frames(self.arm, q, opening).frames
        contacts = []
        closest, closest_pair, closest_sample = REACH, None, None
        for a, b in pairs:
            distances = self.distances(bodies[a], bodies[b], frames)
            k = int(np.argmin(distances))
            if distances[k] < closest:
                closest, closest_pair, closest_sample = float(distances[k]), (a, b), k
            deep = np.flatnonzero(distances < -SELF_TOLERANCE)
            first = (int(deep[0]), 0.0) if deep.size else None
            deepest = float(distances.min())
            swept = None if not between else self._between(
                q, opening, bodies[a], bodies[b], frames, distances, _joints_between(a, b),
                deep[0] if deep.size else len(q))
            if swept is not None:
                first, depth = swept
                deepest = min(deepest, depth)
            if first is not None:
                contacts.append(SelfContact(first[0], first[1], a, b, deepest))
        return SelfCheck(tuple(sorted(contacts, key=lambda c: (c.sample, c.fraction))),
                         closest, closest_pair, closest_sample)

    def _between(self, q, opening, a: BodySurface, b: BodySurface, frames, distances,
                 joints: slice, before: int) -> tuple[tuple[int, float], float] | None:
        """The first contact strictly between set-points, before set-point `before`, as
        ((segment, fraction), depth), or None.

        Conservative advancement: over a piece of a segment no point of b moves more than
        `travel` relative to a, so where the distances at its ends leave less than the
        tolerance's overlap for that travel the bodies cannot meet deeper in between. Other
        pieces are split in `SPLIT` and measured again, down to `SWEEP_STEP` of travel."""
        travel = np.abs(np.diff(q[:, joints], axis=0)) @ LEVER[joints]
        segment = np.arange(min(before, len(travel)))
        t0, t1 = np.zeros(segment.size), np.ones(segment.size)
        d0, d1 = distances[segment], distances[segment + 1]
        found: list[tuple[int, float, float]] = []  # (segment, fraction, depth)
        while segment.size:
            span = travel[segment] * (t1 - t0)
            open_ = (d0 + d1 < span - 2 * SELF_TOLERANCE) & (span > SWEEP_STEP)
            segment, t0, t1, d0, d1 = (x[open_] for x in (segment, t0, t1, d0, d1))
            if not segment.size:
                break
            parts = np.minimum(SPLIT, np.ceil(travel[segment] * (t1 - t0) / SWEEP_STEP))
            parts = parts.astype(int)
            owner = np.repeat(np.arange(segment.size), parts)
            index = np.arange(owner.size) - np.repeat(np.cumsum(parts) - parts, parts)
            edges = t0[owner] + (t1 - t0)[owner] * index / parts[owner]  # each piece's start
            inner = np.flatnonzero(index > 0)
            k = segment[owner[inner]]
            at = q[k] + edges[inner, None] * (q[k + 1] - q[k])
            measured = np.empty(owner.size)
            measured[index == 0] = d0[owner[index == 0]]
            between = opening_between(opening, k, edges[inner])
            measured[inner] = self.distances(a, b, body_frames(self.arm, at, between).frames)
            found += [(int(k[n]), float(edges[i]), float(measured[i]))
                      for n, i in enumerate(inner) if measured[i] < -SELF_TOLERANCE]
            ends = np.append(measured[1:], 0.0)
            last = index == parts[owner] - 1
            ends[last] = d1[owner[last]]
            pieces_t1 = np.append(edges[1:], 1.0)
            pieces_t1[last] = t1[owner[last]]
            segment, t0, t1, d0, d1 = segment[owner], edges, pieces_t1, measured, ends
        if not found:
            return None
        first = min(found)
        return (first[0], first[1]), min(depth for *_, depth in found)

    @staticmethod
    def distances(a: BodySurface, b: BodySurface, frames) -> np.ndarray:
        """(configurations,) the two bodies' distance (negative: how deep they overlap); from
        `REACH` on, a lower bound of it."""
        Ta, Tb = frames[a.frame], frames[b.frame]
        out = _sphere_gap(a, b, frames)
        rows = np.flatnonzero(out < REACH)
        for start in range(0, rows.size, CHUNK):
            chunk = rows[start:start + CHUNK]
            b_in_a = np.linalg.inv(Ta[chunk]) @ Tb[chunk]
            least = np.full(chunk.size, np.inf)
            for here, there, pose in ((a, b, b_in_a), (b, a, np.linalg.inv(b_in_a))):
                if here.distance is not None:
                    least = np.minimum(least, _least_distance(here.distance, there, pose))
            out[chunk] = least
        return out


def _least_distance(distance: DistanceFunction, body: BodySurface, poses) -> np.ndarray:
    """(configurations,) the least of `distance` over the body's points, the body placed at
    `poses` (configurations, 4, 4); from `REACH` on, a lower bound of it. No point of a cell
    is nearer than the distance at the cell's centre less its radius (a distance changes no
    faster than the point moves), so only the cells that may hold a point nearer than `REACH`
    have their points measured."""
    centres = body.cell_centres @ np.swapaxes(poses[:, :3, :3], 1, 2) + poses[:, None, :3, 3]
    bound = distance(centres.reshape(-1, 3)).reshape(centres.shape[:2]) - body.cell_radii
    near = bound < REACH
    least = np.where(near, np.inf, bound).min(axis=1)
    row, cell = np.nonzero(near)
    if not row.size:
        return least
    counts = body.cell_starts[cell + 1] - body.cell_starts[cell]
    point = (np.repeat(body.cell_starts[cell] - np.cumsum(counts) + counts, counts)
             + np.arange(counts.sum()))
    owner = np.repeat(row, counts)
    rotation, local = poses[owner, :3, :3], body.points[point]
    placed = (rotation[:, :, 0] * local[:, :1] + rotation[:, :, 1] * local[:, 1:2]
              + rotation[:, :, 2] * local[:, 2:] + poses[owner, :3, 3])
    np.minimum.at(least, owner, distance(placed))
    return least


def _sphere_gap(a: BodySurface, b: BodySurface, frames, rows: slice = slice(None)):
    """(configurations,) how far apart the bodies' bounding spheres are."""
    Ta, Tb = frames[a.frame][rows], frames[b.frame][rows]
    ca = Ta[:, :3, :3] @ a.centre + Ta[:, :3, 3]
    cb = Tb[:, :3, :3] @ b.centre + Tb[:, :3, 3]
    return np.linalg.norm(ca - cb, axis=1) - a.radius - b.radius
