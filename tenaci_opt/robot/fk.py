"""Batched numpy forward kinematics over a DH table.

Consecutive rows with alpha = 0 turn about parallel axes, so a run of them is one planar
transform: the angles add up and the offsets a_i add up along the running angle. The chain
is therefore evaluated as one batched 4x4 product per run (two for this arm) instead of one
per row, with the same result as multiplying the rows out (tested against CasADi).
"""

from __future__ import annotations

import math

import numpy as np

from .dh import DHRow


def _planar(theta: np.ndarray, x: np.ndarray, y: np.ndarray, z) -> np.ndarray:
    """(..., 4, 4): RotZ(theta) with the origin at (x, y, z)."""
    out = np.zeros(theta.shape + (4, 4))
    c, s = np.cos(theta), np.sin(theta)
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    out[..., 3, 3] = 1.0
    out[..., 0, 3] = x
    out[..., 1, 3] = y
    out[..., 2, 3] = z
    return out


def _rot_x(alpha: float) -> np.ndarray:
    c, s = math.cos(alpha), math.sin(alpha)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def chain_frames(rows: tuple[DHRow, ...], q: np.ndarray, stops: tuple[int, ...]) -> np.ndarray:
    """World frames after the given numbers of rows, for joint values q (..., n).

    Returns (..., len(stops), 4, 4).
    """
    batch = q.shape[:-1]
    frames = np.empty(batch + (len(stops), 4, 4))
    stop_index = {count: k for k, count in enumerate(stops)}
    base = None  # world frame at the start of the current run; None = identity
    theta = np.zeros(batch)
    x = np.zeros(batch)
    y = np.zeros(batch)
    z = 0.0

    def run_frame():
        planar = _planar(theta, x, y, z)
        return planar if base is None else base @ planar

    for count, row in enumerate(rows, start=1):
        if row.alpha != 0.0:
            base = (run_frame() if count > 1 else np.broadcast_to(np.eye(4), batch + (4, 4)))
            base = base @ _rot_x(row.alpha)
            theta, x, y, z = np.zeros(batch), np.zeros(batch), np.zeros(batch), 0.0
        # TransX(a), then RotZ(theta_i), then TransZ(d), all in the run's plane.
        if row.a != 0.0:
            x = x + row.a * np.cos(theta)
            y = y + row.a * np.sin(theta)
        joint_theta = row.offset if row.joint is None else row.offset + row.sign * q[..., row.joint]
        theta = theta + joint_theta
        z = z + row.d
        if count in stop_index:
            frames[..., stop_index[count], :, :] = run_frame()
    return frames
