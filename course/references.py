"""The 40-digit references of the library audit (`course.audit`), with mpmath (from sympy).

A reference is a unit quaternion known to `DIGITS` digits, held as an object array of mpmath
numbers; the test input is its rotation matrix (E-39), each entry rounded once to float64.
`course.audit.errors` measures a conversion's answer against it.

Examples
--------
>>> q = exact_quaternions([1, 1, 1, 1])            # (1, 1, 1, 1) / 2, to 40 digits
>>> q[0]
mpf('0.5')
>>> rounded_matrices(q)
array([[0., 0., 1.],
       [1., 0., 0.],
       [0., 1., 0.]])
"""

import mpmath
import numpy as np

from quatlib.relations import rotation_entries
from quatlib.validation import as_array, stack

DIGITS = 40
"""Decimal digits of the references: far beyond float64's 16."""

_mpf = np.frompyfunc(mpmath.mpf, 1, 1)
_sqrt = np.frompyfunc(mpmath.sqrt, 1, 1)
_sin = np.frompyfunc(mpmath.sin, 1, 1)
_cos = np.frompyfunc(mpmath.cos, 1, 1)


def exact(x):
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
        return _normalized(exact(q))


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
        half = exact(delta)[..., None] / 2
        n = _normalized(exact(axis))
        vector = _cos(half) * n
        scalar = np.broadcast_to(_sin(half), vector.shape[:-1] + (1,))
        return np.concatenate([scalar, vector], axis=-1)


def rounded_matrices(q_exact):
    """The rotation matrices R(q) (E-39) of exact quaternions, each entry rounded once to float64."""
    with mpmath.workdps(DIGITS):
        q = _normalized(q_exact)
        return stack(rotation_entries(*np.moveaxis(q, -1, 0))).astype(np.float64)
