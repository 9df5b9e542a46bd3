"""Nearest points on line segments: where a point is closest to a stroke or a path."""

from __future__ import annotations

import numpy as np


def nearest_on_segments(starts: np.ndarray, ends: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, d) the nearest point to each of points (n, d) on any of the segments from starts
    (k, d) to ends (k, d)."""
    along = ends - starts
    length2 = np.maximum((along**2).sum(axis=1), 1e-18)
    s = np.clip(((points[:, None, :] - starts[None]) * along[None]).sum(axis=2) / length2,
                0.0, 1.0)
    nearest = starts[None] + s[..., None] * along[None]
    k = np.argmin(((points[:, None, :] - nearest) ** 2).sum(axis=2), axis=1)
    return nearest[np.arange(len(points)), k]
