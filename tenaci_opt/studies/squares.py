"""The report's IK demo: a 10 x 10 cm square traced in each Cartesian plane.

Each square is a closed list of corner waypoints joined by rest-to-rest task-space cubics
(the interpolator and the IK of `staging`), so the demo exercises the same path as a plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planners.staging import waypoints_to_stages
from ..plans.waypoint import Waypoint
from ..robot.arm import Arm

SIDE = 0.10

# plane name -> (centre, first in-plane axis, second in-plane axis); pitch 0 for every square.
# The centres keep every sample of each square on one IK branch inside the measured limits.
PLANES: dict[str, tuple[tuple[float, float, float], int, int]] = {
    "Y-Z": ((0.0, 0.22, 0.17), 1, 2),
    "X-Y": ((0.0, 0.22, 0.12), 0, 1),
    "X-Z": ((0.0, 0.22, 0.14), 0, 2),
}


@dataclass(frozen=True)
class TracedSquare:
    """plane: e.g. "Y-Z"; corners (5, 3) closed; q (n, 4) joint samples; tcp (n, 3) = FK(q)."""

    plane: str
    corners: np.ndarray
    q: np.ndarray
    tcp: np.ndarray


def square_corners(plane: str, side: float = SIDE) -> np.ndarray:
    """(5, 3) corners of the square in `plane`, the first repeated at the end."""
    centre, axis_a, axis_b = PLANES[plane]
    half = side / 2
    corners = []
    for da, db in ((-half, -half), (half, -half), (half, half), (-half, half), (-half, -half)):
        point = np.array(centre, dtype=float)
        point[axis_a] += da
        point[axis_b] += db
        corners.append(point)
    return np.array(corners)


def trace_square(
    arm: Arm, plane: str, edge_time: float = 1.0, period: float = 0.05
) -> TracedSquare:
    corners = square_corners(plane)
    waypoints = [
        Waypoint.at((*c, 0.0), gripper=0.0, time=edge_time, name=f"{plane} corner {i}")
        for i, c in enumerate(corners)
    ]
    stages = waypoints_to_stages(arm, waypoints, period)
    q = np.concatenate([s.q for s in stages])
    return TracedSquare(plane=plane, corners=corners, q=q, tcp=arm.fk(q)[:, :3, 3])


def trace_all_squares(arm: Arm, period: float = 0.05) -> list[TracedSquare]:
    return [trace_square(arm, plane, period=period) for plane in PLANES]
