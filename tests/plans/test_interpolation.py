import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.plans.derivatives import finite_differences
from tenaci_opt.plans.interpolation import (
    evenly_timed_spline,
    on_grid,
    rest_to_rest_cubic,
    sample_times,
    spline,
)
from tenaci_opt.plans.plan import Stage


def test_sample_times_follow_the_reference():
    np.testing.assert_allclose(sample_times(0.3, 0.05), np.arange(7) * 0.05)
    # 0.12 s at 0.05 s: 0, 0.05, 0.10 (the end is not a sample: the reference's quirk)
    np.testing.assert_allclose(sample_times(0.12, 0.05), [0.0, 0.05, 0.10])
    np.testing.assert_allclose(sample_times(0.0, 0.05), [0.0])
    with pytest.raises(InvalidInputError, match="period"):
        sample_times(1.0, 0.0)


def test_a_stage_s_grid_times_are_the_plan_s():
    """A stage starting 0.123 s into the plan has its set-points on the plan's 10 ms grid."""
    np.testing.assert_allclose(on_grid(0.123, 0.05, 0.01), [0.007, 0.017, 0.027, 0.037, 0.047])
    np.testing.assert_allclose(on_grid(0.12, 0.031, 0.01), [0.01, 0.02, 0.03])  # on it
    np.testing.assert_allclose(on_grid(0.0, 0.01, 0.01), [])  # the ends are not grid times


def test_finite_differences_are_exact_on_a_cubic_however_spaced():
    """k! times the k-th divided difference: a cubic's jerk exactly, also where the set-points
    are unevenly spaced (a stage's first and last steps, off its grid); iterating first
    differences at midpoints read it 8% low here."""
    t = np.array([0.0, 0.002, 0.012, 0.022, 0.032, 0.035])
    c = np.array([0.3, -1.0, 4.0, 7.0])
    q = np.tile((c[0] + c[1] * t + c[2] * t**2 + c[3] * t**3)[:, None], (1, 4))
    (_, v), (_, a), (_, j) = finite_differences(Stage(t=t, q=q, gripper=0.0))
    inner = slice(1, -1)  # leaving out the padding's rest samples before and after
    np.testing.assert_allclose(j[inner], 6 * c[3], rtol=1e-9)
    # twice the second divided difference of a cubic: 2 c2 + 2 c3 (t0 + t1 + t2)
    np.testing.assert_allclose(a[inner, 0], 2 * c[2] + 2 * c[3] * (t[:-2] + t[1:-1] + t[2:]),
                               rtol=1e-9)
    np.testing.assert_allclose(v[inner, 0], np.diff(q[:, 0]) / np.diff(t), rtol=1e-12)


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
