import numpy as np
import pytest

from tenaci_opt.studies.squares import PLANES, SIDE, trace_all_squares


@pytest.fixture(scope="module")
def squares(arm):
    return trace_all_squares(arm)


def test_each_square_lies_in_its_plane(squares):
    for square in squares:
        centre, axis_a, axis_b = PLANES[square.plane]
        normal = 3 - axis_a - axis_b
        np.testing.assert_allclose(square.tcp[:, normal], centre[normal], atol=1e-9)


def test_each_square_is_a_10cm_square_through_its_corners(squares):
    for square in squares:
        _, axis_a, axis_b = PLANES[square.plane]
        in_plane = square.tcp[:, [axis_a, axis_b]]
        extent = in_plane.max(axis=0) - in_plane.min(axis=0)
        np.testing.assert_allclose(extent, [SIDE, SIDE], atol=1e-9)
        # every sample is on an edge: one in-plane coordinate at its min or max
        low, high = in_plane.min(axis=0), in_plane.max(axis=0)
        on_edge = np.isclose(in_plane, low, atol=1e-9) | np.isclose(in_plane, high, atol=1e-9)
        assert on_edge.any(axis=1).all()
        for corner in square.corners:
            assert np.min(np.linalg.norm(square.tcp - corner, axis=1)) < 1e-9


def test_squares_use_task_space_samples_inside_the_limits(arm, squares):
    for square in squares:
        assert arm.within_limits(square.q).all()
        assert len(square.q) == 4 * 21  # four 1 s edges sampled every 0.05 s
