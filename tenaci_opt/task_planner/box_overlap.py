"""Which pairs of oriented boxes are certainly apart: the separating-axis test on the 15 axes
of two boxes, for whole arrays of pairs at once. It only decides which pairs FCL must measure;
FCL gives every distance that counts."""

from __future__ import annotations

import numpy as np

_EPS = 1e-9  # keeps near-parallel edges' cross axes from reporting a false separation


def separated(centre_a: np.ndarray, axes_a: np.ndarray, half_a: np.ndarray,
              centre_b: np.ndarray, axes_b: np.ndarray, half_b: np.ndarray) -> np.ndarray:
    """(...,) True where box a (centre (..., 3), axes as columns (..., 3, 3), half extents
    (..., 3)) and box b do not overlap: some axis separates them. Broadcasts over `...`.
    Grow one box's half extents by r to learn that the two are at least r apart."""
    rotation = np.swapaxes(axes_a, -1, -2) @ axes_b  # b's axes in a's frame
    spread = np.abs(rotation) + _EPS
    offset = np.einsum("...ji,...j->...i", axes_a, centre_b - centre_a)  # in a's frame
    apart = np.any(np.abs(offset) > half_a + np.einsum("...ij,...j->...i", spread, half_b),
                   axis=-1)
    along_b = np.einsum("...i,...ij->...j", offset, rotation)
    apart |= np.any(np.abs(along_b) > np.einsum("...i,...ij->...j", half_a, spread) + half_b,
                    axis=-1)
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            reach = (half_a[..., i1] * spread[..., i2, j] + half_a[..., i2] * spread[..., i1, j]
                     + half_b[..., j1] * spread[..., i, j2] + half_b[..., j2] * spread[..., i, j1])
            gap = np.abs(offset[..., i2] * rotation[..., i1, j]
                         - offset[..., i1] * rotation[..., i2, j])
            apart |= gap > reach
    return apart
