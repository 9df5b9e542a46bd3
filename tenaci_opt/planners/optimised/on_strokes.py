"""The straight lines of a stroke drawn exactly: their set-points put onto the lines.

The NLP keeps the pen within a corridor of each segment at the knots and halfway between
them, and a minimum-time solution uses the corridor. A drawing motion runs between two
corners the pen stops at (`motions`): a single segment is a line, and what drawing wants is
the line itself: each set-point is moved to the nearest point of the line (same pitch) and
solved back to joints on its branch. The move is at most the corridor (0.5 mm by default: a
few mrad) and smooth along the line, and both ends stay put. The chords of a curve, passed
through without stopping, cannot go onto the chords themselves (they would bend within one
set-point, which breaks the jerk bound), but onto the chords with each joint rounded by an
arc that strays at most a fillet from them: smooth enough for a slow drawing (`stroke_paths`
offers the `FILLETS` in turn). A stage whose moved set-points would break a limit (with the
NLP's own headroom) keeps the NLP's.
"""

from __future__ import annotations

import numpy as np

from ...core.polylines import nearest_on_segments
from ...plans.derivatives import limit_excess
from ...plans.plan import Stage
from ...robot.arm import Arm
from ...robot.limits import JointLimits
from .motions import Motion

# m a rounded joint of two chords may stray from them: the closest first; the jerk of the
# pen going round grows as the fillet's radius (which this sets) shrinks
FILLETS = (0.000005, 0.00001, 0.00002)
FILLET_POINTS = 17  # points along each fillet (odd: its middle, the farthest from the chords)


def stroke_paths(motion: Motion) -> list[np.ndarray]:
    """The polylines (k, 3) a drawing motion's set-points may go onto, the closest to its
    strokes first: a single segment's line (corner to corner), or several segments' chords
    rounded by each of the `FILLETS`; none for other motions."""
    phases = motion.phases
    if not all(p.kind == "segment" for p in phases):
        return []
    points = np.stack([p.start_pose[:3] for p in phases] + [phases[-1].end_pose[:3]])
    if len(phases) == 1:
        return [points]
    return [filleted(points, deviation) for deviation in FILLETS]


def onto_path(arm: Arm, motion: Motion, q: np.ndarray, path: np.ndarray) -> np.ndarray:
    """The set-points q (n, 4) of a drawing motion moved onto `path` (k, 3), at the strokes'
    pitch; unchanged (q itself) where a moved pose has no valid branch."""
    pose = arm.pose(q)
    target = np.column_stack([nearest_on_segments(path[:-1], path[1:], pose[:, :3]),
                              np.full(len(q), motion.phases[0].start_pose[3])])
    choice = arm.ik_nearest(target, q)
    return choice.q if np.all(choice.valid) else q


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


def keeps_limits(stage: Stage, limits: JointLimits, acceleration_share: float = 1.0,
                 jerk_share: float = 1.0) -> bool:
    """The stage within the velocity, `acceleration_share` of the acceleration and
    `jerk_share` of the jerk bound, as the verification measures them (velocity and
    acceleration on the set-points and the dense resample, jerk on the set-points)."""
    return limit_excess(stage, limits, (1.0, acceleration_share, jerk_share)) <= 1.0
