"""The motion NLP's constraints at one knot, as small CasADi functions (SX inside).

A knot's constraints depend on its role (whether an interval follows it, whether a phase ends
there, which phases it belongs to), never on where in the motion it sits, and its clearance
constraints only on how many spheres and sphere-box pairs there are. So a few dozen small
functions serve every knot of every motion: their derivatives are built once (not once per
motion structure, as one expanded graph of a whole motion needs), and they are small enough
to compile to C quickly (`compiled`), once per machine.

Measured on a 25-knot motion: the Hessian of the Lagrangian 4x as fast as the one expanded
graph's (compiled), building a solver 0.05 s instead of 0.5. Finer pieces cost more than
they save: one function per sphere-box pair, mapped, made the Hessian 4x slower again (the
chain through the link5 frame between two functions, differentiated twice in MX).

Units: a knot's variables come in the solver's units (`UNITS`); everything else is physical.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from ...robot.arm import Arm
from ...robot.collision_bodies import LINK_FROM_DH
from .arm_floor import SOLIDS, link_floor_heights_symbolic
from .compiled import function
from .layout import CONTROL, STATE

# The solver works on decision variables divided by these (rad, rad/s, rad/s^2, rad/s^3, s):
# raw jerks in the hundreds next to durations in hundredths make IPOPT's steps badly scaled.
UNITS = {"q": 1.0, "v": 5.0, "a": 30.0, "j": 600.0, "h": 0.05}
STATE_UNITS = np.concatenate([np.full(4, UNITS["q"]), np.full(4, UNITS["v"]),
                              np.full(4, UNITS["a"]), [UNITS["h"]]])
CONTROL_UNITS = np.concatenate([np.full(4, UNITS["j"]), [UNITS["h"]]])
# What the knot functions read besides a knot's variables and its phases' anchors: the
# tightest joint's bounds (3), each joint's velocity bound (4), tolerances (xy, segment,
# stroke pitch, leg pitch: 4), the smoothness weight (1), joint limits between knots (8), a
# leg's held point in link5 (3, `leg_point`), its lean per metre (1), its pitch's turn at
# the stop and per metre (2).
GLOBALS = 26


@dataclass(frozen=True)
class PhaseAtKnot:
    kind: str  # "free", "retreat", "approach" or "segment"
    first: bool  # the knot is the phase's first
    last: bool  # ... or its last
    # the path held halfway to the next knot too: where a pen is carried (its tip inks the
    # paper on its strokes and on the last and first half millimetre of its legs)
    halfway: bool = True


@dataclass(frozen=True, eq=False)
class KnotFunction:
    """A CasADi function and the bounds of the constraints it returns."""

    function: ca.Function
    lbg: np.ndarray
    ubg: np.ndarray


def tcp_expr(arm: Arm, q):
    (frame,) = arm.link_frames_symbolic(q)[-1:]
    return ca.vertcat(frame[0, 3], frame[1, 3], frame[2, 3], -(q[1] + q[2] + q[3]))


def link5_expr(arm: Arm, q):
    index, fixed = LINK_FROM_DH["link5"]
    return ca.mtimes(arm.link_frames_symbolic(q)[index], ca.DM(fixed))


def held_expr(arm: Arm, q, point):
    """The pose (x, y, z, pitch) of a point (3) given in the link5 frame."""
    frame = link5_expr(arm, q)
    return ca.vertcat(ca.mtimes(frame[:3, :3], point) + frame[:3, 3], -(q[1] + q[2] + q[3]))


def box_distance_expr(p, centre, half, yaw):
    """Signed distance (1, n) from points p (3, n) to oriented boxes (centres and half extents
    (3, n), yaw about z (n,)), column by column; smooth outside."""
    c, s = ca.reshape(ca.cos(yaw), 1, -1), ca.reshape(ca.sin(yaw), 1, -1)
    d = p - centre
    local = ca.vertcat(c * d[0, :] + s * d[1, :], -s * d[0, :] + c * d[1, :], d[2, :])
    excess = ca.fabs(local) - half
    outside = ca.sqrt(ca.sum1(ca.fmax(excess, 0) ** 2) + 1e-10)
    inside = ca.fmin(ca.fmax(ca.fmax(excess[0, :], excess[1, :]), excess[2, :]), 0)
    return outside + inside


class _Constraints:
    """Constraint expressions with their bounds, in the order added."""

    def __init__(self):
        self.exprs, self.lower, self.upper = [], [], []

    def add(self, expr, low, high):
        self.exprs.append(expr)
        self.lower += [low] * expr.numel()
        self.upper += [high] * expr.numel()

    def within(self, expr, tol):
        """|expr| <= tol, for a tolerance that is a parameter (bounds must be numbers)."""
        self.add(expr - tol, -ca.inf, 0)
        self.add(-expr - tol, -ca.inf, 0)

    def function(self, name: str, inputs: list, before: list, after: list,
                 variables: int = 1) -> KnotFunction:
        """A function of `inputs` (the first `variables` of them differentiated) returning
        `before`, the constraints, then `after`."""
        constraints = ca.vertcat(*self.exprs) if self.exprs else ca.SX(0, 1)
        return KnotFunction(function(name, inputs, [*before, constraints, *after], variables),
                            np.array(self.lower, float), np.array(self.upper, float))


@cache
def dynamics_function(interval: bool, same_phase: bool, phase_ends: bool,
                      limited: bool = True) -> KnotFunction:
    """(z, globals) -> (the next state in solver units, constraints, q halfway through the
    interval, cost); z is the knot's state, and its interval's control if one follows (else
    the next state and q halfway are empty and the cost is 0). `limited`: the joint limits
    are held between the knots too (`between_knots` says where a motion needs them)."""
    size = STATE + (CONTROL if interval else 0)
    z = ca.SX.sym("z", size)
    globals_ = ca.SX.sym("globals", GLOBALS)
    physical = z * ca.DM(np.concatenate([STATE_UNITS, CONTROL_UNITS])[:size])
    q, v, a, s_prev = physical[0:4], physical[4:8], physical[8:12], physical[12]
    jerk_max, v_max, weight, q_limits = globals_[2], globals_[3:7], globals_[11], globals_[12:20]
    out = _Constraints()

    def velocity_with_bulge(h):
        """|v| at the knot plus the bulge of an interval of duration h touching it."""
        bulge = jerk_max * h ** 2 / 8
        out.add(v + bulge - v_max, -ca.inf, 0)
        out.add(-v + bulge - v_max, -ca.inf, 0)

    after, halfway, cost = ca.SX(0, 1), ca.SX(0, 1), ca.SX(0)
    if interval:
        j, h = physical[13:17], physical[17]
        after = ca.vertcat(q + v * h + a * h**2 / 2 + j * h**3 / 6, v + a * h + j * h**2 / 2,
                           a + j * h, h) / ca.DM(STATE_UNITS)
        if same_phase:
            out.add(h - s_prev, 0, 0)  # one duration per phase
        # The interval's cubic lies within the hull of its Bezier control points: the knots
        # (bounded as variables) and these two, so bounding them holds the joint limits
        # everywhere between knots, not only at samples of it
        controls = (q + v * h / 3, q + 2 * v * h / 3 + a * h**2 / 6) if limited else ()
        for control in controls:
            out.add(control - q_limits[4:], -ca.inf, 0)
            out.add(q_limits[:4] - control, -ca.inf, 0)
        halfway = q + v * h / 2 + a * h**2 / 8 + j * h**3 / 48
        velocity_with_bulge(h)
        cost = h + weight * ca.sumsqr(j) * h / jerk_max**2
    if phase_ends:
        velocity_with_bulge(s_prev)  # the interval before ends here, in its phase
    name = "dynamics_" + "".join(str(int(f)) for f in (interval, same_phase, phase_ends,
                                                        limited))
    return out.function(name, [z, globals_], [after], [halfway, cost])


@cache
def path_function(arm: Arm, phase: PhaseAtKnot) -> KnotFunction | None:
    """(q, q halfway through the interval after, the phase's anchors (8: start and end pose),
    globals) -> the phase's path constraints at the knot; None for a free phase."""
    q, halfway = ca.SX.sym("q", 4), ca.SX.sym("halfway", 4)
    anchors, globals_ = ca.SX.sym("anchors", 8), ca.SX.sym("globals", GLOBALS)
    start, end, tolerance = anchors[:4], anchors[4:], globals_[7:11]
    out = _Constraints()
    vertical = phase.kind in ("retreat", "approach")
    def pose_at(joints):
        return held_expr(arm, joints, globals_[20:23]) if vertical else tcp_expr(arm, joints)

    pose = pose_at(q)
    poses = [pose]
    # halfway through the interval too, with a pen, which inks where its leg strays between
    # knots; a gripper's legs have room to spare, and the rows cost solve time (RESULTS.md)
    if phase.halfway and phase.kind != "free" and not phase.last:
        poses.append(pose_at(halfway))
    for at in poses:
        _path(out, phase.kind, at, start, end, tolerance, globals_[23], globals_[24:26])
    if vertical:
        # never below the stop the leg leaves or reaches, at its knots, or a place would push
        # the cube into what is below it; not halfway too, where fatrop hung (RESULTS.md)
        stop = start if phase.kind == "retreat" else end
        if not (phase.first if phase.kind == "retreat" else phase.last):  # not the stop itself
            out.add(pose[2] - stop[2], 0, ca.inf)
    if phase.kind == "retreat" and phase.last:  # the leg ends at its height above its stop
        out.add(pose[2] - end[2], 0, ca.inf)
    elif phase.kind == "approach" and phase.first:  # the approach starts at its height
        out.add(pose[2] - start[2], 0, ca.inf)
    if not out.exprs:
        return None
    name = f"path_{phase.kind}{int(phase.first)}{int(phase.last)}{int(phase.halfway)}"
    return out.function(name, [q, halfway, anchors, globals_], [], [], variables=2)


def _path(out: _Constraints, kind: str, pose, start, end, tolerance, lean, turn) -> None:
    """The path constraints of a phase of `kind` at a pose (x, y, z, pitch): the TCP's on a
    stroke, the held point's on a leg, whose tolerance widens by `lean` per metre above its
    stop, and its pitch's by turn[1] from turn[0]."""
    if kind in ("retreat", "approach"):
        # the held point up from (down to) the stop inside a narrow square pyramid about
        # its vertical (a round cone, in the offset's norm, made fatrop stall; an octagonal
        # one, as wide, planned the same), the pitch near the stop's
        stop = start if kind == "retreat" else end
        out.within(pose[0:2] - start[0:2], tolerance[0] + lean * (pose[2] - stop[2]))
        out.within(pose[3] - stop[3], tolerance[3])
        out.within(pose[3] - stop[3], turn[0] + turn[1] * (pose[2] - stop[2]))
    elif kind == "segment":
        along = end[0:3] - start[0:3]
        length = ca.sqrt(ca.sumsqr(along) + 1e-12)
        u = along / length
        rel = pose[0:3] - start[0:3]
        s = ca.dot(rel, u)
        # in units of the tolerance: squared metres are far below IPOPT's violation
        # tolerance, which would let the pen wander
        out.add(ca.sumsqr(rel - s * u) / tolerance[1] ** 2 - 1, -ca.inf, 0)
        out.add(s / tolerance[1] + 1, 0, ca.inf)
        out.add((s - length) / tolerance[1] - 1, -ca.inf, 0)
        out.within(pose[3] - start[3], tolerance[2])


# Spheres (or sphere-box pairs) per clearance function, called once per block, so a few
# compiled functions serve any count. Each call computes the link5 frame again: passing it
# between functions slowed the Hessian. Why 16: RESULTS.md
BLOCK = 16


@cache
def links_function(arm: Arm, count: int) -> ca.Function:
    """(q, which solids (count, solids): a row of the identity each, their floor reliefs
    (count,), margin) -> the chosen solids' heights above the floor (of the upper arm's and
    forearm's, `arm_floor.SOLIDS`), less the margin (must be >= 0). Only the solids that come
    near the floor get a row (`proxies.solid_relief`): the solver's work grows with its rows."""
    q, chosen = ca.SX.sym("q", 4), ca.SX.sym("chosen", count, len(SOLIDS))
    relief, margin = ca.SX.sym("relief", count), ca.SX.sym("margin")
    heights = ca.mtimes(chosen, link_floor_heights_symbolic(arm, q))
    return function(f"links{count}", [q, chosen, relief, margin], [heights - margin + relief])


@cache
def spheres_function(arm: Arm, count: int) -> ca.Function:
    """(q, `count` sphere centres (3, count) in the link5 frame, radii, floor reliefs, margin)
    -> each sphere's height above the floor, less the margin (must be >= 0)."""
    q, centres = ca.SX.sym("q", 4), ca.SX.sym("centres", 3, count)
    radii, relief, margin = ca.SX.sym("radii", count), ca.SX.sym("relief", count), \
        ca.SX.sym("margin")
    frame = link5_expr(arm, q)
    heights = ca.mtimes(frame[2, :3], centres).T + frame[2, 3]
    return function(f"spheres{count}", [q, centres, radii, relief, margin],
                    [heights - radii - margin + relief])


@cache
def pairs_function(arm: Arm, count: int) -> ca.Function:
    """(q, `count` sphere centres (3, count) in the link5 frame and radii, their boxes'
    centres and half extents (3, count) and yaws, reliefs, margin) -> each sphere's clearance
    to its box, less the margin (must be >= 0)."""
    q, centres, radii = ca.SX.sym("q", 4), ca.SX.sym("centres", 3, count), \
        ca.SX.sym("radii", count)
    box_c, box_h, yaw = ca.SX.sym("box_c", 3, count), ca.SX.sym("box_h", 3, count), \
        ca.SX.sym("yaw", count)
    relief, margin = ca.SX.sym("relief", count), ca.SX.sym("margin")
    frame = link5_expr(arm, q)
    world = ca.mtimes(frame[:3, :3], centres) + ca.repmat(frame[:3, 3], 1, count)
    distance = box_distance_expr(world, box_c, box_h, yaw).T
    return function(f"pairs{count}", [q, centres, radii, box_c, box_h, yaw, relief, margin],
                    [distance - radii - margin + relief])
