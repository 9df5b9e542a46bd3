"""Drawing strokes: polylines and arcs on the sheet, as pen-tip points."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Line:
    """A polyline through points (n, 2) (world x, y), n >= 2."""

    points: tuple[tuple[float, float], ...]

    @property
    def start(self) -> np.ndarray:
        return np.array(self.points[0])


@dataclass(frozen=True)
class Arc:
    """An arc from `start` about `center` through `angle` degrees (positive: counter-clockwise
    seen from above), at constant radius."""

    start: tuple[float, float]
    center: tuple[float, float]
    angle: float

    @property
    def radius(self) -> float:
        return math.dist(self.start, self.center)

    def points(self, step: float) -> np.ndarray:
        """(n, 2) points every `step` rad along the arc, the start and the exact end included."""
        total = math.radians(self.angle)
        theta0 = math.atan2(self.start[1] - self.center[1], self.start[0] - self.center[0])
        count = int(math.floor(abs(total) / step + 1e-9))
        angles = theta0 + np.sign(total) * step * np.arange(count + 1)
        if abs(count * step - abs(total)) > 1e-9:
            angles = np.append(angles, theta0 + total)
        return np.column_stack([self.center[0] + self.radius * np.cos(angles),
                                self.center[1] + self.radius * np.sin(angles)])


Stroke = Line | Arc


def stroke_start(stroke: Stroke) -> np.ndarray:
    return stroke.start if isinstance(stroke, Line) else np.array(stroke.start)


def stroke_points(stroke: Stroke, arc_step: float) -> np.ndarray:
    return np.array(stroke.points) if isinstance(stroke, Line) else stroke.points(arc_step)
