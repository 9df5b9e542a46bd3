"""Whether a motion needs its joint limits held between the knots, not only at them.

The NLP bounds each knot's joint positions as variables; holding the limits between knots
too takes 16 rows a knot (each interval's two inner Bezier control points, `knot_functions`),
a tenth of the solver's work on a typical motion. Most motions never come near a limit, so a
motion gets those rows only if its seed comes near one, or if its answer without them leaves
the limits between two knots (it is then solved again with them, from that answer).
"""

from __future__ import annotations

import numpy as np


def near_limits(q: np.ndarray, h: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                a_max: np.ndarray) -> bool:
    """Whether a joint path (knots (n, 4), intervals h (n - 1,)) comes so near its limits that
    some cubic within the acceleration bound a_max could leave them between two of its knots:
    such a cubic strays from the chord between its knots by at most h^2 / 8 times its largest
    |acceleration|, and the chord stays between the knots."""
    bulge = (h[:, None] ** 2 / 8) * a_max[None]
    low = np.minimum(q[:-1], q[1:]) - bulge
    high = np.maximum(q[:-1], q[1:]) + bulge
    return bool((low < lower).any() or (high > upper).any())


def cubics_leave_limits(q: np.ndarray, v: np.ndarray, a: np.ndarray, jerk: np.ndarray,
                        h: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether the piecewise-cubic joint path (knot states (n, 4), jerks (n - 1, 4),
    intervals h (n - 1,)) passes a limit anywhere: at its knots, or at a turning point
    between them (where the velocity v + a t + j t^2 / 2 is zero)."""
    q0, v0, a0 = q[:-1], v[:-1], a[:-1]
    span = np.broadcast_to(h[:, None], q0.shape)
    # the velocity's roots; a quadratic whose jerk is (nearly) zero has the one of its line
    disc = a0**2 - 2 * jerk * v0
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        curved = np.abs(jerk) > 1e-12
        candidates = [np.where(curved, (-a0 + root) / jerk, -v0 / a0),
                      np.where(curved, (-a0 - root) / jerk, np.nan)]
    extremes = [q]
    for t in candidates:
        inside = np.isfinite(t) & (t > 0) & (t < span) & ((disc >= 0) | ~curved)
        t = np.where(inside, t, 0.0)  # t = 0 is the knot itself
        extremes.append(q0 + v0 * t + a0 * t**2 / 2 + jerk * t**3 / 6)
    values = np.concatenate(extremes)
    return bool((values < lower).any() or (values > upper).any())
