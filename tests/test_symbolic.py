"""The single definition: sympy checks E-39, E-42 and E-43, and the numbers agree with it."""

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose

import quatlib as ql
from conftest import CUBE, EPS, KINDS
from quatlib import symbolic

Q = symbolic.Q
R = symbolic.rotation_matrix()
QQ = sp.Matrix(Q) * sp.Matrix(Q).T  # q qᵀ

rng = np.random.default_rng(1987)
RANDOM_Q = rng.normal(size=(5, 4))
RANDOM_Q /= np.linalg.norm(RANDOM_Q, axis=-1, keepdims=True)


def is_zero(matrix):
    return sp.expand(matrix) == sp.zeros(*matrix.shape)


def test_rotation_matrix_is_the_jacobian_of_q_v_q_conjugate():
    """E-39: R(q) (times |q|²) is d(q v q*)/dv, exactly."""
    v = sp.symbols("x y z", real=True)
    assert is_zero(symbolic.rotate(Q, v).jacobian(v) - R)


def test_relation_matrix_of_rotation_matrix_is_4_q_qT_on_the_unit_sphere():
    """K(R(q)) = 4 q qᵀ once q_s² + q_i² + q_j² + q_k² = 1."""
    D = symbolic.relation_matrix(R) - 4 * QQ
    assert D.applyfunc(symbolic.on_unit_sphere) == sp.zeros(4, 4)


def test_e43_holds_for_any_q_but_e42_needs_a_unit_q():
    """Off the diagonal (E-43) K = 4 q qᵀ for every q; on it (E-42) K - 4 q qᵀ = 1 - |q|²."""
    D = sp.expand(symbolic.relation_matrix(R) - 4 * QQ)
    assert D - sp.diag(*[D[p, p] for p in range(4)]) == sp.zeros(4, 4)
    assert [D[p, p] for p in range(4)] == [sp.expand(1 - sum(c**2 for c in Q))] * 4


def test_trace_of_relation_matrix_is_4_for_any_matrix():
    """The four E-42 terms sum to 4 whatever the m's: the largest is at least 1."""
    assert sp.expand(symbolic.relation_matrix().trace()) == 4


@pytest.mark.parametrize("p", range(4), ids=ql.COMPONENTS)
def test_pivot_formulas_give_q_back(p):
    """With m = R(q), each E-43 formula of pivot q_p gives back its component of q."""
    m = dict(zip(symbolic.M, R))
    for eq in symbolic.pivot_formulas(p)[1:]:
        assert sp.cancel(eq.rhs.subs(m)) == eq.lhs


@pytest.mark.parametrize("q", RANDOM_Q)
def test_to_matrix_agrees_with_sympy_quaternion(q):
    """The numeric R(q) equals sympy's own Quaternion.to_rotation_matrix within 4 eps."""
    expected = np.array(sp.Quaternion(*q).to_rotation_matrix(), dtype=float)
    assert_allclose(ql.to_matrix(q), expected, rtol=0, atol=4 * EPS)


def test_numeric_relation_matrix_is_4_q_qT():
    """On random rotations the numeric K is 4 q qᵀ within 16 eps (entries up to 4)."""
    K = ql.relation_matrix(ql.to_matrix(RANDOM_Q))
    assert_allclose(K, 4 * RANDOM_Q[:, :, None] * RANDOM_Q[:, None, :], rtol=0, atol=16 * EPS)


def test_sympy_from_rotation_matrix_gives_zero_for_half_turns():
    """Documents a sympy limitation (seen in 1.14), not a quatlib promise.

    sympy's Quaternion.from_rotation_matrix takes the signs of q_i, q_j, q_k from
    sign(m32 - m23) etc., which is sign(0) = 0 for every half-turn, so it returns the
    zero quaternion: it cannot serve as an oracle here. If this test starts failing,
    sympy has fixed it.
    """
    half_turns = [M for M, kind in zip(CUBE, KINDS) if "half-turn" in kind]
    assert len(half_turns) == 9
    for M in half_turns:
        q = sp.Quaternion.from_rotation_matrix(sp.Matrix(M))
        assert [q.a, q.b, q.c, q.d] == [0, 0, 0, 0]


def test_k_of_any_matrix_gives_trace_of_r_transpose_m():
    """qᵀ K(M) q = |q|² + trace(R(q)ᵀ M) for every q and every M, not only rotations.

    With R(q) the rotation of q times |q|² (E-39) and K the E-42/E-43 matrix. So for unit q,
    the rotation nearest M (largest trace(Rᵀ M)) has q the top eigenvector of K: that is how
    from_matrix(orthogonalize=True) finds it.
    """
    q = sp.Matrix(Q)
    K = symbolic.relation_matrix()
    assert sp.expand((q.T * K * q)[0] - (q.T * q)[0] - (R.T * symbolic.M).trace()) == 0
