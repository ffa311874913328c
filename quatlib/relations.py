"""The relations between a unit quaternion and its rotation matrix, written once.

Both functions are plain arithmetic, so the same definition works on numbers,
on numpy arrays (one entry of every matrix in a stack at a time) and on sympy
symbols. The numeric algorithm, the sympy derivations, the written steps (`FORMULAS`) and
the plots all use it.
"""

__all__ = ["COMPONENTS", "FORMULAS"]

COMPONENTS = ("q_s", "q_i", "q_j", "q_k")
"""Names of the quaternion components, scalar first."""


def rotation_entries(qs, qi, qj, qk):
    """The rotation matrix of q, times ``|q|²`` (E-39), as nested 3×3 tuples.

    ``v' = q v q*`` for a pure quaternion ``v``; for a unit quaternion the
    factor ``|q|² = 1`` and this is R(q) itself. Note ``m32 = 2(q_j q_k + q_s q_i)``.

    Examples
    --------
    >>> rotation_entries(1, 0, 0, 0)
    ((1, 0, 0), (0, 1, 0), (0, 0, 1))
    """
    return (
        (qs*qs + qi*qi - qj*qj - qk*qk, 2*(qi*qj - qs*qk), 2*(qi*qk + qs*qj)),
        (2*(qi*qj + qs*qk), qs*qs - qi*qi + qj*qj - qk*qk, 2*(qj*qk - qs*qi)),
        (2*(qi*qk - qs*qj), 2*(qj*qk + qs*qi), qs*qs - qi*qi - qj*qj + qk*qk),
    )


def relation_entries(m):
    """The symmetric 4×4 ``K = 4 q qᵀ`` from the entries ``m[r][c]`` of M, nested tuples.

    The diagonal holds the four terms of E-42 (``K[0][0] = 1 + m11 + m22 + m33 = 4q_s²``),
    the off-diagonal the six relations of E-43 (``K[0][1] = m32 - m23 = 4 q_s q_i``): row p
    holds the relations that contain q_p. This is the table algorithm E.2.3 works from; which
    row it takes, the pivot, and what it does with it are the algorithm's, not this table's.

    Examples
    --------
    Example ① of the homework:

    >>> K = relation_entries([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    >>> [K[p][p] for p in range(4)]
    [1, 1, 1, 1]
    >>> K[0]
    (1, -1, -1, -1)
    """
    (m11, m12, m13), (m21, m22, m23), (m31, m32, m33) = m
    return (
        (1 + m11 + m22 + m33, m32 - m23, m13 - m31, m21 - m12),
        (m32 - m23, 1 + m11 - m22 - m33, m21 + m12, m13 + m31),
        (m13 - m31, m21 + m12, 1 - m11 + m22 - m33, m32 + m23),
        (m21 - m12, m13 + m31, m32 + m23, 1 - m11 - m22 + m33),
    )


class _Written:
    """A formula as written, a sum of terms ``(coefficient, (row, column) or None)``: fed to
    `relation_entries` instead of numbers, ``+`` and ``-`` record it in that function's order."""

    def __init__(self, terms):
        self.terms = terms

    @staticmethod
    def _of(x, sign=1):
        terms = x.terms if isinstance(x, _Written) else ((x, None),)
        return tuple((sign * c, e) for c, e in terms)

    def __add__(self, other):
        return _Written(self.terms + self._of(other))

    def __radd__(self, other):
        return _Written(self._of(other) + self.terms)

    def __sub__(self, other):
        return _Written(self.terms + self._of(other, -1))

    def __rsub__(self, other):
        return _Written(self._of(other) + self._of(self, -1))


FORMULAS = tuple(tuple(entry.terms for entry in row) for row in relation_entries(
    [[_Written(((1, (r, c)),)) for c in range(3)] for r in range(3)]))
"""The entries of ``K = 4 q qᵀ`` as written in E-42 and E-43: ``FORMULAS[p][r]`` is a tuple
of ``(coefficient, (row, column))`` terms, ``(1, None)`` for the constant 1 (rows and columns
from 0). ``FORMULAS[0][1]`` is ``m32 - m23``:

>>> FORMULAS[0][1]
((1, (2, 1)), (-1, (1, 2)))
>>> FORMULAS[1][1]
((1, None), (1, (0, 0)), (-1, (1, 1)), (-1, (2, 2)))
"""
