"""High-precision references for measuring rounding errors, with mpmath (which ships with sympy).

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

from .relations import rotation_entries
from .rotation import _as_array, _stack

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
    q = _as_array(q, "a quaternion (q_s, q_i, q_j, q_k)", (4,))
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
    axis = _as_array(axis, "an axis (x, y, z)", (3,))
    delta = _as_array(delta, "an angle in radians", ())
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
        return _stack(rotation_entries(*np.moveaxis(q, -1, 0))).astype(np.float64)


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
