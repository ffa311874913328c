"""High-precision references for measuring rounding errors, with mpmath (which ships with sympy).

Also here: the peers quatlib is compared with (scipy's and sympy's conversions, in
quatlib's scalar-first order), and the errors of a method that may fail on some items.

A reference is a unit quaternion known to `DIGITS` digits, held as an object array of
mpmath numbers; the test input is its rotation matrix (E-39) rounded once to float64. An
error is ``|q - q_exact|`` up to sign (``q`` and ``-q`` are the same rotation), the largest
over the four components, in units of machine epsilon.

Examples
--------
>>> q = exact_quaternions([1, 1, 1, 1])            # (1, 1, 1, 1) / 2, to 40 digits
>>> M = rounded_matrices(q)
>>> M
array([[0., 0., 1.],
       [1., 0., 0.],
       [0., 1., 0.]])
>>> from quatlib import from_matrix
>>> print(errors_in_eps(from_matrix(M), q))
0.0
"""

import mpmath
import numpy as np
import sympy as sp
from scipy.spatial.transform import Rotation

from quatlib.relations import rotation_entries
from quatlib.validation import SingularityError, as_array, stack

EPS = np.finfo(np.float64).eps
"""Machine epsilon of float64, 2⁻⁵², the unit of every error here."""

DIGITS = 40
"""Decimal digits of the references: far beyond float64's 16."""

_mpf = np.frompyfunc(mpmath.mpf, 1, 1)
_sqrt = np.frompyfunc(mpmath.sqrt, 1, 1)
_sin = np.frompyfunc(mpmath.sin, 1, 1)
_cos = np.frompyfunc(mpmath.cos, 1, 1)


def _exact(x):
    """Floats as mpmath numbers, exactly (every float is a binary fraction)."""
    if np.asarray(x).dtype == object:
        return x
    return np.asarray(_mpf(np.asarray(x, dtype=np.float64)), dtype=object)


def _normalized(v):
    return v / _sqrt(np.sum(v * v, axis=-1, keepdims=True))


def exact_quaternions(q):
    """``q / |q|`` to `DIGITS` digits, an object array (..., 4); float entries are taken exactly.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Nonzero quaternions, scalar first, any length.
    """
    q = as_array(q, "a quaternion (q_s, q_i, q_j, q_k)", (4,))
    with mpmath.workdps(DIGITS):
        return _normalized(_exact(q))


def exact_near_half_turns(axis, delta):
    """Quaternions of rotations by ``π - δ`` about ``axis``, to `DIGITS` digits (E-35, E-36).

    ``q = (cos((π - δ)/2), sin((π - δ)/2) n) = (sin(δ/2), cos(δ/2) n)``, with π and the
    half-angles in high precision, so that a tiny δ keeps all its digits in ``q_s``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; any nonzero length.
    delta : array_like, shape (...)
        How far short of a half-turn, in radians; broadcast against the axes.
    """
    axis = as_array(axis, "an axis (x, y, z)", (3,))
    delta = as_array(delta, "an angle in radians", ())
    with mpmath.workdps(DIGITS):
        half = _exact(delta)[..., None] / 2
        n = _normalized(_exact(axis))
        vector = _cos(half) * n
        scalar = np.broadcast_to(_sin(half), vector.shape[:-1] + (1,))
        return np.concatenate([scalar, vector], axis=-1)


def rounded_matrices(q_exact):
    """The rotation matrices R(q) (E-39) of exact quaternions, each entry rounded once to float64."""
    with mpmath.workdps(DIGITS):
        q = _normalized(q_exact)
        return stack(rotation_entries(*np.moveaxis(q, -1, 0))).astype(np.float64)


def errors_in_eps(q, q_exact):
    """``max_c |q_c - q_exact_c|`` for the nearer of ``±q``, in units of `EPS`, per item.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Computed quaternions (float64).
    q_exact : ndarray of mpmath numbers, shape (..., 4)
        References, as from `exact_quaternions` or `exact_near_half_turns`.

    Returns
    -------
    errors : ndarray of float, shape (...)
    """
    q = _exact(np.asarray(q, dtype=np.float64))
    with mpmath.workdps(DIGITS):
        plus = np.abs(q - q_exact).max(axis=-1)
        minus = np.abs(q + q_exact).max(axis=-1)
        return np.asarray(np.minimum(plus, minus)).astype(np.float64) / EPS


def errors_of(method, M, q_exact):
    """`errors_in_eps` of ``method(M)``, with infinity for each item that got no real answer.

    No answer: ``method`` raised `SingularityError` for the item (a forced pivot whose
    E-42 term is 0), or returned a complex quaternion for it (sympy's root of an E-42 term
    that rounded below 0).

    Parameters
    ----------
    method : callable
        Maps a stack of matrices (n, 3, 3) to quaternions (n, 4).
    M : ndarray, shape (n, 3, 3)
    q_exact : ndarray of mpmath numbers, shape (n, 4)

    Examples
    --------
    >>> M = [np.eye(3), np.diag([1, -1, -1])]             # the identity, a half-turn
    >>> q_exact = exact_quaternions([[1, 0, 0, 0], [0, 1, 0, 0]])
    >>> from quatlib import from_matrix
    >>> errors_of(lambda M: from_matrix(M, pivot=0), np.array(M, float), q_exact)
    array([ 0., inf])
    """
    failed = np.zeros(len(M), bool)
    try:
        q = method(M)
    except SingularityError as error:
        failed[error.items] = True
        q = np.zeros((len(M), 4))
        q[~failed] = method(M[~failed])
    if np.iscomplexobj(q):
        failed |= (q.imag != 0).any(axis=-1)
        q = q.real
    errors = np.full(len(M), np.inf)
    errors[~failed] = errors_in_eps(q[~failed], q_exact[~failed])
    return errors


def scipy_from_matrix(M, *, canonical=False, **options):
    """scipy's ``Rotation.from_matrix(M, **options)`` as quaternions (..., 4), scalar first.

    scipy keeps quaternions scalar last, ``(x, y, z, w)``; this rolls them to quatlib's order.
    scipy pivots like E.2.3 but breaks ties towards the vector part (it tries q_i, q_j, q_k,
    then q_s); ``canonical=True`` asks it for the sign with ``q_s >= 0`` instead.
    """
    return np.roll(Rotation.from_matrix(M, **options).as_quat(canonical=canonical), 1, axis=-1)


def sympy_from_matrix(M):
    """sympy's ``Quaternion.from_rotation_matrix``, one matrix at a time, evaluated numerically.

    sympy takes each component as the square root of an E-42 term, and its sign from an
    E-43 difference: a half-turn (difference 0, sign 0) gives the zero quaternion, and a
    term that rounds below 0 gives an imaginary component. The result is complex if any
    component is, else float.
    """
    M = as_array(M, "a 3×3 rotation matrix", (3, 3))
    q = [sp.Quaternion.from_rotation_matrix(sp.Matrix(m)) for m in M.reshape(-1, 3, 3)]
    q = np.array([[complex(x.a), complex(x.b), complex(x.c), complex(x.d)] for x in q],
                 dtype=np.complex128).reshape(M.shape[:-2] + (4,))
    return q if (q.imag != 0).any() else q.real


def error_table(deltas, errors):
    """The largest error of each method at each δ, as a text table (one row per δ).

    Parameters
    ----------
    deltas : array_like, shape (n,)
        How far short of a half-turn each row's rotations are (radians).
    errors : dict of name -> ndarray, shape (n, axes)
        Errors in eps, as from `errors_of`; infinity where a method gave no answer.

    Returns
    -------
    str
        A column per method: the largest finite error, and ``k✗`` where k items got no answer.

    Examples
    --------
    >>> print(error_table([0.1], {"a": np.array([[0.5, np.inf]])}))
          δ                   a
      1e-01         0.5 eps  1✗
    <BLANKLINE>
    largest error over the 2 axes; k✗: k of the 2 got no answer at all
    """
    lines = [f"{'δ':>7}" + "".join(f"{name:>20}" for name in errors)]
    for k, delta in enumerate(np.asarray(deltas, dtype=float)):
        cells = []
        for e in errors.values():
            failed = np.isinf(e[k]).sum()
            cells.append(f"{np.max(e[k], where=np.isfinite(e[k]), initial=0):>12.3g} eps"
                         + (f" {failed:2d}✗" if failed else "    "))
        lines.append(f"{delta:7.0e}" + "".join(cells))
    axes = next(iter(errors.values())).shape[-1]
    lines += ["", f"largest error over the {axes} axes; k✗: k of the {axes} got no answer at all"]
    return "\n".join(line.rstrip() for line in lines)
