"""The motion NLP: piecewise-constant jerk between knots, one interval duration per phase.

Decision variables (`layout`, in stage order): joint position, velocity and acceleration at
every knot, the jerk and duration of every interval (equal within a phase). Integrating
constant jerk exactly keeps the acceleration piecewise linear, so |a| and |j| bounded at the
knots hold everywhere; velocity is piecewise quadratic and bulges at most j_max h^2 / 8
above its knot values, which the velocity constraint includes. Positions are kept 0.02 rad
inside the limits for the same reason (a_max h^2 / 8 with h <= H_MAX).

Everything that changes between motions (end configurations, phase anchors, spheres, boxes,
masks and reliefs, limits, margin) is a parameter, so one solver serves every motion of one
structure (phase kinds and interval counts, sphere and box counts): built once, called many
times.

The stages are kept apart (every constraint involves one knot and the interval after it, and
the dynamics link one stage to the next), so fatrop's Riccati-based linear algebra applies;
IPOPT solves the same NLP when asked, or when fatrop fails.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import casadi as ca
import numpy as np

from ..arm import Arm
from ..robot_geometry import LINK_FROM_DH
from .arm_floor import SOLIDS, link_floor_heights_symbolic
from .layout import STATE, Layout

H_MIN, H_MAX = 0.002, 0.08
# A drawing point a few millimetres from the next, pinned within the tolerance, may need a
# long interval to start or stop there smoothly (0.08 s would force the pen to surge and
# brake); the joints hardly move along such a short segment, so no position bulge to fear.
H_MAX_SEGMENT = 0.25


def interval_bound(kind: str) -> float:
    return H_MAX_SEGMENT if kind == "segment" else H_MAX
# The solver works on decision variables divided by these (rad, rad/s, rad/s^2, rad/s^3, s):
# raw jerks in the hundreds next to durations in hundredths make IPOPT's steps badly scaled.
UNITS = {"q": 1.0, "v": 5.0, "a": 30.0, "j": 600.0, "h": 0.05}
POSITION_INSET = 0.02  # rad kept free at the joint limits for the bulge between knots
MIDPOINT_INSET = 0.001  # rad, the same halfway between knots (the cubic peaks off halfway)
IPOPT_PRINT_LEVEL = 0  # 5 to watch the iterations
MAX_ITERATIONS = 300  # a motion that needs more falls back (measured: most need < 150)
# strokes in a narrow corridor (0.1 mm, the drawing trade-off's tightest) take IPOPT up to a
# few hundred iterations from the seed, then again from the free solve's point (measured: 700,
# 700 and 210 on the demo-day pattern at pace 0.3)
STROKE_MAX_ITERATIONS = 700
SOLVER_OPTIONS = {"expand": True, "print_time": False}
IPOPT_OPTIONS = {"print_level": IPOPT_PRINT_LEVEL, "max_iter": MAX_ITERATIONS, "tol": 1e-6,
                 "acceptable_tol": 1e-4, "acceptable_iter": 5, "sb": "yes"}
FATROP_OPTIONS = {"print_level": 0, "max_iter": MAX_ITERATIONS, "tol": 1e-6}
Solver = Literal["fatrop", "ipopt"]


@dataclass(frozen=True)
class Structure:
    """What fixes the NLP's shape."""

    phases: tuple[tuple[str, int], ...]  # (kind, intervals)
    spheres: int
    pairs: int  # sphere-box pairs with a clearance constraint (the near ones)

    @property
    def intervals(self) -> int:
        return sum(n for _, n in self.phases)

    @property
    def knots(self) -> int:
        return self.intervals + 1


@dataclass(frozen=True, eq=False)
class MotionNLP:
    structure: Structure
    solver: ca.Function
    layout: Layout
    x_unit: np.ndarray  # physical x = x_unit * solver x
    lbg: np.ndarray
    ubg: np.ndarray
    max_iterations: int


def _tcp_expr(arm: Arm, q):
    (frame,) = arm.link_frames_symbolic(q)[-1:]
    return ca.vertcat(frame[0, 3], frame[1, 3], frame[2, 3], -(q[1] + q[2] + q[3]))


def _link5_expr(arm: Arm, q):
    index, fixed = LINK_FROM_DH["link5"]
    return ca.mtimes(arm.link_frames_symbolic(q)[index], ca.DM(fixed))


def _box_distance(p, centre, half, yaw):
    """Signed distance (1, n) from points p (3, n) to oriented boxes (centres and half extents
    (3, n), yaw about z (n,)), column by column; smooth outside."""
    c, s = ca.reshape(ca.cos(yaw), 1, -1), ca.reshape(ca.sin(yaw), 1, -1)
    d = p - centre
    local = ca.vertcat(c * d[0, :] + s * d[1, :], -s * d[0, :] + c * d[1, :], d[2, :])
    excess = ca.fabs(local) - half
    outside = ca.sqrt(ca.sum1(ca.fmax(excess, 0) ** 2) + 1e-10)
    inside = ca.fmin(ca.fmax(ca.fmax(excess[0, :], excess[1, :]), excess[2, :]), 0)
    return outside + inside


def _units(layout: Layout) -> np.ndarray:
    unit = np.empty(layout.size)
    for name in ("q", "v", "a", "j", "h"):
        unit[getattr(layout, name)] = UNITS[name]
    unit[layout.s] = UNITS["h"]
    return unit


@lru_cache(maxsize=64)
def build_nlp(arm: Arm, structure: Structure, solver: Solver = "fatrop") -> MotionNLP:
    n_knots, n_int, n_phase = structure.knots, structure.intervals, len(structure.phases)
    S, P = structure.spheres, structure.pairs
    layout = Layout(n_int)
    x_unit = _units(layout)
    x_solver = ca.SX.sym("x", layout.size)
    x = x_solver * ca.DM(x_unit)

    def column(index):  # physical quantities at the layout's indices
        return ca.vertcat(*[x[int(i)] for i in np.atleast_1d(index)])

    Q = [column(layout.q[:, k]) for k in range(n_knots)]
    V = [column(layout.v[:, k]) for k in range(n_knots)]
    A = [column(layout.a[:, k]) for k in range(n_knots)]
    s_prev = [x[int(i)] for i in layout.s]
    J = [column(layout.j[:, k]) for k in range(n_int)]
    H = [x[int(i)] for i in layout.h]

    anchors = ca.SX.sym("anchors", 8, n_phase)  # start pose, end pose per phase
    centres = ca.SX.sym("centres", 3, S)
    radii = ca.SX.sym("radii", S)
    # one slot per sphere-box pair: the sphere (link5 frame) and the box (world)
    pair_centre = ca.SX.sym("pair_centre", 3, P)
    pair_radius = ca.SX.sym("pair_radius", P)
    box_c = ca.SX.sym("box_c", 3, P)
    box_h = ca.SX.sym("box_h", 3, P)
    box_yaw = ca.SX.sym("box_yaw", P)
    relief = ca.SX.sym("relief", n_knots, P)  # m of the margin a pair is let off at a knot
    floor_relief = ca.SX.sym("floor_relief", n_knots, S)  # m of the floor margin let off
    link_relief = ca.SX.sym("link_relief", n_knots, len(SOLIDS))  # the same for the links
    limits = ca.SX.sym("limits", 3)  # velocity, acceleration, jerk (the tightest joint's)
    v_max = ca.SX.sym("v_max", 4)
    margin = ca.SX.sym("margin")
    tolerance = ca.SX.sym("tolerance", 4)  # vertical xy, segment distance, stroke pitch,
    # vertical-leg pitch
    weight = ca.SX.sym("weight")
    q_limits = ca.SX.sym("q_limits", 8)  # lower, upper joint limits
    p = ca.vertcat(ca.vec(anchors), ca.vec(centres), radii, ca.vec(pair_centre), pair_radius,
                   ca.vec(box_c), ca.vec(box_h), box_yaw, ca.vec(relief), ca.vec(floor_relief),
                   ca.vec(link_relief), limits, v_max, margin, tolerance, weight, q_limits)

    g, lbg, ubg = [], [], []

    def add(expr, low, high):
        g.append(expr)
        n = expr.numel()
        lbg.extend([low] * n if np.isscalar(low) else list(low))
        ubg.extend([high] * n if np.isscalar(high) else list(high))

    def within(expr, tol):
        """|expr| <= tol, for a tolerance that is a parameter (bounds must be numbers)."""
        add(expr - tol, -ca.inf, 0)
        add(-expr - tol, -ca.inf, 0)

    q_sym = ca.SX.sym("q", 4)
    tcp_fun = ca.Function("tcp", [q_sym], [_tcp_expr(arm, q_sym)])
    link5_fun = ca.Function("link5", [q_sym], [_link5_expr(arm, q_sym)])
    links_low = ca.Function("links_low", [q_sym], [link_floor_heights_symbolic(arm, q_sym)])
    phase_of_interval = [i for i, (_, n) in enumerate(structure.phases) for _ in range(n)]
    phase_start = np.concatenate([[0], np.cumsum([n for _, n in structure.phases])])
    jerk_max = limits[2]

    def inside(k, fraction):  # q part-way through interval k, from the exact cubic
        tau = H[k] * fraction
        return Q[k] + V[k] * tau + A[k] * tau**2 / 2 + J[k] * tau**3 / 6

    def velocity_with_bulge(k, h):
        """|v| at knot k plus the bulge of an interval of duration h touching it."""
        bulge = jerk_max * h ** 2 / 8
        add(V[k] + bulge - v_max, -ca.inf, 0)
        add(-V[k] + bulge - v_max, -ca.inf, 0)

    def path(k):
        """The path constraints of every phase knot k belongs to (a phase's two end knots
        belong to it), and, on a stroke, halfway through interval k."""
        for index, (kind, n) in enumerate(structure.phases):
            first, last = phase_start[index], phase_start[index] + n
            if not first <= k <= last:
                continue
            start, end = anchors[:4, index], anchors[4:, index]
            points = [Q[k]] + ([inside(k, 0.5)] if kind == "segment" and k < last else [])
            for q_point in points:
                pose = tcp_fun(q_point)
                if kind in ("retreat", "approach"):
                    # straight up from (down to) the stop: its x, y and pitch all the way
                    within(pose[0:2] - start[0:2], tolerance[0])
                    stop = start if kind == "retreat" else end
                    within(pose[3] - stop[3], tolerance[3])
                elif kind == "segment":
                    along = end[0:3] - start[0:3]
                    length = ca.sqrt(ca.sumsqr(along) + 1e-12)
                    u = along / length
                    rel = pose[0:3] - start[0:3]
                    s = ca.dot(rel, u)
                    # in units of the tolerance: squared metres are far below IPOPT's
                    # violation tolerance, which would let the pen wander
                    add(ca.sumsqr(rel - s * u) / tolerance[1] ** 2 - 1, -ca.inf, 0)
                    add(s / tolerance[1] + 1, 0, ca.inf)
                    add((s - length) / tolerance[1] - 1, -ca.inf, 0)
                    within(pose[3] - start[3], tolerance[2])
            if kind == "retreat" and k == last:  # the leg ends at its height above its stop
                add(tcp_fun(Q[k])[2] - end[2], 0, ca.inf)
            elif kind == "approach" and k == first:  # the approach starts at its height
                add(tcp_fun(Q[k])[2] - start[2], 0, ca.inf)

    def clearance(k):
        """Every sphere and the upper arm's and forearm's solids to the floor, and the near
        sphere-box pairs, at knot k."""
        add(links_low(Q[k]) - margin + link_relief[k, :].T, 0, ca.inf)
        frame = link5_fun(Q[k])
        world = ca.mtimes(frame[:3, :3], centres) + ca.repmat(frame[:3, 3], 1, S)
        add(world[2, :].T - radii - margin + floor_relief[k, :].T, 0, ca.inf)
        pair_world = ca.mtimes(frame[:3, :3], pair_centre) + ca.repmat(frame[:3, 3], 1, P)
        d = _box_distance(pair_world, box_c, box_h, box_yaw).T
        add(d - pair_radius - margin + relief[k, :].T, 0, ca.inf)

    unit_state = np.concatenate([np.full(4, UNITS["q"]), np.full(4, UNITS["v"]),
                                 np.full(4, UNITS["a"]), [UNITS["h"]]])
    cost = 0
    for k in range(n_knots):
        if k < n_int:
            h = H[k]
            # the dynamics first (fatrop's stage order), in solver units: the next state
            # enters with the identity
            after = ca.vertcat(Q[k] + V[k] * h + A[k] * h**2 / 2 + J[k] * h**3 / 6,
                               V[k] + A[k] * h + J[k] * h**2 / 2, A[k] + J[k] * h, h)
            next_state = x_solver[int(layout.q[0, k + 1]):int(layout.q[0, k + 1]) + STATE]
            add(next_state - after / ca.DM(unit_state), 0, 0)
            if k > 0 and phase_of_interval[k] == phase_of_interval[k - 1]:
                add(h - s_prev[k], 0, 0)  # one duration per phase
            # halfway through, within the limits themselves: the knots keep the inset, but
            # not where a stop is nearer a limit than that, and then the cubic can bulge
            halfway = inside(k, 0.5)
            add(halfway - q_limits[4:], -ca.inf, 0)
            add(q_limits[:4] - halfway, -ca.inf, 0)
            velocity_with_bulge(k, h)
            cost += h + weight * ca.sumsqr(J[k]) * h / jerk_max**2
        if k > 0 and (k == n_int or phase_of_interval[k] != phase_of_interval[k - 1]):
            velocity_with_bulge(k, s_prev[k])  # the interval before ends here, in its phase
        path(k)
        clearance(k)

    # common subexpressions (the same FK serves a knot's clearance and path constraints)
    # merged: about a sixth off every evaluation
    nlp = {"x": x_solver, "p": p, "f": ca.cse(cost), "g": ca.cse(ca.vertcat(*g))}
    lbg, ubg = np.array(lbg, float), np.array(ubg, float)
    own = dict(FATROP_OPTIONS if solver == "fatrop" else IPOPT_OPTIONS)
    if any(kind == "segment" for kind, _ in structure.phases):
        own["max_iter"] = STROKE_MAX_ITERATIONS
    options = {**SOLVER_OPTIONS, solver: own}
    if solver == "fatrop":
        options |= {"structure_detection": "auto", "equality": [bool(e) for e in lbg == ubg]}
    return MotionNLP(structure, ca.nlpsol("motion", solver, nlp, options), layout, x_unit,
                     lbg, ubg, int(own["max_iter"]))
