"""Self-checks for the exercises of notebooks 01-03, one function per exercise.

Each takes the student's answer and returns a `Verdict`, shown as one line:

- ``not attempted yet: ...`` while the answer is still ``None`` or ``...``;
- ``correct: ...``;
- otherwise what is wrong, precisely: ``matrix 5 has det −1: a reflection, not a rotation``.

A wrong answer is not an error, so a check never raises for one. It raises
ValueError only when misused: given data that the exercise provides is invalid (a
non-rotation ``M`` for `check_quaternion`). "matrix n" is item n of the student's
list in `check_24`, and ``ql.cube_rotations()[n]`` everywhere else (numbered from 0).
"""

from dataclasses import dataclass

import numpy as np
import sympy as sp

from .cube import KINDS, cube_kinds, cube_rotations, det_exact
from .explain import _and, explain
from .relations import COMPONENTS
from .rotation import TOL, _as_rotation, choose_pivot, from_matrix, pivot_terms
from .symbolic import M as M_SYMBOLS


@dataclass(frozen=True)
class Verdict:
    """The outcome of a self-check: ``status`` is "correct", "wrong" or "not attempted"."""

    status: str
    message: str

    @property
    def ok(self):
        return self.status == "correct"

    def __repr__(self):
        return self.message


def _correct(message):
    return Verdict("correct", "correct: " + message)


def _wrong(message):
    return Verdict("wrong", message)


def _not_attempted(answer, what):
    """The verdict for an answer still None or ``...``; None once there is an answer."""
    if answer is None or answer is Ellipsis:
        return Verdict("not attempted", f"not attempted yet: replace the None with {what}")
    return None


def _got(x):
    """What came, for a message: the shape of an array of numbers, else the type and value."""
    a = _floats(x) if isinstance(x, (list, tuple, np.ndarray)) else None
    return f"shape {a.shape}" if a is not None else f"{type(x).__name__} {x!r:.40}"


def _is_int(x):
    return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))


def _floats(x):
    """``x`` as a float array, or None if it is not a rectangular array of numbers."""
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None


_KIND_PHRASES = {
    "identity": ("the identity", "the identity"),
    "quarter-turn": ("a quarter-turn about a face axis", "{} quarter-turns about face axes"),
    "face half-turn": ("a half-turn about a face axis", "{} half-turns about face axes"),
    "third-turn": ("a third-turn about a body diagonal", "{} third-turns about body diagonals"),
    "edge half-turn": ("a half-turn about an edge axis", "{} half-turns about edge axes"),
}


def _kinds(indices):
    """What the cube rotations ``indices`` are, by kind only: 'a third-turn about a body
    diagonal and 2 half-turns about edge axes'."""
    kinds = [cube_kinds()[n] for n in indices]
    counts = [(kind, kinds.count(kind)) for kind in KINDS if kind in kinds]
    return _and([_KIND_PHRASES[kind][count > 1].format(count) for kind, count in counts])


def _repeated(items):
    """(n, later positions) for the first item in ``items`` that comes again, or None."""
    for n, item in enumerate(items):
        again = [k for k in range(n + 1, len(items)) if items[k] == item]
        if again:
            return n, again
    return None


def _times(again):
    return "twice" if len(again) == 1 else f"{len(again) + 1} times"


def _indices(answer, expected, what, why_not):
    """Compare a set of cube indices with the expected one: None if equal, else what is wrong.

    ``why_not(n)`` says why matrix n does not belong."""
    if isinstance(answer, np.ndarray):
        answer = answer.tolist()
    if not isinstance(answer, (list, tuple, set)):
        return ("expected a list of matrix numbers n (0 to 23, as in ql.cube_rotations()); "
                f"got {_got(answer)}")
    values = list(answer)
    for x in values:
        if isinstance(x, (bool, np.bool_)):
            return ("expected the matrix numbers n, not True/False for each; np.flatnonzero(mask) "
                    "turns a mask into numbers")
        if not _is_int(x) or not 0 <= x < 24:
            return f"expected matrix numbers n from 0 to 23; got {x!r}"
    values = [int(x) for x in values]
    repeated = _repeated(values)
    if repeated:
        return f"matrix {values[repeated[0]]} is listed {_times(repeated[1])}"
    extra = [n for n in values if n not in expected]
    if extra:
        return f"matrix {extra[0]} {why_not(extra[0])}"
    missing = [n for n in expected if n not in values]
    if missing:
        return f"you found {len(values)} of {len(expected)} that {what}; missing: {_kinds(missing)}"
    return None


# --- notebook 01 -------------------------------------------------------------------------

def check_sum_of_terms(total):
    """Exercise 1.1: the sum of the four E-42 terms, built from sympy's m11 ... m33.

    Examples
    --------
    >>> from quatlib.symbolic import relation_matrix
    >>> check_sum_of_terms(relation_matrix().trace())
    correct: the four E-42 terms sum to 4 for every matrix: each of m11, m22, m33 comes twice with +, twice with −
    """
    verdict = _not_attempted(total, "the sum of the four E-42 terms")
    if verdict:
        return verdict
    if isinstance(total, (int, float, np.number)) and not isinstance(total, bool):
        if total == 4:
            return _wrong(f"{total} is the number, but show it for every matrix: add the four "
                          "diagonal entries of K = ql.symbolic.relation_matrix(M), in symbols")
        return _wrong(f"the four terms sum to 4 for every matrix, not {total}")
    try:
        expanded = sp.expand(sp.sympify(total, strict=True))
    except (sp.SympifyError, TypeError, AttributeError):
        return _wrong(f"expected a sympy expression in m11 ... m33; got {_got(total)}")
    others = expanded.free_symbols - set(M_SYMBOLS)
    if others:
        return _wrong(f"expected an expression in m11 ... m33 only; it also has "
                      f"{', '.join(sorted(map(str, others)))}")
    if expanded != 4:
        return _wrong(f"the sum expands to {expanded}, not 4: add all four diagonal entries "
                      "K[0, 0] ... K[3, 3], each once")
    return _correct("the four E-42 terms sum to 4 for every matrix: each of m11, m22, m33 "
                    "comes twice with +, twice with −")


# --- notebook 02 -------------------------------------------------------------------------

def check_24(Ms):
    """Exercise 2.1 (homework step 1): the 24 rotations that send the axes onto ± axes.

    ``Ms`` is a list of 3×3 matrices (or an array (n, 3, 3)), in any order.

    Examples
    --------
    >>> check_24(cube_rotations()[:22])
    you found 22 of 24; missing: 2 half-turns about edge axes
    """
    verdict = _not_attempted(Ms, "your 24 matrices")
    if verdict:
        return verdict
    M = _floats(Ms)
    if M is None or M.ndim != 3 or M.shape[1:] != (3, 3):
        return _wrong(f"expected a list of 3×3 matrices (shape (n, 3, 3)); got {_got(Ms)}")
    for n, m in enumerate(M):
        if not np.isin(m, (-1, 0, 1)).all():
            return _wrong(f"matrix {n} has entries other than 0 and ±1: its columns are where "
                          "X, Y, Z go, each a ± axis")
        if not (np.abs(m).sum(axis=0) == 1).all():
            return _wrong(f"matrix {n} has a column that is not one ±1 and two 0s: each column "
                          "is where X, Y or Z goes, a ± axis")
        if not (m @ m.T == np.eye(3)).all():
            return _wrong(f"matrix {n} sends two axes onto the same axis, so M Mᵀ ≠ I")
        if det_exact(m.astype(int)) < 0:
            return _wrong(f"matrix {n} has det −1: a reflection, not a rotation")
    keys = [m.astype(int).tobytes() for m in M]
    repeated = _repeated(keys)
    if repeated:
        n, again = repeated
        others = (f"matrix {again[0]}" if len(again) == 1 else
                  f"matrices {', '.join(map(str, again))}")
        return _wrong(f"matrix {n} appears {_times(again)} (again as {others})")
    cube = [m.astype(int).tobytes() for m in cube_rotations()]
    missing = [n for n, key in enumerate(cube) if key not in keys]
    if missing:
        return _wrong(f"you found {len(M)} of 24; missing: {_kinds(missing)}")
    return _correct("all 24 rotations, each once: the identity, 6 quarter-turns, 3 face "
                    "half-turns, 8 third-turns, 6 edge half-turns")


def check_orthogonal(products):
    """Exercise 2.2 (homework step 2): ``M Mᵀ`` for each of the 24, in `cube_rotations` order.

    Examples
    --------
    >>> M = cube_rotations()
    >>> check_orthogonal(M @ M.transpose(0, 2, 1))
    correct: M Mᵀ = I for all 24, exactly (integer arithmetic): every M is orthogonal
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
    cube = cube_rotations()
    bad = np.flatnonzero(np.abs(P - np.eye(3)).max(axis=(1, 2)) > 1e-9)
    if bad.size:
        if np.allclose(P, cube @ cube):
            return _wrong("these are M M, not M Mᵀ: transpose the second factor")
        n = bad[0]
        return _wrong(f"product {n} is not I but {P[n].tolist()}; for a rotation M Mᵀ = I, so "
                      f"check how product {n} was computed")
    how = ("exactly (integer arithmetic)" if np.asarray(products).dtype.kind in "iu"
           else "to rounding (floating point; integer matrices make it exact)")
    return _correct(f"M Mᵀ = I for all 24, {how}: every M is orthogonal")


# --- notebook 03 -------------------------------------------------------------------------

def _diagnose(M, q, expected, tol):
    """What is wrong with q as the E.2.3 quaternion of M (expected), or None if nothing."""
    def near(a, b):
        return np.abs(a - b).max() <= tol
    norm = np.linalg.norm(q)
    pivot = COMPONENTS[int(choose_pivot(pivot_terms(M)))]
    if near(q, expected):
        return None
    if near(q, -expected):
        return (f"q is right up to sign: q and −q are the same rotation, but algorithm E.2.3 "
                f"takes the root of the pivot, {pivot}, positive")
    if norm > 0 and min(np.abs(q / norm - s * expected).max() for s in (1, -1)) <= tol:
        return (f"|q| = {norm:.4g}, not 1, but q/|q| is right: a rotation is a unit quaternion "
                "(did you forget the / 2 in q_p = √(4q_p²) / 2?)")
    conjugate = expected * [1, -1, -1, -1]
    if near(q, conjugate) or near(q, -conjugate):
        return ("q is the inverse rotation (its matrix is Mᵀ): the E-43 differences are "
                "m32 − m23, m13 − m31, m21 − m12, in that order")
    if near(np.roll(q, 1), expected) or near(np.roll(q, 1), -expected):
        return "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"
    if abs(norm - 1) > tol:
        return f"|q| = {norm:.4g}, not 1: not a unit quaternion"
    return "R(q) ≠ M: q is another rotation; ql.explain(M) shows the steps"


def check_quaternion(M, q, *, tol=1e-3):
    """Exercise 3.1 (homework step 3): q of rotation M by algorithm E.2.3, for one M or a stack.

    ``q`` may be rounded by hand: each component within ``tol`` counts (0.707 for √2/2).

    Examples
    --------
    >>> check_quaternion([[0, 1, 0], [0, 0, 1], [1, 0, 0]], [-0.5, 0.5, 0.5, 0.5])
    q is right up to sign: q and −q are the same rotation, but algorithm E.2.3 takes the root of the pivot, q_s, positive
    """
    M = _as_rotation(M, TOL)
    verdict = _not_attempted(q, "your quaternion (q_s, q_i, q_j, q_k)")
    if verdict:
        return verdict
    shape = M.shape[:-2] + (4,)
    Q = _floats(q)
    if Q is None or Q.shape != shape:
        return _wrong(f"expected q = (q_s, q_i, q_j, q_k), shape {shape}; got {_got(q)}")
    expected = from_matrix(M)
    found = [_diagnose(m, x, e, tol) for m, x, e in
             zip(M.reshape(-1, 3, 3), Q.reshape(-1, 4), expected.reshape(-1, 4))]
    wrong = [n for n, message in enumerate(found) if message]
    if not wrong:
        return _correct("R(q) = M, with the pivot component positive" if len(found) == 1 else
                        f"all {len(found)}: R(q) = M, each with its pivot component positive")
    if len(found) == 1:
        return _wrong(found[0])
    return _wrong(f"{len(wrong)} of {len(found)} wrong; item {wrong[0]}: {found[wrong[0]]}")


def check_pivots(pivots):
    """Exercise 3.2: the pivot algorithm E.2.3 takes for each of the 24, in `cube_rotations` order.

    Each pivot is 0, 1, 2, 3 or its name, "q_s", "q_i", "q_j", "q_k".

    Examples
    --------
    >>> check_pivots(choose_pivot(pivot_terms(cube_rotations())))
    correct: q_s for 15, q_i for 5, q_j for 3, q_k for 1: largest term, ties to the first
    """
    verdict = _not_attempted(pivots, "the 24 pivots")
    if verdict:
        return verdict
    if isinstance(pivots, (str, dict)) or np.ndim(pivots) != 1 or len(pivots) != 24:
        return _wrong(f"expected 24 pivots, one per matrix in ql.cube_rotations() order; got "
                      f"{_got(pivots)}")
    given = []
    for n, p in enumerate(pivots):
        if p in COMPONENTS:
            given.append(COMPONENTS.index(p))
        elif _is_int(p) and 0 <= p <= 3:
            given.append(int(p))
        else:
            return _wrong(f"pivot {n} is {p!r}: expected 0, 1, 2, 3 or "
                          f"{', '.join(map(repr, COMPONENTS))}")
    cube = cube_rotations()
    expected = choose_pivot(pivot_terms(cube))
    wrong = [n for n in range(24) if given[n] != expected[n]]
    if wrong:
        n = wrong[0]
        steps = explain(cube[n])
        why = (f"{steps.choice}, not {COMPONENTS[given[n]]}" if given[n] in steps.tied else
               f"4{COMPONENTS[given[n]]}² = {steps.terms[given[n]]} is not the largest term")
        return _wrong(f"{len(wrong)} of 24 wrong; the first, matrix {n}: {why}")
    counts = ", ".join(f"{c} for {list(expected).count(p)}" for p, c in enumerate(COMPONENTS))
    return _correct(f"{counts}: largest term, ties to the first")


def _four_way():
    terms = pivot_terms(cube_rotations())
    return [int(n) for n in np.flatnonzero((terms == terms[:, :1]).all(axis=1))]


def check_four_way_ties(signs):
    """Exercise 3.3: which of the 24 tie four ways, and the signs of their q by the tie rule.

    ``signs`` is a dict ``{n: (sign of q_s, q_i, q_j, q_k)}``, each sign +1 or -1,
    for every n whose four E-42 terms are equal.

    Examples
    --------
    >>> check_four_way_ties({11: (1, -1, -1, -1)})
    you found 1 of 8 that tie four ways; missing: 7 third-turns about body diagonals
    """
    verdict = _not_attempted(signs, "a dict {n: (sign of q_s, q_i, q_j, q_k)}")
    if verdict:
        return verdict
    if not isinstance(signs, dict):
        return _wrong(f"expected a dict {{n: (sign of q_s, q_i, q_j, q_k)}}, e.g. "
                      f"{{11: (1, -1, -1, -1)}}; got {_got(signs)}")
    expected = _four_way()
    cube = cube_rotations()
    problem = _indices(list(signs), expected, "tie four ways",
                       lambda n: f"does not tie four ways: {explain(cube[n]).choice}")
    if problem:
        return _wrong(problem)
    for n, given in signs.items():
        s = _floats(given)
        if s is None or s.shape != (4,) or not np.isin(s, (-1, 1)).all():
            return _wrong(f"matrix {n}: expected four signs, +1 or -1, for (q_s, q_i, q_j, q_k); "
                          f"got {given!r}")
        if s[0] != 1:
            return _wrong(f"matrix {n}: the tie rule takes q_s as the pivot, and its root "
                          "positive: q_s = +1/2")
        right = np.sign(from_matrix(cube[n]))
        r = int(np.flatnonzero(s != right)[0]) if (s != right).any() else None
        if r is not None:
            return _wrong(f"matrix {n}: the sign of {COMPONENTS[r]} is wrong; with q_s = +1/2 it "
                          f"is the sign of the E-43 relation 4q_s {COMPONENTS[r]}")
    return _correct(f"{_kinds(expected)} tie four ways (every term 1); the tie rule "
                    "takes q_s = +1/2, and q_i, q_j, q_k = ±1/2 with the signs of m32 − m23, "
                    "m13 − m31, m21 − m12")


def check_failing(fails):
    """Exercise 3.4 (homework step 4): the n for which always dividing by q_s (pivot=0) fails.

    Examples
    --------
    >>> check_failing([7, 8, 9, 10])
    matrix 10 does not fail: 4q_s² = 1 there
    """
    verdict = _not_attempted(fails, "the list of matrix numbers n that fail")
    if verdict:
        return verdict
    terms = pivot_terms(cube_rotations())
    expected = [int(n) for n in np.flatnonzero(~(terms[:, 0] > 0))]
    problem = _indices(fails, expected, "fail",
                       lambda n: f"does not fail: 4q_s² = {terms[n, 0]:g} there")
    if problem:
        return _wrong(problem)
    return _correct(f"dividing by q_s fails on exactly these {len(expected)}, "
                    f"{_kinds(expected)}: 4q_s² = 0, q_s = cos 90° = 0")


# --- notebook 04 -------------------------------------------------------------------------

def check_sign_flips(flips):
    """Exercise 4.1: the n for which scipy's ``Rotation.from_matrix`` returns ``-q`` of quatlib's.

    Examples
    --------
    >>> check_sign_flips([2, 4, 6, 7])
    matrix 7 is not flipped: scipy returns the same q as quatlib there
    """
    verdict = _not_attempted(flips, "the list of matrix numbers n where scipy gives -q")
    if verdict:
        return verdict
    from .precision import scipy_from_matrix             # scipy only when this check runs
    cube = cube_rotations()
    expected = [int(n) for n in
                np.flatnonzero((from_matrix(cube) * scipy_from_matrix(cube)).sum(axis=-1) < 0)]
    problem = _indices(flips, expected, "scipy returns as -q", lambda n:
                       "is not flipped: scipy returns the same q as quatlib there")
    if problem:
        return _wrong(problem)
    return _correct(f"scipy returns -q on exactly these {len(expected)}, {_kinds(expected)}: "
                    "each a tie between q_s and a vector component, which scipy breaks the "
                    "other way")
