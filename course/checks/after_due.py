"""The self-checks of the notebooks after the homework (04, 06, 07): they compare an answer
with what the full quatlib (and the audited libraries) compute, which the after-due release
ships. "matrix n" is ``ql.cube_rotations()[n]``.
"""

import numpy as np

from quatlib.cube import KINDS, cube_kinds, cube_rotations
from quatlib.extraction import from_matrix, pivot_terms
from quatlib.opk import from_opk, to_opk

from . import correct, exercise, floats, got, index_set, joined, not_attempted, wrong


def _wrap(a):
    """Angles ``a`` (radians) moved by a multiple of 2π into [-π, π)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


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
    return joined([_KIND_PHRASES[k][kinds.count(k) > 1].format(kinds.count(k))
                 for k in KINDS if k in kinds])


# --- notebook 04 -------------------------------------------------------------------------


@exercise("4.1")
def check_sign_flips(flips):
    """Exercise 4.1: the n for which scipy's ``Rotation.from_matrix`` returns ``-q`` of quatlib's.

    Examples
    --------
    >>> check_sign_flips([0])
    matrix 0 is not flipped: scipy returns the same q as quatlib there
    """
    verdict = not_attempted(flips, "the list of matrix numbers n where scipy gives -q")
    if verdict:
        return verdict
    from ..audit import scipy_from_matrix                 # scipy only when this runs
    cube = cube_rotations()
    flipped = (from_matrix(cube) * scipy_from_matrix(cube)).sum(axis=-1) < 0
    expected = [int(n) for n in np.flatnonzero(flipped)]
    problem = index_set(flips, expected, lambda n: "is not flipped: scipy returns the same q "
                         "as quatlib there", "is flipped")
    if problem:
        return wrong(problem, "compare the signs of ql.from_matrix(cube) and "
                               "audit.scipy_from_matrix(cube), row by row")
    return correct(f"scipy returns -q on exactly these {len(expected)}, {_kinds(expected)}: "
                    "each a tie between q_s and a vector component, which scipy breaks the "
                    "other way")


# --- notebook 06 -------------------------------------------------------------------------


@exercise("6.1")
def check_gimbal_locked(locked):
    """Exercise 6.1: which of the 24 cube rotations are gimbal-locked in ω-φ-κ (cos φ = 0).

    Examples
    --------
    >>> check_gimbal_locked([0])
    matrix 0 is not locked: its m31 = sin φ is 0, so cos φ = 1 and ω, κ are both determined
    """
    verdict = not_attempted(locked, "the list of matrix numbers n that are gimbal-locked")
    if verdict:
        return verdict
    m31 = cube_rotations()[:, 2, 0]
    expected = [int(n) for n in np.flatnonzero(np.abs(m31) == 1)]
    problem = index_set(locked, expected, lambda n: f"is not locked: its m31 = sin φ is "
                         f"{m31[n]}, so cos φ = 1 and ω, κ are both determined", "is locked")
    if problem:
        return wrong(problem, "m31 = sin φ, and cube[:, 2, 0] holds m31 of all 24 at once")
    up = int((m31[expected] > 0).sum())
    return correct(f"these {len(expected)} have m31 = sin φ = ±1 ({up} with φ = +90°, "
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


@exercise("6.2")
def check_locked_angles(triples):
    """Exercise 6.2: two (ω, φ, κ) in degrees, with different κ, both giving `LOCKED_MATRIX`.

    Examples
    --------
    >>> check_locked_angles([(0, 90, 0), (0, 90, 10)])
    triple 0 has φ = 90°, so m31 = sin φ = 1, but LOCKED_MATRIX has m31 = -1
    """
    verdict = not_attempted(triples, "two triples (ω, φ, κ) in degrees, "
                                      "[(ω1, φ1, κ1), (ω2, φ2, κ2)]")
    if verdict:
        return verdict
    A = floats(triples)
    if A is None or A.shape != (2, 3):
        return wrong("expected two triples (ω, φ, κ) in degrees, shape (2, 3); got "
                      f"{got(triples)}")
    for n in range(2):
        if not np.isfinite(A[n]).all():
            return wrong(f"triple {n} has NaN or infinity")
    target = LOCKED_MATRIX
    M = from_opk(*np.radians(A).T)
    for n in range(2):
        if np.abs(M[n] - target).max() <= LOCKED_TOL:
            continue
        if np.abs(from_opk(*A[n]) - target).max() <= LOCKED_TOL:
            return wrong(f"triple {n} fits in radians: give the angles in degrees "
                          "(np.degrees converts)")
        if abs(M[n, 2, 0] - target[2, 0]) > LOCKED_TOL:
            return wrong(f"triple {n} has φ = {A[n, 1]:g}°, so m31 = sin φ = {M[n, 2, 0]:.4g}, "
                          f"but LOCKED_MATRIX has m31 = {target[2, 0]:g}")
        r, c = np.unravel_index(np.argmax(np.abs(M[n] - target)), (3, 3))
        return wrong(f"triple {n} has the right φ but gives another matrix: its m{r + 1}{c + 1} "
                      f"is {M[n, r, c]:.4f}, where LOCKED_MATRIX has {target[r, c]:.4f}",
                      "put this φ into ql.symbolic.opk_matrix() and simplify each entry "
                      "(sp.trigsimp): which combination of ω and κ is left?")
    if abs(_wrap(np.radians(A[0, 2] - A[1, 2]))) <= np.radians(1e-3):
        return wrong("both triples have the same κ (up to 360°): give two with different κ, "
                      "to see whether M fixes κ")
    omega, _, kappa = np.degrees(to_opk(LOCKED_MATRIX, at_lock=0))
    return correct(f"both give LOCKED_MATRIX: at φ = −90° it fixes only ω − κ = "
                    f"{omega - kappa:.6g}°, so every κ works, with ω = κ + "
                    f"{omega - kappa:.6g}°")


# --- notebook 07 -------------------------------------------------------------------------

HUGHES = "ahrs DCM.to_quaternion hughes"
"""The conversion exercise 7.1 asks about: its name in `course.audit.conversions`."""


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
    verdict = not_attempted(hughes_fails, "the list of matrix numbers n that ahrs's Hughes "
                                           "method gets wrong")
    if verdict:
        return verdict
    from ..audit import conversions, failures            # ahrs only when this runs
    expected = failures(cube_rotations(), {HUGHES: conversions()[HUGHES]})[HUGHES]
    terms = pivot_terms(cube_rotations())

    def why_not(n):
        if terms[n, 0] > 0:
            return (f"is right: 4q_s² = 1 + m11 + m22 + m33 = {terms[n, 0]:g} there, so "
                    "η = q_s ≠ 0 and ε comes from the E-43 differences divided by 4η")
        return ("is right: η = 0 there, and the nonzero components of its q have one sign, "
                "so the unsigned roots √((1 + m_ii)/2) give q itself")

    problem = index_set(hughes_fails, expected, why_not,
                         "is one that the Hughes method gets wrong")
    if problem:
        return wrong(problem, "where η = ½√(1 + m11 + m22 + m33) is 0, compare the signs of "
                               "√((1 + m11)/2), √((1 + m22)/2), √((1 + m33)/2) with those of "
                               "ql.from_matrix(cube[n])")
    return correct(f"the Hughes method gets exactly these {len(expected)} wrong, "
                   f"{_kinds(expected)}: there η = 0, and its unsigned roots √((1 + m_ii)/2) "
                   "lose a sign")
