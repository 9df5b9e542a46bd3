"""Cubic interpolation in time: rest-to-rest cubics and cubic splines through knots.

Built on scipy's CubicSpline (which solves the tridiagonal system), with the two end
conditions the project uses: ``natural`` (zero second derivative, as the reference) and
``clamped`` (zero end velocity).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline

from ..core.errors import InvalidInputError
from ..core.validation import finite_array, positive_float

SplineEnds = Literal["natural", "clamped"]
_ENDS = ("natural", "clamped")


def sample_times(duration: float, period: float) -> np.ndarray:
    """t = 0, period, 2*period, ... <= duration (the reference's sampling; the end is included
    only when duration is a multiple of period, to rounding)."""
    period = positive_float(period, "period")
    if not np.isfinite(duration) or duration < 0:
        raise InvalidInputError(f"duration must be a finite number >= 0, got {duration!r}")
    count = int(np.floor(duration / period + 1e-9)) + 1
    return np.arange(count) * period


def on_grid(start: float, duration: float, period: float) -> np.ndarray:
    """The times in (0, duration), from a stage's start, that fall on the plan's period grid
    (multiples of `period` from the plan's start, the stage starting `start` s into it), but
    for those within a microsecond of either end (the ends are set-points of their own)."""
    period = positive_float(period, "period")
    first = np.ceil(start / period - 1e-9) * period - start  # the first grid time, >= 0
    times = np.arange(first, duration, period)
    return times[(times > 1e-6) & (times < duration - 1e-6)]


def spline(knot_times, knot_values, ends: SplineEnds = "natural") -> CubicSpline:
    """A cubic spline per column of knot_values (k, d) through times (k,), k >= 2.

    ``natural``: zero acceleration at both ends (the reference; velocity jumps there).
    ``clamped``: zero velocity at both ends. With two knots, clamped is the rest-to-rest cubic.
    """
    if ends not in _ENDS:
        raise InvalidInputError(f"unknown spline ends {ends!r}; allowed: {list(_ENDS)}")
    times = finite_array(knot_times, "knot_times")
    values = finite_array(knot_values, "knot_values")
    if times.ndim != 1 or times.size < 2 or np.any(np.diff(times) <= 0):
        raise InvalidInputError("knot_times must be at least 2 strictly increasing times")
    if values.shape[0] != times.size:
        raise InvalidInputError(
            f"knot_values must have {times.size} rows (one per knot), got shape {values.shape}"
        )
    return CubicSpline(times, values, axis=0, bc_type=ends)


def rest_to_rest_cubic(start, end, duration: float) -> CubicSpline:
    """The cubic from `start` to `end` (d,) in `duration` s, at rest at both ends."""
    duration = positive_float(duration, "duration")
    return spline(
        [0.0, duration],
        np.stack([finite_array(start, "start"), finite_array(end, "end")]),
        "clamped",
    )


def evenly_timed_spline(knot_values, duration: float, ends: SplineEnds) -> CubicSpline:
    """A spline through knots spaced evenly in time over `duration` (the reference's groups)."""
    values = finite_array(knot_values, "knot_values")
    duration = positive_float(duration, "duration")
    return spline(np.linspace(0.0, duration, values.shape[0]), values, ends)
