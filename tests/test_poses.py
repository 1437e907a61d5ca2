import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mm_phri_env.exceptions import InvalidShapeError, NonFiniteInputError, UnknownNameError
from mm_phri_env.kinematics import mobile_ur10e, planar_2p3r
from mm_phri_env.kinematics.poses import (
    layout_of,
    pose_error,
    pose_from_transform,
    quaternion_multiply,
    quaternion_to_rotation,
    quaternion_to_rotvec,
    rotation_to_quaternion,
    rotvec_to_quaternion,
)

rotvecs = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


def _rodrigues(r):
    th = np.linalg.norm(r)
    if th < 1e-12:
        return np.eye(3)
    k = r / th
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


@given(rotvecs)
def test_quaternion_round_trips_against_rodrigues(r):
    R = _rodrigues(r)
    q = rotation_to_quaternion(R)
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
    np.testing.assert_allclose(quaternion_to_rotation(q), R, atol=1e-12)
    np.testing.assert_allclose(quaternion_to_rotation(rotvec_to_quaternion(r)), R, atol=1e-12)
    if np.linalg.norm(r) < np.pi - 1e-6:
        np.testing.assert_allclose(quaternion_to_rotvec(q), r, atol=1e-9)


@given(rotvecs, rotvecs)
def test_quaternion_product_is_the_rotation_product(a, b):
    qa, qb = rotvec_to_quaternion(a), rotvec_to_quaternion(b)
    np.testing.assert_allclose(quaternion_to_rotation(quaternion_multiply(qa, qb)),
                               _rodrigues(a) @ _rodrigues(b), atol=1e-12)


def test_rotation_to_quaternion_is_batched_and_covers_every_branch():
    rng = np.random.default_rng(0)
    # rotations by nearly π about each axis exercise the diagonal branches
    rs = np.vstack([rng.uniform(-3, 3, (50, 3)), np.diag([3.1, 3.1, 3.1]), [[0.0, 0.0, 0.0]]])
    Rs = np.array([_rodrigues(r) for r in rs])
    qs = rotation_to_quaternion(Rs)
    assert qs.shape == (len(rs), 4)
    np.testing.assert_allclose(quaternion_to_rotation(qs), Rs, atol=1e-12)


@given(rotvecs, st.lists(st.floats(-2, 2), min_size=3, max_size=3))
def test_spatial_pose_error_is_the_rotation_and_offset_between_poses(r, dp):
    rng = np.random.default_rng(1)
    qc = rotvec_to_quaternion(rng.uniform(-1, 1, 3))
    small = np.asarray(r) * 0.3  # below π: the rotation vector is unique
    qt = quaternion_multiply(rotvec_to_quaternion(small), qc)
    pc = np.array([0.1, -0.2, 1.0])
    err = pose_error(np.r_[pc + dp, qt], np.r_[pc, qc])
    np.testing.assert_allclose(err[:3], dp, atol=1e-12)
    np.testing.assert_allclose(err[3:], small, atol=1e-9)
    np.testing.assert_allclose(pose_error(np.r_[pc, qc], np.r_[pc, -qc]), 0.0, atol=1e-12)


def test_planar_pose_error_wraps_the_heading():
    err = pose_error(np.array([1.0, 2.0, np.pi - 0.1]), np.array([0.5, 2.5, -np.pi + 0.1]))
    np.testing.assert_allclose(err, [0.5, -0.5, -0.2], atol=1e-12)


def test_task_pose_layouts_follow_the_robot():
    p, u = planar_2p3r(), mobile_ur10e()
    assert p.pose_layout == "planar" and u.pose_layout == "spatial"
    assert p.task_pose(p.home_q).shape == (3,) and u.task_pose(u.home_q).shape == (7,)
    T = u.fk(u.home_q)
    np.testing.assert_allclose(quaternion_to_rotation(u.task_pose(u.home_q)[3:]), T[:3, :3], atol=1e-12)
    np.testing.assert_allclose(p.task_pose(p.home_q), [1.0, 1.5, np.pi / 2], atol=1e-7)
    qs = np.tile(u.home_q, (4, 1))
    assert u.task_pose(qs).shape == (4, 7)


def test_bad_layouts_raise():
    with pytest.raises(InvalidShapeError, match=r"3 .* or 7"):
        layout_of(np.zeros(5))
    with pytest.raises(InvalidShapeError, match="layout"):
        pose_error(np.zeros(3), np.r_[np.zeros(3), 1.0, 0, 0, 0])
    with pytest.raises(UnknownNameError, match="planar, spatial"):
        pose_from_transform(np.eye(4), "cylindrical")


def test_single_pose_kernel_equals_the_batched_numpy_path():
    rng = np.random.default_rng(3)
    for _ in range(50):
        qt, qc = rotvec_to_quaternion(rng.uniform(-2, 2, (2, 3)))
        t = np.r_[rng.normal(size=3), qt]
        c = np.r_[rng.normal(size=3), qc]
        batched = pose_error(t[None], c[None])[0]
        np.testing.assert_allclose(pose_error(t, c), batched, atol=1e-12)
        tp, cp = rng.uniform(-4, 4, 3), rng.uniform(-4, 4, 3)
        np.testing.assert_allclose(pose_error(tp, cp), pose_error(tp[None], cp[None])[0], atol=1e-12)
    with pytest.raises(NonFiniteInputError):
        pose_error(np.array([0.0, np.nan, 0.0]), np.zeros(3))
