"""How high the vertical legs at a grasp or release need to go: until the gripper (and what it
carries) is above everything around the site by the clearance, and no higher (the design
notes: the legs cost real time, make them only as long as the holder walls need)."""

from __future__ import annotations

import numpy as np


def leg_height(centres: np.ndarray, radii: np.ndarray, objects, clearance: float,
               lowest: float, highest: float) -> float:
    """Rise (m) after which every sphere (centres (n, 3) and radii (n,) at the stop) is
    `clearance` above the top of every object under it, kept within [lowest, highest]."""
    needed = lowest
    for obj in objects:
        lo, hi = obj.aabb()
        reach = radii + clearance
        over = np.all((centres[:, :2] >= lo[:2] - reach[:, None])
                      & (centres[:, :2] <= hi[:2] + reach[:, None]), axis=1)
        if over.any():
            bottoms = centres[over, 2] - radii[over]
            needed = max(needed, float(np.max(hi[2] + clearance - bottoms)))
    return min(needed, highest)
