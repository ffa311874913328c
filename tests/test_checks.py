"""ql.checks: every verdict each self-check can give, and what counts as misuse."""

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
    "sum: 4 typed": (checks.check_sum_of_terms, [4], "correct", "correct: the four E-42 terms"),
    "sum: sympy 4": (checks.check_sum_of_terms, [sp.Integer(4)], "correct", "correct"),
    "sum: numpy 4": (checks.check_sum_of_terms, [np.int64(4)], "correct", "correct"),
    "sum: an equation": (checks.check_sum_of_terms, [sp.Eq(K.trace(), 4)], "correct",
                         "sympy confirms the equation"),
    "sum: an unevaluated equation": (checks.check_sum_of_terms,
                                     [sp.Eq(K[0, 0] + K[1, 1] + K[2, 2] + K[3, 3], 4,
                                            evaluate=False)], "correct", "correct"),
    "sum: a wrong equation": (checks.check_sum_of_terms, [sp.Eq(K[0, 0] + K[1, 1], 4, evaluate=False)],
                              "wrong", "the two sides of your equation differ by 2*m11 - 2"),
    "sum: a false equation": (checks.check_sum_of_terms, [sp.Eq(sp.Integer(5), 4)], "wrong",
                              "sympy says the two sides of your equation differ"),
    "sum: one matrix": (checks.check_sum_of_terms, [ql.pivot_terms(EXAMPLE_1).sum()], "wrong",
                        "4 is a floating-point number, from one matrix; show the sum for every matrix"),
    "sum: NaN": (checks.check_sum_of_terms, [float("nan")], "wrong", "nan is not a number"),
    "sum: wrong number": (checks.check_sum_of_terms, [5], "wrong", "the sum expands to 5: add all four"),
    "sum: two terms": (checks.check_sum_of_terms, [K[0, 0] + K[1, 1]], "wrong",
                       "the sum expands to 2*m11 + 2: add all four diagonal entries"),
    "sum: other symbol": (checks.check_sum_of_terms, [K[0, 0] + sp.Symbol("x")], "wrong",
                          "in m11 ... m33 only; it also has x"),
    "sum: text": (checks.check_sum_of_terms, ["four"], "wrong",
                  "expected a sympy expression in m11 ... m33; got str 'four'"),
    "sum: True": (checks.check_sum_of_terms, [True], "wrong", "expected a sympy expression"),
    # notebook 02, step 1
    "24: correct": (checks.check_24, [CUBE], "correct", "correct: all 24 rotations, each once"),
    "24: any order, any form": (checks.check_24, [[m.tolist() for m in CUBE[::-1]]], "correct",
                                "correct: all 24"),
    "24: floats within rounding": (checks.check_24, [CUBE + 1e-12], "correct", "correct: all 24"),
    "24: floats to round": (checks.check_24, [CUBE + 1e-5], "wrong",
                            "matrix 0 has entries near but not equal to 0 or ±1 (off by up to "
                            "1.0e-05): round them, np.rint(M)"),
    "24: NaN": (checks.check_24, [replaced(CUBE, (3, 1, 1), np.nan)], "wrong",
                "matrix 3 has an entry that is NaN or infinite"),
    "24: one matrix": (checks.check_24, [CUBE[0]], "wrong",
                       "expected a list of 3×3 matrices (shape (n, 3, 3)); got shape (3, 3)"),
    "24: none": (checks.check_24, [[]], "wrong", "expected a list of 3×3 matrices"),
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
                  "matrix 3 appears again as matrix 23"),
    "24: missing two": (checks.check_24, [CUBE[:22]], "wrong",
                        "your 22 matrices are all rotations that send the axes onto ± axes, "
                        "each once, but some are missing"),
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
                     "product 6 is not I: check how product 6 was computed"),
    "MMt: NaN": (checks.check_orthogonal, [replaced(MMT, (9, 2, 2), np.nan)], "wrong",
                 "product 9 has an entry that is NaN or infinite"),
    # notebook 03, step 3
    "q: correct": (checks.check_quaternion, [CUBE[18], Q[18]], "correct",
                   "correct: R(q) = M, with the pivot component positive"),
    "q: rounded by hand": (checks.check_quaternion, [CUBE[18], [0, 0.707, 0.707, 0]], "correct",
                           "correct"),
    "q: exact sympy": (checks.check_quaternion, [CUBE[1], ql.explain(CUBE[1]).q], "correct",
                       "correct"),
    "q: sympy.Quaternion": (checks.check_quaternion,
                            [CUBE[18], sp.Quaternion(0, sp.sqrt(2) / 2, sp.sqrt(2) / 2, 0)],
                            "correct", "correct"),
    "q: NaN from 0/0": (checks.check_quaternion, [CUBE[18], [0, np.nan, np.nan, np.nan]], "wrong",
                        "q has NaN or infinity, which is what dividing by zero gives"),
    "q: up to sign": (checks.check_quaternion, [CUBE[18], -Q[18]], "wrong",
                      "q is right up to sign: q and −q are the same rotation, but algorithm "
                      "E.2.3 takes the root of the pivot positive; which E-42 term is the largest"),
    "q: not halved": (checks.check_quaternion, [EXAMPLE_1, 2 * Q[11]], "wrong",
                      "|q| = 2, not 1, but q/|q| is right"),
    "q: inverse": (checks.check_quaternion, [EXAMPLE_1, Q[11] * [1, -1, -1, -1]], "wrong",
                   "q is the inverse rotation (its matrix is Mᵀ)"),
    "q: scalar last": (checks.check_quaternion, [CUBE[3], np.roll(Q[3], -1)], "wrong",
                       "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"),
    "q: a wrong magnitude": (checks.check_quaternion, [CUBE[18], [0.3, 0.707, 0.707, 0]], "wrong",
                             "|q_s| does not fit this M: |q_s| = √(4q_s²) / 2"),
    "q: a wrong sign": (checks.check_quaternion, [EXAMPLE_1, [0.5, -0.5, -0.5, 0.5]], "wrong",
                        "the sign of q_k is wrong: it comes from the E-43 relation that pairs q_k "
                        "with the pivot"),
    "q: shape": (checks.check_quaternion, [EXAMPLE_1, [1, 0, 0]], "wrong",
                 "expected q = (q_s, q_i, q_j, q_k), shape (4,); got shape (3,)"),
    "q: all 24": (checks.check_quaternion, [CUBE, Q], "correct",
                  "correct: all 24: R(q) = M, each with its pivot component positive"),
    "q: 2 of 24": (checks.check_quaternion, [CUBE, Q * np.where(np.isin(np.arange(24), [3, 9]),
                                                                -1, 1)[:, None]], "wrong",
                   "2 of your 24 are wrong; the first, item 3: q is right up to sign"),
    "q18: correct": (checks.check_quaternion_18, [Q[18]], "correct", "correct"),
    "q24: a list of sympy.Quaternions": (checks.check_all_quaternions,
                                         [[sp.Quaternion(*map(sp.nsimplify, q)) for q in Q]],
                                         "correct", "correct: all 24"),
    # notebook 03: pivots
    "pivots: correct": (checks.check_pivots, [PIVOTS], "correct",
                        "correct: q_s for 15, q_i for 5, q_j for 3, q_k for 1"),
    "pivots: names": (checks.check_pivots, [[ql.COMPONENTS[p] for p in PIVOTS]], "correct",
                      "correct"),
    "pivots: a column": (checks.check_pivots, [PIVOTS[:, None]], "correct", "correct"),
    "pivots: sympy integers": (checks.check_pivots, [[sp.Integer(p) for p in PIVOTS]], "correct",
                               "correct"),
    "pivots: tie lost": (checks.check_pivots, [replaced(PIVOTS, 18, 2)], "wrong",
                         "matrix 18: its pivot is not q_j; 4q_j² ties for the largest term, but "
                         "the tie rule takes the first of the tied"),
    "pivots: always q_s": (checks.check_pivots, [[0] * 24], "wrong",
                           "matrix 7: its pivot is not q_s; compare its four E-42 terms"),
    "pivots: too few": (checks.check_pivots, [PIVOTS[:3]], "wrong",
                        "expected 24 pivots, one per matrix in ql.cube_rotations() order; got "
                        "shape (3,)"),
    "pivots: text": (checks.check_pivots, ["q_s"], "wrong", "expected 24 pivots"),
    "pivots: bad entry": (checks.check_pivots, [replaced(PIVOTS, 5, "x")], "wrong",
                          "pivot 5 is str 'x': expected 0, 1, 2, 3 or 'q_s', 'q_i', 'q_j', 'q_k'"),
    "pivots: NaN": (checks.check_pivots, [replaced(PIVOTS.astype(float), 5, np.nan)], "wrong",
                    "pivot 5 is float nan"),
    # notebook 03: four-way ties
    "ties: correct": (checks.check_four_way_ties, [SIGNS], "correct",
                      "correct: 8 third-turns about body diagonals tie four ways"),
    "ties: np.sign arrays": (checks.check_four_way_ties,
                             [{n: np.sign(Q[n]) for n in THIRD_TURNS}], "correct", "correct"),
    "ties: not a dict": (checks.check_four_way_ties, [THIRD_TURNS], "wrong",
                         "expected a dict {n: (sign of q_s, q_i, q_j, q_k)}"),
    "ties: one found": (checks.check_four_way_ties, [{11: SIGNS[11]}], "wrong",
                        "every matrix you listed ties four ways, but some are missing"),
    "ties: not a tie": (checks.check_four_way_ties, [{**SIGNS, 0: (1, 1, 1, 1)}], "wrong",
                        "matrix 0 does not tie four ways: its E-42 terms are not all equal"),
    "ties: bad key": (checks.check_four_way_ties, [{"x": (1, 1, 1, 1)}], "wrong",
                      "expected matrix numbers n from 0 to 23; got str 'x'"),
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
    "fails: a set of numpy ints": (checks.check_failing, [set(np.array(HALF_TURNS))], "correct",
                                   "correct"),
    "fails: np.where": (checks.check_failing, [np.where(np.isin(np.arange(24), HALF_TURNS))],
                        "correct", "correct"),
    "fails: a tuple of sympy integers": (checks.check_failing,
                                         [tuple(map(sp.Integer, HALF_TURNS))], "correct", "correct"),
    "fails: ranges": (checks.check_failing, [[*range(7, 10), *range(18, 24)]], "correct", "correct"),
    "fails: np.argwhere": (checks.check_failing, [np.argwhere(np.isin(np.arange(24), HALF_TURNS))],
                           "correct", "correct"),
    "fails: a third-turn": (checks.check_failing, [HALF_TURNS + [10]], "wrong",
                            "matrix 10 does not fail: 4q_s² = 1 + m11 + m22 + m33 is not 0 there"),
    "fails: twice": (checks.check_failing, [[7, 8, 7]], "wrong", "matrix 7 is listed 2 times"),
    "fails: missing": (checks.check_failing, [[7, 8]], "wrong",
                       "every matrix you listed fails, but some are missing"),
    "fails: none": (checks.check_failing, [[]], "wrong", "some are missing"),
    "fails: a mask": (checks.check_failing, [np.isin(np.arange(24), HALF_TURNS)], "wrong",
                      "not True/False for each; np.flatnonzero(mask)"),
    "fails: out of range": (checks.check_failing, [[7, 30]], "wrong",
                            "expected matrix numbers n from 0 to 23; got int 30"),
    "fails: NaN": (checks.check_failing, [[7, np.nan]], "wrong",
                   "expected matrix numbers n from 0 to 23; got float nan"),
    "fails: a number": (checks.check_failing, [7], "wrong",
                        "expected a list of matrix numbers n (0 to 23"),
}

ANSWER_SETS = {checks.check_failing: HALF_TURNS, checks.check_four_way_ties: THIRD_TURNS}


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
    answer = {n: SIGNS[n] for n in given} if check is checks.check_four_way_ties else given
    verdict = check(answer)
    assert verdict.status == "wrong"
    missing = [n for n in expected if n not in given]
    numbers = [int(x) for x in re.findall(r"\d+", verdict.message)]
    assert not set(numbers) & set(missing)
    assert str(len(missing)) not in verdict.message and "half-turn" not in verdict.message


def test_hints_come_on_request_or_on_a_repeat():
    first = checks.check("3.5", [7])
    assert "hint" not in first.message
    again = checks.check("3.5", [7])
    assert again.message.startswith(first.message) and "(hint: ql.pivot_terms(cube)" in again.message
    assert "hint" not in checks.check("3.5", [7, 8]).message                    # a new answer
    assert "(hint: " in checks.check("3.1", -Q[18], hint=True).message
    assert "ql.explain(M)" in checks.check("3.1", -Q[18], hint=True).message


def test_check_refuses_unknown_exercises_and_wrong_arity():
    with pytest.raises(ValueError, match="expected an exercise id, one of 1.1, 2.1"):
        checks.check("9.9", None)
    with pytest.raises(ValueError, match="exercise 3.1 takes 1 answer"):
        checks.check("3.1", None, None)


@pytest.mark.parametrize("tol", [-1, np.nan, "0.1", None, True])
def test_a_bad_tol_is_a_value_error(tol):
    with pytest.raises(ValueError, match="expected tol to be a number >= 0"):
        checks.check_quaternion(EXAMPLE_1, Q[11], tol=tol)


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
    (FLIPS[:-1], "wrong", "every matrix you listed is flipped, but some are missing"),
    (FLIPS + [7], "wrong", "matrix 7 is not flipped: scipy returns the same q as quatlib there"),
    (FLIPS + [2], "wrong", "matrix 2 is listed 2 times"),
    (np.isin(range(24), FLIPS), "wrong", "np.flatnonzero(mask)"),
])
def test_sign_flips(answer, status, message):
    verdict = checks.check_sign_flips(answer)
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
        verdict = exercise.check(answer)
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
    assert exercise.check(*answer).status == "correct"
