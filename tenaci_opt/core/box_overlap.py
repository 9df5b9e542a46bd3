"""How far two oriented boxes reach into each other, for whole arrays of pairs at once: the
separating-axis test on the 15 axes of two boxes (their 6 face normals and the 9 cross
products of their edges). The least overlap of their projections over those axes is the
depth of their penetration, exactly: the shortest move that parts two boxes is along one of
them. FCL's signed distance is not reliable there (a box resting face down on another was
reported a metre deep); it measures the pairs that are apart."""

from __future__ import annotations

import numpy as np

_PARALLEL = 1e-6  # an edges' cross product shorter than this is no axis (a face's covers it)
# m: boxes nearer than this are touching, measured by their axes: FCL's GJK is unstable there
# (python-fcl 0.7 aborts the process on some such pairs)
TOUCHING = 1e-6


def penetration(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
                centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray) -> np.ndarray:
    """(...,) how deep box a (centre (..., 3), axes as columns (..., 3, 3), half extents
    (..., 3)) and box b overlap (m); negative where an axis parts them (by at least that
    much: a lower bound of their distance, not the distance). Broadcasts over `...`."""
    return penetration_grown(centre_a, axes_a, half_a, centre_b, axes_b, half_b, 0.0)[0]


def penetration_grown(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
                      centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray,
                      grow: float) -> tuple[np.ndarray, np.ndarray]:
    """(depth, grown): `penetration` of the two boxes, and of the two with box a's half
    extents grown by `grow` (m), in one pass: each axis's overlap is linear in a's extents."""
    rotation = np.swapaxes(axes_a, -1, -2) @ axes_b  # b's axes in a's frame
    spread = np.abs(rotation)
    offset = np.einsum("...ji,...j->...i", axes_a, centre_b - centre_a)  # in a's frame
    on_a = half_a + np.einsum("...ij,...j->...i", spread, half_b) - np.abs(offset)
    depth, grown = np.min(on_a, axis=-1), np.min(on_a + grow, axis=-1)
    along_b = np.einsum("...i,...ij->...j", offset, rotation)
    on_b = np.einsum("...i,...ij->...j", half_a, spread) + half_b - np.abs(along_b)
    depth = np.minimum(depth, np.min(on_b, axis=-1))
    grown = np.minimum(grown, np.min(on_b + grow * spread.sum(axis=-2), axis=-1))
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            length = np.sqrt(np.maximum(1.0 - rotation[..., i, j] ** 2, 0.0))
            reach_a = half_a[..., i1] * spread[..., i2, j] + half_a[..., i2] * spread[..., i1, j]
            reach = (reach_a + half_b[..., j1] * spread[..., i, j2]
                     + half_b[..., j2] * spread[..., i, j1])
            gap = np.abs(offset[..., i2] * rotation[..., i1, j]
                         - offset[..., i1] * rotation[..., i2, j])
            axis = length > _PARALLEL
            scale = 1.0 / np.maximum(length, _PARALLEL)
            overlap = (reach - gap) * scale
            depth = np.where(axis, np.minimum(depth, overlap), depth)
            extra = grow * (spread[..., i2, j] + spread[..., i1, j]) * scale
            grown = np.where(axis, np.minimum(grown, overlap + extra), grown)
    return depth, grown


def separated(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
              centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray) -> np.ndarray:
    """(...,) True where box a and box b do not overlap: some axis separates them. Grow one
    box's half extents by r to learn that the two are at least r apart."""
    return penetration(centre_a, axes_a, half_a, centre_b, axes_b, half_b) < 0.0
