"""CasADi forward kinematics generated from the same DH table as the numpy one.

Rows whose axes stay parallel (alpha 0 between them) turn about one axis: within such a run
the frame is a planar one, whose angle is the sum of the rows' thetas and whose position
adds each row's offset along the angle reached so far. Built that way (a cosine and a sine
of each summed angle) rather than as a product of 4x4 matrices (products of cosines and
sines of the single angles), the link5 frame's Hessian takes 627 SX instructions instead of
1838 (every clearance constraint of the NLP goes through it), the same frames to 2e-16.
"""

from __future__ import annotations

import math

import casadi as ca

from .dh import DHRow


def chain_frames_symbolic(rows: tuple[DHRow, ...], q, stops: tuple[int, ...]) -> list:
    """World frames (4x4 CasADi expressions) after the given numbers of rows.

    `q` is a CasADi SX or MX column of joint values; the result list follows `stops`.
    """
    base = ca.DM.eye(4)  # the frame where the current run of parallel axes starts
    run = _PlanarRun()
    frames = {}
    for count, row in enumerate(rows, start=1):
        if row.alpha != 0.0:  # the axis turns: the run so far goes into the base
            base = ca.mtimes(ca.mtimes(base, run.frame()), _rot_x(row.alpha))
            run = _PlanarRun()
        theta = row.offset if row.joint is None else row.offset + row.sign * q[row.joint]
        run.add(row.a, theta, row.d)
        if count in stops:
            frames[count] = ca.mtimes(base, run.frame())
    return [frames[count] for count in stops]


class _PlanarRun:
    """TransX(a) RotZ(theta) TransZ(d), row after row, about one z axis."""

    def __init__(self):
        self.angle, self.cos, self.sin = 0.0, 1.0, 0.0
        self.x, self.y, self.z = 0.0, 0.0, 0.0

    def add(self, a: float, theta, d: float) -> None:
        if a:
            self.x, self.y = self.x + a * self.cos, self.y + a * self.sin
        if not (isinstance(theta, float) and theta == 0.0):
            self.angle = self.angle + theta
            self.cos, self.sin = ca.cos(self.angle), ca.sin(self.angle)
        self.z = self.z + d

    def frame(self):
        return ca.vertcat(ca.horzcat(self.cos, -self.sin, 0.0, self.x),
                          ca.horzcat(self.sin, self.cos, 0.0, self.y),
                          ca.horzcat(0.0, 0.0, 1.0, self.z),
                          ca.horzcat(0.0, 0.0, 0.0, 1.0))


def _rot_x(alpha: float) -> ca.DM:
    # cos(pi/2) is 6e-17 in floating point: an exact 0 (or 1) lets CasADi drop the terms
    c, s = (_exact(f(alpha)) for f in (math.cos, math.sin))
    return ca.DM([[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _exact(value: float) -> float:
    nearest = float(round(value))
    return nearest if abs(value - nearest) < 1e-12 else value


def fk_function(rows: tuple[DHRow, ...], n_joints: int) -> ca.Function:
    """A CasADi Function ``fk(q[n]) -> T_world_tool (4x4)``, expanded to SX."""
    q = ca.SX.sym("q", n_joints)
    (tool,) = chain_frames_symbolic(rows, q, (len(rows),))
    return ca.Function("fk", [q], [ca.simplify(tool)], ["q"], ["T_world_tool"])
