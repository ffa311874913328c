"""ql.checks: every verdict each self-check can give, and what counts as misuse."""

import numpy as np
import pytest
import sympy as sp

import quatlib as ql
from conftest import CUBE, EXAMPLE_1
from quatlib import checks

K = ql.symbolic.relation_matrix()
MMT = CUBE @ CUBE.transpose(0, 2, 1)
Q = ql.from_matrix(CUBE)
PIVOTS = ql.choose_pivot(ql.pivot_terms(CUBE))
HALF_TURNS = [n for n, kind in enumerate(ql.cube_kinds()) if kind.endswith("half-turn")]
THIRD_TURNS = [n for n, kind in enumerate(ql.cube_kinds()) if kind == "third-turn"]
SIGNS = {n: tuple(np.sign(Q[n]).astype(int)) for n in THIRD_TURNS}


def replaced(a, index, value):
    """A copy of array a with a[index] = value (upcast to hold it)."""
    a = np.array(a, dtype=object if isinstance(value, str) else np.result_type(np.asarray(a), value))
    a[index] = value
    return a


def with_sign(signs, n, r, value):
    """A copy of the signs dict with component r of matrix n set to value."""
    s = dict(signs)
    s[n] = tuple(value if k == r else x for k, x in enumerate(s[n]))
    return s


CASES = {
    # notebook 01
    "sum: correct": (checks.check_sum_of_terms, [K.trace()], "correct",
                     "correct: the four E-42 terms sum to 4 for every matrix"),
    "sum: typed 4": (checks.check_sum_of_terms, [4], "wrong", "4 is the number, but show it"),
    "sum: one matrix": (checks.check_sum_of_terms, [ql.pivot_terms(EXAMPLE_1).sum()], "wrong",
                        "4.0 is the number, but show it for every matrix"),
    "sum: wrong number": (checks.check_sum_of_terms, [5], "wrong", "sum to 4 for every matrix, not 5"),
    "sum: two terms": (checks.check_sum_of_terms, [K[0, 0] + K[1, 1]], "wrong",
                       "the sum expands to 2*m11 + 2, not 4"),
    "sum: other symbol": (checks.check_sum_of_terms, [K[0, 0] + sp.Symbol("x")], "wrong",
                          "in m11 ... m33 only; it also has x"),
    "sum: text": (checks.check_sum_of_terms, ["four"], "wrong",
                  "expected a sympy expression in m11 ... m33; got str 'four'"),
    # notebook 02, step 1
    "24: correct": (checks.check_24, [CUBE], "correct", "correct: all 24 rotations, each once"),
    "24: any order, any form": (checks.check_24, [[m.tolist() for m in CUBE[::-1]]], "correct",
                                "correct: all 24"),
    "24: one matrix": (checks.check_24, [CUBE[0]], "wrong",
                       "expected a list of 3×3 matrices (shape (n, 3, 3)); got shape (3, 3)"),
    "24: text": (checks.check_24, ["x"], "wrong", "got str 'x'"),
    "24: not 0 or 1": (checks.check_24, [replaced(CUBE, (2, 0, 0), 0.5)], "wrong",
                       "matrix 2 has entries other than 0 and ±1"),
    "24: a column of zeros": (checks.check_24, [replaced(CUBE, (4, 1, 1), 0)], "wrong",
                              "matrix 4 has a column that is not one ±1 and two 0s"),
    "24: two axes on one": (checks.check_24, [[[[1, 0, 0], [0, 0, 0], [0, 1, 1]]]], "wrong",
                            "matrix 0 sends two axes onto the same axis, so M Mᵀ ≠ I"),
    "24: reflection": (checks.check_24, [replaced(CUBE, (5, 2), -CUBE[5, 2])], "wrong",
                       "matrix 5 has det −1: a reflection, not a rotation"),
    "24: twice": (checks.check_24, [np.concatenate([CUBE[:23], CUBE[3:4]])], "wrong",
                  "matrix 3 appears twice (again as matrix 23)"),
    "24: three times": (checks.check_24, [[CUBE[0]] * 3], "wrong",
                        "matrix 0 appears 3 times (again as matrices 1, 2)"),
    "24: missing two": (checks.check_24, [CUBE[:22]], "wrong",
                        "you found 22 of 24; missing: 2 half-turns about edge axes"),
    "24: missing kinds": (checks.check_24, [CUBE[1:17]], "wrong",
                          "you found 16 of 24; missing: the identity, a third-turn about a body "
                          "diagonal and 6 half-turns about edge axes"),
    # notebook 02, step 2
    "MMt: correct": (checks.check_orthogonal, [MMT], "correct",
                     "correct: M Mᵀ = I for all 24, exactly (integer arithmetic)"),
    "MMt: floats": (checks.check_orthogonal, [MMT.astype(float)], "correct", "to rounding"),
    "MMt: M.T on a stack": (checks.check_orthogonal, [np.einsum("nij,jkm->nik", CUBE, CUBE.T)
                                                      .transpose(1, 2, 0)], "wrong",
                            "shape (3, 3, 24): on a stack, M.T reverses all three axes"),
    "MMt: shape": (checks.check_orthogonal, [MMT[:3]], "wrong",
                   "expected the 24 products M Mᵀ, shape (24, 3, 3); got shape (3, 3, 3)"),
    "MMt: a bool": (checks.check_orthogonal, [True], "wrong", "got bool True"),
    "MMt: M M": (checks.check_orthogonal, [CUBE @ CUBE], "wrong", "these are M M, not M Mᵀ"),
    "MMt: one off": (checks.check_orthogonal, [replaced(MMT, (6, 0, 1), 1)], "wrong",
                     "product 6 is not I but [[1.0, 1.0, 0.0]"),
    # notebook 03, step 3
    "q: correct": (checks.check_quaternion, [CUBE[18], Q[18]], "correct",
                   "correct: R(q) = M, with the pivot component positive"),
    "q: rounded by hand": (checks.check_quaternion, [CUBE[18], [0, 0.707, 0.707, 0]], "correct",
                           "correct"),
    "q: exact sympy": (checks.check_quaternion, [CUBE[1], ql.explain(CUBE[1]).q], "correct",
                       "correct"),
    "q: up to sign": (checks.check_quaternion, [CUBE[18], -Q[18]], "wrong",
                      "q is right up to sign: q and −q are the same rotation, but algorithm "
                      "E.2.3 takes the root of the pivot, q_i, positive"),
    "q: not halved": (checks.check_quaternion, [EXAMPLE_1, 2 * Q[11]], "wrong",
                      "|q| = 2, not 1, but q/|q| is right"),
    "q: inverse": (checks.check_quaternion, [EXAMPLE_1, Q[11] * [1, -1, -1, -1]], "wrong",
                   "q is the inverse rotation (its matrix is Mᵀ)"),
    "q: scalar last": (checks.check_quaternion, [CUBE[3], np.roll(Q[3], -1)], "wrong",
                       "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"),
    "q: not unit": (checks.check_quaternion, [EXAMPLE_1, [1, 1, 0, 0]], "wrong",
                    "|q| = 1.414, not 1: not a unit quaternion"),
    "q: another rotation": (checks.check_quaternion, [EXAMPLE_1, [1, 0, 0, 0]], "wrong",
                            "R(q) ≠ M: q is another rotation; ql.explain(M) shows the steps"),
    "q: shape": (checks.check_quaternion, [EXAMPLE_1, [1, 0, 0]], "wrong",
                 "expected q = (q_s, q_i, q_j, q_k), shape (4,); got shape (3,)"),
    "q: all 24": (checks.check_quaternion, [CUBE, Q], "correct",
                  "correct: all 24: R(q) = M, each with its pivot component positive"),
    "q: 2 of 24": (checks.check_quaternion, [CUBE, Q * np.where(np.isin(np.arange(24), [3, 9]),
                                                                -1, 1)[:, None]], "wrong",
                   "2 of 24 wrong; item 3: q is right up to sign"),
    # notebook 03: pivots
    "pivots: correct": (checks.check_pivots, [PIVOTS], "correct",
                        "correct: q_s for 15, q_i for 5, q_j for 3, q_k for 1"),
    "pivots: names": (checks.check_pivots, [[ql.COMPONENTS[p] for p in PIVOTS]], "correct",
                      "correct"),
    "pivots: tie lost": (checks.check_pivots, [replaced(PIVOTS, 18, 2)], "wrong",
                         "1 of 24 wrong; the first, matrix 18: 4q_i² and 4q_j² tie at 2, the "
                         "largest: the tie rule takes the first, q_i, not q_j"),
    "pivots: always q_s": (checks.check_pivots, [[0] * 24], "wrong",
                           "9 of 24 wrong; the first, matrix 7: 4q_s² = 0 is not the largest term"),
    "pivots: too few": (checks.check_pivots, [PIVOTS[:3]], "wrong",
                        "expected 24 pivots, one per matrix in ql.cube_rotations() order; got "
                        "shape (3,)"),
    "pivots: text": (checks.check_pivots, ["q_s"], "wrong", "expected 24 pivots"),
    "pivots: bad entry": (checks.check_pivots, [replaced(PIVOTS, 5, "x")], "wrong",
                          "pivot 5 is 'x': expected 0, 1, 2, 3 or 'q_s', 'q_i', 'q_j', 'q_k'"),
    # notebook 03: four-way ties
    "ties: correct": (checks.check_four_way_ties, [SIGNS], "correct",
                      "correct: 8 third-turns about body diagonals tie four ways"),
    "ties: not a dict": (checks.check_four_way_ties, [THIRD_TURNS], "wrong",
                         "expected a dict {n: (sign of q_s, q_i, q_j, q_k)}"),
    "ties: one found": (checks.check_four_way_ties, [{11: SIGNS[11]}], "wrong",
                        "you found 1 of 8 that tie four ways; missing: 7 third-turns about body "
                        "diagonals"),
    "ties: not a tie": (checks.check_four_way_ties, [{**SIGNS, 0: (1, 1, 1, 1)}], "wrong",
                        "matrix 0 does not tie four ways: the largest is 4q_s² = 4: pivot q_s"),
    "ties: bad key": (checks.check_four_way_ties, [{"x": (1, 1, 1, 1)}], "wrong",
                      "expected matrix numbers n from 0 to 23; got 'x'"),
    "ties: three signs": (checks.check_four_way_ties, [{**SIGNS, 10: (1, 1, 1)}], "wrong",
                          "matrix 10: expected four signs, +1 or -1"),
    "ties: q_s negative": (checks.check_four_way_ties, [with_sign(SIGNS, 12, 0, -1)], "wrong",
                           "matrix 12: the tie rule takes q_s as the pivot, and its root positive"),
    "ties: a wrong sign": (checks.check_four_way_ties, [with_sign(SIGNS, 13, 2, -SIGNS[13][2])],
                           "wrong", "matrix 13: the sign of q_j is wrong"),
    # notebook 03, step 4
    "fails: correct": (checks.check_failing, [HALF_TURNS], "correct",
                       "correct: dividing by q_s fails on exactly these 9, 3 half-turns about "
                       "face axes and 6 half-turns about edge axes"),
    "fails: as a set of numpy ints": (checks.check_failing, [set(np.array(HALF_TURNS))], "correct",
                                      "correct"),
    "fails: a third-turn": (checks.check_failing, [HALF_TURNS + [10]], "wrong",
                            "matrix 10 does not fail: 4q_s² = 1 there"),
    "fails: twice": (checks.check_failing, [[7, 8, 7]], "wrong", "matrix 7 is listed twice"),
    "fails: missing": (checks.check_failing, [[7, 8]], "wrong",
                       "you found 2 of 9 that fail; missing: a half-turn about a face axis and 6 "
                       "half-turns about edge axes"),
    "fails: a mask": (checks.check_failing, [np.isin(np.arange(24), HALF_TURNS)], "wrong",
                      "not True/False for each; np.flatnonzero(mask)"),
    "fails: out of range": (checks.check_failing, [[7, 30]], "wrong",
                            "expected matrix numbers n from 0 to 23; got 30"),
    "fails: a column of numbers": (checks.check_failing, [np.argwhere(np.isin(np.arange(24),
                                                                           HALF_TURNS))],
                                   "wrong", "expected matrix numbers n from 0 to 23; got [7]"),
    "fails: a number": (checks.check_failing, [7], "wrong",
                        "expected a list of matrix numbers n (0 to 23"),
}


@pytest.mark.parametrize("check, args, status, message", CASES.values(), ids=CASES.keys())
def test_verdict(check, args, status, message):
    """Each branch: its status, and a message that says precisely what is right or wrong."""
    verdict = check(*args)
    assert verdict.status == status
    assert message in repr(verdict)
    assert verdict.ok == (status == "correct")


@pytest.mark.parametrize("check", [checks.check_sum_of_terms, checks.check_24,
                                   checks.check_orthogonal, checks.check_pivots,
                                   checks.check_four_way_ties, checks.check_failing,
                                   checks.check_sign_flips])
@pytest.mark.parametrize("answer", [None, ...], ids=["None", "Ellipsis"])
def test_unattempted_is_not_a_failure(check, answer):
    """None or ... is 'not attempted yet', saying what to put there."""
    verdict = check(answer)
    assert verdict.status == "not attempted"
    assert repr(verdict).startswith("not attempted yet: replace the None with ")


def test_unattempted_quaternion():
    assert repr(checks.check_quaternion(EXAMPLE_1, None)).startswith("not attempted yet")


def test_misuse_raises():
    """The M given to check_quaternion is the exercise's, so a bad one is an error."""
    with pytest.raises(ValueError, match="det M = -1"):
        checks.check_quaternion(np.diag([1, 1, -1]), [1, 0, 0, 0])


FLIPS = [2, 4, 6, 11, 13, 15, 17]    # ties of q_s with a vector component: scipy takes the latter


@pytest.mark.parametrize("answer, status, message", [
    (FLIPS, "correct", "scipy returns -q on exactly these 7, 3 quarter-turns about face axes "
                       "and 4 third-turns about body diagonals"),
    (np.array(FLIPS), "correct", "exactly these 7"),
    (FLIPS[:-1], "wrong", "you found 6 of 7 that scipy returns as -q; missing: a third-turn "
                          "about a body diagonal"),
    (FLIPS + [7], "wrong", "matrix 7 is not flipped: scipy returns the same q as quatlib there"),
    (FLIPS + [2], "wrong", "matrix 2 is listed twice"),
    (np.isin(range(24), FLIPS), "wrong", "np.flatnonzero(mask)"),
])
def test_sign_flips(answer, status, message):
    verdict = checks.check_sign_flips(answer)
    assert verdict.status == status
    assert message in repr(verdict)
