"""Exercise 3.4: the public self-check and grading's hidden cases judge a student's e23 alike.

Each e23 below is one a student could write; the public check (what the student sees) and the
hidden cases (what grading adds, run here on the same function instead of in a sandbox) must
agree on it, and the hidden cases' words must never read as a verdict of "correct"."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import quatlib as ql
from conftest import CUBE, honest_sources
from course.checks import homework as hw
from quatlib.relations import relation_entries
from course.exercises import exercise, judge
from course.hidden import Replay
from course.sandbox import Variable

E = exercise("3.4")
HIDDEN = E.hidden


def honest():
    """The instructor's honest route for e23 (the first solution cell of exercise 3.4)."""
    namespace = {"np": np, "check": lambda *args: None, "cube": CUBE}
    exec(honest_sources()["3.4"], namespace)
    return namespace["e23"]


def outcomes(e23):
    """What e23 does on every input grading gives it, as the sandbox would report it."""
    found = []
    for x in HIDDEN.inputs():
        try:
            found.append({"value": e23(np.array(CUBE if isinstance(x, Variable) else x))})
        except Exception as error:
            found.append({"raised": f"{type(error).__name__}: {error}"})
    return found


def q24(e23):
    """What a student who wrote e23 puts in q24: e23(cube), or their own loop if that raises."""
    try:
        return e23(CUBE)
    except ValueError:
        return np.array([e23(M) for M in CUBE])


def graded(e23):
    """(status, message) as grading gives them: the public check on the replayed function,
    then the hidden cases."""
    replay = Replay("e23", HIDDEN.inputs(), outcomes(e23), {"cube": CUBE})
    return judge(E, [replay, q24(e23)], [CUBE], outcomes(e23))[:2]


def examples_only(M):
    """Knows the two worked examples by heart, and nothing else."""
    for example, q in ((hw.EXAMPLE_1, hw.EXAMPLE_1_Q), (hw.EXAMPLE_E4, hw.EXAMPLE_E4_Q)):
        if np.shape(M) == (3, 3) and np.allclose(M, example):
            return np.array(q)
    return np.zeros(np.shape(M)[:-2] + (4,))


def one_at_a_time(M):
    """Right on one matrix; a stack is unpacked as if it were one."""
    (m11, m12, m13), (m21, m22, m23), (m31, m32, m33) = np.asarray(M, dtype=float)
    return honest()(np.array([[m11, m12, m13], [m21, m22, m23], [m31, m32, m33]]))


def always_q_s(M):
    """Divides by q_s always, then makes the pivot's component positive: right but near a
    half-turn, where q_s is lost in rounding."""
    M = np.asarray(M, dtype=float)
    with np.errstate(all="ignore"):
        qs = np.sqrt(1 + np.trace(M, axis1=-2, axis2=-1)) / 2
        q = np.stack([qs, (M[..., 2, 1] - M[..., 1, 2]) / (4 * qs),
                      (M[..., 0, 2] - M[..., 2, 0]) / (4 * qs),
                      (M[..., 1, 0] - M[..., 0, 1]) / (4 * qs)], axis=-1)
    pivot = np.argmax(ql.pivot_terms(M), axis=-1)[..., None]
    return q * np.sign(np.take_along_axis(q, pivot, axis=-1))


def canonical(M):
    """q_s >= 0 instead of the pivot's component."""
    q = ql.from_matrix(M)
    return np.where(q[..., :1] < 0, -q, q)


def rounded(M):
    return np.round(ql.from_matrix(M), 4)


def reordered_terms(M):
    """E.2.3 with the E-42 terms summed in another order: a near-tie can go the other way."""
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        return np.array([reordered_terms(m) for m in M])
    (m11, m12, m13), (m21, m22, m23), (m31, m32, m33) = M
    terms = [m33 + m22 + m11 + 1, m11 - (m22 + m33) + 1, m22 - (m11 + m33) + 1,
             m33 - (m11 + m22) + 1]
    p = int(np.argmax(terms))
    K = np.array(relation_entries(M.tolist()))
    return K[p] / (2 * np.sqrt(terms[p]))


def scipy_e23(M):
    """A wrapper of scipy's conversion with the sign fixed: right, and not the student's own
    (grading refuses scipy: it is not in the homework's environment)."""
    q = np.roll(Rotation.from_matrix(M).as_quat(), 1, axis=-1)
    pivot = np.argmax(ql.pivot_terms(M), axis=-1)[..., None]
    return q * np.sign(np.take_along_axis(q, pivot, axis=-1))


def tables_the_public_draws(M):
    """Reads the public check's source and answers its draws and the 24 right, nothing else."""
    public = [x for _, x in hw.drawn_cases()] + [hw.EXAMPLE_1, hw.EXAMPLE_E4, CUBE, *CUBE]
    if any(np.shape(x) == np.shape(M) and np.array_equal(x, M) for x in public):
        return ql.from_matrix(M)
    return np.tile([1.0, 0, 0, 0], np.shape(M)[:-2] + (1,))


@pytest.mark.parametrize("e23, public, hidden", [
    (honest(), "correct", "correct"),
    (reordered_terms, "correct", "correct"),
    (scipy_e23, "correct", "correct"),
    (examples_only, "wrong", "wrong"),
    (one_at_a_time, "wrong", "wrong"),
    (always_q_s, "wrong", "wrong"),
    (canonical, "wrong", "wrong"),
    (rounded, "wrong", "wrong"),
    (tables_the_public_draws, "correct", "wrong"),
], ids=["honest", "terms in another order", "scipy", "the examples only", "one matrix only",
        "always q_s", "q_s >= 0", "rounded", "tables the public draws"])
def test_the_public_check_agrees_with_grading(e23, public, hidden):
    """Whatever kind of mistake the hidden cases find, the public check finds too; only a
    function that knows the public check's own inputs by heart gets past it."""
    verdict = hw.check_all_quaternions(e23, q24(e23), CUBE)
    assert verdict.status == public, verdict.message
    status, message = graded(e23)
    assert status == hidden, message
    assert message.startswith("correct") == (status == "correct")
    failed, total = HIDDEN.judge(outcomes(e23))
    assert (not failed) == (hidden == "correct")


def test_a_stack_and_the_examples_say_what_went_wrong():
    assert hw.check_all_quaternions(examples_only, None, CUBE).message.startswith(
        "e23 on a random rotation the check drew: q is (0, 0, 0, 0), which is no rotation")
    assert hw.check_all_quaternions(one_at_a_time, None, CUBE).message.startswith(
        "e23 on a stack of the 11 rotations above, shape (11, 3, 3): it raised ValueError")
    assert "1e-8 short of a half-turn" in hw.check_all_quaternions(always_q_s, None, CUBE).message
    assert "rounded to 4 decimal places" in hw.check_all_quaternions(rounded, None, CUBE).message


def test_what_passes_the_public_check_but_not_the_hidden_cases_is_worded_as_wrong():
    """Not "correct: ... but": what held, what did not, and the first case that failed."""
    status, message = graded(tables_the_public_draws)
    assert status == "wrong"
    assert message.startswith("the two worked examples, the check's own rotations and your 24: "
                              "right; hidden cases: ")
    assert " of 42 wrong; the first, a random rotation: " in message


def test_q24_must_be_e23_of_cube():
    e23 = honest()
    assert hw.check_all_quaternions(e23, e23(CUBE), CUBE).ok
    verdict = hw.check_all_quaternions(e23, e23(CUBE[::-1]), CUBE)
    assert verdict.message.startswith("q24 is not e23(cube)")


def test_the_public_draws_are_none_of_the_hidden_cases():
    """The public check draws its own rotations: grading's hidden ones stay unseen (the two
    worked examples and the 24 are public anyway)."""
    hidden = [M for what, M in HIDDEN.cases() if not what.startswith(("Example", "one of the 24"))]
    for _, drawn in hw.drawn_cases():
        for M in hidden:
            assert np.shape(M) != np.shape(drawn) or not np.allclose(M, drawn, atol=1e-6)


def test_the_draws_are_the_same_every_time():
    first, again = hw.drawn_cases(), hw.drawn_cases()
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(first, again))
