"""The motion NLP: piecewise-constant jerk between knots, one interval duration per phase.

Decision variables (`layout`, in stage order): joint position, velocity and acceleration at
every knot, the jerk and duration of every interval (equal within a phase). Integrating
constant jerk exactly keeps the acceleration piecewise linear, so |a| and |j| bounded at the
knots hold everywhere; velocity is piecewise quadratic and bulges at most j_max h^2 / 8
above its knot values, which the velocity constraint includes. Each interval's cubic lies
within the hull of its four Bezier control points (the two knots and two more, linear in
the knot's state and bilinear in the duration), which keep the joint limits.

Everything that changes between motions (end configurations, phase anchors, spheres, boxes,
masks and reliefs, limits, margin) is a parameter, so one solver serves every motion of one
structure (phase kinds and interval counts, sphere and box counts): built once, called many
times. The NLP itself is a graph of calls to small per-knot functions (`knot_functions`,
compiled to C where a compiler is at hand), so a new structure costs little to build.

The stages are kept apart (every constraint involves one knot and the interval after it, and
the dynamics link one stage to the next), so fatrop's Riccati-based linear algebra applies;
IPOPT solves the same NLP when asked, or when fatrop fails.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import casadi as ca
import numpy as np

from ...robot.arm import Arm
from . import compiled
from .arm_floor import SOLIDS
from .knot_functions import (
    BLOCK,
    GLOBALS,
    UNITS,
    PhaseAtKnot,
    dynamics_function,
    links_function,
    pairs_function,
    path_function,
    spheres_function,
)
from .layout import CONTROL, STATE, STRIDE, Layout

H_MIN, H_MAX = 0.002, 0.08
# A drawing point a few millimetres from the next, pinned within the tolerance, may need a
# long interval to start or stop there smoothly (0.08 s would force the pen to surge and
# brake); the joints hardly move along such a short segment, so no position bulge to fear.
H_MAX_SEGMENT = 0.25


def interval_bound(kind: str) -> float:
    return H_MAX_SEGMENT if kind == "segment" else H_MAX


# rad kept free at the joint limits, at the knots and between them (the dynamics function
# holds each interval's Bezier control points): the verification's spline through the 10 ms
# set-points may stray a little past the cubics it samples
POSITION_INSET = 0.001
IPOPT_PRINT_LEVEL = 0  # 5 to watch the iterations
MAX_ITERATIONS = 300  # a motion that needs more falls back (measured: most need < 150)
# strokes in a narrow corridor (0.1 mm, the drawing trade-off's tightest; IPOPT's alone) take
# IPOPT up to a few hundred iterations from the seed, then again from the free solve's point
# (measured: 700, 700 and 210 on the demo-day pattern at pace 0.3)
STROKE_MAX_ITERATIONS = 700
SOLVER_OPTIONS = {"print_time": False}
IPOPT_OPTIONS = {"print_level": IPOPT_PRINT_LEVEL, "max_iter": MAX_ITERATIONS, "tol": 1e-6,
                 "acceptable_tol": 1e-4, "acceptable_iter": 5, "sb": "yes"}
# fatrop stops at 1e-5 (its scaled optimality error): against 1e-6, 6% fewer iterations on 100
# generated layouts (seeds 1 and 2), the same plans to 0.05 ms a layout, none falling back
FATROP_OPTIONS = {"print_level": 0, "max_iter": MAX_ITERATIONS, "tol": 1e-5}
Solver = Literal["fatrop", "ipopt"]


@dataclass(frozen=True)
class Structure:
    """What fixes the NLP's shape."""

    phases: tuple[tuple[str, int], ...]  # (kind, intervals)
    spheres: int  # spheres with a floor constraint (`proxies.floor_rows`)
    pairs: int  # sphere-box pairs with a clearance constraint (the near ones)
    solids: int  # the links' solids with a floor constraint (the ones near the floor)
    limited: bool  # joint limits held between the knots, not only at them
    halfway: bool  # paths held halfway between knots too (`PhaseAtKnot.halfway`)

    @property
    def intervals(self) -> int:
        return sum(n for _, n in self.phases)

    @property
    def knots(self) -> int:
        return self.intervals + 1

    @property
    def phase_starts(self) -> np.ndarray:
        """(phases + 1,) the knot each phase starts at, and the last knot."""
        return np.concatenate([[0], np.cumsum([n for _, n in self.phases])])


@dataclass(frozen=True)
class KnotRole:
    """What decides a knot's constraints (which knot functions it calls)."""

    interval: bool  # an interval follows (every knot but the motion's last)
    same_phase: bool  # that interval is in the same phase as the one before (equal durations)
    phase_ends: bool  # the interval before ends a phase here (or the motion)
    phases: tuple[PhaseAtKnot, ...]  # the phases the knot belongs to (one, or two at a seam)
    indices: tuple[int, ...]  # ... and their places in the motion (for their anchors)


@dataclass(frozen=True, eq=False)
class MotionNLP:
    structure: Structure
    solver: ca.Function
    layout: Layout
    x_unit: np.ndarray  # physical x = x_unit * solver x
    lbg: np.ndarray
    ubg: np.ndarray
    max_iterations: int
    # one solve at a time: the solver's statistics (status, iterations) are its last call's
    in_use: threading.Lock = field(default_factory=threading.Lock)


def _units(layout: Layout) -> np.ndarray:
    unit = np.empty(layout.size)
    for name in ("q", "v", "a", "j", "h"):
        unit[getattr(layout, name)] = UNITS[name]
    unit[layout.s] = UNITS["h"]
    return unit


# one thread builds at a time: two building at once could compile the same knot function
# twice, the second writing over the library the first has loaded
_BUILDING = threading.Lock()


@lru_cache(maxsize=64)
def build_nlp(arm: Arm, structure: Structure, solver: Solver = "fatrop") -> MotionNLP:
    with _BUILDING:
        return _build_nlp(arm, structure, solver)


def _build_nlp(arm: Arm, structure: Structure, solver: Solver) -> MotionNLP:
    n_knots, n_int, n_phase = structure.knots, structure.intervals, len(structure.phases)
    S, P, L = structure.spheres, structure.pairs, structure.solids
    layout = Layout(n_int)
    x = ca.MX.sym("x", layout.size)  # in the solver's units

    anchors = ca.MX.sym("anchors", 8, n_phase)  # start pose, end pose per phase
    centres = ca.MX.sym("centres", 3, S)
    radii = ca.MX.sym("radii", S)
    # one slot per sphere-box pair: the sphere (link5 frame) and the box (world)
    pair_centre = ca.MX.sym("pair_centre", 3, P)
    pair_radius = ca.MX.sym("pair_radius", P)
    box_c = ca.MX.sym("box_c", 3, P)
    box_h = ca.MX.sym("box_h", 3, P)
    box_yaw = ca.MX.sym("box_yaw", P)
    # per knot (a column each, so that a knot's is one contiguous slice): m of the margin a
    # pair is let off, of the floor margin a sphere is, and the same for the links
    relief = ca.MX.sym("relief", P, n_knots)
    floor_relief = ca.MX.sym("floor_relief", S, n_knots)
    # the links' solids with a floor constraint: a row of the identity each, and their reliefs
    chosen = ca.MX.sym("chosen", L, len(SOLIDS))
    link_relief = ca.MX.sym("link_relief", L, n_knots)
    margin = ca.MX.sym("margin")
    globals_ = ca.MX.sym("globals", GLOBALS)  # see `knot_functions.GLOBALS`
    p = ca.vertcat(ca.vec(anchors), ca.vec(centres), radii, ca.vec(pair_centre), pair_radius,
                   ca.vec(box_c), ca.vec(box_h), box_yaw, ca.vec(relief), ca.vec(floor_relief),
                   ca.vec(chosen), ca.vec(link_relief), margin, globals_)
    # the clearance functions, and their knot-independent arguments, block by block (MX
    # makes a node of every slice: taken once, not at every knot)
    links = links_function(arm, L) if L else None
    sphere_blocks = [(block, (spheres_function(arm, block.stop - block.start),
                              centres[:, block], radii[block])) for block in _blocks(S)]
    pair_blocks = [(block, (pairs_function(arm, block.stop - block.start), pair_centre[:, block],
                            pair_radius[block], box_c[:, block], box_h[:, block],
                            box_yaw[block])) for block in _blocks(P)]
    g: list[Any] = []
    lbg: list[np.ndarray] = []
    ubg: list[np.ndarray] = []
    cost: Any = 0

    def add(expr, low, high):
        g.append(expr)
        lbg.append(np.broadcast_to(low, expr.shape[0]))
        ubg.append(np.broadcast_to(high, expr.shape[0]))

    for k in range(n_knots):
        role = knot_role(structure, k)
        start = STRIDE * k
        z = x[start:start + STATE + (CONTROL if role.interval else 0)]
        q = z[:4]
        dynamics = dynamics_function(role.interval, role.same_phase, role.phase_ends,
                                     structure.limited)
        after, constraints, halfway, knot_cost = dynamics.function(z, globals_)
        if role.interval:
            # the dynamics first (fatrop's stage order): the next state enters with the identity
            add(x[start + STRIDE:start + STRIDE + STATE] - after, 0.0, 0.0)
        else:
            halfway = q  # no interval after the last knot: nothing halfway to constrain
        add(constraints, dynamics.lbg, dynamics.ubg)
        cost += knot_cost
        for index, phase in zip(role.indices, role.phases, strict=True):
            path = path_function(arm, phase)
            if path is not None:
                constraints = path.function(q, halfway, anchors[:, index], globals_)
                add(constraints, path.lbg, path.ubg)
        # the upper arm's and forearm's solids and the spheres near the floor to the floor,
        # and the near sphere-box pairs to their boxes
        if links is not None:
            add(links(q, chosen, link_relief[:, k], margin), 0.0, np.inf)
        for block, (spheres, *sphere_data) in sphere_blocks:
            add(spheres(q, *sphere_data, floor_relief[block, k], margin), 0.0, np.inf)
        for block, (pairs, *pair_data) in pair_blocks:
            add(pairs(q, *pair_data, relief[block, k], margin), 0.0, np.inf)

    nlp = {"x": x, "p": p, "f": cost, "g": ca.vertcat(*g)}
    lower, upper = np.concatenate(lbg), np.concatenate(ubg)
    own: dict[str, Any] = dict(FATROP_OPTIONS if solver == "fatrop" else IPOPT_OPTIONS)
    if solver == "ipopt" and any(kind == "segment" for kind, _ in structure.phases):
        own["max_iter"] = STROKE_MAX_ITERATIONS
    # without compiled functions, an expanded graph evaluates faster than calls to the
    # interpreted ones, and builds more slowly (`compiled.expands`)
    options: dict[str, Any] = {**SOLVER_OPTIONS, "expand": compiled.expands(),
                               solver: own}
    if solver == "fatrop":
        options |= {"structure_detection": "auto",
                    "equality": [bool(e) for e in np.equal(lower, upper)]}
    with compiled.compiling():  # the solver compiles the knot functions' derivatives it needs
        built = ca.nlpsol("motion", solver, nlp, options)
    return MotionNLP(structure, built, layout, _units(layout), lower, upper,
                     int(own["max_iter"]))


def _blocks(count: int) -> list[slice]:
    return [slice(first, min(first + BLOCK, count)) for first in range(0, count, BLOCK)]


def knot_role(structure: Structure, k: int) -> KnotRole:
    """What decides knot k's constraints; a phase's two end knots belong to it."""
    starts = structure.phase_starts
    phase_of_interval = np.repeat(np.arange(len(structure.phases)), np.diff(starts))
    n_int = structure.intervals
    interval = k < n_int
    same_phase = interval and k > 0 and phase_of_interval[k] == phase_of_interval[k - 1]
    phase_ends = k > 0 and (k == n_int or phase_of_interval[k] != phase_of_interval[k - 1])
    indices = tuple(i for i in range(len(structure.phases)) if starts[i] <= k <= starts[i + 1])
    phases = tuple(PhaseAtKnot(structure.phases[i][0], bool(k == starts[i]),
                               bool(k == starts[i + 1]), structure.halfway) for i in indices)
    return KnotRole(interval, bool(same_phase), bool(phase_ends), phases, indices)
