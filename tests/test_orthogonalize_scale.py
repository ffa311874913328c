"""orthogonalize=True on any scale and any conditioning: s·R gives R's quaternion, an
ill-conditioned M a rotation as accurate as numpy's SVD gives, and det M > 0 is decided
without overflow, underflow or rounding noise."""

import warnings

import mpmath
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, assert_equal_up_to_sign, raises


def random_rotations(n, seed):
    q = np.random.default_rng(seed).standard_normal((n, 4))
    return ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))


def ill_conditioned(n, singular_values, seed):
    """Rotation · diag(singular_values) · rotation: the last singular value's sign is det M's."""
    return (random_rotations(n, seed) @ np.diag(singular_values)
            @ random_rotations(n, seed + 1))


def nearest_exactly(M):
    """The rotation nearest M (det M > 0) from a 40-digit SVD: the reference for both methods."""
    with mpmath.workdps(40):
        U, _, V = mpmath.svd_r(mpmath.matrix(M.tolist()))
        return np.array((U * V).tolist(), dtype=object)


def error_in_eps(R, exact):
    with mpmath.workdps(40):
        return float(max(abs(mpmath.mpf(float(r)) - e) for r, e in zip(R.flat, exact.flat))) / EPS


def no_warnings():
    context = warnings.catch_warnings()
    context.__enter__()
    warnings.simplefilter("error")
    return context


@pytest.mark.parametrize("scale", [1e-300, 1e-200, 1e-110, 1e-16, 1e-8, 1e-2, 1e2, 1e155, 1e200,
                                   1e300, np.finfo(float).max])
def test_any_positive_scale_gives_the_quaternion_of_r(scale):
    """s·R with s from 1e-300 to the largest float: R's quaternion, sign included, to ~1 eps
    (it used to drift as 1/s: 1e8 eps at s = 1e-8, nonsense at 1e-16, refused beyond 1e155)."""
    R = np.concatenate([CUBE, random_rotations(500, 3)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        q = ql.from_matrix(scale * R, orthogonalize=True)
    assert_allclose(q, ql.from_matrix(R), rtol=0, atol=2 * EPS)


@pytest.mark.parametrize("scale", [1e200, np.finfo(float).max])
def test_a_huge_identity_is_the_identity(scale):
    """1e200 I gave (0, 0, 0, 0) silently, finfo.max I NaN with RuntimeWarnings."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert_array_equal(ql.from_matrix(scale * np.eye(3), orthogonalize=True), [1, 0, 0, 0])


def test_subnormal_matrices_give_the_rotation_nearest_what_is_left_of_them():
    """Entries below 2.2e-308 keep fewer digits; the answer is the nearest rotation of what
    they keep, to ~1 eps (numpy's SVD of the same matrices, scaled up, is off by up to 20 eps)."""
    M = 1e-310 * random_rotations(20, 4)
    R = ql.to_matrix(ql.from_matrix(M, orthogonalize=True))
    errors = [error_in_eps(r, nearest_exactly(np.ldexp(m, 1000))) for m, r in zip(M, R)]
    assert max(errors) <= 2


@pytest.mark.parametrize("scale", [1e155, 1e-110, 1e300, 1e-300])
def test_det_m_of_a_scaled_rotation_is_decided_positive(scale):
    """det(1e155 R) overflows and det(1e-110 R) underflows: once refused as "det M = nan"/"= 0".
    A positive scale changes nothing: the rotation is R itself."""
    R = random_rotations(20, 5)
    q = ql.from_matrix(scale * R, orthogonalize=True)
    assert_allclose(ql.to_matrix(q), R, rtol=0, atol=8 * EPS)


@pytest.mark.parametrize("scale, det", [(1e200, "-1e+600"), (1e-200, "-1e-600"), (1, "-1")])
def test_a_scaled_reflection_is_refused_with_its_det(scale, det):
    with raises("det M > 0", f"det M = {det}", "reflection", "the input"):
        ql.from_matrix(scale * np.diag([1, 1, -1]), orthogonalize=True)


def test_nearly_singular_matrices_with_det_positive_are_all_accepted():
    """Singular values 1, 1e-10, 1e-10: det M = 1e-20 > 0, far above its rounding error in M's
    own entries (1e-26); the cofactor formula's rounding (1e-16) called 849 of 2000 reflections."""
    ql.from_matrix(ill_conditioned(2000, [1, 1e-10, 1e-10], 6), orthogonalize=True)
    with raises("det M > 0", "reflection", "items 0, 1, 2, 3, 4, 5, ... (2000 of 2000)"):
        ql.from_matrix(ill_conditioned(2000, [1, 1e-10, -1e-10], 6), orthogonalize=True)


@pytest.mark.parametrize("singular_values", [(1, 1e-10, 1e-10), (1, 1e-5, 1e-8), (1, 1, 1e-12),
                                             (1, 0.5, 0.2), (1, 0.999, 0.998)],
                         ids=["kappa 5e9", "kappa 1e5", "kappa 1", "far", "near the switch"])
def test_ill_conditioned_matrices_are_as_accurate_as_the_svd(singular_values):
    """Against a 40-digit polar factor: the errors no larger than the SVD's (U Vᵀ: both are
    random; the median and the largest of 25 within 2 times and an eps: at kappa 5e9 the
    SVD's own error varies by half between numpy builds and CPUs, and on an AMD EPYC here the
    median of ours was 1.75 times the SVD's for this seed, 0.98-1.53 times over three seeds of
    100), and at most 2 eps times s1 / (s2 + s3), the bound that conditioning sets; eigh of K
    was 3-6 times worse."""
    M = ill_conditioned(25, singular_values, 7)
    U, _, Vt = np.linalg.svd(M)
    ours, svd = [], []
    for m, R, polar in zip(M, ql.to_matrix(ql.from_matrix(M, orthogonalize=True)), U @ Vt):
        exact = nearest_exactly(m)
        ours.append(error_in_eps(R, exact))
        svd.append(error_in_eps(polar, exact))
    kappa = max(1, singular_values[0] / (singular_values[1] + singular_values[2]))
    assert max(ours) <= 2 * max(svd) + 1, (max(ours), max(svd))
    assert np.median(ours) <= 2 * np.median(svd) + 1, (np.median(ours), np.median(svd))
    assert max(ours) <= 2 * kappa, (max(ours), max(svd))


def test_a_rotation_is_still_taken_as_is():
    """The 24 and random rotations: the same q (and sign) as without orthogonalizing, as before."""
    for M in (CUBE, random_rotations(1000, 8)):
        assert_allclose(ql.from_matrix(M, orthogonalize=True), ql.from_matrix(M), rtol=0,
                        atol=4 * EPS)


def test_measured_rotations_scaled_agree_with_unscaled():
    """Scaling a measured (non-orthogonal) matrix does not move its nearest rotation either."""
    rng = np.random.default_rng(9)
    M = random_rotations(300, 9) + 1e-3 * rng.uniform(-1, 1, (300, 3, 3))
    q = ql.from_matrix(M, orthogonalize=True)
    for scale in (1e-250, 3.0, 1e250):
        assert_equal_up_to_sign(ql.from_matrix(scale * M, orthogonalize=True), q, atol=4 * EPS)
