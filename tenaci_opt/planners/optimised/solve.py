"""One motion through its NLP: parameters, bounds, warm start, solve, and sampling."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import cache
from typing import Literal

import numpy as np

from ...core.errors import InvalidInputError
from ...robot.arm import Arm
from ...robot.limits import JointLimits
from ...world.self_collision import elbow_fold_limit
from .arm_floor import SOLIDS
from .between_knots import cubics_leave_limits, near_limits
from .layout import Layout
from .leg_point import leg_anchors, leg_point
from .motions import Motion, Phase
from .proxies import (
    RELIEVED,
    Boxes,
    Pairs,
    Spheres,
    floor_rows,
    gripper_spheres,
    near_pairs,
)
from .seed import seed_derivatives
from .transcription import (
    H_MIN,
    POSITION_INSET,
    Solver,
    Structure,
    build_nlp,
    interval_bound,
)

# Largest violation of a constraint (in the solver's units: m, rad, tolerances) a solution
# may keep: IPOPT's own default acceptance is 1e-4.
CONSTRAINT_VIOLATION = 1e-5
FOLD_SPAN = 0.2  # rad of shoulder motion beyond the seed's that the elbow's bound allows for
USUAL_TOLERANCE_XY = 0.0005  # m a vertical leg or a stroke may stray, unless asked otherwise


VELOCITY_SHARE = 0.9  # of the Arm's velocity bound that plans use: the servos' headroom


@dataclass(frozen=True)
class OptimiserSettings:
    margin: float = 0.005  # clearance FCL must find, m
    cushion: float = 0.0005  # the spheres keep margin + cushion, so rounding cannot fail it
    tolerance_xy: float = USUAL_TOLERANCE_XY  # vertical legs and strokes, m
    # m off the vertical a pen's legs may stray: the pen inks its last half millimetre down
    # and its first up, so on the stroke only if straight above its stop (the drawing
    # trade-off asks for 10 um; 3-enjoy then takes 7.07 s instead of 6.82)
    pen_leg_tolerance: float = USUAL_TOLERANCE_XY
    tolerance_pitch: float = 0.002  # rad, on strokes (the pen tip moves 78 mm x the error)
    vertical_pitch: float = 0.3  # rad the pitch may change along a vertical leg
    # ... and near its stop at most this, and this much more per metre risen: turning more,
    # the cube's far corner and the finger tips (40 mm from the TCP) would dip below the stop
    # or swing into a holder's walls
    vertical_pitch_at_stop: float = 0.0125
    vertical_pitch_per_m: float = 2.5
    # m a gripper's leg may lean out of the vertical per metre risen, beyond tolerance_xy, so
    # the arm turns on its way up; within the holder's 2 mm play as the cube rises past its walls
    leg_lean: float = 0.02
    # m of straight vertical retreat and approach at a grasp or release: as much as the site
    # needs (`legs`), within these
    min_rise: float = 0.005
    rise: float = 0.03
    # m a pen goes straight up off the paper and down onto it, clear of the ink (a tip within
    # 0.5 mm of the paper marks it)
    pen_leg: float = 0.002
    # m/s the pen's tip may rise or fall on those legs; None: as fast as the joints allow. The
    # servos lag by tens of ms, each joint its own, so a pen landing fast marks a tail off its
    # stroke as the joints catch up (the drawing trade-off sets it)
    pen_leg_speed: float | None = None
    # ... and on the legs off it, where set (None: `pen_leg_speed`). As the tip leaves the
    # paper, the arm springs back from the drag it carried; a fast lift takes the tip out of
    # the ink before the spring-back marks it (the drawing trade-off sets it too)
    pen_lift_speed: float | None = None
    smoothness: float = 0.01  # weight of the integrated squared (normalised) jerk
    free_intervals: int = 16
    vertical_intervals: int = 4
    rounds: int = 3  # solve, check with FCL, grow the spheres, solve again
    box_reach: float = 0.08  # boxes farther than this from the seed's spheres are left out
    # Sphere-box pairs farther apart along the path get no constraint, nor solids higher above
    # the floor: an FCL round adds them where the path comes nearer. Why 2 and 3 cm: RESULTS.md
    pair_reach: float = 0.02
    floor_reach: float = 0.03
    sample_period: float = 0.01  # s between set-points: the executor's period (ROBOTIS: 10 ms)
    # Drawing strokes as if in slow motion by this factor: velocity x k, acceleration x k^2,
    # jerk x k^3 (the same paths, slower); `drawing_tradeoff` lowers it until the servos,
    # as modelled, draw within a tracking bound.
    drawing_pace: float = 1.0
    # And single strokes at their own pace, by the name of the drawing point each ends on
    # (`drawing_tradeoff` slows down the strokes the servos, as modelled, draw worst).
    stroke_paces: tuple[tuple[str, float], ...] = ()
    # fatrop exploits the stages (a Riccati recursion); a motion it fails is solved again
    # with IPOPT, strokes go to IPOPT (`_solvers`), and `solver="ipopt"` uses IPOPT alone
    solver: Solver = "fatrop"
    # Kept in hand below the Arm's acceleration bound: the verification's cubic-spline
    # resample of jerk-limited set-points reads up to ~2% high (measured).
    acceleration_headroom: float = 0.97
    # A tenth of the velocity bound is left to the servos: a slow unit on a low supply, under
    # load, tops out near 4 rad/s, and at the full bound it falls behind (benchmarks/RESULTS.md,
    # "Velocity headroom"). The resample also reads a peak up to ~1e-5 of it high.
    velocity_headroom: float = VELOCITY_SHARE * 0.999
    # And below the jerk bound: the resample's acceleration rings with the jerk's switches
    # (3-enjoy's peak: 0.984 of the bound at 0.95, 0.998 at 0.99; measured).
    jerk_headroom: float = 0.95
    # What the headrooms leave, each motion but a stroke takes back by a uniform retiming
    # (`squeeze`). The jerk keeps 1%: ruckig meets each cycle's state only with some to spare.
    squeeze_shares: tuple[float, float, float] = (VELOCITY_SHARE * 0.999, 0.999, 0.99)
    # motions solved at once, each in a thread: CasADi lets go of Python while a solver runs
    threads: int = 2

    def __post_init__(self):
        for name, speed in (("leg", self.pen_leg_speed), ("lift", self.pen_lift_speed)):
            if speed is not None and not (isinstance(speed, (int, float)) and speed > 0):
                raise InvalidInputError(f"pen {name} speed {speed!r} m/s: allowed a number > 0,"
                                        " or None for the joints' own bounds")

    def inking_speed(self, kind: str) -> float | None:
        """m/s a pen's leg of `kind` ("retreat": off the paper, "approach": onto it) is held
        to; None: not held."""
        if kind == "retreat" and self.pen_lift_speed is not None:
            return self.pen_lift_speed
        return self.pen_leg_speed

    @property
    def holds_inking_legs(self) -> bool:
        return self.pen_leg_speed is not None or self.pen_lift_speed is not None


def for_stroke(settings: OptimiserSettings, name: str) -> OptimiserSettings:
    """The settings for the stroke that ends on the drawing point `name`."""
    pace = dict(settings.stroke_paces).get(name)
    return settings if pace is None else replace(settings, drawing_pace=pace)


def straight_legs(settings: OptimiserSettings) -> OptimiserSettings:
    """The settings for a motion to or from a tight stop: its legs neither lean nor turn, so
    the gripper and a carried cube keep to what the task planner checked."""
    return replace(settings, leg_lean=0.0, vertical_pitch_at_stop=0.0, vertical_pitch_per_m=0.0)


def kept_bounds(limits: JointLimits, settings: OptimiserSettings):
    """(velocity, acceleration, jerk) per joint, each within its headroom: what the NLP keeps."""
    return (np.array(limits.velocity) * settings.velocity_headroom,
            np.array(limits.acceleration) * settings.acceleration_headroom,
            np.array(limits.jerk) * settings.jerk_headroom)


def paced(limits: JointLimits, pace: float) -> JointLimits:
    """The limits of the same motions played `pace` times as fast (pace <= 1: slower)."""
    if not 0 < pace <= 1:
        raise InvalidInputError(f"drawing pace {pace!r}: allowed 0 < pace <= 1")
    return replace(limits, velocity=tuple(np.array(limits.velocity) * pace),
                   acceleration=tuple(np.array(limits.acceleration) * pace**2),
                   jerk=tuple(np.array(limits.jerk) * pace**3))


@dataclass(frozen=True)
class MotionSolution:
    success: bool
    status: str
    knots_q: np.ndarray  # (knots, 4)
    knots_v: np.ndarray
    knots_a: np.ndarray
    jerk: np.ndarray  # (intervals, 4)
    h: np.ndarray  # (intervals,)
    solve_seconds: float
    x: np.ndarray
    solver: str  # the one whose answer this is (or the last one tried)
    iterations: tuple[tuple[str, int], ...] = ()  # each solver tried, in turn, and its count

    @property
    def duration(self) -> float:
        return float(self.h.sum())

    def retimed(self, scale: float) -> MotionSolution:
        """The same path with every duration multiplied by `scale` (velocity / scale,
        acceleration / scale^2, jerk / scale^3)."""
        return replace(self, knots_v=self.knots_v / scale, knots_a=self.knots_a / scale**2,
                       jerk=self.jerk / scale**3, h=self.h * scale)

    def sample(self, times: np.ndarray) -> np.ndarray:
        """q at times (n,) in [0, duration], exactly (cubic within each interval)."""
        starts = np.concatenate([[0.0], np.cumsum(self.h)[:-1]])
        k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, len(self.h) - 1)
        tau = (times - starts[k])[:, None]
        q = (self.knots_q[k] + self.knots_v[k] * tau + self.knots_a[k] * tau**2 / 2
             + self.jerk[k] * tau**3 / 6)
        # the stop itself, not the last cubic's end (the dynamics hold to ~1e-8 rad): a
        # gripper touching the board there can read as deep in it to FCL at 1e-8 off
        q[times >= self.duration] = self.knots_q[-1]
        return q


@dataclass
class SolveEffort:
    """What one motion's solves cost, over every round and retry: seconds, and iterations by
    solver."""

    seconds: float = 0.0
    iterations: dict[str, int] = field(default_factory=dict)

    def add(self, solution: MotionSolution) -> MotionSolution:
        self.seconds += solution.solve_seconds
        for name, count in solution.iterations:
            self.iterations[name] = self.iterations.get(name, 0) + count
        return solution


def _longest_interval(phase: Phase, settings: OptimiserSettings) -> float:
    """A slower stroke may take proportionally longer per interval, and a pen's leg held to
    `pen_leg_speed` (or `pen_lift_speed`) as long as it needs to cover its height from rest to
    rest at that speed."""
    speed = settings.inking_speed(phase.kind) if phase.inks else None
    if speed is not None:
        return max(H_MIN, 2 * _leg_time(phase, speed) / phase.intervals)
    return interval_bound(phase.kind) / (settings.drawing_pace if phase.kind == "segment"
                                         else 1.0)


def structure_of(motion: Motion, floor_rows: np.ndarray, pairs: Pairs,
                 solid_rows: np.ndarray, limited: bool, pen: bool) -> Structure:
    return Structure(tuple((p.kind, p.intervals) for p in motion.phases),
                     len(floor_rows), len(pairs.sphere), len(solid_rows), limited, pen)


def _elbow_bound(upper: float, seed_q: np.ndarray, ends: np.ndarray) -> float:
    """The elbow's upper bound for a motion: no further than the forearm clears the shoulder
    over the shoulder angles near the seed's, unless the seed or a stop is folded further
    (a bound the seed breaks leaves the solver no feasible start)."""
    reach = np.concatenate([seed_q[:, 1], ends[:, 1]])
    shoulder = np.linspace(reach.min() - FOLD_SPAN, reach.max() + FOLD_SPAN, 32)
    folded = max(seed_q[:, 2].max(), ends[:, 2].max())
    return float(max(min(upper, elbow_fold_limit(shoulder).min()), folded))


LEG_STEP = 0.001  # m: the rise over which a leg's joint rates are measured
LEG_RATE_FLOOR = 0.1  # of the fastest joint's: the others may still correct the tip's drift


def _leg_time(phase: Phase, speed: float) -> float:
    """s a pen's leg takes at `speed` m/s throughout."""
    return abs(float(phase.end_pose[2] - phase.start_pose[2])) / speed


def _inking_leg_caps(arm: Arm, motion: Motion, q_start, q_end,
                     settings: OptimiserSettings) -> tuple[np.ndarray, np.ndarray]:
    """(4, knots) rad/s and rad/s^2 each joint may turn and accelerate at each knot: on a pen's
    leg onto or off the paper (`Phase.inks`) held to a speed (`inking_speed`), in proportion
    to the rates that move the TCP straight up or down at that speed at the leg's stop;
    elsewhere no cap (inf).

    The acceleration reaches `speed` in the leg's time at that speed (`_leg_time`). Between
    two knots an interval of at most twice that time over the leg's intervals
    (`_longest_interval`) then adds at most 1 / intervals of the speed, which the knots' cap
    leaves free, so the TCP keeps to `speed` along the whole leg."""
    velocity = np.full((4, motion.intervals + 1), np.inf)
    acceleration = velocity.copy()
    knot = 0
    for phase in motion.phases:
        speed = settings.inking_speed(phase.kind)
        if phase.inks and phase.kind in ("retreat", "approach") and speed is not None:
            stop, q_stop = ((phase.start_pose, q_start) if phase.kind == "retreat"
                            else (phase.end_pose, q_end))
            above = arm.ik_one(stop + [0.0, 0.0, LEG_STEP, 0.0], q_seed=q_stop)
            per_metre = np.abs(above - q_stop) / LEG_STEP
            rate = np.maximum(per_metre, LEG_RATE_FLOOR * per_metre.max()) * speed
            span = slice(knot, knot + phase.intervals + 1)
            velocity[:, span] = (rate * (1 - 1 / phase.intervals))[:, None]
            acceleration[:, span] = (rate / _leg_time(phase, speed))[:, None]
        knot += phase.intervals
    return velocity, acceleration


def solve_motion(arm: Arm, limits: JointLimits, motion: Motion, q_start, q_end,
                 seed_q: np.ndarray, seed_h: np.ndarray, seed_v, seed_a, seed_j,
                 spheres: Spheres, boxes: Boxes, pairs: Pairs, floor_relief: np.ndarray,
                 link_relief: np.ndarray,
                 settings: OptimiserSettings, warm: np.ndarray | None = None) -> MotionSolution:
    rows, row_relief = floor_rows(floor_relief)
    solid_rows, solid_row_relief = floor_rows(link_relief)
    layout = Layout(motion.intervals)
    n_knots, n_int = layout.knots, layout.intervals
    # Inside the limits by the inset, unless a stop itself is closer to them (the reference's
    # orientation search leaves stops right at a limit).
    ends = np.stack([q_start, q_end])
    lower = np.minimum(np.array(limits.lower) + POSITION_INSET, ends.min(axis=0))
    upper = np.maximum(np.array(limits.upper) - POSITION_INSET, ends.max(axis=0))
    upper[2] = _elbow_bound(upper[2], seed_q, ends)
    v_max, a_max, j_max = kept_bounds(limits, settings)
    q_lo = np.tile(lower[:, None], (1, n_knots))
    q_hi = np.tile(upper[:, None], (1, n_knots))
    q_lo[:, 0] = q_hi[:, 0] = q_start
    q_lo[:, -1] = q_hi[:, -1] = q_end
    v_lo, v_hi = np.tile(-v_max[:, None], (1, n_knots)), np.tile(v_max[:, None], (1, n_knots))
    a_lo, a_hi = np.tile(-a_max[:, None], (1, n_knots)), np.tile(a_max[:, None], (1, n_knots))
    if settings.holds_inking_legs:
        v_cap, a_cap = _inking_leg_caps(arm, motion, q_start, q_end, settings)
        v_lo, v_hi = np.maximum(v_lo, -v_cap), np.minimum(v_hi, v_cap)
        a_lo, a_hi = np.maximum(a_lo, -a_cap), np.minimum(a_hi, a_cap)
    for bound in (v_lo, v_hi, a_lo, a_hi):  # at rest at both ends
        bound[:, [0, n_knots - 1]] = 0.0
    j_lo, j_hi = np.tile(-j_max[:, None], (1, n_int)), np.tile(j_max[:, None], (1, n_int))
    h_hi = np.concatenate([np.full(p.intervals, _longest_interval(p, settings))
                           for p in motion.phases])
    # s, the previous interval's duration, follows from the dynamics; the first has no
    # interval before it, and is held where it cannot matter
    s_lo, s_hi = np.full(n_knots, -np.inf), np.full(n_knots, np.inf)
    s_lo[0] = s_hi[0] = H_MIN
    lbx = layout.pack(q_lo, v_lo, a_lo, j_lo, np.full(n_int, H_MIN), s_lo)
    ubx = layout.pack(q_hi, v_hi, a_hi, j_hi, h_hi, s_hi)
    if warm is None:
        # s is the interval before's duration as the solver will see it: within its bounds
        h0 = np.clip(seed_h, H_MIN, h_hi)
        x0 = layout.pack(seed_q.T, seed_v.T, seed_a.T, seed_j.T, h0,
                         np.concatenate([[H_MIN], h0]))
    else:
        x0 = warm
    x0 = np.clip(x0, lbx, ubx)
    order: Literal["F"] = "F"  # CasADi vec() stacks columns
    point = leg_point(spheres)
    anchors = leg_anchors(arm, motion, q_start, q_end, point)
    p = np.concatenate([
        anchors.ravel(order), spheres.centres[rows].T.ravel(order), spheres.radii[rows],
        spheres.centres[pairs.sphere].T.ravel(order), spheres.radii[pairs.sphere],
        boxes.centres[pairs.box].T.ravel(order), boxes.halves[pairs.box].T.ravel(order),
        boxes.yaws[pairs.box], pairs.relief.T.ravel(order), row_relief.T.ravel(order),
        np.eye(len(SOLIDS))[solid_rows].ravel(order), solid_row_relief.T.ravel(order),
        [settings.margin + settings.cushion],
        [v_max.min(), a_max.min(), j_max.min()], v_max,
        [_leg_tolerance(spheres, settings), settings.tolerance_xy, settings.tolerance_pitch,
         settings.vertical_pitch],
        [settings.smoothness],
        lower, upper, point,
        [_leg_lean(spheres, settings)],
        [settings.vertical_pitch_at_stop, settings.vertical_pitch_per_m]])

    # the joint limits between the knots only for a motion that starts near them, or whose
    # answer leaves them (`between_knots`)
    Q, _, _, _, h = layout.unpack(x0)
    limited = near_limits(Q.T, h, lower, upper, a_max)
    pen = bool(spheres.pen_tip.any())
    seconds, iterations = 0.0, list[tuple[str, int]]()
    while True:
        structure = structure_of(motion, rows, pairs, solid_rows, limited, pen)
        x, name, status, success, spent = _solve(arm, structure, x0, p, lbx, ubx,
                                                 _solvers(motion, settings), iterations)
        seconds += spent
        Q, V, A, J, h = layout.unpack(x)
        if limited or not success or not cubics_leave_limits(Q.T, V.T, A.T, J.T, h, lower,
                                                             upper):
            break
        limited, x0 = True, np.clip(x, lbx, ubx)  # again, from there, with the limits' rows
    return MotionSolution(success, status, Q.T, V.T, A.T, J.T, h, seconds, x, name,
                          tuple(iterations))


def _solve(arm: Arm, structure: Structure, x0: np.ndarray, p: np.ndarray, lbx: np.ndarray,
           ubx: np.ndarray, solvers: tuple[Solver, ...], iterations: list):
    """The NLP of `structure` from x0 (physical), each solver in turn until one succeeds:
    (x, the last solver's name, its status, success, seconds solving); each solver's
    iteration count is appended to `iterations`."""
    seconds = 0.0
    for name in solvers:
        nlp = build_nlp(arm, structure, name)
        unit = nlp.x_unit
        # not inside `compiled.compiling()`, which one thread at a time may hold: a solver
        # compiles all it needs when it is built (measured: no compiler run inside a solve,
        # planning three tasks with nothing compiled before)
        with nlp.in_use:
            started = time.perf_counter()
            result = nlp.solver(x0=x0 / unit, p=p, lbx=lbx / unit, ubx=ubx / unit,
                                lbg=nlp.lbg, ubg=nlp.ubg)
            seconds += time.perf_counter() - started
            x = np.array(result["x"]).ravel() * unit
            status, success = _outcome(nlp, result, x, lbx, ubx)
            iterations.append((name, int(nlp.solver.stats().get("iter_count", 0))))
        if success:
            break
        # IPOPT goes on from where fatrop stopped: measured on 50 generated layouts (seed 1),
        # the 6 motions fatrop left at its iteration limit took IPOPT a median 35 iterations
        # from there and 214 from the seed, to the same durations
        if np.all(np.isfinite(x)):
            x0 = np.clip(x, lbx, ubx)
    return x, name, status, success, seconds


def _leg_lean(spheres: Spheres, settings: OptimiserSettings) -> float:
    """How far a leg may lean out per metre risen: a pen's not at all."""
    return 0.0 if spheres.pen_tip.any() else settings.leg_lean


def _leg_tolerance(spheres: Spheres, settings: OptimiserSettings) -> float:
    """How far off the vertical a leg may stray: a pen's, hardly at all."""
    return settings.pen_leg_tolerance if spheres.pen_tip.any() else settings.tolerance_xy


def _solvers(motion: Motion, settings: OptimiserSettings) -> tuple[Solver, ...]:
    """The solvers to try on a motion, in turn: fatrop, then IPOPT where it fails (slower,
    and sometimes surer); IPOPT alone when asked, without the fatrop plugin, or for strokes
    in a corridor narrower than the usual: held within 0.1 mm (the drawing trade-off's
    tightest; its squared distance over the tolerance squared is 1e8) they stalled fatrop
    inside one solve for minutes. In the usual corridor fatrop drew the drawing tasks' strokes
    in 6.4 s of solving where IPOPT took 16.8, to the same durations (measured)."""
    narrow = settings.tolerance_xy < USUAL_TOLERANCE_XY and \
        any(phase.kind == "segment" for phase in motion.phases)
    if settings.solver == "ipopt" or narrow or not has_fatrop():
        return ("ipopt",)
    return ("fatrop", "ipopt")


@cache
def has_fatrop() -> bool:
    import casadi as ca

    return bool(ca.has_nlpsol("fatrop"))


def _outcome(nlp, result, x: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> tuple[str, bool]:
    """The solver's status, and whether its answer is one: it said so, within the iteration
    limit (fatrop reports success when it stops there), and the constraints hold."""
    stats = nlp.solver.stats()
    status = str(stats.get("unified_return_status", stats.get("return_status", "unknown")))
    said = bool(stats.get("success", False)) or \
        stats.get("return_status") == "Solved_To_Acceptable_Level"
    if stats.get("iter_count", 0) >= nlp.max_iterations:
        return f"{status} at the iteration limit ({nlp.max_iterations})", False
    violation = _violation(nlp, np.array(result["g"]).ravel(), x, lbx, ubx)
    if said and violation > CONSTRAINT_VIOLATION:
        return f"{status} with a constraint off by {violation:.1e}", False
    return status, said


def _violation(nlp, g: np.ndarray, x: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> float:
    """The largest violation of a constraint or bound at x (physical) with constraints g, in
    the solver's units."""
    return max(float(np.max(nlp.lbg - g, initial=0.0)), float(np.max(g - nlp.ubg, initial=0.0)),
               float(np.max((lbx - x) / nlp.x_unit, initial=0.0)),
               float(np.max((x - ubx) / nlp.x_unit, initial=0.0)))


def solve_unobstructed(arm: Arm, q_start: np.ndarray, q_end: np.ndarray, intervals: int,
                       settings: OptimiserSettings | None = None) -> MotionSolution:
    """A rest-to-rest motion of one free phase with nothing near (no box, the floor's and the
    links' constraints relieved), seeded by the straight joint path at 0.05 s an interval:
    how the transcription itself fares where no path constraint is in the way."""
    settings = settings or OptimiserSettings()
    knots = intervals + 1
    spheres = gripper_spheres(0.01, None)
    nowhere = Boxes(np.array([[0.0, 0.0, -5.0]]), np.full((1, 3), 1e-3), np.zeros(1), ("",))
    pairs = near_pairs(spheres, nowhere, np.zeros((knots, len(spheres.radii), 3)),
                       np.zeros((knots, 1)), settings.pair_reach, settings.margin,
                       np.full(knots, -1))
    motion = Motion(0, 1, (Phase("free", intervals, arm.pose(q_start), arm.pose(q_end)),))
    path, h = np.linspace(q_start, q_end, knots), np.full(intervals, 0.05)
    v, a, j = seed_derivatives(path, h)
    return solve_motion(arm, arm.limits, motion, q_start, q_end, path, h, v, a, j, spheres,
                        nowhere, pairs, np.full((knots, len(spheres.radii)), RELIEVED),
                        np.full((knots, len(SOLIDS)), RELIEVED), settings)
