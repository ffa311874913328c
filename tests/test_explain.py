"""ql.explain: the homework's Example ① step by step, exact and decimal steps, and agreement
with from_matrix."""

import re
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, EXAMPLE_1, IDS
from quatlib.relations import FORMULAS
from quatlib.relations import relation_entries
from test_rotation import E4_EXACT, E4_PRINTED, E4_Q

HALF = sp.Rational(1, 2)
R2 = sp.sqrt(2)


def lines(M, **kwargs):
    return str(ql.explain(M, **kwargs)).splitlines()


# --- Example ① as the homework writes it --------------------------------------------

def test_example_1_four_terms_as_written_in_the_homework():
    """'4q_s² = 1 + m11 + m22 + m33 = 1 + 0 + 0 + 0 = 1', and the three others, all 1."""
    assert lines(EXAMPLE_1)[2:6] == [
        "  4q_s² = 1 + m11 + m22 + m33 = 1 + 0 + 0 + 0 = 1",
        "  4q_i² = 1 + m11 − m22 − m33 = 1 + 0 − 0 − 0 = 1",
        "  4q_j² = 1 − m11 + m22 − m33 = 1 − 0 + 0 − 0 = 1",
        "  4q_k² = 1 − m11 − m22 + m33 = 1 − 0 − 0 + 0 = 1",
    ]


def test_example_1_all_the_same_choose_the_first_positive_root():
    """'all the same, choose 1st one'; 'q_s = 0.5 (either sign ok, choose +)'."""
    steps = ql.explain(EXAMPLE_1)
    assert steps.terms == (1, 1, 1, 1) and steps.tied == (0, 1, 2, 3) and steps.pivot == 0
    assert steps.choice == "all four equal 1: the tie rule takes the first, q_s"
    assert steps.root == HALF
    assert lines(EXAMPLE_1)[7].startswith("q_s = √1 / 2 = 1/2   (the positive root")


def test_example_1_three_e43_relations_and_q():
    """'4q_s q_i = m32 − m23', q_i = (1/4)(1/0.5)(0 − 1) = −0.5, likewise q_j, q_k."""
    assert lines(EXAMPLE_1)[8:] == [
        "E-43, the three relations with q_s:",
        "  4q_s q_i = m32 − m23 = 0 − 1 = −1  ⇒  q_i = −1 / (4·1/2) = −1/2",
        "  4q_s q_j = m13 − m31 = 0 − 1 = −1  ⇒  q_j = −1 / (4·1/2) = −1/2",
        "  4q_s q_k = m21 − m12 = 0 − 1 = −1  ⇒  q_k = −1 / (4·1/2) = −1/2",
        "q = (q_s, q_i, q_j, q_k) = (1/2, −1/2, −1/2, −1/2)",
    ]
    assert ql.explain(EXAMPLE_1).q == (HALF, -HALF, -HALF, -HALF)


# --- other cases ---------------------------------------------------------------------

def test_face_half_turn_pivots_on_q_i_exactly():
    """Half-turn about +x: 4q_s² = 1 + 1 + (−1) + (−1) = 0, the largest is 4q_i² = 4, q = (0, 1, 0, 0)."""
    steps = ql.explain(CUBE[7])
    assert steps.exact and steps.pivot == 1 and steps.q == (0, 1, 0, 0)
    text = str(steps)
    assert "4q_s² = 1 + m11 + m22 + m33 = 1 + 1 + (−1) + (−1) = 0" in text
    assert "the largest is 4q_i² = 4: pivot q_i" in text
    assert "4q_s q_i = m32 − m23 = 0 − 0 = 0  ⇒  q_s = 0 / (4·1) = 0" in text


def test_edge_half_turn_two_way_tie():
    """Edge half-turn about +x+y: 4q_i² and 4q_j² tie at 2, q_i wins; 4q_i q_j = m21 + m12."""
    steps = ql.explain(CUBE[18])
    assert steps.choice == "4q_i² and 4q_j² tie at 2, the largest: the tie rule takes the first, q_i"
    assert "4q_i q_j = m21 + m12 = 1 + 1 = 2  ⇒  q_j = 2 / (4·√2/2) = √2/2" in str(steps)


def test_three_way_tie_with_fractions_is_exact():
    """q = (1, 1, 1, 0)/√3 has rational entries (thirds): three terms tie at 4/3."""
    M = [[Fraction(int(x), 3) for x in row] for row in ql.symbolic.rotation_matrix((1, 1, 1, 0)).tolist()]
    steps = ql.explain(M)
    assert steps.exact and steps.terms == (sp.Rational(4, 3),) * 3 + (0,)
    assert steps.choice == ("4q_s², 4q_i² and 4q_j² tie at 4/3, the largest: the tie rule "
                            "takes the first, q_s")
    assert steps.q == (sp.sqrt(3) / 3,) * 3 + (0,)


def test_quarter_turn_is_exact_root_2_over_2():
    """A quarter-turn about +x: q = (√2/2, √2/2, 0, 0) exactly, with the decimals after '≈'."""
    steps = ql.explain(CUBE[1])
    assert steps.q == (R2 / 2, R2 / 2, 0, 0)
    assert "q_s = √2 / 2 = √2/2" in str(steps)
    assert lines(CUBE[1])[-1] == ("q = (q_s, q_i, q_j, q_k) = (√2/2, √2/2, 0, 0) "
                                  "≈ (0.70710678, 0.70710678, 0, 0)")


def test_exact_sympy_matrix_of_example_e4():
    """E-4 with entries √3/2, √2/4, ...: q exactly a unit quaternion, equal to from_matrix."""
    r2, r3, r6 = sp.sqrt(2), sp.sqrt(3), sp.sqrt(6)
    M = sp.Matrix([[r3 / 2, r2 / 4, r2 / 4], [-HALF, r6 / 4, r6 / 4], [0, -r2 / 2, r2 / 2]])
    steps = ql.explain(M)
    assert steps.exact
    assert sp.simplify(sum(x ** 2 for x in steps.q) - 1) == 0
    assert_allclose(np.array(steps.q, dtype=float), ql.from_matrix(E4_EXACT), rtol=0, atol=2 * EPS)
    assert "√3/2" in lines(M)[0]


def test_float_matrix_uses_decimals_to_8_digits():
    """E-4 as printed: decimals of 8 significant digits, the textbook's q to its 6 digits."""
    steps = ql.explain(E4_PRINTED)
    q = ql.from_matrix(E4_PRINTED)
    assert not steps.exact
    assert [f"{x:.6g}" for x in steps.q] == E4_Q
    shown = ", ".join(f"{x:.8g}".replace("-", "−") for x in q)
    assert lines(E4_PRINTED)[-1] == f"q = (q_s, q_i, q_j, q_k) = ({shown})"
    assert "= 1 + 0.8660254 + 0.61237244 + 0.70710678 = 3.1855046" in lines(E4_PRINTED)[2]


def test_integer_valued_floats_still_use_decimals():
    """The identity as floats is explained in decimals, q_s = 1 (no exact √)."""
    steps = ql.explain(np.eye(3))
    assert not steps.exact and steps.q == (1, 0, 0, 0)
    assert "decimals to 8 digits" in lines(np.eye(3))[0]


# --- forced pivots -----------------------------------------------------------------

def test_forced_pivot_that_fails_explains_why():
    """pivot=0 on a half-turn: '4q_s² = 0: cannot divide by q_s', no root, no q."""
    steps = ql.explain(CUBE[7], pivot=0)
    assert steps.q is None and steps.root is None
    assert lines(CUBE[7], pivot=0)[-2:] == ["pivot=0 forces q_s; the largest term is 4q_i² = 4",
                                            "4q_s² = 0: cannot divide by q_s"]


def test_forced_pivot_with_a_negative_rounded_term():
    """A float half-turn off by 2⁻³⁰ (within tol) has 4q_s² = −2⁻³⁰ ≤ 0: still no division."""
    M = np.diag([1, -1, -1 - 2.0 ** -30])
    assert lines(M, pivot=0)[-1] == "4q_s² = −9.3132257e−10 ≤ 0: cannot divide by q_s"
    assert r"4q_s^2 = -9.3132257 \cdot 10^{-10} \le 0" in ql.explain(M, pivot=0)._repr_latex_()
    with pytest.raises(ql.SingularityError):
        ql.from_matrix(M, pivot=0)


def test_forced_pivot_that_is_not_the_largest():
    """pivot=1 on E-4: it says so, and q agrees with from_matrix(pivot=1)."""
    steps = ql.explain(E4_PRINTED, pivot=1)
    assert steps.choice == "pivot=1 forces q_i; the largest term is 4q_s² = 3.1855046"
    assert_allclose(steps.q, ql.from_matrix(E4_PRINTED, pivot=1), rtol=0, atol=2 * EPS)
    assert ql.explain(CUBE[0], pivot=0).choice == "pivot=0 forces q_s (also the largest)"


@pytest.mark.parametrize("pivot", [0, 1, 2, 3])
def test_forced_pivot_fails_exactly_where_from_matrix_does(pivot):
    """For each forced pivot, q is None on exactly the items SingularityError lists."""
    with pytest.raises(ql.SingularityError) as failure:
        ql.from_matrix(CUBE, pivot=pivot)
    assert [n for n, M in enumerate(CUBE) if ql.explain(M, pivot=pivot).q is None] == \
        failure.value.items


# --- agreement with from_matrix ------------------------------------------------------

@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_exact_steps_agree_with_from_matrix_on_the_24(M):
    """Same pivot as choose_pivot, and q = from_matrix(M) to 1 eps (0, ±1/2, ±√2/2, ±1)."""
    steps = ql.explain(M)
    assert steps.exact and steps.pivot == ql.choose_pivot(ql.pivot_terms(M))
    assert_allclose(np.array(steps.q, dtype=float), ql.from_matrix(M), rtol=0, atol=EPS)
    assert_array_equal(np.array(steps.terms, dtype=float), ql.pivot_terms(M))


def test_decimal_steps_agree_with_from_matrix_on_random_rotations():
    """Random float rotations, every pivot: the same q as from_matrix, to 2 eps."""
    rng = np.random.default_rng(43)
    q = rng.normal(size=(20, 4))
    for M in ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)):
        for pivot in (None, 0, 1, 2, 3):
            assert_allclose(ql.explain(M, pivot=pivot).q, ql.from_matrix(M, pivot=pivot),
                            rtol=0, atol=2 * EPS)


def test_formulas_are_the_relations():
    """The written formulas (FORMULAS) evaluate to relation_entries on a random matrix."""
    m = np.random.default_rng(7).normal(size=(3, 3))
    written = [[sum(c * (1 if e is None else m[e]) for c, e in FORMULAS[p][r]) for r in range(4)]
               for p in range(4)]
    assert_allclose(written, relation_entries(m), rtol=0, atol=4 * EPS)
    assert FORMULAS[0][1] == ((1, (2, 1)), (-1, (1, 2)))          # m32 − m23


# --- LaTeX ----------------------------------------------------------------------------

@pytest.mark.parametrize("M, pivot", [(EXAMPLE_1, None), (CUBE[7], 0), (E4_PRINTED, None),
                                      (CUBE[1], None)], ids=["example_1", "fails", "e4", "quarter"])
def test_latex_is_one_aligned_block_with_one_line_per_step(M, pivot):
    """$$\\begin{aligned} ... \\end{aligned}$$, balanced braces, no Unicode, a line per text line."""
    latex = ql.explain(M, pivot=pivot)._repr_latex_()
    assert latex.startswith("$$\\begin{aligned}\n") and latex.endswith("\n\\end{aligned}$$")
    depth = 0
    for char in latex:
        depth += {"{": 1, "}": -1}.get(char, 0)
        assert depth >= 0
    assert depth == 0
    assert not re.search(r"[^\x00-\x7f]", latex)
    body = latex.removeprefix("$$\\begin{aligned}\n").removesuffix("\n\\end{aligned}$$")
    assert len(body.split(" \\\\\n")) == len(lines(M, pivot=pivot))


def test_latex_of_example_1():
    """The E-43 line in LaTeX: fractions, not slashes."""
    latex = ql.explain(EXAMPLE_1)._repr_latex_()
    assert (r"4q_s q_i = m_{32} - m_{23} = 0 - 1 = -1 \;\Rightarrow\; "
            r"q_i = \frac{-1}{4 \cdot \frac{1}{2}} = - \frac{1}{2}") in latex


# --- bad input -----------------------------------------------------------------------

@pytest.mark.parametrize("M", [np.zeros((3, 4)), 2 * np.eye(3), np.diag([1, 1, -1]),
                               [[1, 0, 0], [0, 1, 0], [0, 0, None]]],
                         ids=["shape", "not_orthogonal", "reflection", "none_entry"])
def test_bad_matrix_raises_as_from_matrix_does(M):
    """The same ValueError as from_matrix, from the same validation."""
    with pytest.raises(ValueError) as expected:
        ql.from_matrix(M)
    with pytest.raises(ValueError) as got:
        ql.explain(M)
    assert str(got.value) == str(expected.value)


def test_a_stack_is_refused_naming_its_shape():
    with pytest.raises(ValueError, match=r"one matrix, shape \(3, 3\); got shape \(24, 3, 3\)"):
        ql.explain(CUBE)


@pytest.mark.parametrize("pivot", [4, -1, 1.0, True, "q_s"])
def test_bad_pivot_raises(pivot):
    with pytest.raises(ValueError, match="expected pivot=None or 0, 1, 2, 3"):
        ql.explain(EXAMPLE_1, pivot=pivot)
