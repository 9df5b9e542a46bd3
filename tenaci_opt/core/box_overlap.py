"""How far two oriented boxes reach into each other, for whole arrays of pairs at once: the
separating-axis test on the 15 axes of two boxes (their 6 face normals and the 9 cross
products of their edges). The least overlap of their projections over those axes is the
depth of their penetration, exactly: the shortest move that parts two boxes is along one of
them. FCL's signed distance is not reliable there (a box resting face down on another was
reported a metre deep); it measures the pairs that are apart."""

from __future__ import annotations

import numpy as np

# The edge-pair axes (a's edge i, b's edge j) and the edges beside each, as index arrays.
_I, _J = (a.ravel() for a in np.meshgrid(np.arange(3), np.arange(3), indexing="ij"))
_I1, _I2, _J1, _J2 = (_I + 1) % 3, (_I + 2) % 3, (_J + 1) % 3, (_J + 2) % 3
_PARALLEL = 1e-6  # an edges' cross product shorter than this is no axis (a face's covers it)
# m: boxes nearer than this are touching, measured by their axes: FCL's GJK is unstable there
# (python-fcl 0.7 aborts the process on some such pairs)
TOUCHING = 1e-6


def penetration(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
                centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray) -> np.ndarray:
    """(...,) how deep box a (centre (..., 3), axes as columns (..., 3, 3), half extents
    (..., 3)) and box b overlap (m); negative where an axis parts them (by at least that
    much: a lower bound of their distance, not the distance). Broadcasts over `...`."""
    families = _overlaps(centre_a, axes_a, half_a, centre_b, axes_b, half_b)
    return np.minimum.reduce([overlap.min(axis=-1) for overlap, _ in families])


def penetration_grown(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
                      centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray,
                      grow: float) -> tuple[np.ndarray, np.ndarray]:
    """(depth, grown): `penetration` of the two boxes, and of the two with box a's half
    extents grown by `grow` (m), in one pass: each axis's overlap is linear in a's extents."""
    families = _overlaps(centre_a, axes_a, half_a, centre_b, axes_b, half_b)
    return (np.minimum.reduce([overlap.min(axis=-1) for overlap, _ in families]),
            np.minimum.reduce([(overlap + grow * rate).min(axis=-1)
                               for overlap, rate in families]))


def _overlaps(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
              centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray
              ) -> list[tuple[np.ndarray, np.ndarray | float]]:
    """Per family of axes (a's faces, b's faces, the 9 edge pairs): the two boxes'
    projections' overlap on each axis (..., k), and how fast it grows with a's half extents
    (per m of them; an edge pair that is no axis overlaps without end)."""
    rotation = np.swapaxes(axes_a, -1, -2) @ axes_b  # b's axes in a's frame
    spread = np.abs(rotation)
    offset = np.einsum("...ji,...j->...i", axes_a, centre_b - centre_a)  # in a's frame
    on_a = half_a + np.einsum("...ij,...j->...i", spread, half_b) - np.abs(offset)
    along_b = np.einsum("...i,...ij->...j", offset, rotation)
    on_b = np.einsum("...i,...ij->...j", half_a, spread) + half_b - np.abs(along_b)
    # the 9 edge-pair axes at once: a's edge i with b's edge j, the other two of each beside
    r_ij = rotation[..., _I, _J]
    length = np.sqrt(np.maximum(1.0 - r_ij ** 2, 0.0))
    s_i2j, s_i1j = spread[..., _I2, _J], spread[..., _I1, _J]
    reach = (half_a[..., _I1] * s_i2j + half_a[..., _I2] * s_i1j
             + half_b[..., _J1] * spread[..., _I, _J2] + half_b[..., _J2] * spread[..., _I, _J1])
    gap = np.abs(offset[..., _I2] * rotation[..., _I1, _J]
                 - offset[..., _I1] * rotation[..., _I2, _J])
    scale = 1.0 / np.maximum(length, _PARALLEL)
    edges = np.where(length > _PARALLEL, (reach - gap) * scale, np.inf)
    return [(on_a, 1.0), (on_b, spread.sum(axis=-2)), (edges, (s_i2j + s_i1j) * scale)]


def separated(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
              centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray) -> np.ndarray:
    """(...,) True where box a and box b do not overlap: some axis separates them. Grow one
    box's half extents by r to learn that the two are at least r apart."""
    return penetration(centre_a, axes_a, half_a, centre_b, axes_b, half_b) < 0.0
