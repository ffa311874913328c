"""The 24 rotations that send the axes X, Y, Z onto ± axes: the rotations of a cube.

Such a matrix has one ±1 in each column (where X, Y, Z go) and in each row, so it
is a signed permutation matrix. There are 3! · 2³ = 48 of those; the 24 with
det +1 are rotations, the other 24 are reflections.
"""

import itertools

import numpy as np

from .extraction import from_matrix
from .inspection import det_exact
from .quaternion import to_axis_angle

__all__ = ["KINDS", "signed_permutations", "cube_rotations", "cube_names", "cube_kinds"]

KINDS = ("identity", "quarter-turn", "face half-turn", "third-turn", "edge half-turn")
"""The five kinds, in the order `cube_rotations` lists them (1 + 6 + 3 + 8 + 6 = 24)."""


def signed_permutations():
    """All 48 signed permutation matrices, int (48, 3, 3): rotations and reflections.

    Examples
    --------
    >>> P = signed_permutations()
    >>> P.shape, np.unique(np.linalg.det(P).round()).tolist()
    ((48, 3, 3), [-1.0, 1.0])
    """
    perms = np.eye(3, dtype=int)[list(itertools.permutations(range(3)))]      # (6, 3, 3)
    signs = np.array(list(itertools.product((1, -1), repeat=3)))              # (8, 3)
    return (perms[:, None] * signs[None, :, None, :]).reshape(48, 3, 3)       # column j × sign j


def _describe(M):
    """(sort key, kind, name) of each cube rotation in the stack M."""
    axis, angle = to_axis_angle(from_matrix(M))
    described = []
    for n, degrees in zip(axis, np.degrees(angle)):
        d = np.sign(n.round(9)).astype(int)               # the axis as a direction of -1, 0, 1
        theta = int(round(degrees))
        theta = theta - 360 if theta > 180 else theta     # signed, in (-180, 180]
        if d[np.flatnonzero(d)[0]] < 0:                   # first nonzero component positive
            d, theta = -d, -theta
        theta = abs(theta) if abs(theta) == 180 else theta
        if theta == 0:
            described.append(((0,), "identity", "identity"))
            continue
        nonzero = np.count_nonzero(d)
        kind = {1: "quarter-turn" if abs(theta) == 90 else "face half-turn",
                2: "edge half-turn", 3: "third-turn"}[nonzero]
        label = "".join(("+" if c > 0 else "-") + x for c, x in zip(d, "xyz") if c)
        turn = "180°" if theta == 180 else f"{theta:+d}°"
        key = (KINDS.index(kind), tuple(-abs(d)), tuple(-d), -theta)
        described.append((key, kind, f"{kind} {turn} about {label}"))
    return described


def _cube():
    P = signed_permutations()
    R = P[det_exact(P) == 1]
    described = _describe(R)
    order = sorted(range(len(R)), key=lambda n: described[n][0])
    return R[order], [described[n][1:] for n in order]


def cube_rotations():
    """The 24 rotation matrices that send the axes onto ± axes, int (24, 3, 3).

    Each column is where X, Y, Z go. They come sorted by kind (see `KINDS`), then
    axis, then angle (a positive angle turns counterclockwise looking down the axis);
    each axis is written with its first nonzero component positive:

    >>> for n, name in enumerate(cube_names()):
    ...     print(n, name)
    0 identity
    1 quarter-turn +90° about +x
    2 quarter-turn -90° about +x
    3 quarter-turn +90° about +y
    4 quarter-turn -90° about +y
    5 quarter-turn +90° about +z
    6 quarter-turn -90° about +z
    7 face half-turn 180° about +x
    8 face half-turn 180° about +y
    9 face half-turn 180° about +z
    10 third-turn +120° about +x+y+z
    11 third-turn -120° about +x+y+z
    12 third-turn +120° about +x+y-z
    13 third-turn -120° about +x+y-z
    14 third-turn +120° about +x-y+z
    15 third-turn -120° about +x-y+z
    16 third-turn +120° about +x-y-z
    17 third-turn -120° about +x-y-z
    18 edge half-turn 180° about +x+y
    19 edge half-turn 180° about +x-y
    20 edge half-turn 180° about +x+z
    21 edge half-turn 180° about +x-z
    22 edge half-turn 180° about +y+z
    23 edge half-turn 180° about +y-z
    >>> cube_rotations()[11]    # Example ① of the homework
    array([[0, 1, 0],
           [0, 0, 1],
           [1, 0, 0]])
    """
    return _cube()[0]


def cube_names():
    """The names of the 24 `cube_rotations`, in their order: kind, angle, axis."""
    return tuple(name for _, name in _cube()[1])


def cube_kinds():
    """The kind (one of `KINDS`) of each of the 24 `cube_rotations`, in their order."""
    return tuple(kind for kind, _ in _cube()[1])
