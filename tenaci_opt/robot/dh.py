"""The modified (Craig) Denavit-Hartenberg table of the OpenMANIPULATOR-X, in servo angles.

One table drives the numpy FK, the CasADi FK, the IK's link lengths and the collision frames,
so they can never disagree. Each row is ``alpha_{i-1}, a_{i-1}, d_i, theta_i`` with
``theta_i = offset + sign * q[joint]`` (or just ``offset`` for a fixed row).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# The upper arm is offset: 0.128 m up, then 0.024 m forward, to joint 3.
BETA = math.pi / 2 - math.atan(0.024 / 0.128)


@dataclass(frozen=True)
class DHRow:
    """One modified-DH transform: RotX(alpha) * TransX(a) * RotZ(theta) * TransZ(d)."""

    alpha: float
    a: float
    d: float
    offset: float = 0.0
    joint: int | None = None  # index into q (0-based), None for a fixed row
    sign: float = 1.0

    def entries(self, cos_theta, sin_theta) -> list[list]:
        """The 4x4 matrix as nested lists; entries may be floats, numpy arrays or CasADi SX."""
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        c, s = cos_theta, sin_theta
        return [
            [c, -s, 0.0, self.a],
            [s * ca, c * ca, -sa, -sa * self.d],
            [s * sa, c * sa, ca, ca * self.d],
            [0.0, 0.0, 0.0, 1.0],
        ]


# docs/robot.md's table. The report's Table 1 uses DH angles (the negated servo angles of joints
# 2-4); the signs here make the chain take servo angles directly.
OPENMANIPULATOR_X_DH: tuple[DHRow, ...] = (
    DHRow(0.0, 0.0, 0.0, offset=math.pi / 2, joint=0, sign=1.0),
    DHRow(0.0, 0.0, 0.077),
    DHRow(math.pi / 2, 0.0, 0.0),
    DHRow(0.0, 0.0, 0.0, offset=BETA, joint=1, sign=-1.0),
    DHRow(0.0, 0.130, 0.0, offset=-BETA, joint=2, sign=-1.0),
    DHRow(0.0, 0.124, 0.0, offset=0.0, joint=3, sign=-1.0),
    DHRow(0.0, 0.126, 0.0),
)

# Frames reported by Arm.link_frames: the name and the number of DH rows applied to reach it.
LINK_FRAMES: tuple[tuple[str, int], ...] = (
    ("joint1", 1),
    ("joint2", 4),
    ("joint3", 5),
    ("joint4", 6),
    ("tcp", 7),
)


@dataclass(frozen=True)
class PlanarGeometry:
    """What the analytic IK needs, read off the DH table.

    The shoulder (joint 2) is `shoulder_height` above the world origin; in the vertical plane
    of the arm the upper arm has length `upper` at angle `beta - q2`, the forearm `forearm`,
    and the TCP is `tool` beyond joint 4 along the pitch direction.
    """

    shoulder_height: float
    upper: float
    forearm: float
    tool: float
    beta: float

    @classmethod
    def from_dh(cls, rows: tuple[DHRow, ...]) -> PlanarGeometry:
        return cls(
            shoulder_height=rows[1].d,
            upper=rows[4].a,
            forearm=rows[5].a,
            tool=rows[6].a,
            beta=rows[3].offset,
        )
