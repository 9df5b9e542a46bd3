"""The straight lines of a stroke drawn exactly: their set-points put onto the lines.

The NLP keeps the pen within a corridor of each segment at the knots and halfway between
them, and a minimum-time solution uses the corridor. Between two corners the pen stops at
(the NLP's knots there are pinned to the corners, `solve_motion`) the line is what drawing
wants: each set-point of such a segment is moved to the nearest point of the line (same
pitch) and solved back to joints on its branch. The move is at most the corridor (0.5 mm by
default: a few mrad) and smooth along the line, and both ends stay put. Segments the pen
passes through without stopping (an arc's chords) keep the NLP's path: put onto the chords
they would bend within one set-point, which breaks the jerk bound. A stage whose moved
set-points would break a limit (with the NLP's own headroom) keeps the NLP's.
"""

from __future__ import annotations

import numpy as np

from ..arm import Arm
from ..derivatives import stage_derivatives
from ..limits import JointLimits
from ..plan import Stage
from .motions import Motion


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
                 q: np.ndarray) -> np.ndarray:
    """q (n, 4) at `times` with every set-point of a straight segment between stops on its
    line; unchanged where a moved pose has no valid branch."""
    phase = phase_of_times(motion, h, times)
    moved = straight_between_stops(motion)[phase]
    if not moved.any():
        return q
    start = np.stack([p.start_pose for p in motion.phases])[phase[moved]]
    end = np.stack([p.end_pose for p in motion.phases])[phase[moved]]
    pose = arm.pose(q[moved])
    along = end[:, :3] - start[:, :3]
    length2 = np.maximum((along**2).sum(axis=1), 1e-18)
    s = np.clip(((pose[:, :3] - start[:, :3]) * along).sum(axis=1) / length2, 0.0, 1.0)
    target = np.column_stack([start[:, :3] + s[:, None] * along, start[:, 3]])
    choice = arm.ik_nearest(target, q[moved])
    if not np.all(choice.valid):
        return q
    out = q.copy()
    out[moved] = choice.q
    return out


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
