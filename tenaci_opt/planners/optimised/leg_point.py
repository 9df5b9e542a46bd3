"""The point a vertical leg holds on its vertical: the TCP, or the tip of a carried pen.

A pen marks the paper wherever its tip goes while on it, not where the TCP goes: a leg that
held the TCP's x and y had also to hold the pitch to a couple of milliradians (the tip is far
below the TCP), and lifted and lowered the pen in a fifth of a second where the jerk bound
alone needs far less (measured on 3-enjoy's pen-down motions). Held at the tip, the pen may
tilt about it as a gripper leg's pitch may turn.
"""

from __future__ import annotations

import numpy as np

from ...robot.arm import Arm
from ...robot.collision_bodies import body_frames, tcp_from_link5
from .motions import Motion
from .proxies import Spheres


def leg_point(spheres: Spheres) -> np.ndarray:
    """(3,) the held point in the link5 frame: a pen's tip when the spheres carry one."""
    if spheres.pen_tip.any():
        return spheres.centres[np.flatnonzero(spheres.pen_tip)[0]]
    return tcp_from_link5()[:3, 3]


def leg_anchors(arm: Arm, motion: Motion, q_start, q_end, point: np.ndarray) -> np.ndarray:
    """(8, phases) each phase's start and end poses, a leg's moved from the TCP to the held
    point (the same shift at both ends: the leg is vertical and its pitch the stop's)."""
    columns = []
    for phase in motion.phases:
        start, end = phase.start_pose.copy(), phase.end_pose.copy()
        if phase.kind in ("retreat", "approach"):
            q_stop = q_start if phase.kind == "retreat" else q_end
            link5 = body_frames(arm, np.asarray(q_stop, float), 0.0).frames["link5"]
            shift = (link5 @ np.append(point, 1.0))[:3] - arm.pose(q_stop)[:3]
            start[:3] += shift
            end[:3] += shift
        columns.append(np.concatenate([start, end]))
    return np.column_stack(columns)
