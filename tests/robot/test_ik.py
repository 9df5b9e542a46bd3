import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tenaci_opt import Arm
from tenaci_opt.core.errors import InvalidInputError, UnreachableError
from tenaci_opt.robot.branches import first_valid, nearest_valid
from tenaci_opt.robot.ik import BRANCH_NAMES

from .test_arm import MEASURED, joint_vectors


def as_set(rows):
    return sorted(tuple(np.round(r, 6)) for r in rows)


def test_ik_matches_reference_vectors_as_a_set(arm, vectors):
    for case in vectors["ik"]:
        solution = arm.ik(case["pose"])
        expected = [s for s in case["solutions"] if s["q"] is not None]
        assert solution.reachable.sum() == len(expected)
        assert as_set(solution.q[solution.reachable]) == as_set([s["q"] for s in expected])
        valid_expected = as_set([s["q"] for s in expected if s["within_default_limits"]])
        assert as_set(solution.q[solution.within_limits]) == valid_expected


def test_unreachable_branches_are_nan(arm):
    solution = arm.ik([0.0, 0.4, 0.1, 0.0])
    assert not solution.reachable.any()
    assert np.isnan(solution.q).all()


def test_output_shapes(arm):
    poses = np.tile([0.1, 0.15, 0.05, -np.pi / 2], (2, 3, 1))
    solution = arm.ik(poses)
    assert solution.q.shape == (2, 3, 4, 4)
    assert solution.reachable.shape == solution.within_limits.shape == (2, 3, 4)


@settings(max_examples=200, deadline=None)
@given(q=joint_vectors())
def test_fk_of_every_ik_branch_returns_the_pose(arm, q):
    pose = arm.pose(q)
    solution = arm.ik(pose)
    assert solution.reachable.any()
    for branch in np.flatnonzero(solution.reachable):
        back = arm.pose(solution.q[branch])
        np.testing.assert_allclose(back[:3], pose[:3], atol=1e-9)
        assert np.isclose(np.cos(back[3] - pose[3]), 1.0)


@settings(max_examples=200, deadline=None)
@given(q=joint_vectors())
def test_the_configuration_itself_is_among_the_branches(arm, q):
    solution = arm.ik(arm.pose(q))
    wrapped = (q + np.pi) % (2 * np.pi) - np.pi
    distance = np.abs(np.angle(np.exp(1j * (solution.q - wrapped)))).max(axis=-1)
    assert np.nanmin(distance) < 1e-6


def test_batched_equals_one_at_a_time(arm):
    rng = np.random.default_rng(1)
    poses = arm.pose(rng.uniform(MEASURED.lower, MEASURED.upper, size=(64, 4)))
    poses[::7, 1] += 0.3  # some out of reach
    batch = arm.ik(poses)
    for i, pose in enumerate(poses):
        single = arm.ik(pose)
        np.testing.assert_array_equal(single.reachable, batch.reachable[i])
        np.testing.assert_array_equal(single.within_limits, batch.within_limits[i])
        np.testing.assert_allclose(single.q, batch.q[i], equal_nan=True)


def test_branch_order_is_forward_then_backward_elbow_up_first(arm):
    solution = arm.ik([0.1, 0.1, 0.037, -np.pi / 2])
    frames = arm.link_frames(solution.q)
    for branch, name in enumerate(BRANCH_NAMES):
        if not solution.reachable[branch]:
            continue
        shoulder, elbow, wrist = (
            frames[branch, 1, :3, 3],
            frames[branch, 2, :3, 3],
            frames[branch, 3, :3, 3],
        )
        # Elbow height above the straight shoulder-wrist line at the elbow's position.
        along = np.dot(elbow - shoulder, wrist - shoulder) / np.dot(
            wrist - shoulder, wrist - shoulder
        )
        above = elbow[2] - (shoulder + along * (wrist - shoulder))[2]
        assert (above > 0) == ("elbow-up" in name), name
        # Forward branches face the target, backward ones turn q1 by pi.
        direction = np.array([-np.sin(solution.q[branch, 0]), np.cos(solution.q[branch, 0])])
        facing = np.dot(direction, [0.1, 0.1])
        assert (facing > 0) == name.startswith("forward"), name


def test_within_limits_implies_reachable_and_inside_limits(arm):
    rng = np.random.default_rng(2)
    poses = np.column_stack(
        [
            rng.uniform(-0.3, 0.3, (500, 2)),
            rng.uniform(-0.05, 0.35, 500),
            rng.uniform(-np.pi, np.pi / 2, 500),
        ]
    )
    solution = arm.ik(poses)
    assert not (solution.within_limits & ~solution.reachable).any()
    q = solution.q[solution.within_limits]
    assert np.all((q >= MEASURED.lower_array) & (q <= MEASURED.upper_array))
    # Using the URDF limits can only remove solutions.
    urdf = Arm.default().with_limits(type(MEASURED).preset("urdf")).ik(poses)
    assert not (urdf.within_limits & ~solution.within_limits).any()
    assert solution.within_limits.sum() > urdf.within_limits.sum()


def test_first_valid_takes_the_reference_order(arm):
    solution = arm.ik([-0.175, 0.0, 0.07, -np.pi / 2])
    choice = first_valid(solution)
    assert choice.valid and choice.branch == int(np.argmax(solution.within_limits))
    np.testing.assert_allclose(choice.q, solution.q[choice.branch])


def test_nearest_valid_follows_the_seed(arm):
    # A pose with two valid branches: the choice follows whichever is nearer to the seed.
    rng = np.random.default_rng(3)
    for _ in range(200):
        pose = arm.pose(rng.uniform(MEASURED.lower, MEASURED.upper))
        solution = arm.ik(pose)
        if solution.within_limits.sum() >= 2:
            break
    valid = np.flatnonzero(solution.within_limits)
    for branch in valid:
        seed = solution.q[branch] + 0.01
        choice = nearest_valid(solution, seed, arm.limits)
        assert choice.branch == branch


def test_nearest_valid_unwraps_joint_one_past_pi(arm):
    # Straight behind the base q1 is +-pi; from a seed at +3.1 the choice stays near +pi.
    pose = arm.pose([3.1, 0.2, 0.3, 0.4])
    pose_behind = pose.copy()
    pose_behind[:2] = [0.0, -np.hypot(*pose[:2])]  # exactly behind: q1 = +-pi
    choice = arm.ik_nearest(pose_behind, [3.1, 0.2, 0.3, 0.4])
    assert choice.q[0] == pytest.approx(np.pi)


def test_ik_one_out_of_reach_names_pose_and_reason(arm):
    with pytest.raises(UnreachableError) as info:
        arm.ik_one([0.0, 0.45, 0.1, 0.0], name="above cube 1")
    assert info.value.reason == "out of reach"
    message = str(info.value)
    assert "above cube 1" in message and "y=0.4500" in message and "out of reach" in message


def test_ik_one_joint_limit_names_the_joint(arm):
    # Reachable by the planar chain, but every branch breaks a measured limit.
    with pytest.raises(UnreachableError) as info:
        arm.ik_one([0.0, 0.15, 0.05, 0.0])
    assert info.value.reason == "joint limit"
    assert "q4=" in str(info.value) and "below -2.000" in str(info.value)


def test_ik_one_with_seed(arm):
    q = np.array([0.3, 0.2, 0.4, 0.6])
    np.testing.assert_allclose(arm.ik_one(arm.pose(q), q_seed=q), q, atol=1e-9)


@pytest.mark.parametrize("bad", [[0, 0.2, np.nan, 0], [0, 0.2, 0.1], [[0, 0.2]], None])
def test_ik_rejects_bad_poses(arm, bad):
    with pytest.raises(InvalidInputError, match="poses"):
        arm.ik(bad)


def test_ik_one_rejects_batches(arm):
    with pytest.raises(InvalidInputError, match="shape \\(4,\\)"):
        arm.ik_one(np.zeros((2, 4)))


@settings(max_examples=50, deadline=None)
@given(
    x=st.floats(-0.5, 0.5),
    y=st.floats(-0.5, 0.5),
    z=st.floats(-0.2, 0.5),
    pitch=st.floats(-np.pi, np.pi),
)
def test_reachable_means_fk_reproduces_the_pose(arm, x, y, z, pitch):
    solution = arm.ik([x, y, z, pitch])
    for branch in np.flatnonzero(solution.reachable):
        np.testing.assert_allclose(arm.pose(solution.q[branch])[:3], [x, y, z], atol=1e-7)


def test_the_forward_branches_alone_are_the_first_two_of_all_four(arm):
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(-0.3, 0.3, (2000, 3)) + [0, 0, 0.1],
                             rng.uniform(-2.5, 1.0, 2000)]).reshape(40, 50, 4)
    every, forward = arm.ik(poses), arm.ik(poses, forward_only=True)
    assert forward.q.shape == (40, 50, 2, 4)
    assert np.array_equal(forward.q, every.q[..., :2, :], equal_nan=True)
    assert np.array_equal(forward.within_limits, every.within_limits[..., :2])
    assert 0 < forward.within_limits.mean() < 1  # both kinds of pose were drawn
