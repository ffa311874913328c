"""The self-checks of the homework's notebooks (01-03): each judges the student's own work.

They know no answer. A quaternion is right when ``R(q)`` (E-39) gives its matrix back and its
pivot component (of the largest E-42 term, ties to the first) is positive; a pivot is right
when it is the largest of the matrix's own E-42 terms (ties: the first); the 24 are right when
they are 24 different rotations that send the axes onto ± axes; a function ``e23`` is right
when every quaternion it gives for the homework's examples and for rotations the check draws
is. Exercises 2.2 to 2.4 and 3.x are judged on the student's own matrices from exercise 2.1
(``my_24``, ``cube`` in notebook 03), so that a mistake there costs 2.1 only: an item of them
that is no rotation of the cube is not judged here. Only what the homework release ships is
used: R(q), the E-42/E-43 relations (`quatlib.relations`), det; algorithm E.2.3 itself, the
choice of the pivot and the divisions, is the student's to write.
"""

import numpy as np

from quatlib.inspection import det_exact
from quatlib.quaternion import to_matrix
from quatlib.relations import COMPONENTS, relation_entries

from . import Verdict, correct, exercise, floats, got, index_set, is_int, not_attempted, wrong

ROUNDING = 1e-9
"""How far a float entry may lie from 0 or ±1 and still count as it (a matrix computed
with sines and cosines holds 6e-17 where it means 0)."""

PLACES = 3
"""Decimal places that count in a quaternion worked by hand: 0.707 for √2/2."""

CLOSE = 0.6 * 10.0 ** -PLACES
"""How far each component may be from the exact one: rounding to `PLACES` places, and a bit."""

EXAMPLE_1 = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
EXAMPLE_1_Q = (0.5, -0.5, -0.5, -0.5)
"""Example ① of the homework and its answer, as the homework works it."""

EXAMPLE_E4 = np.array([[0.8660254, 0.35355339, 0.35355339],
                       [-0.5, 0.61237244, 0.61237244],
                       [0.0, -0.70710678, 0.70710678]])
EXAMPLE_E4_Q = (0.892399, -0.369644, 0.0990458, -0.239118)
"""Example E-4 as printed (8 digits) and its quaternion as the textbook prints it (E-36)."""

M_HAND = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
"""The matrix of exercise 3.1, worked by hand (read-only)."""
M_HAND.flags.writeable = False


def _terms(M):
    """The four E-42 terms of a float matrix (3, 3), from the one table (E-42)."""
    K = relation_entries(M.tolist())
    return np.array([K[p][p] for p in range(4)], dtype=float)


def _pivot(values):
    """The first of the largest of four values (within rounding): the tie rule."""
    values = np.asarray(values, dtype=float)
    return int(np.flatnonzero(values >= values.max() - 1e-9)[0])


# --- notebook 01 -------------------------------------------------------------------------

def _sympy():
    import sympy as sp                              # only the check of 1.1 needs it
    return sp


def _expression(x):
    """``x`` as an expanded sympy expression in the symbols m11 ... m33 of
    `quatlib.symbolic.M`, or None if it is not one (or a number). A symbol is matched by its
    name, whatever its assumptions: ``sp.symbols("m11")`` is m11 too."""
    sp = _sympy()
    from quatlib.symbolic import M

    if isinstance(x, (bool, np.bool_, str, bytes)) or x is None:
        return None
    try:
        expression = sp.sympify(x, strict=True)
        if not isinstance(expression, sp.Expr):
            return None
        by_name = {s.name: s for s in M}
        expression = expression.xreplace({s: by_name[s.name] for s in expression.free_symbols
                                          if getattr(s, "name", None) in by_name})
        return sp.expand(expression)
    except (sp.SympifyError, TypeError, AttributeError, ValueError):
        return None


def _four(terms):
    """``terms`` as a list of four items, from any sequence of four: a list or tuple, a numpy
    or sympy array, a row or column of four (``K.diagonal()``); None otherwise."""
    if isinstance(terms, (list, tuple)):
        return list(terms) if len(terms) == 4 else None
    if hasattr(terms, "shape") and hasattr(terms, "tolist") and not isinstance(terms, str):
        try:
            shape = tuple(int(n) for n in terms.shape)
            items = list(np.asarray(terms, dtype=object).reshape(-1))
        except (TypeError, ValueError):
            return None
        return items if sorted(shape)[-1:] == [4] and np.prod(shape) == 4 else None
    return None


E42 = ("1 + m11 + m22 + m33", "1 + m11 − m22 − m33", "1 − m11 + m22 − m33",
       "1 − m11 − m22 + m33")
"""The four E-42 terms as the homework writes them, 4q_s² to 4q_k²."""


@exercise("1.1")
def check_sum_of_terms(terms, total):
    """Exercise 1.1: the four E-42 terms (the diagonal of K, in symbols) and their sum.

    ``terms`` may be any sequence of the four: a list, a tuple, ``K.diagonal()``, a numpy
    array; a symbol counts by its name (``sp.symbols("m11")`` is m11, with or without
    ``real=True``).

    Examples
    --------
    >>> import quatlib as ql
    >>> K = ql.symbolic.relation_matrix()
    >>> check_sum_of_terms([K[0, 0], K[1, 1], K[2, 2], K[0, 0]], 4)
    terms[3] is not 4q_k² = 1 − m11 − m22 + m33: take the four diagonal entries of K, in order
    """
    sp = _sympy()
    from quatlib.symbolic import M, relation_matrix

    verdict = not_attempted(terms, "the four E-42 terms, the diagonal of K")
    if verdict:
        return verdict
    four = _four(terms)
    if four is None:
        return wrong(f"expected terms, a list of the four E-42 terms K[0, 0] ... K[3, 3]; got "
                     f"{got(terms)}")
    K = relation_matrix()
    for p, term in enumerate(four):
        if isinstance(term, str):
            return wrong(f"terms[{p}] is text, {got(term)}: write it with sympy, from the "
                         "symbols m11 ... m33 (the diagonal entries of K are)")
        expanded = _expression(term)
        if expanded is None or expanded.free_symbols - set(M) or \
                sp.expand(expanded - K[p, p]) != 0:
            return wrong(f"terms[{p}] is not 4{COMPONENTS[p]}² = {E42[p]}: take the four "
                         "diagonal entries of K, in order")
    expanded, verdict = _read(total, "their sum, simplified by sympy", _expression,
                              "total, a sympy expression")
    if verdict:
        return verdict
    if sp.expand(expanded - sum(K[p, p] for p in range(4))) != 0:
        return wrong(f"total expands to {sp.sstr(expanded)[:60]}, which is not the sum of your "
                     "four terms: add them, each once")
    return correct("your four terms are the E-42 terms, for every matrix, and total is their "
                   "sum as sympy simplifies it")


def _read(answer, what, read, expected):
    """``(answer as read by read, None)``, or ``(None, the verdict)`` while ``answer`` is
    still None (``what`` goes there), or when ``read`` cannot read it (it gives None)."""
    verdict = not_attempted(answer, what)
    if verdict:
        return None, verdict
    value = read(answer)
    return (value, None) if value is not None else (
        None, wrong(f"expected {expected}; got {got(answer)}"))


def _number(x):
    """``x`` as a float if it is one real number (int, float, numpy, sympy, a 0-d array)."""
    if isinstance(x, (bool, np.bool_, str, bytes)) or x is None:
        return None
    try:
        value = float(x)
    except (TypeError, ValueError, OverflowError):
        return None
    return value if np.isfinite(value) else None


@exercise("1.2")
def check_least_pivot_term(least):
    """Exercise 1.2: the least value that the largest of the four E-42 terms can take, for a
    rotation matrix: one number (int, float, or sympy).

    Examples
    --------
    >>> check_least_pivot_term(0.5)
    if the largest term were 0.5, all four would be 0.5 or less (none is negative: each is 4 q_p², a square); but your sum of exercise 1.1 says what they add up to
    """
    x, verdict = _read(least, "a number: the least the largest term can be", _number,
                       "one number")
    if verdict:
        return verdict
    hint = "four terms that are all equal: how large is each?"
    if x < 0:
        return wrong("each term is 4 q_p², a square times 4: none is negative, and so neither "
                     "is the largest", hint)
    if x < 1 - 1e-9:
        return wrong(f"if the largest term were {x:g}, all four would be {x:g} or less (none is "
                     "negative: each is 4 q_p², a square); but your sum of exercise 1.1 says "
                     "what they add up to", hint)
    if abs(x - 1) <= 1e-9:
        return correct("four terms 4 q_p², none negative, with the sum of exercise 1.1: the "
                       "largest is at least their mean, and equals it when all four are equal")
    return wrong(f"the largest term can be less than {x:g}: it is least when the four terms are "
                 "as even as they can be", hint)


# --- notebook 02 -------------------------------------------------------------------------

def _matrices(Ms):
    """``Ms`` as a float array (n, 3, 3), or None."""
    M = floats(Ms)
    return M if M is not None and M.ndim == 3 and M.shape[1:] == (3, 3) and len(M) else None


@exercise("2.1")
def check_24(my_24):
    """Exercise 2.1 (homework step 1): the 24 rotations that send the axes onto ± axes.

    ``my_24`` is a list of 3×3 matrices (or an array (n, 3, 3)), in any order; float entries
    within `ROUNDING` of 0 or ±1 count as those. There are exactly 24 such rotations, so 24
    different valid ones are all of them: the check needs no list.

    Examples
    --------
    >>> check_24([[[1, 0, 0], [0, 0, 1], [0, 1, 0]]])
    matrix 0 has det −1: a reflection, not a rotation
    """
    verdict = not_attempted(my_24, "your 24 matrices")
    if verdict:
        return verdict
    M = _matrices(my_24)
    if M is None:
        return wrong(f"expected a list of 3×3 matrices (shape (n, 3, 3)); got {got(my_24)}")
    for n, m in enumerate(M):
        if not np.isfinite(m).all():
            return wrong(f"matrix {n} has an entry that is NaN or infinite")
        near = np.rint(m)
        if not (np.abs(m - near) <= ROUNDING).all() or not np.isin(near, (-1, 0, 1)).all():
            if (np.abs(m - near) <= 1e-3).all() and np.isin(near, (-1, 0, 1)).all():
                return wrong(f"matrix {n} has entries near but not equal to 0 or ±1 (off by up "
                             f"to {np.abs(m - near).max():.1e}): round them, np.rint(M)")
            return wrong(f"matrix {n} has entries other than 0 and ±1: its columns are where "
                         "X, Y, Z go, each a ± axis")
        M[n] = near
    for n, m in enumerate(M):
        if not (np.abs(m).sum(axis=0) == 1).all():
            return wrong(f"matrix {n} has a column that is not one ±1 and two 0s: each column "
                         "is where X, Y or Z goes, a ± axis")
        if not (m @ m.T == np.eye(3)).all():
            return wrong(f"matrix {n} sends two axes onto the same axis, so M Mᵀ ≠ I")
        if det_exact(m.astype(int)) < 0:
            return wrong(f"matrix {n} has det −1: a reflection, not a rotation",
                         "det M = (X' × Y') · Z' must be +1: the images stay a right-handed triad")
    keys = [m.astype(int).tobytes() for m in M]
    for n, key in enumerate(keys):
        again = [k for k in range(n + 1, len(keys)) if keys[k] == key]
        if again:
            return wrong(f"matrix {n} appears again as matrix {again[0]}")
    if len(keys) < 24:
        return wrong(f"your {len(keys)} matrices are all rotations that send the axes onto "
                     "± axes, each once, but some are missing",
                     "turn a cube about each of its symmetry axes: through faces, through "
                     "opposite corners, through the midpoints of opposite edges")
    return correct("all 24 rotations that send the axes onto ± axes, each once")


UNJUDGED = 4
"""The most items of the student's 2.1 that may be no rotation of the cube (or a repeat) and
still leave 3.x judged on the rest: a mistake or two there costs 2.1 only, while a list of
a few rotations, or of one rotation 24 times, judges nothing."""


def _given(cube, where="exercise 2.1 (my_24, notebook 02)", rotations=True):
    """The student's own matrices as floats (n, 3, 3), or the verdict if they cannot be judged
    on: absent, not matrices, or (``rotations``) not 24 of which all but `UNJUDGED` are
    different rotations that send the axes onto ± axes."""
    if cube is None:
        return None, Verdict("not attempted", f"not attempted yet: your matrices from {where} "
                                              "are not there: do that exercise, and run "
                                              "notebook 02 to the end")
    M = _matrices(cube)
    if M is None or not np.isfinite(M).all():
        return None, wrong(f"your matrices from {where} are not a list of 3×3 matrices "
                           f"(got {got(cube)}): fix that exercise first")
    judged = len({np.rint(m).astype(int).tobytes() for m in M[_rotations(M)]}) if rotations \
        else len(M)
    if len(M) != 24 or judged < 24 - UNJUDGED:
        kept = f", {judged} of them different rotations of the cube" if rotations else ""
        return None, wrong(f"your matrices from {where} are {len(M)}{kept}: this exercise is "
                           "judged on your 24, so fix that exercise first")
    return M, None


def _attempted(answer, given, rotations=True):
    """``(the student's matrices, None)``, or ``(None, the verdict)`` while ``answer`` is
    ``(value, what it should be)`` still None, or the matrices ``given`` cannot be judged on."""
    verdict = not_attempted(*answer)
    return (None, verdict) if verdict else _given(given, rotations=rotations)


def _rotations(M):
    """Which of the matrices M (n, 3, 3) are rotations that send the axes onto ± axes: entries
    0 or ±1 (within `ROUNDING`), orthogonal, det +1."""
    axes = (np.abs(M - np.rint(M)) <= ROUNDING).all(axis=(1, 2)) & \
        (np.abs(np.rint(M)) <= 1).all(axis=(1, 2))
    orthogonal = np.abs(M @ M.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2)) <= 1e-6
    return axes & orthogonal & (np.linalg.det(M) > 0)


def _unjudged(M):
    return {int(n) for n in np.flatnonzero(~_rotations(M))}


def _skipped(M):
    bad = np.flatnonzero(~_rotations(M))
    if not bad.size:
        return ""
    shown = ", ".join(map(str, bad[:5])) + (", ..." if bad.size > 5 else "")
    return f" (not judged: your matrix {shown}, no rotation of the cube; see exercise 2.1)"


@exercise("2.2")
def check_orthogonal(products, my_24):
    """Exercise 2.2 (homework step 2): ``M Mᵀ`` for each of your 24, in their order.

    Examples
    --------
    >>> check_orthogonal(None, None)
    not attempted yet: replace the None with the products M Mᵀ of your matrices
    """
    M, verdict = _attempted((products, "the products M Mᵀ of your matrices"), my_24)
    if verdict:
        return verdict
    P = floats(products)
    if P is not None and P.shape == (3, 3, len(M)) and len(M) != 3:
        return wrong(f"shape {P.shape}: on a stack, M.T reverses all three axes; transpose "
                     "each matrix with M.transpose(0, 2, 1)")
    if P is None or P.shape != M.shape:
        return wrong(f"expected the {len(M)} products M Mᵀ of your matrices, shape {M.shape}; "
                     f"got {got(products)}")
    expected = M @ M.transpose(0, 2, 1)
    bad = np.flatnonzero(~(np.abs(P - expected) <= ROUNDING).all(axis=(1, 2)))   # NaN too
    if bad.size:
        if np.allclose(P, M @ M):
            return wrong("these are M M, not M Mᵀ: transpose the second factor")
        n = bad[0]
        if not np.isfinite(P[n]).all():
            return wrong(f"product {n} has an entry that is NaN or infinite")
        return wrong(f"product {n} is not M Mᵀ of your matrix {n}: check how product {n} was "
                     "computed", "each product is one of your matrices times its own transpose")
    identity = (np.abs(expected - np.eye(3)) <= ROUNDING).all(axis=(1, 2))
    if not identity.all():
        return correct(f"these are M Mᵀ of your matrices; for matrix {np.flatnonzero(~identity)[0]} "
                       "it is not I, so that one is not orthogonal (see exercise 2.1)")
    how = ("exactly (integer arithmetic)" if np.asarray(products).dtype.kind in "iu"
           else "to rounding (floating point; integer matrices make it exact)")
    return correct(f"M Mᵀ = I for all {len(M)}, {how}")


@exercise("2.3")
def check_determinants(dets, my_24):
    """Exercise 2.3 (homework step 2): det M of each of your 24, in their order, exactly.

    Examples
    --------
    The check judges your own 24 from exercise 2.1; 24 zero matrices judge nothing:

    >>> check_determinants([0] * 24, np.zeros((24, 3, 3)))
    your matrices from exercise 2.1 (my_24, notebook 02) are 24, 0 of them different rotations of the cube: this exercise is judged on your 24, so fix that exercise first
    """
    M, verdict = _attempted((dets, "det M of each of your matrices"), my_24)
    if verdict:
        return verdict
    d = floats(dets)
    if d is not None and d.shape == (len(M), 1):
        d = d[:, 0]
    if d is None or d.shape != (len(M),):
        return wrong(f"expected {len(M)} numbers, det M of each of your matrices; got "
                     f"{got(dets)}")
    exact = np.linalg.det(M)
    bad = np.flatnonzero(~(np.abs(d - exact) <= 1e-9))                    # NaN too
    if bad.size:
        return wrong(f"det {bad[0]} is not det M of your matrix {bad[0]}: det M = (X' × Y') · "
                     "Z', the images' triple product", "ql.det_exact(M) computes it exactly")
    other = np.flatnonzero(~(np.abs(d - 1) <= 1e-9))
    if other.size:
        return correct(f"these are det M of your matrices; matrix {other[0]} has det "
                       f"{d[other[0]]:g}, not +1, so it is no rotation (see exercise 2.1)")
    how = "exactly (integer arithmetic)" if np.asarray(dets).dtype.kind in "iu" else \
        "to rounding (integer matrices make it exact)"
    return correct(f"det M = +1 for each of your {len(M)}, {how}: with M Mᵀ = I, each is a "
                   "rotation")


KINDS = ("identity", "quarter-turn", "face half-turn", "third-turn", "edge half-turn")
"""The five kinds of rotation that send the axes onto ± axes, as exercise 2.4 names them."""

_KIND_ALIASES = {"face quarter-turn": "quarter-turn"}

_WHAT_KIND_DOES = {
    "identity": "sends every axis onto itself",
    "quarter-turn": "keeps one axis where it is and turns the other two by 90°",
    "face half-turn": "keeps one axis where it is and reverses the other two",
    "third-turn": "keeps no axis where it is: it cycles all three (with signs)",
    "edge half-turn": "reverses one axis and swaps the other two (with signs)",
}


def _kind_name(x):
    """A kind as one of `KINDS` (any case, spaces or hyphens), or None."""
    if not isinstance(x, str):
        return None
    name = " ".join(x.lower().replace("_", " ").split()).replace("quarter turn", "quarter-turn") \
        .replace("half turn", "half-turn").replace("third turn", "third-turn")
    name = _KIND_ALIASES.get(name, name)
    return name if name in KINDS else None


def _kind(m):
    """The kind of a rotation m that sends the axes onto ± axes (integer entries)."""
    trace = int(round(np.trace(m)))
    if trace == -1:
        return "face half-turn" if (np.abs(np.diag(m)) == 1).all() else "edge half-turn"
    return {3: "identity", 1: "quarter-turn", 0: "third-turn"}[trace]


@exercise("2.4")
def check_kinds(kinds, my_24):
    """Exercise 2.4 (homework step 1): the kind of each of your 24, in their order: one of
    "identity", "quarter-turn", "face half-turn", "third-turn", "edge half-turn".

    Examples
    --------
    >>> check_kinds("identity", None)
    expected a list of kinds, one per matrix of my_24, in its order; got str 'identity'
    """
    verdict = not_attempted(kinds, "the kind of each of your matrices")
    if verdict:
        return verdict
    if isinstance(kinds, np.ndarray):
        kinds = kinds.tolist()
    if not isinstance(kinds, (list, tuple)):
        return wrong(f"expected a list of kinds, one per matrix of my_24, in its order; got "
                     f"{got(kinds)}")
    M, verdict = _given(my_24)
    if verdict:
        return verdict
    if len(kinds) != len(M):
        return wrong(f"expected {len(M)} kinds, one per matrix of my_24, in its order; got "
                     f"{got(kinds)}")
    names = [_kind_name(k) for k in kinds]
    for n, (given, name) in enumerate(zip(kinds, names)):
        if name is None:
            return wrong(f"kind {n} is {got(given)}: expected one of "
                         f"{', '.join(map(repr, KINDS))}")
    judged = np.flatnonzero(_rotations(M))
    for n in judged:
        if names[n] != _kind(np.rint(M[n])):
            article = "an" if names[n][0] in "aeiou" else "a"
            return wrong(f"matrix {n} is no {names[n]}: {article} {names[n]} "
                         f"{_WHAT_KIND_DOES[names[n]]}",
                         f"write down where X, Y and Z go for matrix {n}: which stay, which swap")
    counts = ", ".join(f"{sum(names[n] == k for n in judged)} {k}" for k in KINDS)
    return correct(f"{counts}{_skipped(M)}")


# --- notebook 03 -------------------------------------------------------------------------

TIE = 1e-12
"""How far below the largest E-42 term another may be and still tie with it, in a matrix that
is not whole numbers: there rounding decides the tie, so E.2.3 may take either as the pivot."""

TIGHT = 1e-6
"""How far what your function e23 gives may be from E.2.3's q: rounding, never a lost digit
(a quaternion worked by hand may be `CLOSE`)."""


def pivots_allowed(M):
    """The components E.2.3 may take as the pivot of the float matrix M (3, 3): the first of
    the largest E-42 terms; in a matrix that is not whole numbers, also any term within `TIE`
    of the largest."""
    terms = _terms(M)
    if (M == np.rint(M)).all():
        return [int(np.flatnonzero(terms == terms.max())[0])]
    return [int(p) for p in np.flatnonzero(terms >= terms.max() - TIE)]


def _decimals(q):
    """The fewest decimal places that write every component of q exactly (up to 6)."""
    for places in range(7):
        if np.allclose(q, np.round(q, places), rtol=0, atol=1e-12):
            return places
    return None


def _near(R, M, tol):
    return np.abs(R - M).max() <= tol


def diagnose(q, M, close=CLOSE):
    """The first wrong step that quaternion q shows as the E.2.3 quaternion of rotation M
    (float arrays (4,) and (3, 3)); None if it is right. ``close`` is how far each component
    may be off: `CLOSE` for a quaternion worked by hand, `TIGHT` for e23's. Uses only R(q)
    (E-39) and the E-42 terms of M."""
    if not np.isfinite(q).all():
        return ("q has NaN or infinity, which is what dividing by zero gives (0/0 is NaN): "
                "one of your divisions was by a component that is 0 for this M; algorithm "
                "E.2.3 divides by the pivot, the root of the largest E-42 term")
    if np.abs(q).max() > 1e6:
        return "|q| is far from 1: a rotation is a unit quaternion, |q| = 1"
    norm = np.linalg.norm(q)
    if norm == 0:
        return "q is (0, 0, 0, 0), which is no rotation: a unit quaternion has |q| = 1"
    unit = q / norm
    tol = 4 * close                                 # R(q) of a q that is off by close
    R = to_matrix(unit)
    if abs(norm - 1) > 0.05 and _near(R, M, tol):
        return (f"|q| = {norm:.4g}, not 1, but q/|q| is right: a rotation is a unit quaternion "
                "(did you forget the / 2 in q_p = √(4q_p²) / 2?)")
    if _near(R, M, tol) and abs(norm - 1) <= tol:
        allowed = pivots_allowed(M)
        if not any(q[p] > 0 for p in allowed):
            return ("right up to sign: E.2.3 takes the pivot's root positive, and the pivot "
                    f"here is {COMPONENTS[allowed[0]]} (the largest term; ties: the first)")
        return None
    return _what_is_off(q, unit, M, close)


def _what_is_off(q, unit, M, close):
    """`diagnose`'s words for a q whose R(q) is not M."""
    tol = 4 * close
    places = _decimals(q)
    if places is not None and places < PLACES and _near(to_matrix(unit), M, 40 * CLOSE):
        return (f"q is rounded to {places} decimal place{'s' * (places != 1)}, too few for "
                f"R(q) to give M back: {PLACES} places count (0.707 for √2/2)")
    if close < CLOSE and places is not None and _near(to_matrix(unit), M, 40 * CLOSE):
        return (f"q is rounded to {places} decimal places: compute it, to every digit a float "
                "holds, rather than round it")
    if _near(to_matrix(unit), M.T, tol):
        return ("q is the inverse rotation (its matrix is Mᵀ): the E-43 differences are "
                "m32 − m23, m13 − m31, m21 − m12, in that order")
    if _near(to_matrix(np.roll(unit, 1)), M, tol):
        return "q looks scalar-last, (q_i, q_j, q_k, q_s): write q_s first"
    magnitudes = np.sqrt(np.maximum(_terms(M), 0)) / 2
    wrong_size = np.flatnonzero(np.abs(np.abs(q) - magnitudes) > 2 * close)
    if wrong_size.size:
        c = COMPONENTS[wrong_size[0]]
        return (f"|{c}| does not fit this M: |{c}| = √(4{c}²) / 2, with the E-42 term "
                f"4{c}² from the diagonal of M; recheck that term, and the division that gave {c}")
    allowed = pivots_allowed(M)
    for r in sorted(range(4), key=lambda r: r in allowed):     # the pivot's sign last
        flipped = unit.copy()
        flipped[r] = -flipped[r]
        if _near(to_matrix(flipped), M, tol):
            c = COMPONENTS[r]
            return (f"the sign of {c} is wrong: it comes from the E-43 relation that pairs {c} "
                    "with the pivot; recheck which entries of M it subtracts or adds, and their "
                    "signs")
    return ("the magnitudes fit, but the signs of two components are wrong: each comes from "
            "the E-43 relation that pairs it with the pivot")


def _quaternions(q, shape):
    """q as floats of ``shape``, or None. A quaternion may be any sequence of four numbers, a
    column or a row too (a sympy ``Matrix``, an array (4, 1)), or a sympy ``Quaternion``; a
    list of them for several."""
    if type(q).__name__ == "Quaternion":
        q = [q.a, q.b, q.c, q.d]
    elif isinstance(q, (list, tuple)) and q and all(type(x).__name__ == "Quaternion" for x in q):
        q = [[x.a, x.b, x.c, x.d] for x in q]
    Q = floats(q)
    if Q is None or Q.dtype.kind not in "iuf":
        return None
    if Q.shape != shape and [n for n in Q.shape if n != 1] == [n for n in shape if n != 1]:
        Q = Q.reshape(shape)                        # a column (4, 1), a stack of columns
    return Q if Q.shape == shape else None


@exercise("3.1")
def check_quaternion_by_hand(q_hand):
    """Exercise 3.1: q of `M_HAND` by algorithm E.2.3, worked by hand; decimals rounded to
    `PLACES` places count. q may be any sequence of four numbers, a column too.

    Examples
    --------
    >>> check_quaternion_by_hand([0.5, 0.5, 0.5, 0.5])
    |q_s| does not fit this M: |q_s| = √(4q_s²) / 2, with the E-42 term 4q_s² from the diagonal of M; recheck that term, and the division that gave q_s
    """
    verdict = not_attempted(q_hand, "your quaternion (q_s, q_i, q_j, q_k)")
    if verdict:
        return verdict
    Q = _quaternions(q_hand, (4,))
    if Q is None:
        return wrong(f"expected q = (q_s, q_i, q_j, q_k), four numbers; got {got(q_hand)}")
    problem = diagnose(Q, M_HAND.astype(float))
    if problem:
        return wrong(problem, "write out the four E-42 terms of M with its entries put in, as "
                              "Example ① does, then the three E-43 relations of the pivot")
    return correct("R(q) = M, with the pivot component positive")


def _index(x, n):
    return is_int(x) and 0 <= x < n


def _terms_problem(terms, M):
    """What is wrong with ``terms``, the E-42 terms of each of the matrices M (n, 3, 3); None."""
    T = floats(terms)
    if T is not None and T.shape != (len(M), 4) and T.size == 4 * len(M) and T.shape[:1] == (
            len(M),):
        T = T.reshape(len(M), 4)                        # a list of rows (1, 4), K.diagonal()
    if T is None or T.shape != (len(M), 4):
        return (f"expected the four E-42 terms of each of your {len(M)} matrices, shape "
                f"({len(M)}, 4); got {got(terms)}")
    for n in np.flatnonzero(_rotations(M)):
        bad = np.flatnonzero(~(np.abs(T[n] - _terms(M[n])) <= ROUNDING))     # NaN too
        if bad.size:
            p = bad[0]
            return (f"terms[{n}, {p}] is not 4{COMPONENTS[p]}² = {E42[p]} of your matrix {n}: "
                    "put in its diagonal entries")
    return None


@exercise("3.2")
def check_pivots(terms, pivots, cube):
    """Exercise 3.2: the four E-42 terms of each of your matrices, shape (n, 4), and the pivot
    algorithm E.2.3 takes for each, in their order: 0, 1, 2, 3 or "q_s", "q_i", "q_j", "q_k".

    Examples
    --------
    >>> check_pivots(None, None, None)
    not attempted yet: replace the None with the four E-42 terms of each of your matrices
    """
    M, verdict = _attempted((terms, "the four E-42 terms of each of your matrices"), cube)
    if verdict:
        return verdict
    problem = _terms_problem(terms, M)
    if problem:
        return wrong(problem, "E-42: 4q_s² = 1 + m11 + m22 + m33, and so on (notebook 01)")
    verdict = not_attempted(pivots, "the pivots of your matrices")
    if verdict:
        return verdict
    if isinstance(pivots, np.ndarray) and pivots.ndim == 2 and pivots.shape[1:] == (1,):
        pivots = pivots[:, 0]
    if isinstance(pivots, (str, dict, set)) or np.ndim(pivots) != 1 or len(pivots) != len(M):
        return wrong(f"expected {len(M)} pivots, one per matrix of cube, in its order; got "
                     f"{got(pivots)}")
    given = []
    for n, p in enumerate(pivots):
        name = p if isinstance(p, str) else getattr(p, "name", None)    # a sympy symbol too
        if isinstance(name, str) and name in COMPONENTS:
            given.append(COMPONENTS.index(name))
        elif _index(p, 4):
            given.append(int(p))
        else:
            return wrong(f"pivot {n} is {got(p)}: expected 0, 1, 2, 3 or "
                         f"{', '.join(map(repr, COMPONENTS))}")
    return _pivots_verdict(given, M)


def _pivots_verdict(given, M):
    """The verdict on valid pivots ``given`` (numbers 0-3) of the matrices M."""
    judged = _rotations(M)
    for n in np.flatnonzero(judged):
        terms = _terms(M[n])
        if given[n] != _pivot(terms):
            c = COMPONENTS[given[n]]
            if terms[given[n]] >= terms.max() - 1e-9:
                why = f"4{c}² ties for the largest term, but the tie rule takes the first of the tied"
            else:
                why = "compare its four E-42 terms: the largest wins, and on a tie the first"
            return wrong(f"matrix {n}: its pivot is not {c}; {why}",
                         f"write out the four E-42 terms of matrix {n} with its entries put in")
    counts = ", ".join(f"{c} for {sum(given[n] == p for n in np.flatnonzero(judged))}"
                       for p, c in enumerate(COMPONENTS))
    return correct(f"{counts}: largest term, ties to the first{_skipped(M)}")


@exercise("3.3")
def check_four_way_ties(four_way, cube):
    """Exercise 3.3: which of your matrices tie four ways, and the signs of their q by the tie
    rule: a dict ``{n: (sign of q_s, q_i, q_j, q_k)}``, each sign +1 or -1.

    Examples
    --------
    >>> check_four_way_ties([10, 11], None)
    expected a dict {n: (sign of q_s, q_i, q_j, q_k)}, e.g. {n: (+1, -1, +1, -1)}; got shape (2,)
    """
    verdict = not_attempted(four_way, "a dict {n: (sign of q_s, q_i, q_j, q_k)}")
    if verdict:
        return verdict
    if not isinstance(four_way, dict):
        return wrong("expected a dict {n: (sign of q_s, q_i, q_j, q_k)}, e.g. "
                     f"{{n: (+1, -1, +1, -1)}}; got {got(four_way)}")
    M, verdict = _given(cube)
    if verdict:
        return verdict
    judged = np.flatnonzero(_rotations(M))
    ties = [int(n) for n in judged if np.ptp(_terms(M[n])) <= 1e-9]
    problem = index_set(list(four_way), ties, lambda n: "does not tie four ways: its E-42 "
                        "terms are not all equal", "ties four ways", len(M), _unjudged(M))
    if problem:
        return wrong(problem, "write out the four E-42 terms of each of your matrices")
    for n, signs in four_way.items():
        if int(n) in _unjudged(M):
            continue
        s = floats([{"+": 1, "-": -1}.get(x, x) if isinstance(x, str) else x for x in signs]
                   if isinstance(signs, (list, tuple)) else signs)      # "+", "-", "+1" too
        if s is None or s.shape != (4,) or not np.isin(s, (-1, 1)).all():
            return wrong(f"matrix {n}: expected four signs, +1 or -1, for (q_s, q_i, q_j, q_k); "
                         f"got {got(signs)}")
        if s[0] != 1:
            return wrong(f"matrix {n}: the tie rule takes q_s as the pivot, and its root "
                         "positive, so the sign of q_s is +1")
        if not _near(to_matrix(s / 2), M[int(n)], 1e-9):
            problem = diagnose(s / 2, M[int(n)])
            return wrong(f"matrix {n}: with q_s = +1/2, {problem}")
    return correct(f"these {len(ties)} tie four ways (every term 1); the tie rule takes "
                   "q_s = +1/2, and q_i, q_j, q_k = ±1/2 with the signs of m32 − m23, "
                   f"m13 − m31, m21 − m12{_skipped(M)}")


def _call(e23, M):
    """``(what e23(M) returned, None)``, or ``(None, why not)`` if it raised."""
    try:
        return e23(np.array(M)), None
    except Exception as error:                           # the student's function, any error
        return None, f"it raised {type(error).__name__}: {' '.join(str(error).split())[:80]}"


def judge_e23(q, M):
    """What is wrong with ``q``, what a function e23 returned for M (a matrix (3, 3) or a
    stack (n, 3, 3)), as algorithm E.2.3's q of each, in words; None if it is right. The
    self-check of exercise 3.4 judges with it, and so does grading."""
    M = np.asarray(M, dtype=float)
    shape = M.shape[:-2] + (4,)
    Q = _quaternions(q, shape)
    if Q is None:
        wanted = "four numbers" if M.ndim == 2 else f"shape {shape}, one q per matrix"
        return f"it returned {got(q)}, not {wanted}"
    for n, (q1, m1) in enumerate(zip(Q.reshape(-1, 4), M.reshape(-1, 3, 3))):
        problem = diagnose(q1, m1, TIGHT)
        if problem:
            return problem if M.ndim == 2 else f"matrix {n} of the stack: {problem}"
    return None


def _axis_words(axis):
    return "(" + ", ".join(f"{x:.3g}" for x in axis) + ")"


def drawn_cases():
    """The rotations the self-check of exercise 3.4 draws itself, as ``(what, M)``: random
    ones, some 1e-8 short of or past a half-turn, and a stack of them all, shape (n, 3, 3).
    The same every time (the draw is seeded); grading holds back cases of its own."""
    from quatlib.quaternion import from_axis_angle

    rng = np.random.default_rng(1987)
    cases = [("a random rotation the check drew", to_matrix(q / np.linalg.norm(q)))
             for q in rng.standard_normal((3, 4))]
    for axis in ((0, 0, 1), (1, 0, 1), (-1, 1, 1), rng.standard_normal(3)):
        for how, angle in (("short of", np.pi - 1e-8), ("past", np.pi + 1e-8)):
            cases.append((f"a rotation 1e-8 {how} a half-turn about {_axis_words(axis)}",
                          to_matrix(from_axis_angle(axis, angle))))
    stack = np.array([M for _, M in cases])
    return cases + [(f"a stack of the {len(stack)} rotations above, shape {stack.shape}", stack)]


EXAMPLES = (("Example ①", EXAMPLE_1, EXAMPLE_1_Q),
            ("Example E-4 as printed", EXAMPLE_E4, EXAMPLE_E4_Q))
"""The homework's two worked examples, with the q it prints for each."""


def _e23_problem(e23):
    """What is wrong with the student's e23 on the worked examples and the drawn cases."""
    for name, M, expected in EXAMPLES:
        q, problem = _call(e23, M)
        Q = None if problem else _quaternions(q, (4,))
        if problem or Q is None:
            return f"e23 on {name}: {problem or judge_e23(q, M)}"
        if not np.allclose(Q, expected, rtol=0, atol=1e-6):
            return (f"e23 on {name} does not give the homework's q: "
                    f"{diagnose(Q, M.astype(float), TIGHT) or 'compare it with the homework'}")
    for what, M in drawn_cases():
        q, problem = _call(e23, M)
        problem = problem or judge_e23(q, M)
        if problem:
            return f"e23 on {what}: {problem}"
    return None


@exercise("3.4")
def check_all_quaternions(e23, q24, cube):
    """Exercise 3.4 (homework step 3): your function ``e23(M)``, algorithm E.2.3 for one
    matrix (3, 3) or each of a stack (n, 3, 3), and ``q24``, what it gives for your matrices,
    ``e23(cube)``: shape (n, 4).

    ``e23`` is tried on the homework's two examples, whose answers the homework prints, then on
    rotations this check draws (random ones, some near a half-turn, and all of them as a
    stack); when your work is graded, it also runs on matrices you have not seen.

    Examples
    --------
    >>> check_all_quaternions(lambda M: np.array([0.5, -0.5, -0.5, -0.5]), None, None)
    e23 on Example E-4 as printed does not give the homework's q: |q_s| does not fit this M: |q_s| = √(4q_s²) / 2, with the E-42 term 4q_s² from the diagonal of M; recheck that term, and the division that gave q_s
    """
    if e23 is None or e23 is Ellipsis:
        return not_attempted(None, "your function e23(M)")
    if not callable(e23):
        return wrong(f"expected e23 to be your function, def e23(M): ...; got {got(e23)}")
    problem = _e23_problem(e23)
    if problem:
        return wrong(problem, "work that matrix by hand, as Example ① does, and compare")
    M, verdict = _attempted((q24, "your quaternions, e23(cube)"), cube)
    if verdict:
        return verdict
    Q = _quaternions(q24, (len(M), 4))
    if Q is None:
        return wrong(f"expected q = (q_s, q_i, q_j, q_k) for each of your {len(M)} matrices, "
                     f"shape ({len(M)}, 4); got {got(q24)}")
    judged = np.flatnonzero(_rotations(M))
    mine, problem = _call(e23, cube)
    mine = None if problem else _quaternions(mine, (len(M), 4))
    if mine is None or not np.allclose(mine[judged], Q[judged], rtol=0, atol=1e-9):
        return wrong("q24 is not e23(cube), your function on your matrices: compute it, "
                     "q24 = e23(cube)" + (f" (e23(cube) {problem})" if problem else ""))
    found = {int(n): diagnose(Q[n], M[n], TIGHT) for n in judged}
    bad = [n for n, problem in found.items() if problem]
    if bad:
        n = bad[0]
        return wrong(f"{len(bad)} of your {len(judged)} are wrong; the first, item {n}: "
                     f"{found[n]}", f"work item {n} by hand, as Example ① does")
    return correct(f"e23 gives the homework's q on both examples and is right on every "
                   f"rotation the check drew and on a stack; q24 = e23(cube): all "
                   f"{len(judged)} give R(q) = M, each pivot component positive{_skipped(M)}")


@exercise("3.5")
def check_failing(fails, cube):
    """Exercise 3.5 (homework step 4): the n (as in cube) for which always dividing by q_s
    fails.

    Examples
    --------
    The check judges your own 24 from exercise 2.1; 24 copies of one matrix judge nothing:

    >>> check_failing([0], np.array([np.eye(3)] * 24))
    your matrices from exercise 2.1 (my_24, notebook 02) are 24, 1 of them different rotations of the cube: this exercise is judged on your 24, so fix that exercise first
    """
    M, verdict = _attempted((fails, "the list of matrix numbers n that fail"), cube)
    if verdict:
        return verdict
    judged = np.flatnonzero(_rotations(M))
    expected = [int(n) for n in judged if abs(_terms(M[n])[0]) <= 1e-9]
    problem = index_set(fails, expected, lambda n: "does not fail: 4q_s² = 1 + m11 + m22 + "
                        "m33 is not 0 there, so q_s is not 0", "fails", len(M), _unjudged(M))
    if problem:
        return wrong(problem, "4q_s² = 1 + m11 + m22 + m33: where is it 0?")
    return correct(f"dividing by q_s fails on exactly these {len(expected)}: there "
                   f"4q_s² = 1 + m11 + m22 + m33 = 0{_skipped(M)}")


@exercise("3.6")
def check_pivot_failing(pivot_fails, cube):
    """Exercise 3.6 (homework step 4): the n (as in cube) for which algorithm E.2.3, with the
    pivot, fails, dividing by zero: a list of matrix numbers, empty if there are none.

    Examples
    --------
    >>> check_pivot_failing(None, None)
    not attempted yet: replace the None with the list of matrix numbers n that fail (an empty list if there are none)
    """
    M, verdict = _attempted((pivot_fails, "the list of matrix numbers n that fail (an empty list "
                                          "if there are none)"), cube)
    if verdict:
        return verdict
    largest = {int(n): _terms(M[n]).max() for n in np.flatnonzero(_rotations(M))}
    expected = [n for n, term in largest.items() if term <= 1e-9]
    problem = index_set(pivot_fails, expected, lambda n: (
        f"does not fail: its largest E-42 term is {largest[n]:g}, so E.2.3 divides by "
        f"4q_p = {2 * np.sqrt(largest[n]):g}"), "fails", len(M), _unjudged(M))
    if problem:
        return wrong(problem, "E.2.3 divides by 4q_p, of the pivot: how small can the largest "
                              "term be (exercise 1.2)?")
    smallest = min(largest.values())
    return correct(f"the largest E-42 term of each of your {len(largest)} is at least "
                   f"{smallest:g}, so E.2.3 divides by {2 * np.sqrt(smallest):g} or more"
                   f"{_skipped(M)}")
