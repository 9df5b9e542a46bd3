"""CasADi forward kinematics generated from the same DH table as the numpy one."""

from __future__ import annotations

import casadi as ca

from .dh import DHRow


def chain_frames_symbolic(rows: tuple[DHRow, ...], q, stops: tuple[int, ...]) -> list:
    """World frames (4x4 CasADi expressions) after the given numbers of rows.

    `q` is a CasADi SX or MX column of joint values; the result list follows `stops`.
    """
    current = ca.DM.eye(4)
    frames = {}
    for count, row in enumerate(rows, start=1):
        theta = row.offset if row.joint is None else row.offset + row.sign * q[row.joint]
        entries = row.entries(ca.cos(theta), ca.sin(theta))
        current = ca.mtimes(current, ca.vertcat(*[ca.horzcat(*line) for line in entries]))
        frames[count] = current
    return [frames[count] for count in stops]


def fk_function(rows: tuple[DHRow, ...], n_joints: int) -> ca.Function:
    """A CasADi Function ``fk(q[n]) -> T_world_tool (4x4)``, expanded to SX."""
    q = ca.SX.sym("q", n_joints)
    (tool,) = chain_frames_symbolic(rows, q, (len(rows),))
    return ca.Function("fk", [q], [ca.simplify(tool)], ["q"], ["T_world_tool"])
