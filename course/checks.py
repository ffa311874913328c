"""Self-checks for the notebooks' exercises, one function per exercise, each registered under
its exercise's id (`exercise`); a notebook calls ``check("3.5", fails)``.

Each takes the student's answer and returns a `Verdict`, shown as one line:

- ``not attempted yet: ...`` while the answer is still ``None`` or ``...``;
- ``correct: ...``;
- otherwise what is wrong with the answer given: the first wrong step of the student's own
  work (which term, which relation, which sign, which item), never the right answer. For an
  answer that is a set, it names a given item that does not belong and why, or says that
  some are missing, no more. ``Verdict.hint`` is the next step, shown on request.

A wrong answer is not an error, so a check never raises for one. It raises ValueError only
when misused (a bad ``tol``, or invalid data that the exercise itself provides). "matrix n"
is item n of the student's list in `check_24`, and ``ql.cube_rotations()[n]`` everywhere
else (numbered from 0).

The checks are public: they ship with a release. The answer keys and the declarations of the
exercises (`course.exercises`, `course.keys`) do not.

Examples
--------
>>> check("3.5", None)
not attempted yet: replace the None with the list of matrix numbers n that fail
"""

import inspect
import numbers
import sys
from dataclasses import dataclass, replace

import numpy as np
import sympy as sp

from quatlib.cube import KINDS, cube_kinds, cube_rotations
from quatlib.extraction import choose_pivot, from_matrix, pivot_terms
from quatlib.inspection import det_exact
from quatlib.opk import from_opk, to_opk
from quatlib.relations import COMPONENTS
from quatlib.symbolic import M as M_SYMBOLS
from quatlib.validation import TOL, as_rotation, check_tol


@dataclass(frozen=True)
class Verdict:
    """The outcome of a self-check: ``status`` is "correct", "wrong" or "not attempted".

    ``message`` is one line; ``hint``, if any, is the next step for a wrong answer.
    """

    status: str
    message: str
    hint: str | None = None

    @property
    def ok(self):
        return self.status == "correct"

    def __repr__(self):
        return self.message


CHECKS = {}
"""Exercise id -> its self-check, filled by `exercise`."""


def exercise(id):
    """Register the decorated function as the self-check of exercise ``id`` ("3.5")."""
    def register(check):
        if id in CHECKS:
            raise ValueError(f"exercise {id} has a check already: {CHECKS[id].__name__}")
        CHECKS[id] = check
        check.exercise = id
        return check
    return register


_last_wrong = {}
"""Exercise id -> a fingerprint of the last wrong answer checked, to notice a repeat."""


def check(id, *answers, hint=False):
    """Check the answer to exercise ``id`` with its self-check: a `Verdict`, shown as one line.

    A wrong answer's message names the first wrong step. With ``hint=True``, or when the
    same wrong answer is checked again, the verdict adds the next hint.
    """
    if id not in CHECKS:
        raise ValueError(f"expected an exercise id, one of {', '.join(CHECKS)}; got {id!r}")
    names = [p.name for p in inspect.signature(CHECKS[id]).parameters.values()
             if p.default is p.empty]
    if len(answers) != len(names):
        raise ValueError(f"exercise {id} takes {len(names)} answer(s), {', '.join(names)}; "
                         f"got {len(answers)}")
    verdict = CHECKS[id](*answers)
    if verdict.status != "wrong":
        _last_wrong.pop(id, None)
        return verdict
    with np.printoptions(threshold=sys.maxsize):
        fingerprint = repr(answers)
    repeated = _last_wrong.get(id) == fingerprint
    _last_wrong[id] = fingerprint
    if verdict.hint and (hint or repeated):
        return replace(verdict, message=f"{verdict.message} (hint: {verdict.hint})")
    return verdict


def _and(names):
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _wrap(a):
    """Angles ``a`` (radians) moved by a multiple of 2π into [-π, π)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def _correct(message):
    return Verdict("correct", "correct: " + message)


def _wrong(message, hint=None):
    return Verdict("wrong", message, hint)


def _not_attempted(answer, what):
    """The verdict for an answer still None or ``...``; None once there is an answer."""
    if answer is None or answer is Ellipsis:
        return Verdict("not attempted", f"not attempted yet: replace the None with {what}")
    return None


def _got(x):
    """What came, for a message, in one short line: a shape, or a type and value."""
    a = _floats(x) if isinstance(x, (list, tuple, np.ndarray)) else None
    if a is not None:
        return f"shape {a.shape}"
    if isinstance(x, np.generic):
        x = x.item()                                    # 'float nan', not 'np.float64(nan)'
    text = " ".join(repr(x).split())
    return f"{type(x).__name__} {text[:40]}" + ("…" if len(text) > 40 else "")


def _is_int(x):
    """A whole number: int, numpy or sympy integer, or a float with no fraction (7.0)."""
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, (numbers.Integral, sp.Integer)):
        return True
    return isinstance(x, (float, np.floating)) and float(x).is_integer()


def _floats(x):
    """``x`` as a float array, or None if it is not a rectangular array of real numbers."""
    if isinstance(x, sp.Quaternion):
        x = [x.a, x.b, x.c, x.d]
    try:
        with np.errstate(all="ignore"):
            return np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return None


_KIND_PHRASES = {
    "identity": ("the identity", "the identity"),
    "quarter-turn": ("a quarter-turn about a face axis", "{} quarter-turns about face axes"),
    "face half-turn": ("a half-turn about a face axis", "{} half-turns about face axes"),
    "third-turn": ("a third-turn about a body diagonal", "{} third-turns about body diagonals"),
    "edge half-turn": ("a half-turn about an edge axis", "{} half-turns about edge axes"),
}


def _kinds(indices):
    """What the cube rotations ``indices`` are, by kind: 'the identity and 2 half-turns about
    edge axes'. Only for "correct" messages: the student has found them already."""
    kinds = [cube_kinds()[n] for n in indices]
    return _and([_KIND_PHRASES[k][kinds.count(k) > 1].format(kinds.count(k))
                 for k in KINDS if k in kinds])


def _index_set(answer, expected, why_not, what):
    """Compare an answer that is a set of cube indices with ``expected``: None if they are
    equal, else what is wrong with the answer, in one line.

    Accepts lists, tuples, sets, ranges, numpy arrays (also a column, as from ``np.argwhere``),
    the tuple that ``np.where`` returns, and numpy or sympy integers. ``why_not(n)`` says why
    matrix n does not belong; ``what`` is what the listed matrices should do ("fail").
    The message names a wrong item, or says that some are missing: never which, or how many.
    """
    if isinstance(answer, tuple) and len(answer) == 1 and isinstance(answer[0], np.ndarray):
        answer = answer[0]                              # np.where(...) of a 1-D condition
    if isinstance(answer, np.ndarray):
        if answer.dtype == bool:
            return ("expected the matrix numbers n, not True/False for each; "
                    "np.flatnonzero(mask) turns a mask into numbers")
        if answer.ndim == 2 and answer.shape[1:] == (1,):
            answer = answer[:, 0]                       # np.argwhere(...) of a 1-D condition
        if answer.ndim != 1:
            return f"expected a list of matrix numbers n (0 to 23); got shape {answer.shape}"
        answer = answer.tolist()
    if not isinstance(answer, (list, tuple, set, frozenset, range)):
        return ("expected a list of matrix numbers n (0 to 23, as in ql.cube_rotations()); "
                f"got {_got(answer)}")
    values = list(answer)
    for x in values:
        if isinstance(x, (bool, np.bool_)):
            return ("expected the matrix numbers n, not True/False for each; "
                    "np.flatnonzero(mask) turns a mask into numbers")
        if not _is_int(x) or not 0 <= x < 24:
            return f"expected matrix numbers n from 0 to 23; got {_got(x)}"
    values = [int(x) for x in values]
    for n in values:
        if values.count(n) > 1:
            return f"matrix {n} is listed {values.count(n)} times"
    for n in values:
        if n not in expected:
            return f"matrix {n} {why_not(n)}"
    if any(n not in values for n in expected):
        return f"every matrix you listed {what}, but some are missing"
    return None


# --- notebook 01 -------------------------------------------------------------------------

def _expected_sum_of_terms():
    """Exercise 1.1's answer as a notebook would assign it: ``(total,)``, from sympy's K."""
    from quatlib.symbolic import relation_matrix
    K = relation_matrix()
    return sum(K[p, p] for p in range(4))


@exercise("1.1")
def check_sum_of_terms(total):
    """Exercise 1.1: the sum of the four E-42 terms, built from sympy's m11 ... m33.

    ``total`` may be the sum, or an equation ``sp.Eq(sum, value)``.

    Examples
    --------
    >>> from quatlib.symbolic import relation_matrix
    >>> K = relation_matrix()
    >>> check_sum_of_terms(K[0, 0] + K[1, 1])
    the sum expands to 2*m11 + 2: add all four diagonal entries K[0, 0] ... K[3, 3], each once
    """
    verdict = _not_attempted(total, "the sum of the four E-42 terms")
    if verdict:
        return verdict
    if total is sp.true:                                # what sp.Eq(sum, value) evaluates to
        return _correct("sympy confirms the equation: the four E-42 terms sum to 4 for every "
                        "matrix, since each of m11, m22, m33 comes twice with +, twice with −")
    if total is sp.false:
        return _wrong("sympy says the two sides of your equation differ: compare the expanded "
                      "sum of the four diagonal entries with the value you wrote")
    if isinstance(total, sp.Equality):
        difference = sp.expand(total.lhs - total.rhs)
        if difference != 0:
            return _wrong(f"the two sides of your equation differ by {sp.sstr(difference)}")
        total = total.lhs if total.lhs.free_symbols else total.rhs
    if isinstance(total, (float, np.floating)) and not np.isfinite(total):
        return _wrong(f"{float(total)} is not a number you can add up to: NaN and infinity come "
                      "from 0/0 or a division by zero; add the diagonal entries of K in symbols")
    if isinstance(total, (float, np.floating)):
        return _wrong(f"{float(total):g} is a floating-point number, from one matrix; show the "
                      "sum for every matrix: add the diagonal entries of "
                      "K = ql.symbolic.relation_matrix(M), in symbols")
    if isinstance(total, (bool, np.bool_, str)) or not isinstance(
            total, (numbers.Number, np.number, sp.Basic)):
        return _wrong(f"expected a sympy expression in m11 ... m33; got {_got(total)}")
    try:
        expanded = sp.expand(sp.sympify(total, strict=True))
    except (sp.SympifyError, TypeError, AttributeError):
        return _wrong(f"expected a sympy expression in m11 ... m33; got {_got(total)}")
    others = expanded.free_symbols - set(M_SYMBOLS)
    if others:
        return _wrong(f"expected an expression in m11 ... m33 only; it also has "
                      f"{', '.join(sorted(map(str, others)))}")
    if expanded.free_symbols or expanded != sp.expand(_expected_sum_of_terms()):
        text = sp.sstr(expanded)
        return _wrong(f"the sum expands to {text[:60]}: add all four diagonal entries "
                      "K[0, 0] ... K[3, 3], each once",
                      "K = ql.symbolic.relation_matrix(); its diagonal holds the four E-42 terms")
    return _correct("the four E-42 terms sum to 4 for every matrix: each of m11, m22, m33 "
                    "comes twice with +, twice with −")


# --- notebook 02 -------------------------------------------------------------------------

ROUNDING = 1e-9
"""How far a float entry may lie from 0 or ±1 and still count as it (a matrix computed
with sines and cosines holds 6e-17 where it means 0)."""


def _expected_24():
    """Exercise 2.1's answer, as the check expects it: ``(my_24,)``, the matrices of `cube_rotations`."""
    return cube_rotations()


@exercise("2.1")
def check_24(Ms):
    """Exercise 2.1 (homework step 1): the 24 rotations that send the axes onto ± axes.

    ``Ms`` is a list of 3×3 matrices (or an array (n, 3, 3)), in any order; float entries
    within `ROUNDING` of 0 or ±1 count as those.

    Examples
    --------
    >>> check_24([[[1, 0, 0], [0, 0, 1], [0, 1, 0]]])
    matrix 0 has det −1: a reflection, not a rotation
    """
    verdict = _not_attempted(Ms, "your 24 matrices")
    if verdict:
        return verdict
    M = _floats(Ms)
    if M is None or M.ndim != 3 or M.shape[1:] != (3, 3):
        return _wrong(f"expected a list of 3×3 matrices (shape (n, 3, 3)); got {_got(Ms)}")
    for n, m in enumerate(M):
        if not np.isfinite(m).all():
            return _wrong(f"matrix {n} has an entry that is NaN or infinite")
        near = np.rint(m)
        if not (np.abs(m - near) <= ROUNDING).all() or not np.isin(near, (-1, 0, 1)).all():
            if (np.abs(m - near) <= 1e-3).all() and np.isin(near, (-1, 0, 1)).all():
                return _wrong(f"matrix {n} has entries near but not equal to 0 or ±1 (off by up "
                              f"to {np.abs(m - near).max():.1e}): round them, np.rint(M)")
            return _wrong(f"matrix {n} has entries other than 0 and ±1: its columns are where "
                          "X, Y, Z go, each a ± axis")
        M[n] = near
    for n, m in enumerate(M):
        if not (np.abs(m).sum(axis=0) == 1).all():
            return _wrong(f"matrix {n} has a column that is not one ±1 and two 0s: each column "
                          "is where X, Y or Z goes, a ± axis")
        if not (m @ m.T == np.eye(3)).all():
            return _wrong(f"matrix {n} sends two axes onto the same axis, so M Mᵀ ≠ I")
        if det_exact(m.astype(int)) < 0:
            return _wrong(f"matrix {n} has det −1: a reflection, not a rotation",
                          "det M = (X' × Y') · Z' must be +1: the images stay a right-handed triad")
    keys = [m.astype(int).tobytes() for m in M]
    for n, key in enumerate(keys):
        again = [k for k in range(n + 1, len(keys)) if keys[k] == key]
        if again:
            return _wrong(f"matrix {n} appears again as matrix {again[0]}")
    cube = {m.astype(int).tobytes() for m in _expected_24()}
    if len(keys) < len(cube):
        return _wrong(f"your {len(keys)} matrices are all rotations that send the axes onto "
                      "± axes, each once, but some are missing",
                      "turn a cube about each of its symmetry axes: through faces, through "
                      "opposite corners, through the midpoints of opposite edges")
    return _correct("all 24 rotations, each once: the identity, 6 quarter-turns, 3 face "
                    "half-turns, 8 third-turns, 6 edge half-turns")


def _expected_orthogonal():
    """Exercise 2.2's answer, as the check expects it: ``(products,)``, M Mᵀ of each `cube_rotations`, in integers."""
    cube = cube_rotations()
    return cube @ cube.transpose(0, 2, 1)


@exercise("2.2")
def check_orthogonal(products):
    """Exercise 2.2 (homework step 2): ``M Mᵀ`` for each of the 24, in `cube_rotations` order.

    Examples
    --------
    >>> M = cube_rotations()
    >>> check_orthogonal(M @ M)
    these are M M, not M Mᵀ: transpose the second factor
    """
    verdict = _not_attempted(products, "the 24 products M Mᵀ")
    if verdict:
        return verdict
    P = _floats(products)
    if P is not None and P.shape == (3, 3, 24):
        return _wrong("shape (3, 3, 24): on a stack, M.T reverses all three axes; transpose "
                      "each matrix with M.transpose(0, 2, 1)")
    if P is None or P.shape != (24, 3, 3):
        return _wrong(f"expected the 24 products M Mᵀ, shape (24, 3, 3); got {_got(products)}")
    bad = np.flatnonzero(~(np.abs(P - _expected_orthogonal()) <= ROUNDING).all(axis=(1, 2)))  # NaN too
    if bad.size:
        cube = cube_rotations()
        if np.allclose(P, cube @ cube):
            return _wrong("these are M M, not M Mᵀ: transpose the second factor")
        n = bad[0]
        if not np.isfinite(P[n]).all():
            return _wrong(f"product {n} has an entry that is NaN or infinite")
        return _wrong(f"product {n} is not I: check how product {n} was computed",
                      "cube @ cube.transpose(0, 2, 1) multiplies each M by its own transpose")
    how = ("exactly (integer arithmetic)" if np.asarray(products).dtype.kind in "iu"
           else "to rounding (floating point; integer matrices make it exact)")
    return _correct(f"M Mᵀ = I for all 24, {how}: every M is orthogonal")


# --- notebook 03 -------------------------------------------------------------------------

def _diagnose(q, expected, tol):
    """The first wrong step that q shows, as the E.2.3 quaternion ``expected`` of some M;
    None if it is right."""
    def near(a, b):
        return np.abs(a - b).max() <= tol

    if not np.isfinite(q).all():
        return ("q has NaN or infinity, which is what dividing by zero gives (0/0 is NaN): "
                "one of your divisions was by a component that is 0 for this M; algorithm "
                "E.2.3 divides by the pivot, the root of the largest E-42 term")
    if near(q, expected):
        return None
    if near(q, -expected):
        return ("q is right up to sign: q and −q are the same rotation, but algorithm E.2.3 "
                "takes the root of the pivot positive; which E-42 term is the largest (ties: "
                "the first)?")
    norm = np.linalg.norm(q)
    if norm > 0 and min(np.abs(q / norm - s * expected).max() for s in (1, -1)) <= tol:
        return (f"|q| = {norm:.4g}, not 1, but q/|q| is right: a rotation is a unit quaternion "
                "(did you forget the / 2 in q_p = √(4q_p²) / 2?)")
    conjugate = expected * [1, -1, -1, -1]
    if near(q, conjugate) or near(q, -conjugate):
        return ("q is the inverse rotation (its matrix is Mᵀ): the E-43 differences are "
                "m32 − m23, m13 − m31, m21 − m12, in that order")
    if near(np.roll(q, 1), expected) or near(np.roll(q, 1), -expected):
        return "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"
    wrong = np.flatnonzero(np.abs(np.abs(q) - np.abs(expected)) > tol)
    if wrong.size:
        c = COMPONENTS[wrong[0]]
        return (f"|{c}| does not fit this M: |{c}| = √(4{c}²) / 2, with the E-42 term "
                f"4{c}² from the diagonal of M; recheck that term, and the division that gave {c}")
    aligned = -expected if q @ expected < 0 else expected
    signs = np.flatnonzero((np.sign(q) != np.sign(aligned)) & (np.abs(aligned) > tol))
    c = COMPONENTS[signs[0]]      # magnitudes right and q not ±expected: a sign differs
    return (f"the sign of {c} is wrong: it comes from the E-43 relation that pairs {c} with the "
            "pivot; recheck which entries of M it subtracts or adds, and their signs")


def check_quaternion(M, q, *, tol=1e-3):
    """q of rotation M by algorithm E.2.3, for one M or a stack (exercises 3.1 and 3.4).

    ``q`` may be rounded by hand: each component within ``tol`` counts (0.866 for √3/2).
    It may be an array, a list, or a ``sympy.Quaternion``.

    Examples
    --------
    >>> check_quaternion([[0, 1, 0], [0, 0, 1], [1, 0, 0]], [0.5, -0.5, -0.5, 0.5])
    the sign of q_k is wrong: it comes from the E-43 relation that pairs q_k with the pivot; recheck which entries of M it subtracts or adds, and their signs
    """
    check_tol(tol)
    M = as_rotation(M, TOL)
    verdict = _not_attempted(q, "your quaternion (q_s, q_i, q_j, q_k)")
    if verdict:
        return verdict
    shape = M.shape[:-2] + (4,)
    if isinstance(q, (list, tuple)) and q and all(isinstance(x, sp.Quaternion) for x in q):
        q = [[x.a, x.b, x.c, x.d] for x in q]
    Q = _floats(q)
    if Q is None or Q.shape != shape:
        return _wrong(f"expected q = (q_s, q_i, q_j, q_k), shape {shape}; got {_got(q)}")
    expected = from_matrix(M)
    found = [_diagnose(x, e, tol) for x, e in zip(Q.reshape(-1, 4), expected.reshape(-1, 4))]
    wrong = [n for n, message in enumerate(found) if message]
    if not wrong:
        return _correct("R(q) = M, with the pivot component positive" if len(found) == 1 else
                        f"all {len(found)}: R(q) = M, each with its pivot component positive; "
                        "with the pivot none fails, since the largest E-42 term is at least 1")
    if len(found) == 1:
        return _wrong(found[0], "ql.explain(M) prints every step of algorithm E.2.3 for this M")
    n = wrong[0]
    return _wrong(f"{len(wrong)} of your {len(found)} are wrong; the first, item {n}: {found[n]}",
                  f"ql.explain(cube[{n}]) prints every step of algorithm E.2.3 for item {n}")



@exercise("3.1")
def check_quaternion_18(q18):
    """Exercise 3.1: q of ``ql.cube_rotations()[18]`` by algorithm E.2.3, worked by hand.

    Examples
    --------
    >>> check_quaternion_18(None)
    not attempted yet: replace the None with your quaternion (q_s, q_i, q_j, q_k)
    """
    return check_quaternion(cube_rotations()[18], q18)



@exercise("3.4")
def check_all_quaternions(q24):
    """Exercise 3.4 (homework step 3): q of each of the 24 by algorithm E.2.3, shape (24, 4).

    Examples
    --------
    >>> check_all_quaternions(np.zeros((24, 3)))
    expected q = (q_s, q_i, q_j, q_k), shape (24, 4); got shape (24, 3)
    """
    return check_quaternion(cube_rotations(), q24)


def _expected_pivots():
    """Exercise 3.2's answer, as the check expects it: ``(pivots,)``, an int array of 24 (0 for q_s ... 3 for q_k)."""
    return choose_pivot(pivot_terms(cube_rotations()))


@exercise("3.2")
def check_pivots(pivots):
    """Exercise 3.2: the pivot algorithm E.2.3 takes for each of the 24, in `cube_rotations` order.

    Each pivot is 0, 1, 2, 3 or its name, "q_s", "q_i", "q_j", "q_k".

    Examples
    --------
    >>> check_pivots(["q_k"] * 24)
    matrix 0: its pivot is not q_k; compare its four E-42 terms: the largest wins, and on a tie the first
    """
    verdict = _not_attempted(pivots, "the 24 pivots")
    if verdict:
        return verdict
    if isinstance(pivots, np.ndarray) and pivots.ndim == 2 and pivots.shape[1:] == (1,):
        pivots = pivots[:, 0]
    if isinstance(pivots, (str, dict, set)) or np.ndim(pivots) != 1 or len(pivots) != 24:
        return _wrong(f"expected 24 pivots, one per matrix in ql.cube_rotations() order; got "
                      f"{_got(pivots)}")
    given = []
    for n, p in enumerate(pivots):
        if isinstance(p, str) and p in COMPONENTS:
            given.append(COMPONENTS.index(p))
        elif _is_int(p) and 0 <= p <= 3:
            given.append(int(p))
        else:
            return _wrong(f"pivot {n} is {_got(p)}: expected 0, 1, 2, 3 or "
                          f"{', '.join(map(repr, COMPONENTS))}")
    terms = pivot_terms(cube_rotations())
    expected = _expected_pivots()
    for n in range(24):
        if given[n] != expected[n]:
            c = COMPONENTS[given[n]]
            if terms[n, given[n]] == terms[n].max():
                why = f"4{c}² ties for the largest term, but the tie rule takes the first of the tied"
            else:
                why = "compare its four E-42 terms: the largest wins, and on a tie the first"
            return _wrong(f"matrix {n}: its pivot is not {c}; {why}",
                          f"ql.pivot_terms(cube[{n}]) gives the four terms of matrix {n}")
    counts = ", ".join(f"{c} for {list(expected).count(p)}" for p, c in enumerate(COMPONENTS))
    return _correct(f"{counts}: largest term, ties to the first")


def _expected_four_way_ties():
    """Exercise 3.3's answer, as the check expects it: ``(four_way,)``, a dict {n: signs of q, four ints}."""
    cube = cube_rotations()
    terms = pivot_terms(cube)
    ties = np.flatnonzero((terms == terms[:, :1]).all(axis=1))
    return {int(n): tuple(int(s) for s in np.sign(from_matrix(cube[n]))) for n in ties}


@exercise("3.3")
def check_four_way_ties(signs):
    """Exercise 3.3: which of the 24 tie four ways, and the signs of their q by the tie rule.

    ``signs`` is a dict ``{n: (sign of q_s, q_i, q_j, q_k)}``, each sign +1 or -1,
    for every n whose four E-42 terms are equal.

    Examples
    --------
    >>> check_four_way_ties({0: (1, 1, 1, 1)})
    matrix 0 does not tie four ways: its E-42 terms are not all equal
    """
    verdict = _not_attempted(signs, "a dict {n: (sign of q_s, q_i, q_j, q_k)}")
    if verdict:
        return verdict
    if not isinstance(signs, dict):
        return _wrong(f"expected a dict {{n: (sign of q_s, q_i, q_j, q_k)}}, e.g. "
                      f"{{11: (1, -1, -1, -1)}}; got {_got(signs)}")
    answer = _expected_four_way_ties()
    expected = list(answer)
    problem = _index_set(list(signs), expected, lambda n: "does not tie four ways: its E-42 "
                         "terms are not all equal", "ties four ways")
    if problem:
        return _wrong(problem, "ql.pivot_terms(cube) gives the four terms of every matrix")
    for n, given in signs.items():
        s = _floats(given)
        if s is None or s.shape != (4,) or not np.isin(s, (-1, 1)).all():
            return _wrong(f"matrix {n}: expected four signs, +1 or -1, for (q_s, q_i, q_j, q_k); "
                          f"got {_got(given)}")
        if s[0] != 1:
            return _wrong(f"matrix {n}: the tie rule takes q_s as the pivot, and its root "
                          "positive, so the sign of q_s is +1")
        right = np.array(answer[int(n)])
        if (s != right).any():
            c = COMPONENTS[int(np.flatnonzero(s != right)[0])]
            return _wrong(f"matrix {n}: the sign of {c} is wrong; with q_s = +1/2 it is the sign "
                          f"of the E-43 relation 4q_s {c}",
                          f"ql.explain(cube[{n}]) prints every step of E.2.3 for matrix {n}")
    return _correct(f"{_kinds(expected)} tie four ways (every term 1); the tie rule takes "
                    "q_s = +1/2, and q_i, q_j, q_k = ±1/2 with the signs of m32 − m23, "
                    "m13 − m31, m21 − m12")


def _expected_failing():
    """Exercise 3.5's answer, as the check expects it: ``(fails,)``, a list of matrix numbers."""
    terms = pivot_terms(cube_rotations())
    return [int(n) for n in np.flatnonzero(~(terms[:, 0] > 0))]


@exercise("3.5")
def check_failing(fails):
    """Exercise 3.5 (homework step 4): the n for which always dividing by q_s (pivot=0) fails.

    Examples
    --------
    >>> check_failing([0])
    matrix 0 does not fail: 4q_s² = 1 + m11 + m22 + m33 is not 0 there, so q_s is not 0
    """
    verdict = _not_attempted(fails, "the list of matrix numbers n that fail")
    if verdict:
        return verdict
    expected = _expected_failing()
    problem = _index_set(fails, expected, lambda n: "does not fail: 4q_s² = 1 + m11 + m22 + m33 "
                         "is not 0 there, so q_s is not 0", "fails")
    if problem:
        return _wrong(problem, "ql.pivot_terms(cube)[:, 0] holds 4q_s² for each of the 24")
    return _correct(f"dividing by q_s fails on exactly these {len(expected)}, "
                    f"{_kinds(expected)}: there 4q_s² = 1 + m11 + m22 + m33 = 0")


# --- notebook 04 -------------------------------------------------------------------------

def _expected_sign_flips():
    """Exercise 4.1's answer, as the check expects it: ``(flips,)``, a list of matrix numbers (scipy's, compared)."""
    from .audit import scipy_from_matrix                 # scipy only when this runs
    cube = cube_rotations()
    return [int(n) for n in
             np.flatnonzero((from_matrix(cube) * scipy_from_matrix(cube)).sum(axis=-1) < 0)]


@exercise("4.1")
def check_sign_flips(flips):
    """Exercise 4.1: the n for which scipy's ``Rotation.from_matrix`` returns ``-q`` of quatlib's.

    Examples
    --------
    >>> check_sign_flips([0])
    matrix 0 is not flipped: scipy returns the same q as quatlib there
    """
    verdict = _not_attempted(flips, "the list of matrix numbers n where scipy gives -q")
    if verdict:
        return verdict
    expected = _expected_sign_flips()
    problem = _index_set(flips, expected, lambda n: "is not flipped: scipy returns the same q "
                         "as quatlib there", "is flipped")
    if problem:
        return _wrong(problem, "compare the signs of ql.from_matrix(cube) and "
                               "precision.scipy_from_matrix(cube), row by row")
    return _correct(f"scipy returns -q on exactly these {len(expected)}, {_kinds(expected)}: "
                    "each a tie between q_s and a vector component, which scipy breaks the "
                    "other way")


# --- notebook 06 -------------------------------------------------------------------------

def _expected_gimbal_locked():
    """Exercise 6.1's answer, as the check expects it: ``(locked,)``, a list of matrix numbers."""
    m31 = cube_rotations()[:, 2, 0]
    return [int(n) for n in np.flatnonzero(np.abs(m31) == 1)]


@exercise("6.1")
def check_gimbal_locked(locked):
    """Exercise 6.1: which of the 24 cube rotations are gimbal-locked in ω-φ-κ (cos φ = 0).

    Examples
    --------
    >>> check_gimbal_locked([0])
    matrix 0 is not locked: its m31 = sin φ is 0, so cos φ = 1 and ω, κ are both determined
    """
    verdict = _not_attempted(locked, "the list of matrix numbers n that are gimbal-locked")
    if verdict:
        return verdict
    m31 = cube_rotations()[:, 2, 0]
    expected = _expected_gimbal_locked()
    problem = _index_set(locked, expected, lambda n: f"is not locked: its m31 = sin φ is "
                         f"{m31[n]}, so cos φ = 1 and ω, κ are both determined", "is locked")
    if problem:
        return _wrong(problem, "m31 = sin φ, and cube[:, 2, 0] holds m31 of all 24 at once")
    up = int((m31[expected] > 0).sum())
    return _correct(f"these {len(expected)} have m31 = sin φ = ±1 ({up} with φ = +90°, "
                    f"{len(expected) - up} with −90°): the image z axis (row 3 of M) lies on "
                    "±X, "
                    "the axis of ω, so κ turns about the same line as ω and M fixes only one "
                    "combination of the two")


LOCKED_MATRIX = np.array([[0, -np.sqrt(3) / 2, 0.5], [0, 0.5, np.sqrt(3) / 2], [-1, 0, 0]])
"""The matrix of exercise 6.2: a rotation with m31 = −1, gimbal-locked (read-only)."""
LOCKED_MATRIX.flags.writeable = False

LOCKED_TOL = 2e-5
"""How close ``from_opk`` of a triple must come to `LOCKED_MATRIX`, entry by entry: about
0.001° in the angles, so that angles rounded to a few decimals count."""


def _expected_locked_angles():
    """Exercise 6.2's answer, as the check expects it: ``(triples,)``, two (ω, φ, κ) in degrees, κ = 0° and κ = 90°."""
    return [tuple(float(a) for a in np.degrees(to_opk(LOCKED_MATRIX, at_lock=kappa)))
             for kappa in (0, np.pi / 2)]


@exercise("6.2")
def check_locked_angles(triples):
    """Exercise 6.2: two (ω, φ, κ) in degrees, with different κ, both giving `LOCKED_MATRIX`.

    Examples
    --------
    >>> check_locked_angles([(0, 90, 0), (0, 90, 10)])
    triple 0 has φ = 90°, so m31 = sin φ = 1, but LOCKED_MATRIX has m31 = -1
    """
    verdict = _not_attempted(triples, "two triples (ω, φ, κ) in degrees, "
                                      "[(ω1, φ1, κ1), (ω2, φ2, κ2)]")
    if verdict:
        return verdict
    A = _floats(triples)
    if A is None or A.shape != (2, 3):
        return _wrong("expected two triples (ω, φ, κ) in degrees, shape (2, 3); got "
                      f"{_got(triples)}")
    for n in range(2):
        if not np.isfinite(A[n]).all():
            return _wrong(f"triple {n} has NaN or infinity")
    target = LOCKED_MATRIX
    M = from_opk(*np.radians(A).T)
    for n in range(2):
        if np.abs(M[n] - target).max() <= LOCKED_TOL:
            continue
        if np.abs(from_opk(*A[n]) - target).max() <= LOCKED_TOL:
            return _wrong(f"triple {n} fits in radians: give the angles in degrees "
                          "(np.degrees converts)")
        if abs(M[n, 2, 0] - target[2, 0]) > LOCKED_TOL:
            return _wrong(f"triple {n} has φ = {A[n, 1]:g}°, so m31 = sin φ = {M[n, 2, 0]:.4g}, "
                          f"but LOCKED_MATRIX has m31 = {target[2, 0]:g}")
        r, c = np.unravel_index(np.argmax(np.abs(M[n] - target)), (3, 3))
        return _wrong(f"triple {n} has the right φ but gives another matrix: its m{r + 1}{c + 1} "
                      f"is {M[n, r, c]:.4f}, where LOCKED_MATRIX has {target[r, c]:.4f}",
                      "put this φ into ql.symbolic.opk_matrix() and simplify each entry "
                      "(sp.trigsimp): which combination of ω and κ is left?")
    if abs(_wrap(np.radians(A[0, 2] - A[1, 2]))) <= np.radians(1e-3):
        return _wrong("both triples have the same κ (up to 360°): give two with different κ, "
                      "to see whether M fixes κ")
    omega, _, kappa = _expected_locked_angles()[0]
    return _correct(f"both give LOCKED_MATRIX: at φ = −90° it fixes only ω − κ = "
                    f"{omega - kappa:.6g}°, so every κ works, with ω = κ + "
                    f"{omega - kappa:.6g}°")


# --- notebook 07 -------------------------------------------------------------------------

HUGHES = "ahrs DCM.to_quaternion hughes"
"""The conversion exercise 7.1 asks about: its name in `course.audit.conversions`."""


def _expected_hughes_failures():
    """Exercise 7.1's answer, as the check expects it: ``(hughes_fails,)``, what ahrs itself does (`course.audit`)."""
    from .audit import conversions, failures            # ahrs only when this runs
    return failures(cube_rotations(), {HUGHES: conversions()[HUGHES]})[HUGHES]


@exercise("7.1")
def check_hughes_failures(hughes_fails):
    """Exercise 7.1: the n of the 24 that ahrs's Hughes method (``to_quaternion('hughes')``)
    gets wrong, predicted from its formula.

    The expected set is what ahrs itself does, as `quatlib.peers.failures` finds it.

    Examples
    --------
    >>> check_hughes_failures([0])
    matrix 0 is right: 4q_s² = 1 + m11 + m22 + m33 = 4 there, so η = q_s ≠ 0 and ε comes from the E-43 differences divided by 4η
    """
    verdict = _not_attempted(hughes_fails, "the list of matrix numbers n that ahrs's Hughes "
                                           "method gets wrong")
    if verdict:
        return verdict
    expected = _expected_hughes_failures()
    terms = pivot_terms(cube_rotations())

    def why_not(n):
        if terms[n, 0] > 0:
            return (f"is right: 4q_s² = 1 + m11 + m22 + m33 = {terms[n, 0]:g} there, so "
                    "η = q_s ≠ 0 and ε comes from the E-43 differences divided by 4η")
        return ("is right: η = 0 there, and the nonzero components of its q have one sign, "
                "so the unsigned roots √((1 + m_ii)/2) give q itself")

    problem = _index_set(hughes_fails, expected, why_not,
                         "is one that the Hughes method gets wrong")
    if problem:
        return _wrong(problem, "where η = ½√(1 + m11 + m22 + m33) is 0, compare the signs of "
                               "√((1 + m11)/2), √((1 + m22)/2), √((1 + m33)/2) with those of "
                               "ql.from_matrix(cube[n])")
    return _correct(f"the Hughes method gets exactly these {len(expected)} wrong, the half-turns "
                    "about +x−y, +x−z and +y−z: there η = 0, and its unsigned roots "
                    "√((1 + m_ii)/2) drop the opposite signs of the two nonzero components")
