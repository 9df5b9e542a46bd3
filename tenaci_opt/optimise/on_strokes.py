"""The straight lines of a stroke drawn exactly: their set-points put onto the lines.

The NLP keeps the pen within a corridor of each segment at the knots and halfway between
them, and a minimum-time solution uses the corridor. Between two corners the pen stops at
(the NLP's knots there are pinned to the corners, `solve_motion`) the line is what drawing
wants: each set-point of such a segment is moved to the nearest point of the line (same
pitch) and solved back to joints on its branch. The move is at most the corridor (0.5 mm by
default: a few mrad) and smooth along the line, and both ends stay put. Segments the pen
passes through without stopping (an arc's chords) keep the NLP's path: put onto the chords
they would bend within one set-point, which breaks the jerk bound; asked to (`fillet`), a
chain of them goes onto the chords with each joint between two rounded by an arc that strays
at most `fillet` m from them: smooth enough for a slow drawing (the planner tries the
`FILLETS` in turn). A stage whose moved set-points would break a limit (with the NLP's own
headroom) keeps the NLP's.
"""

from __future__ import annotations

import numpy as np

from ..arm import Arm
from ..derivatives import stage_derivatives
from ..limits import JointLimits
from ..plan import Stage
from .motions import Motion

# m a rounded joint of two chords may stray from them: the closest first; the jerk of the
# pen going round grows as the fillet's radius (which this sets) shrinks
FILLETS = (0.000005, 0.00001, 0.00002)
FILLET_POINTS = 17  # points along each fillet (odd: its middle, the farthest from the chords)


def phase_of_times(motion: Motion, h: np.ndarray, times: np.ndarray) -> np.ndarray:
    """(n,) index of the phase each time (s from the motion's start) falls in."""
    counts = np.cumsum([p.intervals for p in motion.phases])
    ends = np.concatenate([[0.0], np.cumsum(h)])[counts]
    return np.minimum(np.searchsorted(ends, times, side="left"), len(motion.phases) - 1)


def straight_between_stops(motion: Motion) -> np.ndarray:
    """(phases,) True for a segment that starts and ends at rest (a motion starts and ends
    at rest; inside it, a phase with `rest_after` ends at a corner)."""
    rests = [p.rest_after for p in motion.phases[:-1]]
    return np.array([p.kind == "segment" and starts and ends for p, starts, ends
                     in zip(motion.phases, [True, *rests], [*rests, True], strict=True)])


def onto_strokes(arm: Arm, motion: Motion, h: np.ndarray, times: np.ndarray,
                 q: np.ndarray, fillet: float | None = None) -> np.ndarray:
    """q (n, 4) at `times` with every set-point of a straight segment between stops on its
    line, and given a `fillet` (m) every set-point of a chain of chords on the chords rounded
    by it; unchanged where a moved pose has no valid branch."""
    phase = phase_of_times(motion, h, times)
    pose = arm.pose(q)
    target = pose.copy()
    moved = np.zeros(len(times), dtype=bool)
    for phases, line, pitch in _runs(motion, fillet):
        mine = np.isin(phase, phases)
        target[mine, :3] = _nearest_on(line, pose[mine, :3])
        target[mine, 3] = pitch
        moved |= mine
    if not moved.any():
        return q
    choice = arm.ik_nearest(target[moved], q[moved])
    if not np.all(choice.valid):
        return q
    out = q.copy()
    out[moved] = choice.q
    return out


def _runs(motion: Motion, fillet: float | None
          ) -> list[tuple[list[int], np.ndarray, float]]:
    """The phases to move, the polyline (k, 3) to move their set-points onto, and their
    pitch: each straight segment between stops, and given a `fillet` each chain of segments
    the pen passes through without stopping, its joints rounded."""
    straight = straight_between_stops(motion)
    runs, chain = [], []
    for i, phase in enumerate(motion.phases):
        if straight[i]:
            runs.append(([i], np.stack([phase.start_pose[:3], phase.end_pose[:3]]),
                         float(phase.start_pose[3])))
            continue
        if phase.kind == "segment":
            chain.append(i)
        if chain and (phase.kind != "segment" or phase.rest_after or i == len(motion.phases) - 1):
            if fillet is not None:
                corners = [motion.phases[k].start_pose[:3] for k in chain]
                runs.append((chain, filleted(np.stack(
                    [*corners, motion.phases[chain[-1]].end_pose[:3]]), fillet),
                    float(motion.phases[chain[0]].start_pose[3])))
            chain = []
    return runs


def filleted(points: np.ndarray, deviation: float) -> np.ndarray:
    """The polyline through points (k, 3) with each inner joint replaced by the circular arc
    tangent to both chords that strays at most `deviation` (m) from them (less where the
    chords are short: each fillet takes at most half of either chord), as a finer polyline."""
    out = [points[0]]
    for before, corner, after in zip(points[:-2], points[1:-1], points[2:], strict=True):
        u_in, u_out = corner - before, after - corner
        len_in, len_out = np.linalg.norm(u_in), np.linalg.norm(u_out)
        if len_in < 1e-12 or len_out < 1e-12:
            continue
        u_in, u_out = u_in / len_in, u_out / len_out
        turn = float(np.arccos(np.clip(u_in @ u_out, -1.0, 1.0)))
        if turn < 1e-9 or turn > np.pi - 1e-6:
            out.append(corner)
            continue
        radius = deviation / (1 - np.cos(turn / 2))
        tangent = min(radius * np.tan(turn / 2), 0.5 * len_in, 0.5 * len_out)
        radius = tangent / np.tan(turn / 2)
        normal = u_out - (u_out @ u_in) * u_in
        normal /= np.linalg.norm(normal)
        centre = corner - u_in * tangent + normal * radius
        angles = np.linspace(0.0, turn, FILLET_POINTS)[:, None]
        out.extend(centre + radius * (-normal * np.cos(angles) + u_in * np.sin(angles)))
    out.append(points[-1])
    return np.array(out)


def _nearest_on(polyline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(n, 3) the nearest point of the polyline (k, 3) to each of points (n, 3)."""
    a, ab = polyline[:-1], np.diff(polyline, axis=0)
    length2 = np.maximum((ab**2).sum(axis=1), 1e-18)
    s = np.clip(((points[:, None, :] - a[None]) * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
    nearest = a[None] + s[..., None] * ab[None]
    k = np.argmin(((points[:, None, :] - nearest) ** 2).sum(axis=2), axis=1)
    return nearest[np.arange(len(points)), k]


def keeps_limits(stage: Stage, limits: JointLimits, acceleration_share: float = 1.0,
                 jerk_share: float = 1.0) -> bool:
    """The stage within the velocity, `acceleration_share` of the acceleration and
    `jerk_share` of the jerk bound, as the verification measures them (velocity and
    acceleration on the set-points and the dense resample, jerk on the set-points)."""
    d = stage_derivatives(stage)
    peaks = np.maximum(d.setpoint_peaks, d.dense_peaks)
    return bool((peaks[0] <= np.array(limits.velocity)).all()
                and (peaks[1] <= acceleration_share * np.array(limits.acceleration)).all()
                and (d.setpoint_peaks[2] <= jerk_share * np.array(limits.jerk)).all())
