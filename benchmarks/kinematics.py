"""FK and IK throughput of tenaci-opt against a straightforward numpy implementation.

The peer is written here the way one would at first: FK as one 4x4 matmul per DH row
(no folding of fixed rows), IK as a Python loop over the four branches with a fresh
array per intermediate and the limits checked per branch. Both run in this process on the
same inputs, single-threaded (set OMP/OPENBLAS threads to 1 before numpy loads).

    python benchmarks/kinematics.py [--repeat 3]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from tenaci_opt import Arm  # noqa: E402


def naive_fk(arm: Arm, q: np.ndarray) -> np.ndarray:
    T = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4))
    for row in arm.dh:
        theta = row.offset + (0.0 if row.joint is None else row.sign * q[..., row.joint])
        theta = np.broadcast_to(theta, q.shape[:-1])
        c, s = np.cos(theta), np.sin(theta)
        ca, sa = math.cos(row.alpha), math.sin(row.alpha)
        A = np.zeros(q.shape[:-1] + (4, 4))
        A[..., 0, 0], A[..., 0, 1], A[..., 0, 3] = c, -s, row.a
        A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = s * ca, c * ca, -sa, -sa * row.d
        A[..., 2, 0], A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = s * sa, c * sa, ca, ca * row.d
        A[..., 3, 3] = 1.0
        T = T @ A
    return T


def naive_ik(arm: Arm, poses: np.ndarray):
    g = arm.geometry
    lower, upper = arm.limits.lower_array, arm.limits.upper_array
    x, y, z, p = poses.T
    qs, reach, valid = [], [], []
    for backward in (False, True):
        for up in (True, False):
            q1 = np.arctan2(y, x) - math.pi / 2 + (math.pi if backward else 0.0)
            r = -np.hypot(x, y) if backward else np.hypot(x, y)
            rw = r - g.tool * np.cos(p)
            zw = z - g.shoulder_height - g.tool * np.sin(p)
            c = (rw**2 + zw**2 - g.upper**2 - g.forearm**2) / (2 * g.upper * g.forearm)
            ok = np.abs(c) <= 1
            elbow = np.arccos(np.clip(c, -1, 1))
            sign = 1.0 if up != backward else -1.0
            theta_b = -sign * elbow
            theta_a = np.arctan2(zw, rw) - np.arctan2(
                g.forearm * np.sin(theta_b), g.upper + g.forearm * np.cos(theta_b)
            )
            q2 = g.beta - theta_a
            q3 = -theta_b - g.beta
            q4 = -p - q2 - q3
            q = np.stack([q1, q2, q3, q4], axis=-1)
            q = (q + math.pi) % (2 * math.pi) - math.pi
            qs.append(q)
            reach.append(ok)
            valid.append(ok & np.all((q >= lower) & (q <= upper), axis=-1))
    return np.stack(qs, axis=1), np.stack(reach, axis=1), np.stack(valid, axis=1)


def best_time(function, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    arm = Arm.default()
    rng = np.random.default_rng(0)
    print(f"{'what':<6}{'n':>10}{'tenaci-opt /s':>16}{'naive /s':>14}{'speed-up':>10}")
    for n in (1_000, 1_000_000):
        q = rng.uniform(arm.limits.lower, arm.limits.upper, size=(n, 4))
        poses = arm.pose(q)
        # Same answers before timing anything.
        np.testing.assert_allclose(arm.fk(q[:1000]), naive_fk(arm, q[:1000]), atol=1e-12)
        ours = arm.ik(poses[:1000])
        theirs = naive_ik(arm, poses[:1000])
        np.testing.assert_array_equal(ours.within_limits, theirs[2])
        for name, fast, slow, data in (
            ("FK", arm.fk, lambda x: naive_fk(arm, x), q),
            ("IK", arm.ik, lambda x: naive_ik(arm, x), poses),
        ):
            t_fast = best_time(lambda f=fast, d=data: f(d), args.repeat)
            t_slow = best_time(lambda f=slow, d=data: f(d), args.repeat)
            ratio = t_slow / t_fast
            print(f"{name:<6}{n:>10}{n / t_fast:>16,.0f}{n / t_slow:>14,.0f}{ratio:>9.2f}x")
    print("goal: >= 1,000,000 IK poses/s (all four branches and both masks) on one core")


if __name__ == "__main__":
    main()
