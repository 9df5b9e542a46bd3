import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenaci_opt.errors import InvalidInputError
from tenaci_opt.interpolation import (
    evenly_timed_spline,
    rest_to_rest_cubic,
    sample_times,
    spline,
)


def test_sample_times_follow_the_reference():
    np.testing.assert_allclose(sample_times(0.3, 0.05), np.arange(7) * 0.05)
    # 0.12 s at 0.05 s: 0, 0.05, 0.10 (the end is not a sample: the reference's quirk)
    np.testing.assert_allclose(sample_times(0.12, 0.05), [0.0, 0.05, 0.10])
    np.testing.assert_allclose(sample_times(0.0, 0.05), [0.0])
    with pytest.raises(InvalidInputError, match="period"):
        sample_times(1.0, 0.0)


def test_rest_to_rest_cubic_end_conditions():
    cubic = rest_to_rest_cubic([0.0, 1.0], [2.0, -1.0], 0.8)
    np.testing.assert_allclose(cubic(0.0), [0.0, 1.0])
    np.testing.assert_allclose(cubic(0.8), [2.0, -1.0])
    np.testing.assert_allclose(cubic(0.0, 1), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cubic(0.8, 1), [0.0, 0.0], atol=1e-12)
    # the textbook cubic: peak velocity 1.5 * distance / duration at the middle
    np.testing.assert_allclose(cubic(0.4, 1), 1.5 * np.array([2.0, -2.0]) / 0.8)


knot_strategy = st.lists(st.floats(-1, 1), min_size=3, max_size=8)


@settings(max_examples=50, deadline=None)
@given(values=knot_strategy, ends=st.sampled_from(["natural", "clamped"]))
def test_spline_continuity_at_knots_and_end_conditions(values, ends):
    values = np.array(values)
    duration = 2.0
    curve = evenly_timed_spline(values[:, None], duration, ends)
    knots = np.linspace(0, duration, values.size)
    np.testing.assert_allclose(curve(knots)[:, 0], values, atol=1e-12)
    eps = 1e-7
    for t in knots[1:-1]:
        for order in (0, 1, 2):  # position, velocity, acceleration continuous
            left, right = curve(t - eps, order)[0], curve(t + eps, order)[0]
            assert abs(left - right) < 1e-4 * (1 + abs(left))
    if ends == "natural":
        np.testing.assert_allclose(curve([0, duration], 2)[:, 0], 0.0, atol=1e-9)
    else:
        np.testing.assert_allclose(curve([0, duration], 1)[:, 0], 0.0, atol=1e-9)


def test_natural_spline_starts_with_a_velocity_jump():
    # The reference's grouped trajectories leave rest at a finite velocity.
    curve = spline([0.0, 0.5, 1.0], [[0.0], [1.0], [0.0]], "natural")
    assert abs(curve(0.0, 1)[0]) > 1.0


def test_spline_rejects_bad_knots():
    with pytest.raises(InvalidInputError, match="strictly increasing"):
        spline([0.0, 0.0], [[0], [1]])
    with pytest.raises(InvalidInputError, match="3 rows"):
        spline([0.0, 1.0, 2.0], [[0], [1]])
    with pytest.raises(InvalidInputError, match="allowed: \\['natural', 'clamped'\\]"):
        spline([0.0, 1.0], [[0], [1]], "periodic")
