import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tenaci_opt import Arm, TenaciError
from tenaci_opt.core.errors import InvalidInputError
from tenaci_opt.robot.limits import JointLimits

from ..conftest import DATA

MEASURED = JointLimits.preset("measured")


def joint_vectors():
    """Configurations across the whole measured joint range."""
    return st.tuples(
        *[
            st.floats(lo, hi, allow_nan=False)
            for lo, hi in zip(MEASURED.lower, MEASURED.upper, strict=False)
        ]
    ).map(np.array)


def test_fk_matches_reference_vectors(arm, vectors):
    for case in vectors["fk"]:
        np.testing.assert_allclose(arm.fk(case["q"]), case["T"], atol=1e-8)
        np.testing.assert_allclose(arm.pose(case["q"]), case["pose"], atol=1e-8)


def test_home_is_where_robot_md_says(arm):
    np.testing.assert_allclose(arm.pose(np.zeros(4)), [0.0, 0.27396, 0.20477, 0.0], atol=1e-5)


def test_joint_signs_follow_servo_convention(arm):
    # Positive q1 turns the arm to its left (towards -x); positive q2 pitches it forward/down.
    left = arm.pose([0.3, 0, 0, 0])
    assert left[0] < 0 and left[1] > 0
    down = arm.pose([0, 0.3, 0, 0])
    home = arm.pose(np.zeros(4))
    assert down[2] < home[2]
    assert arm.pose([0, 0, 0, 0.4])[3] == pytest.approx(-0.4)


def test_fk_is_batched_over_any_leading_shape(arm):
    rng = np.random.default_rng(0)
    q = rng.uniform(MEASURED.lower, MEASURED.upper, size=(3, 5, 4))
    frames = arm.fk(q)
    assert frames.shape == (3, 5, 4, 4)
    for index in np.ndindex(3, 5):
        np.testing.assert_allclose(frames[index], arm.fk(q[index]), atol=1e-14)


def test_link_frames_end_at_the_tool_and_start_at_the_shoulder_column(arm):
    q = np.array([0.4, -0.3, 0.5, 0.2])
    frames = arm.link_frames(q)
    assert frames.shape == (5, 4, 4)
    assert arm.frame_names == ("joint1", "joint2", "joint3", "joint4", "tcp")
    np.testing.assert_allclose(frames[-1], arm.fk(q))
    np.testing.assert_allclose(frames[1][:3, 3], [0, 0, 0.077], atol=1e-12)
    # Link lengths between frames are those of the DH table, whatever q is.
    lengths = np.linalg.norm(np.diff(frames[1:, :3, 3], axis=0), axis=1)
    np.testing.assert_allclose(lengths, [0.130, 0.124, 0.126], atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(q=joint_vectors())
def test_numpy_fk_equals_casadi_fk(arm, q):
    np.testing.assert_allclose(np.array(arm.fk_casadi(q)), arm.fk(q), atol=1e-12)


def test_symbolic_link_frames_equal_numpy(arm):
    q_sym = ca.SX.sym("q", 4)
    frames = ca.Function("frames", [q_sym], arm.link_frames_symbolic(q_sym))
    q = np.array([-1.0, 0.6, -0.4, 1.2])
    for k, frame in enumerate(frames(q)):
        np.testing.assert_allclose(np.array(frame), arm.link_frames(q)[k], atol=1e-12)


def test_casadi_fk_gradient_matches_finite_differences(arm):
    q_sym = ca.SX.sym("q", 4)
    position = arm.fk_casadi(q_sym)[:3, 3]
    jacobian = ca.Function("J", [q_sym], [ca.jacobian(position, q_sym)])
    q = np.array([0.2, -0.4, 0.7, 0.3])
    step = 1e-6
    numeric = np.stack(
        [
            (arm.fk(q + step * e)[:3, 3] - arm.fk(q - step * e)[:3, 3]) / (2 * step)
            for e in np.eye(4)
        ],
        axis=1,
    )
    np.testing.assert_allclose(np.array(jacobian(q)), numeric, atol=1e-8)


@pytest.mark.parametrize(
    "bad",
    [
        np.array([0.0, np.nan, 0.0, 0.0]),
        np.array([np.inf, 0, 0, 0]),
        np.zeros(3),
        np.zeros((2, 5)),
        "home",
    ],
)
def test_fk_rejects_bad_input(arm, bad):
    with pytest.raises(InvalidInputError) as info:
        arm.fk(bad)
    assert isinstance(info.value, TenaciError)
    assert "q" in str(info.value)


@settings(max_examples=30, deadline=None)
@given(q=arrays(np.float64, (4,), elements=st.floats(-3, 3)))
def test_pitch_is_minus_the_sum_of_the_tangential_joints(arm, q):
    pitch = arm.pose(q)[3]
    expected = -(q[1] + q[2] + q[3])
    assert np.isclose(np.cos(pitch), np.cos(expected)) and np.isclose(
        np.sin(pitch), np.sin(expected)
    )


def test_default_limits_are_the_measured_ones(vectors):
    arm = Arm.default()
    np.testing.assert_allclose(arm.limits.lower, vectors["default_limits"]["lower"])
    np.testing.assert_allclose(arm.limits.upper, vectors["default_limits"]["upper"])
    assert arm.limits.velocity == (4.8,) * 4


def test_urdf_limits_are_a_named_alternative():
    limits = JointLimits.preset("urdf")
    assert limits.lower[1] == -1.5 and limits.upper[3] == 1.97
    with pytest.raises(InvalidInputError, match="allowed: \\['measured', 'urdf'\\]"):
        JointLimits.preset("ros1")


def test_limits_reject_lower_above_upper_and_non_positive_bounds():
    with pytest.raises(InvalidInputError, match="joint 2: lower limit 1.0 must be below"):
        JointLimits(lower=(-1, 1.0, -1, -1), upper=(1, 0.5, 1, 1))
    with pytest.raises(InvalidInputError, match="jerk bounds must be positive"):
        JointLimits(lower=(-1,) * 4, upper=(1,) * 4, jerk=0.0)
    with pytest.raises(InvalidInputError, match="velocity must be a number or a list of 4"):
        JointLimits(lower=(-1,) * 4, upper=(1,) * 4, velocity=[1, 2])


def test_data_folder_holds_the_copied_vectors():
    assert (DATA / "vectors.json").exists()
