"""The separating-axis depth of two boxes against FCL, where FCL is right, and where it is
not."""

import fcl
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tenaci_opt.core.box_overlap import penetration, separated


def _fcl_distance(half_a, rot_a, centre_a, half_b, rot_b, centre_b) -> float:
    a = fcl.CollisionObject(fcl.Box(*(2 * half_a)), fcl.Transform(rot_a, centre_a))
    b = fcl.CollisionObject(fcl.Box(*(2 * half_b)), fcl.Transform(rot_b, centre_b))
    return fcl.distance(a, b, fcl.DistanceRequest(enable_signed_distance=True),
                        fcl.DistanceResult())


def test_the_depth_of_overlapping_boxes_is_fcl_s_at_generic_poses():
    """On 2,000 random pairs: FCL's penetration depth where they overlap, to 1e-9 m; never
    an overlap where FCL finds them apart."""
    rng = np.random.default_rng(0)
    overlapping = 0
    for _ in range(2000):
        half_a, half_b = rng.uniform(0.005, 0.03, 3), rng.uniform(0.005, 0.03, 3)
        rot_a, rot_b = (Rotation.random(random_state=rng).as_matrix() for _ in range(2))
        centre_b = rng.uniform(-0.04, 0.04, 3)
        depth = penetration(np.zeros(3), rot_a, half_a, centre_b, rot_b, half_b)
        theirs = _fcl_distance(half_a, rot_a, np.zeros(3), half_b, rot_b, centre_b)
        if theirs < 0:
            overlapping += 1
            assert -depth == pytest.approx(theirs, abs=1e-9)
        else:
            assert depth <= 1e-12
    assert overlapping > 500


@pytest.mark.parametrize("at", [(0.025, 0.225), (0.12, -0.1), (0.15, 0.0)])
def test_a_cube_resting_on_the_board_touches_it_at_zero(at):
    """A cube standing on the board's slab, turned to face the base: 0 deep, and 2 mm sunk,
    2 mm. (python-fcl 0.7 puts the first two more than a metre deep.)"""
    from tenaci_opt.world.collision import FLOOR
    from tenaci_opt.world.scene import make_cube

    slab = FLOOR.world_primitives()[0]
    for sunk in (0.0, 0.002):
        cube = make_cube("c", *at, -sunk, "up").world_primitives()[0]
        depth = penetration(cube.pose[:3, 3], cube.pose[:3, :3], cube.half_extents,
                            slab.pose[:3, 3], slab.pose[:3, :3], slab.half_extents)
        assert depth == pytest.approx(sunk, abs=1e-12)


def test_boxes_apart_by_more_than_the_growth_are_separated_and_nearer_ones_are_not():
    half = np.full(3, 0.01)
    for gap in (0.0005, 0.0015, 0.003):
        centre_b = np.array([0.02 + gap, 0.0, 0.0])
        assert separated(np.zeros(3), np.eye(3), half + 0.002, centre_b, np.eye(3), half) == (
            gap > 0.002)
