"""The 40-digit references, and from_matrix's accuracy against them (the benchmark's figures)."""

import mpmath
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import quatlib as ql
from conftest import EPS
from course import precision

N = 5000


@pytest.fixture(scope="module")
def cases():
    rng = np.random.default_rng(7)
    random = precision.exact_quaternions(rng.standard_normal((N, 4)))
    near = precision.exact_near_half_turns(rng.standard_normal((N, 3)), rng.uniform(0, 1e-6, N))
    return {name: (precision.rounded_matrices(q), q)
            for name, q in [("random", random), ("near half-turns", near)]}


@pytest.mark.parametrize("name", ["random", "near half-turns"])
@pytest.mark.parametrize("options", [{}, {"check": False}, {"orthogonalize": True}], ids=str)
def test_from_matrix_is_within_1_5_eps_of_the_exact_quaternion(cases, name, options):
    M, q = cases[name]
    assert precision.errors_in_eps(ql.from_matrix(M, **options), q).max() <= 1.5


def test_always_q_s_loses_digits_near_the_half_turn(cases):
    """Forcing q_s = sin(δ/2) < 5e-7: errors of thousands of eps, and where δ² < eps,
    4q_s² = 1 + m11 + m22 + m33 rounds to 0 and E-43 cannot divide at all."""
    M, q = cases["near half-turns"]
    zero = ql.pivot_terms(M)[:, 0] <= 0
    assert 0 < zero.sum() < 100
    with pytest.raises(ql.SingularityError) as info:
        ql.from_matrix(M, pivot=0)
    assert info.value.items == np.flatnonzero(zero).tolist()
    assert precision.errors_in_eps(ql.from_matrix(M[~zero], pivot=0), q[~zero]).max() > 1000


def test_references_are_unit_to_40_digits(cases):
    for _, q in cases.values():
        with mpmath.workdps(precision.DIGITS):
            norm2 = np.sum(q[:100] * q[:100], axis=-1)
            assert max(abs(x - 1) for x in norm2) < mpmath.mpf(10) ** -38


def test_near_half_turn_keeps_the_digits_of_a_tiny_delta():
    """q_s = sin(δ/2) to full precision even for δ = 1e-12, where π - δ in float64 would not."""
    q = precision.exact_near_half_turns([0, 0, 2], 1e-12)
    with mpmath.workdps(precision.DIGITS):
        assert abs(q[0] - mpmath.sin(mpmath.mpf(1e-12) / 2)) < mpmath.mpf(10) ** -50
        assert q[1] == q[2] == 0 and abs(q[3] - mpmath.cos(mpmath.mpf(1e-12) / 2)) < 1e-39


def test_matrices_are_rounded_once():
    """The entries of R(q) are the correctly rounded exact ones: (1/3)-type values included."""
    q = precision.exact_quaternions([1, 1, 1, 0])                   # q / √3
    M = precision.rounded_matrices(q)
    assert M[0, 0] == 1 / 3 and M[0, 1] == 2 / 3 and M[2, 2] == -1 / 3


def test_errors_are_up_to_sign_and_in_eps():
    q = precision.exact_quaternions([1, 0, 0, 0])
    assert_array_equal(precision.errors_in_eps([[1 + 2 * EPS, 0, 0, 0], [-1, 0, 0, EPS]], q),
                       [2, 1])


def test_bad_input_says_what_was_expected():
    with pytest.raises(ValueError, match=r"expected a quaternion .* got shape \(3,\)"):
        precision.exact_quaternions([1, 0, 0])
    with pytest.raises(ValueError, match="expected an axis"):
        precision.exact_near_half_turns([1, 0], 0.1)


def test_peers_in_quatlib_order():
    """scipy's and sympy's answers, scalar first; sympy's zero quaternion for a half-turn."""
    M = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]])                 # Example ①
    assert_array_equal(precision.scipy_from_matrix(M), [-0.5, 0.5, 0.5, 0.5])
    assert_array_equal(precision.scipy_from_matrix(M, canonical=True), [0.5, -0.5, -0.5, -0.5])
    assert_array_equal(precision.sympy_from_matrix([M, np.diag([1, -1, -1])]),
                       [[0.5, -0.5, -0.5, -0.5], [0, 0, 0, 0]])


def test_a_complex_or_missing_answer_counts_as_no_answer():
    """Near a half-turn 1 + m11 + m22 + m33 can round below 0: sympy's root is imaginary."""
    rng = np.random.default_rng(8)
    q = precision.exact_near_half_turns(rng.standard_normal((40, 3)), 1e-10)
    M = precision.rounded_matrices(q)
    answer = precision.sympy_from_matrix(M)
    assert np.iscomplexobj(answer)
    imaginary = (answer.imag != 0).any(axis=-1)
    assert 0 < imaginary.sum() < 40
    errors = precision.errors_of(precision.sympy_from_matrix, M, q)
    assert (np.isinf(errors) == imaginary).all()
