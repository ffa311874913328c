"""The answer keys (course.keys) against facts known without them: exact values, counts by
kind, the homework's own numbers. The self-check of each exercise must call its key correct
(tests/test_checks.py); here the key itself is checked."""

import numpy as np
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, KINDS
from course.checks.after_due import LOCKED_MATRIX
from course.exercises import exercise

HALF_TURNS = [n for n, kind in enumerate(KINDS) if kind.endswith("half-turn")]
THIRD_TURNS = [n for n, kind in enumerate(KINDS) if kind == "third-turn"]


def key(id):
    """The key's last answer value (the one judged; 1.1's terms and 3.4's function come first)."""
    return exercise(id).key()[-1]


def test_1_1_the_four_terms_sum_to_4():
    assert sp.expand(key("1.1")) == 4


def test_2_1_24_distinct_signed_permutations_with_det_1():
    M = np.asarray(key("2.1"))
    assert M.shape == (24, 3, 3) and len({m.tobytes() for m in M}) == 24
    assert set(np.unique(M)) == {-1, 0, 1} and (np.abs(M).sum(axis=1) == 1).all()
    assert all(round(np.linalg.det(m)) == 1 for m in M)


def test_2_2_every_product_is_exactly_the_identity():
    assert_array_equal(key("2.2"), np.broadcast_to(np.eye(3, dtype=int), (24, 3, 3)))


def test_3_1_m_hand_is_a_half_turn_about_x_plus_y():
    """q = (0, √2/2, √2/2, 0): the half-turn about (1, 1, 0)/√2, pivot q_i by the tie rule."""
    assert_allclose(key("3.1"), [0, np.sqrt(0.5), np.sqrt(0.5), 0], rtol=0, atol=EPS)


def test_3_2_pivots_by_the_largest_term_ties_to_the_first():
    assert np.bincount(key("3.2"), minlength=4).tolist() == [15, 5, 3, 1]


def test_3_3_the_eight_third_turns_with_the_signs_of_e43():
    signs = key("3.3")
    assert sorted(signs) == THIRD_TURNS
    for n, s in signs.items():
        M = CUBE[n]
        assert s == (1, np.sign(M[2, 1] - M[1, 2]), np.sign(M[0, 2] - M[2, 0]),
                     np.sign(M[1, 0] - M[0, 1]))


def test_3_4_each_q_gives_its_matrix_with_the_pivot_positive():
    e23, q = exercise("3.4").key()
    assert_allclose(e23(CUBE[18]), q[18], rtol=0, atol=EPS)
    assert_allclose(ql.to_matrix(q), CUBE, rtol=0, atol=4 * EPS)
    largest = np.argmax(np.round(np.abs(q), 12), axis=1)
    assert (q[np.arange(24), largest] > 0).all()


def test_3_5_always_q_s_fails_on_the_nine_half_turns():
    assert key("3.5") == HALF_TURNS


def test_4_1_scipy_flips_where_q_s_ties_with_a_vector_component():
    """scipy breaks ties towards the vector part: the seven where q_s ties and wins here."""
    flips = key("4.1")
    terms = 1 + np.einsum("nii->n", CUBE)                       # 4q_s²
    assert len(flips) == 7
    for n in flips:
        diag = np.diagonal(CUBE[n])
        assert terms[n] == (1 + 2 * diag - np.trace(CUBE[n])).max()   # a vector term ties


def test_6_1_locked_where_m31_is_plus_or_minus_one():
    assert key("6.1") == [n for n in range(24) if abs(CUBE[n, 2, 0]) == 1]


def test_6_2_both_triples_give_the_locked_matrix_with_different_kappa():
    triples = key("6.2")
    for t in triples:
        assert_allclose(ql.from_opk(*np.radians(t)), LOCKED_MATRIX, rtol=0, atol=1e-12)
    assert triples[0][2] != triples[1][2]


def test_7_1_hughes_fails_on_three_edge_half_turns():
    assert key("7.1") == [19, 21, 23]
    assert all(KINDS[n] == "edge half-turn" for n in key("7.1"))
