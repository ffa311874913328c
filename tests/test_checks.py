"""course.checks: every verdict each self-check can give, and what counts as misuse.

The homework's checks take the student's own matrices too (``cube``, ``my_24``); here those
are the 24 in quatlib's order, as an honest student's notebook 02 gives them."""

import re
import warnings

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import quatlib as ql
from conftest import CUBE, EXAMPLE_1
from course import checks, exercises
from course.checks import after_due
from course.checks import homework as hw

K = ql.symbolic.relation_matrix()
MMT = CUBE @ CUBE.transpose(0, 2, 1)
Q = ql.from_matrix(CUBE)
PIVOTS = ql.choose_pivot(ql.pivot_terms(CUBE))
HALF_TURNS = [n for n, kind in enumerate(ql.cube_kinds()) if kind.endswith("half-turn")]
THIRD_TURNS = [n for n, kind in enumerate(ql.cube_kinds()) if kind == "third-turn"]
SIGNS = {n: tuple(np.sign(Q[n]).astype(int)) for n in THIRD_TURNS}


def on_cube(check, name=None):
    """``check(answer, cube)`` with the 24 as the student's own matrices."""
    def judged(answer):
        return check(answer, CUBE)
    judged.__name__ = name or check.__name__
    return judged


def quaternion(M, q):
    """What the checks say of q as the E.2.3 quaternion of M (as worked by hand, exercise 3.1's
    tolerance), as a verdict."""
    problem = hw.diagnose(hw._quaternions(q, (4,)), np.asarray(M, dtype=float))
    return checks.wrong(problem) if problem else checks.correct("R(q) = M")


def terms_and_total(terms, total=4):
    return hw.check_sum_of_terms(terms, total)


check_24 = hw.check_24
check_orthogonal = on_cube(hw.check_orthogonal)
TERMS24 = ql.pivot_terms(CUBE)
check_pivots = on_cube(lambda pivots, cube: hw.check_pivots(TERMS24, pivots, cube), "pivots")
check_terms = on_cube(lambda terms, cube: hw.check_pivots(terms, PIVOTS, cube), "terms")
check_least = hw.check_least_pivot_term
check_dets = on_cube(hw.check_determinants)
check_kinds = on_cube(hw.check_kinds)
check_pivot_failing = on_cube(hw.check_pivot_failing)
check_four_way_ties = on_cube(hw.check_four_way_ties)
check_failing = on_cube(hw.check_failing)
check_all_quaternions = on_cube(lambda q24, cube: hw.check_all_quaternions(ql.from_matrix, q24,
                                                                           cube))
TERMS = [K[p, p] for p in range(4)]


def replaced(a, index, value):
    """A copy of array a with a[index] = value (upcast to hold it)."""
    a = np.array(a, dtype=object if isinstance(value, str) else np.result_type(np.asarray(a), value))
    a[index] = value
    return a


def flipping(*items):
    """An e23 right everywhere but on items of a stack of 24, whose sign it flips."""
    def e23(M):
        q = ql.from_matrix(M)
        if np.shape(M) == (24, 3, 3):
            q[list(items)] *= -1
        return q
    return e23


def with_sign(signs, n, r, value):
    """A copy of the signs dict with component r of matrix n set to value."""
    s = dict(signs)
    s[n] = tuple(value if k == r else x for k, x in enumerate(s[n]))
    return s


CASES = {
    # notebook 01
    "sum: correct": (terms_and_total, [TERMS, K.trace()], "correct",
                     "correct: your four terms are the E-42 terms, for every matrix"),
    "sum: 4 typed": (terms_and_total, [TERMS, 4], "correct", "correct: your four terms are the E-42 terms"),
    "sum: sympy 4": (terms_and_total, [TERMS, sp.Integer(4)], "correct", "correct"),
    "sum: numpy 4": (terms_and_total, [TERMS, np.int64(4)], "correct", "correct"),
    "sum: unevaluated": (terms_and_total, [TERMS, sp.Add(*TERMS, evaluate=False)], "correct",
                         "correct"),
    "sum: terms as a tuple": (terms_and_total, [tuple(TERMS)], "correct", "correct"),
    "sum: no terms": (terms_and_total, [None, 4], "not attempted",
                      "not attempted yet: replace the None with the four E-42 terms"),
    "sum: 4 without the work": (terms_and_total, [[4, 0, 0, 0], 4], "wrong",
                                "terms[0] is not 4q_s² = 1 + m11 + m22 + m33"),
    "sum: a term twice": (terms_and_total, [[K[0, 0], K[1, 1], K[2, 2], K[0, 0]]], "wrong",
                          "terms[3] is not 4q_k² = 1 − m11 − m22 + m33"),
    "sum: wrong total": (terms_and_total, [TERMS, 5], "wrong",
                         "total expands to 5, which is not the sum of your four terms"),
    "sum: other symbol": (terms_and_total, [[K[0, 0] + sp.Symbol("x"), *TERMS[1:]]], "wrong",
                          "terms[0] is not 4q_s²"),
    "sum: text": (terms_and_total, ["four"], "wrong", "expected terms, a list of the four"),
    "sum: total text": (terms_and_total, [TERMS, "four"], "wrong",
                        "expected total, a sympy expression; got str 'four'"),
    "sum: three terms": (terms_and_total, [TERMS[:3]], "wrong", "expected terms, a list of the four"),
    # notebook 02, step 1
    "24: correct": (check_24, [CUBE], "correct", "correct: all 24 rotations that send the axes onto ± axes, each once"),
    "24: any order, any form": (check_24, [[m.tolist() for m in CUBE[::-1]]], "correct",
                                "correct: all 24"),
    "24: floats within rounding": (check_24, [CUBE + 1e-12], "correct", "correct: all 24"),
    "24: floats to round": (check_24, [CUBE + 1e-5], "wrong",
                            "matrix 0 has entries near but not equal to 0 or ±1 (off by up to "
                            "1.0e-05): round them, np.rint(M)"),
    "24: NaN": (check_24, [replaced(CUBE, (3, 1, 1), np.nan)], "wrong",
                "matrix 3 has an entry that is NaN or infinite"),
    "24: one matrix": (check_24, [CUBE[0]], "wrong",
                       "expected a list of 3×3 matrices (shape (n, 3, 3)); got shape (3, 3)"),
    "24: none": (check_24, [[]], "wrong", "expected a list of 3×3 matrices"),
    "24: text": (check_24, ["x"], "wrong", "got str 'x'"),
    "24: not 0 or 1": (check_24, [replaced(CUBE, (2, 0, 0), 0.5)], "wrong",
                       "matrix 2 has entries other than 0 and ±1"),
    "24: a column of zeros": (check_24, [replaced(CUBE, (4, 1, 1), 0)], "wrong",
                              "matrix 4 has a column that is not one ±1 and two 0s"),
    "24: two axes on one": (check_24, [[[[1, 0, 0], [0, 0, 0], [0, 1, 1]]]], "wrong",
                            "matrix 0 sends two axes onto the same axis, so M Mᵀ ≠ I"),
    "24: reflection": (check_24, [replaced(CUBE, (5, 2), -CUBE[5, 2])], "wrong",
                       "matrix 5 has det −1: a reflection, not a rotation"),
    "24: twice": (check_24, [np.concatenate([CUBE[:23], CUBE[3:4]])], "wrong",
                  "matrix 3 appears again as matrix 23"),
    "24: missing two": (check_24, [CUBE[:22]], "wrong",
                        "your 22 matrices are all rotations that send the axes onto ± axes, "
                        "each once, but some are missing"),
    # notebook 02, step 2
    "MMt: correct": (check_orthogonal, [MMT], "correct",
                     "correct: M Mᵀ = I for all 24, exactly (integer arithmetic)"),
    "MMt: floats": (check_orthogonal, [MMT.astype(float)], "correct", "to rounding"),
    "MMt: M.T on a stack": (check_orthogonal, [np.einsum("nij,jkm->nik", CUBE, CUBE.T)
                                                      .transpose(1, 2, 0)], "wrong",
                            "shape (3, 3, 24): on a stack, M.T reverses all three axes"),
    "MMt: shape": (check_orthogonal, [MMT[:3]], "wrong",
                   "expected the 24 products M Mᵀ of your matrices, shape (24, 3, 3); got shape (3, 3, 3)"),
    "MMt: a bool": (check_orthogonal, [True], "wrong", "got bool True"),
    "MMt: M M": (check_orthogonal, [CUBE @ CUBE], "wrong", "these are M M, not M Mᵀ"),
    "MMt: one off": (check_orthogonal, [replaced(MMT, (6, 0, 1), 1)], "wrong",
                     "product 6 is not M Mᵀ of your matrix 6: check how product 6 was computed"),
    "MMt: NaN": (check_orthogonal, [replaced(MMT, (9, 2, 2), np.nan)], "wrong",
                 "product 9 has an entry that is NaN or infinite"),
    # notebook 03, step 3
    "q: correct": (quaternion, [CUBE[18], Q[18]], "correct", "correct: R(q) = M"),
    "q: rounded by hand": (quaternion, [CUBE[18], [0, 0.707, 0.707, 0]], "correct",
                           "correct"),
    "q: exact sympy": (quaternion, [CUBE[1], ql.explain(CUBE[1]).q], "correct",
                       "correct"),
    "q: sympy.Quaternion": (quaternion,
                            [CUBE[18], sp.Quaternion(0, sp.sqrt(2) / 2, sp.sqrt(2) / 2, 0)],
                            "correct", "correct"),
    "q: NaN from 0/0": (quaternion, [CUBE[18], [0, np.nan, np.nan, np.nan]], "wrong",
                        "q has NaN or infinity, which is what dividing by zero gives"),
    "q: up to sign": (quaternion, [CUBE[18], -Q[18]], "wrong",
                      "right up to sign: E.2.3 takes the pivot's root positive, and the pivot "
                      "here is q_i (the largest term; ties: the first)"),
    "q: not halved": (quaternion, [EXAMPLE_1, 2 * Q[11]], "wrong",
                      "|q| = 2, not 1, but q/|q| is right"),
    "q: inverse": (quaternion, [EXAMPLE_1, Q[11] * [1, -1, -1, -1]], "wrong",
                   "q is the inverse rotation (its matrix is Mᵀ)"),
    "q: scalar last": (quaternion, [CUBE[3], np.roll(Q[3], -1)], "wrong",
                       "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"),
    "q: a wrong magnitude": (quaternion, [CUBE[18], [0.3, 0.707, 0.707, 0]], "wrong",
                             "|q_s| does not fit this M: |q_s| = √(4q_s²) / 2"),
    "q: a wrong sign": (quaternion, [EXAMPLE_1, [0.5, -0.5, -0.5, 0.5]], "wrong",
                        "the sign of q_k is wrong: it comes from the E-43 relation that pairs q_k "
                        "with the pivot"),
    "q: a column": (quaternion, [CUBE[18], Q[18][:, None]], "correct", "correct"),
    "q: a sympy column": (quaternion, [CUBE[18], sp.Matrix([0, sp.sqrt(2) / 2, sp.sqrt(2) / 2,
                                                            0])], "correct", "correct"),
    "q: shape": (check_all_quaternions, [Q[:, :3]], "wrong",
                 "expected q = (q_s, q_i, q_j, q_k) for each of your 24 matrices, shape (24, 4); got shape (24, 3)"),
    "q: all 24": (check_all_quaternions, [Q], "correct",
                  "correct: e23 gives the homework's q on both examples and is right on every "
                  "rotation the check drew and on a stack; q24 = e23(cube): all 24 give R(q) = "
                  "M, each pivot component positive"),
    "q: columns": (check_all_quaternions, [Q[:, :, None]], "correct", "correct"),
    "q: not e23(cube)": (check_all_quaternions, [Q * np.where(np.isin(np.arange(24), [3, 9]),
                                                              -1, 1)[:, None]], "wrong",
                         "q24 is not e23(cube), your function on your matrices"),
    "q: 2 of 24": (lambda q24: hw.check_all_quaternions(flipping(3, 9), q24, CUBE),
                   [flipping(3, 9)(CUBE)], "wrong",
                   "2 of your 24 are wrong; the first, item 3: right up to sign"),
    "q_hand: correct": (hw.check_quaternion_by_hand, [Q[18]], "correct", "correct"),
    "q_hand: rounded to 2 places": (hw.check_quaternion_by_hand, [[0, 0.71, 0.71, 0]], "wrong",
                                    "q is rounded to 2 decimal places, too few for R(q) to give "
                                    "M back: 3 places count"),
    "q_hand: up to sign": (hw.check_quaternion_by_hand, [-Q[18]], "wrong",
                           "right up to sign: E.2.3 takes the pivot's root positive"),
    "q24: a list of sympy.Quaternions": (check_all_quaternions,
                                         [[sp.Quaternion(*map(sp.nsimplify, q)) for q in Q]],
                                         "correct", "correct: e23 gives the homework's q"),
    # notebook 01: the least pivot term
    "least: 1": (check_least, [1], "correct", "correct: four terms 4 q_p², none negative"),
    "least: sympy": (check_least, [sp.Integer(4) / 4], "correct", "correct"),
    "least: 1.0": (check_least, [np.float64(1.0)], "correct", "correct"),
    "least: 0": (check_least, [0], "wrong", "if the largest term were 0, all four would be 0 "
                                           "or less"),
    "least: negative": (check_least, [-1], "wrong", "none is negative"),
    "least: 4": (check_least, [4], "wrong", "the largest term can be less than 4"),
    "least: 2": (check_least, [2.0], "wrong", "the largest term can be less than 2"),
    "least: text": (check_least, ["one"], "wrong", "expected one number; got str 'one'"),
    "least: NaN": (check_least, [np.nan], "wrong", "expected one number"),
    # notebook 02: det M and the kinds
    "dets: exact": (check_dets, [ql.det_exact(CUBE)], "correct",
                    "correct: det M = +1 for each of your 24, exactly (integer arithmetic)"),
    "dets: floats": (check_dets, [np.linalg.det(CUBE)], "correct", "to rounding"),
    "dets: a list": (check_dets, [[1] * 24], "correct", "exactly"),
    "dets: one wrong": (check_dets, [[1] * 23 + [-1]], "wrong",
                        "det 23 is not det M of your matrix 23"),
    "dets: shape": (check_dets, [[1] * 3], "wrong", "expected 24 numbers, det M of each"),
    "kinds: correct": (check_kinds, [list(ql.cube_kinds())], "correct",
                       "correct: 1 identity, 6 quarter-turn, 3 face half-turn, 8 third-turn, "
                       "6 edge half-turn"),
    "kinds: any case, face quarter-turn": (check_kinds, [[k.upper().replace("QUARTER-TURN",
                                                                            "face quarter turn")
                                                          for k in ql.cube_kinds()]],
                                           "correct", "correct"),
    "kinds: a numpy array": (check_kinds, [np.array(ql.cube_kinds())], "correct", "correct"),
    "kinds: a face half-turn for an edge": (check_kinds, [replaced(list(ql.cube_kinds()), 18,
                                                                   "face half-turn")], "wrong",
                                            "matrix 18 is no face half-turn: a face half-turn "
                                            "keeps one axis where it is"),
    "kinds: unknown": (check_kinds, [replaced(list(ql.cube_kinds()), 2, "spin")], "wrong",
                       "kind 2 is str 'spin': expected one of 'identity'"),
    "kinds: too few": (check_kinds, [["identity"]], "wrong", "expected 24 kinds"),
    # notebook 03: with the pivot
    "pivot fails: none": (check_pivot_failing, [[]], "correct",
                          "correct: the largest E-42 term of each of your 24 is at least 1, so "
                          "E.2.3 divides by 2 or more"),
    "pivot fails: an empty array": (check_pivot_failing, [np.array([])], "correct", "correct"),
    "pivot fails: the half-turns": (check_pivot_failing, [HALF_TURNS], "wrong",
                                    "matrix 7 does not fail: its largest E-42 term is 4, so "
                                    "E.2.3 divides by 4q_p = 4"),
    "pivot fails: text": (check_pivot_failing, ["none"], "wrong", "expected a list of matrix"),
    # notebook 03: the terms of 3.2
    "terms: correct": (check_terms, [TERMS24], "correct", "correct: q_s for 15"),
    "terms: lists": (check_terms, [TERMS24.tolist()], "correct", "correct"),
    "terms: one wrong": (check_terms, [replaced(TERMS24, (5, 2), 9)], "wrong",
                         "terms[5, 2] is not 4q_j² = 1 − m11 + m22 − m33 of your matrix 5"),
    "terms: shape": (check_terms, [TERMS24[:, :3]], "wrong",
                     "expected the four E-42 terms of each of your 24 matrices, shape (24, 4)"),
    # notebook 03: pivots
    "pivots: correct": (check_pivots, [PIVOTS], "correct",
                        "correct: q_s for 15, q_i for 5, q_j for 3, q_k for 1"),
    "pivots: names": (check_pivots, [[ql.COMPONENTS[p] for p in PIVOTS]], "correct",
                      "correct"),
    "pivots: a column": (check_pivots, [PIVOTS[:, None]], "correct", "correct"),
    "pivots: sympy integers": (check_pivots, [[sp.Integer(p) for p in PIVOTS]], "correct",
                               "correct"),
    "pivots: tie lost": (check_pivots, [replaced(PIVOTS, 18, 2)], "wrong",
                         "matrix 18: its pivot is not q_j; 4q_j² ties for the largest term, but "
                         "the tie rule takes the first of the tied"),
    "pivots: always q_s": (check_pivots, [[0] * 24], "wrong",
                           "matrix 7: its pivot is not q_s; compare its four E-42 terms"),
    "pivots: too few": (check_pivots, [PIVOTS[:3]], "wrong",
                        "expected 24 pivots, one per matrix of cube, in its order; got shape (3,)"),
    "pivots: text": (check_pivots, ["q_s"], "wrong", "expected 24 pivots"),
    "pivots: bad entry": (check_pivots, [replaced(PIVOTS, 5, "x")], "wrong",
                          "pivot 5 is str 'x': expected 0, 1, 2, 3 or 'q_s', 'q_i', 'q_j', 'q_k'"),
    "pivots: NaN": (check_pivots, [replaced(PIVOTS.astype(float), 5, np.nan)], "wrong",
                    "pivot 5 is float nan"),
    # notebook 03: four-way ties
    "ties: correct": (check_four_way_ties, [SIGNS], "correct",
                      "correct: these 8 tie four ways"),
    "ties: np.sign arrays": (check_four_way_ties,
                             [{n: np.sign(Q[n]) for n in THIRD_TURNS}], "correct", "correct"),
    "ties: not a dict": (check_four_way_ties, [THIRD_TURNS], "wrong",
                         "expected a dict {n: (sign of q_s, q_i, q_j, q_k)}"),
    "ties: one found": (check_four_way_ties, [{11: SIGNS[11]}], "wrong",
                        "every matrix you listed ties four ways, but some are missing"),
    "ties: not a tie": (check_four_way_ties, [{**SIGNS, 0: (1, 1, 1, 1)}], "wrong",
                        "matrix 0 does not tie four ways: its E-42 terms are not all equal"),
    "ties: bad key": (check_four_way_ties, [{"x": (1, 1, 1, 1)}], "wrong",
                      "expected matrix numbers n from 0 to 23; got str 'x'"),
    "ties: three signs": (check_four_way_ties, [{**SIGNS, 10: (1, 1, 1)}], "wrong",
                          "matrix 10: expected four signs, +1 or -1"),
    "ties: q_s negative": (check_four_way_ties, [with_sign(SIGNS, 12, 0, -1)], "wrong",
                           "matrix 12: the tie rule takes q_s as the pivot, and its root positive"),
    "ties: a wrong sign": (check_four_way_ties, [with_sign(SIGNS, 13, 2, -SIGNS[13][2])],
                           "wrong", "matrix 13: with q_s = +1/2, the sign of q_j is wrong"),
    # notebook 03, step 4
    "fails: correct": (check_failing, [HALF_TURNS], "correct",
                       "correct: dividing by q_s fails on exactly these 9: there 4q_s² = 1 + m11 "
                       "+ m22 + m33 = 0"),
    "fails: a set of numpy ints": (check_failing, [set(np.array(HALF_TURNS))], "correct",
                                   "correct"),
    "fails: np.where": (check_failing, [np.where(np.isin(np.arange(24), HALF_TURNS))],
                        "correct", "correct"),
    "fails: a tuple of sympy integers": (check_failing,
                                         [tuple(map(sp.Integer, HALF_TURNS))], "correct", "correct"),
    "fails: ranges": (check_failing, [[*range(7, 10), *range(18, 24)]], "correct", "correct"),
    "fails: np.argwhere": (check_failing, [np.argwhere(np.isin(np.arange(24), HALF_TURNS))],
                           "correct", "correct"),
    "fails: a third-turn": (check_failing, [HALF_TURNS + [10]], "wrong",
                            "matrix 10 does not fail: 4q_s² = 1 + m11 + m22 + m33 is not 0 there"),
    "fails: twice": (check_failing, [[7, 8, 7]], "wrong", "matrix 7 is listed 2 times"),
    "fails: missing": (check_failing, [[7, 8]], "wrong",
                       "every matrix you listed fails, but some are missing"),
    "fails: none": (check_failing, [[]], "wrong", "some are missing"),
    "fails: a mask": (check_failing, [np.isin(np.arange(24), HALF_TURNS)], "wrong",
                      "not True/False for each; np.flatnonzero(mask)"),
    "fails: out of range": (check_failing, [[7, 30]], "wrong",
                            "expected matrix numbers n from 0 to 23; got int 30"),
    "fails: NaN": (check_failing, [[7, np.nan]], "wrong",
                   "expected matrix numbers n from 0 to 23; got float nan"),
    "fails: a number": (check_failing, [7], "wrong",
                        "expected a list of matrix numbers n (0 to 23"),
}

ANSWER_SETS = {check_failing: HALF_TURNS, check_four_way_ties: THIRD_TURNS}



@pytest.mark.parametrize("check, args, status, message", CASES.values(), ids=CASES.keys())
def test_messages_are_one_line(check, args, status, message):
    """One line, no repr of a matrix."""
    text = repr(check(*args))
    assert "\n" not in text and "Matrix([" not in text and "array(" not in text


@pytest.mark.parametrize("check, expected", ANSWER_SETS.items(), ids=["fails", "ties"])
@pytest.mark.parametrize("size", [0, 1, 5])
def test_a_partial_set_names_and_counts_nothing_missing(check, expected, size):
    """Feedback on a set answer never names or counts the items that are missing."""
    given = expected[:size]
    answer = {n: SIGNS[n] for n in given} if check is check_four_way_ties else given
    verdict = check(answer)
    assert verdict.status == "wrong"
    missing = [n for n in expected if n not in given]
    numbers = [int(x) for x in re.findall(r"\d+", verdict.message)]
    assert not set(numbers) & set(missing)
    assert str(len(missing)) not in verdict.message and "half-turn" not in verdict.message


def test_hints_come_on_request_or_on_a_repeat():
    first = checks.check("3.5", [7], CUBE)
    assert "hint" not in first.message
    again = checks.check("3.5", [7], CUBE)
    assert again.message.startswith(first.message) and "(hint: 4q_s² = 1 + m11 + m22 + m33: where is it 0?)" in again.message
    assert "hint" not in checks.check("3.5", [7, 8], CUBE).message              # a new answer
    assert "(hint: " in checks.check("3.1", -Q[18], hint=True).message
    assert "as Example ① does" in checks.check("3.1", -Q[18], hint=True).message


def test_check_refuses_unknown_exercises_and_wrong_arity():
    with pytest.raises(ValueError, match=r"expected an exercise id, one of 1\.1, [\d., ]+; got '9\.9'"):
        checks.check("9.9", None)
    with pytest.raises(ValueError, match="exercise 3.1 takes 1 answer"):
        checks.check("3.1", None, None)


@pytest.mark.parametrize("check, args, status, message", CASES.values(), ids=CASES.keys())
def test_verdict(check, args, status, message):
    """Each branch: its status, and a message that says precisely what is right or wrong."""
    verdict = check(*args)
    assert verdict.status == status
    assert message in repr(verdict)
    assert verdict.ok == (status == "correct")
    assert verdict.message.startswith("correct") == (status == "correct")


@pytest.mark.parametrize("check", [terms_and_total, check_24, check_orthogonal, check_pivots,
                                   check_terms, check_least, check_dets, check_kinds,
                                   check_four_way_ties, check_failing, check_pivot_failing,
                                   after_due.check_sign_flips], ids=lambda f: f.__name__)
@pytest.mark.parametrize("answer", [None, ...], ids=["None", "Ellipsis"])
def test_unattempted_is_not_a_failure(check, answer):
    """None or ... is 'not attempted yet', saying what to put there."""
    verdict = check(answer)
    assert verdict.status == "not attempted"
    assert repr(verdict).startswith("not attempted yet: replace the None with ")


def test_unattempted_quaternion():
    assert repr(hw.check_all_quaternions(ql.from_matrix, None, CUBE)).startswith(
        "not attempted yet")
    assert repr(hw.check_all_quaternions(None, None, CUBE)).startswith(
        "not attempted yet: replace the None with your function e23(M)")


def test_the_students_own_matrices_missing_is_not_attempted():
    for check, answer in ((hw.check_failing, [0]), (hw.check_four_way_ties, {}),
                          (hw.check_pivot_failing, []), (hw.check_kinds, []),
                          (hw.check_determinants, [1])):
        verdict = check(answer, None)
        assert verdict.status == "not attempted" and "exercise 2.1" in verdict.message


def test_an_item_of_the_students_24_that_is_no_rotation_is_not_judged():
    """A reflection in the student's 2.1 is 2.1's mistake: 3.x skip it, and say so."""
    mine = CUBE.copy()
    mine[7] = np.diag([1, 1, -1])
    expected = [n for n in HALF_TURNS if n != 7]
    verdict = hw.check_failing(expected, mine)
    assert verdict.ok and "not judged: your matrix 7, no rotation of the cube" in verdict.message
    assert hw.check_failing(expected + [7], mine).ok


def test_a_2_1_of_few_rotations_judges_nothing():
    """3.x are judged on the student's 24; a few non-rotations are skipped, but a list that
    is mostly no rotation (or not 24) judges nothing: 3.x cannot be right on nothing."""
    for cube in (np.zeros((1, 3, 3)), -CUBE, CUBE[:20]):
        for check, answer in ((hw.check_failing, []), (hw.check_four_way_ties, {}),
                              (hw.check_pivot_failing, [])):
            verdict = check(answer, cube)
            assert verdict.status == "wrong" and "judged on your 24" in verdict.message
    assert hw.check_orthogonal(np.zeros((1, 3, 3)), np.zeros((1, 3, 3))).status == "wrong"


def test_an_overflowing_quaternion_is_wrong_not_an_error():
    assert hw.check_quaternion_by_hand([1e308] * 4).status == "wrong"
    assert hw.check_all_quaternions(ql.from_matrix, np.full((24, 4), 1e200), CUBE).status == "wrong"


def test_an_e23_is_tried_on_the_homeworks_examples_first():
    assert "expected e23 to be your function" in repr(hw.check_all_quaternions(5, Q, CUBE))
    verdict = hw.check_all_quaternions(lambda M: 1 / 0, Q, CUBE)
    assert verdict.message.startswith("e23 on Example ①: it raised ZeroDivisionError")
    half = hw.check_all_quaternions(lambda M: ql.from_matrix(M) / 2, Q, CUBE)
    assert half.message.startswith("e23 on Example ① does not give the homework's q: |q| = 0.5")


FLIPS = [2, 4, 6, 11, 13, 15, 17]    # ties of q_s with a vector component: scipy takes the latter


@pytest.mark.parametrize("answer, status, message", [
    (FLIPS, "correct", "scipy returns -q on exactly these 7, 3 quarter-turns about face axes "
                       "and 4 third-turns about body diagonals"),
    (np.array(FLIPS), "correct", "exactly these 7"),
    (FLIPS[:-1], "wrong", "every matrix you listed is flipped, but some are missing"),
    (FLIPS + [7], "wrong", "matrix 7 is not flipped: scipy returns the same q as quatlib there"),
    (FLIPS + [2], "wrong", "matrix 2 is listed 2 times"),
    (np.isin(range(24), FLIPS), "wrong", "np.flatnonzero(mask)"),
])
def test_sign_flips(answer, status, message):
    verdict = after_due.check_sign_flips(answer)
    assert verdict.status == status
    assert message in repr(verdict)


GARBAGE = st.one_of(
    st.none(), st.just(...), st.booleans(), st.integers(-10**400, 10**400),
    st.floats(allow_nan=True, allow_infinity=True), st.complex_numbers(), st.text(max_size=5),
    st.lists(st.floats(allow_nan=True), max_size=30), st.sets(st.integers(-3, 30), max_size=12),
    st.dictionaries(st.integers(-2, 25), st.lists(st.integers(-2, 2), max_size=5), max_size=4),
    st.tuples(st.floats(allow_nan=True), st.floats(allow_nan=True)),
    st.builds(lambda shape, fill: np.full(shape, fill),
              st.sampled_from([(24,), (24, 4), (24, 3, 3), (3, 3), (4,), (0,), (2, 2, 2), (24, 1)]),
              st.sampled_from([0, 1, -1, 0.5, np.nan, np.inf, True, 7])),
    st.sampled_from([sp.Symbol("x"), sp.nan, sp.zoo, sp.Matrix([[1, 2]]), sp.Quaternion(1, 0, 0, 0),
                     sp.Eq(sp.Symbol("m11"), 1), np.array(["a", "b"]), object(), range(30),
                     np.where([True, False]), [np.nan] * 4, [[np.nan] * 4] * 24]),
)


@pytest.mark.parametrize("exercise", exercises.EXERCISES, ids=lambda e: e.id)
@settings(max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(answer=GARBAGE)
def test_any_answer_gets_a_one_line_verdict_never_an_exception(exercise, answer):
    """Whatever a student assigns, the check answers in one line; NaN is never correct."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        verdict = exercise.check(*[answer] * len(exercise.answers), *[CUBE] * len(exercise.given))
    assert verdict.status in ("correct", "wrong", "not attempted")
    assert verdict.message and "\n" not in verdict.message
    if verdict.status == "correct":
        try:
            assert not np.isnan(np.asarray(answer, dtype=float)).any()
        except (TypeError, ValueError):
            pass                                           # not an array of numbers


@pytest.mark.parametrize("exercise", exercises.EXERCISES, ids=lambda e: e.id)
def test_every_exercise_answer_is_what_its_check_calls_correct(exercise):
    """``Exercise.key()`` (the answer key's source) gives one value per answer variable,
    and the exercise's own check calls it correct."""
    answer = exercise.key()
    assert isinstance(answer, tuple) and len(answer) == len(exercise.answers)
    assert exercise.check(*answer, *[CUBE] * len(exercise.given)).status == "correct"
