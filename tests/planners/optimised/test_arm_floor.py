"""The upper arm's and forearm's exact heights above the board, in numpy and in CasADi."""

import casadi as ca
import numpy as np

from tenaci_opt.planners.optimised.arm_floor import (
    SMOOTHING_ERROR,
    SOLIDS,
    link_floor_heights,
    link_floor_heights_symbolic,
)
from tenaci_opt.robot.collision_bodies import body_frames


def _sampled_lowest(arm, q) -> np.ndarray:
    """The lowest of many points on each solid's surface (a cylinder's rims, a box's
    corners): what the closed form must equal."""
    frames = body_frames(arm, q[None], 0.0).frames
    lowest = []
    for link, solid in SOLIDS:
        pose = frames[link][0] @ solid.pose
        if solid.kind == "box":
            half = np.array(solid.size) / 2
            local = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * half
        else:
            radius, height = solid.size
            angle = np.linspace(0, 2 * np.pi, 7200)
            rim = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
            local = np.vstack([np.column_stack([rim, np.full(angle.size, z)])
                               for z in (-height / 2, height / 2)])
        lowest.append((local @ pose[:3, :3].T + pose[:3, 3])[:, 2].min())
    return np.array(lowest)


def test_heights_are_the_lowest_points_of_the_solids(arm):
    rng = np.random.default_rng(3)
    q = rng.uniform(arm.limits.lower_array, arm.limits.upper_array, (40, 4))
    heights = link_floor_heights(arm, q)
    assert heights.shape == (40, len(SOLIDS))
    sampled = np.array([_sampled_lowest(arm, qk) for qk in q])
    np.testing.assert_allclose(heights, sampled, atol=1e-6)


def test_the_nlp_heights_are_smooth_and_never_above_the_exact_ones(arm):
    rng = np.random.default_rng(4)
    q = rng.uniform(arm.limits.lower_array, arm.limits.upper_array, (40, 4))
    q_sym = ca.SX.sym("q", 4)
    heights = ca.Function("h", [q_sym], [link_floor_heights_symbolic(arm, q_sym)])
    symbolic = np.array([np.array(heights(qk)).ravel() for qk in q])
    exact = link_floor_heights(arm, q)
    assert np.all(symbolic <= exact + 1e-12)
    assert np.all(exact - symbolic <= SMOOTHING_ERROR)
    # and differentiable: the Jacobian exists and matches finite differences
    jacobian = ca.Function("J", [q_sym], [ca.jacobian(link_floor_heights_symbolic(arm, q_sym),
                                                      q_sym)])
    step = 1e-6
    for qk in q[:5]:
        analytic = np.array(jacobian(qk))
        numeric = np.column_stack([(np.array(heights(qk + step * e)) -
                                    np.array(heights(qk - step * e))).ravel() / (2 * step)
                                   for e in np.eye(4)])
        np.testing.assert_allclose(analytic, numeric, atol=1e-5)
