"""from_matrix(orthogonalize=True): the quaternion of the nearest rotation, checked against the SVD."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

import quatlib as ql
from conftest import CUBE, EPS, assert_equal_up_to_sign, raises


def polar_factor(M):
    """The rotation nearest M in the Frobenius norm, for det M > 0: U Vᵀ from M = U S Vᵀ."""
    U, _, Vt = np.linalg.svd(M)
    return U @ Vt


@pytest.fixture(scope="module")
def measured():
    """Rotations with every entry off by up to `scale`, as from an adjustment or a printout."""
    rng = np.random.default_rng(11)
    q = rng.standard_normal((3000, 4))
    R = ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))
    scale = np.repeat([1e-8, 1e-4, 1e-2, 0.3], 750)[:, None, None]
    return R + scale * rng.uniform(-1, 1, R.shape)


def test_nearest_rotation_agrees_with_the_svd_polar_factor(measured):
    assert (np.linalg.det(measured) > 0).all()
    q = ql.from_matrix(measured, orthogonalize=True)
    assert_allclose(np.linalg.norm(q, axis=-1), 1, rtol=0, atol=4 * EPS)
    assert_allclose(ql.to_matrix(q), polar_factor(measured), rtol=0, atol=64 * EPS)


def test_no_nearby_rotation_is_nearer(measured):
    """Turning R(q) a little any way moves it away from M (the Frobenius distance grows)."""
    M = measured[-50:]
    R = ql.to_matrix(ql.from_matrix(M, orthogonalize=True))
    distance = np.linalg.norm(M - R, axis=(-2, -1))
    for axis in np.eye(3):
        for angle in (-1e-3, 1e-3):
            turned = ql.to_matrix(ql.from_axis_angle(axis, angle)) @ R
            assert (np.linalg.norm(M - turned, axis=(-2, -1)) > distance).all()


def test_a_rotation_gives_the_same_quaternion_and_sign_as_without():
    """The 24 (ties included) and random rotations: the same q, within rounding, same sign."""
    rng = np.random.default_rng(5)
    q = rng.standard_normal((1000, 4))
    for M in (CUBE, ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))):
        assert_allclose(ql.from_matrix(M, orthogonalize=True), ql.from_matrix(M),
                        rtol=0, atol=4 * EPS)


def test_a_symmetric_error_leaves_the_rotation():
    """M = R (I + S), S symmetric and small: the polar factor is R itself."""
    M = [[0.001, -1, 0], [1, -0.001, 0], [0, 0, 1]]
    assert_equal_up_to_sign(ql.from_matrix(M, orthogonalize=True),
                            [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=2 * EPS)


def test_orthogonalize_ignores_tol_but_requires_det_positive():
    scaled = 2 * CUBE[5]
    assert_allclose(ql.from_matrix(scaled, orthogonalize=True), ql.from_matrix(CUBE[5]),
                    rtol=0, atol=EPS)
    with raises("det M > 0", "det M = -1", "reflection", "the input"):
        ql.from_matrix(np.diag([1, 1, -1]), orthogonalize=True)
    with raises("det M > 0", "det M = 0", "item 1"):
        ql.from_matrix([np.eye(3), np.diag([1, 1, 0])], orthogonalize=True)
    with raises("NaN or infinity", "the input"):
        ql.from_matrix(np.full((3, 3), np.nan), orthogonalize=True)


def test_orthogonalize_has_no_pivot_to_force():
    with raises("pivot=None with orthogonalize=True", "got pivot=0"):
        ql.from_matrix(np.eye(3), pivot=0, orthogonalize=True)
