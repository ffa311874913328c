"""Quaternion basics: the rotation matrix R(q) (E-39), and axis and angle (E-35, E-36).

``q = (q_s, q_i, q_j, q_k)``, scalar first; ``v' = R(q) @ v`` is the active rotation ``q v q*``.
"""

import numpy as np

from .relations import rotation_entries
from .validation import TOL, as_array, as_quaternion, stack, unit, where

__all__ = ["to_matrix", "from_axis_angle", "to_axis_angle"]


def to_matrix(q, *, tol=TOL):
    """The rotation matrix R(q) of unit quaternion q (E-39), so that ``v' = R(q) @ v``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        ``(q_s, q_i, q_j, q_k)``, unit within ``tol``; it is normalized, so R(q) is
        orthogonal to rounding.
    tol : float
        Largest accepted ``| |q| - 1 |``.

    Returns
    -------
    M : ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> to_matrix([0.5, -0.5, -0.5, -0.5])   # Example ① back again
    array([[0., 1., 0.],
           [0., 0., 1.],
           [1., 0., 0.]])
    """
    q = as_quaternion(q, tol)                  # scaled: no square over- or underflows
    n2 = np.sum(q * q, axis=-1)[..., None, None]
    return stack(rotation_entries(*np.moveaxis(q, -1, 0))) / n2


def from_axis_angle(axis, angle):
    """The unit quaternion of a rotation by ``angle`` (radians) about ``axis`` (E-35, E-36).

    ``q_s = cos(θ/2)`` and ``(q_i, q_j, q_k) = sin(θ/2) · axis / |axis|``; a positive
    angle turns counterclockwise looking down the axis (right-hand rule).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; any nonzero length.
    angle : array_like, shape (...)
        Angles in radians; broadcast against the axes.

    Returns
    -------
    q : ndarray, shape (..., 4)

    Examples
    --------
    >>> from_axis_angle([0, 0, 2], np.pi / 3)
    array([0.8660254, 0.       , 0.       , 0.5      ])
    """
    axis = as_array(axis, "an axis (x, y, z)", (3,))
    angle = as_array(angle, "an angle in radians", ())
    try:
        np.broadcast_shapes(axis.shape[:-1], angle.shape)
    except ValueError:
        raise ValueError(f"expected axes (..., 3) and angles (...) with leading shapes that "
                         f"broadcast; got axis shape {axis.shape} and angle shape "
                         f"{angle.shape}") from None
    axis, norm = unit(axis)
    bad = norm == 0
    if bad.any():
        raise ValueError(f"expected a nonzero axis; got (0, 0, 0) {where(bad)}")
    half = angle[..., None] / 2
    vector = np.sin(half) * axis
    return np.concatenate([np.broadcast_to(np.cos(half), vector.shape[:-1] + (1,)), vector],
                          axis=-1)


def to_axis_angle(q, *, tol=TOL):
    """Axis and angle of unit quaternion q: the inverse of `from_axis_angle` (E-35, E-36).

    ``angle = 2 atan2(|(q_i, q_j, q_k)|, q_s)`` lies in [0, 2π], and
    ``axis = (q_i, q_j, q_k) / sin(angle/2)``. So ``-q`` gives ``2π - angle`` about
    ``-axis``: the same rotation. With no rotation (``q = ±(1, 0, 0, 0)``) the axis
    is undefined; it is returned as +x, ``(1, 0, 0)``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions (within ``tol``).
    tol : float
        Largest accepted ``| |q| - 1 |``.

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit vectors.
    angle : ndarray, shape (...)
        Radians, in [0, 2π].

    Examples
    --------
    >>> axis, angle = to_axis_angle([0.5, -0.5, -0.5, -0.5])   # Example ①
    >>> print(np.degrees(angle).round(9), (axis * np.sqrt(3)).round(9))
    120.0 [-1. -1. -1.]
    """
    q = as_quaternion(q, tol)                  # scaled: no subnormal loses digits
    axis, s = unit(q[..., 1:])
    axis = np.where(s[..., None] > 0, axis, [1.0, 0.0, 0.0])
    return axis, 2 * np.arctan2(s, q[..., 0])
