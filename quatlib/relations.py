"""The relations between a unit quaternion and its rotation matrix, written once.

Both functions are plain arithmetic, so the same definition works on numbers,
on numpy arrays (one entry of every matrix in a stack at a time) and on sympy
symbols. The numeric algorithm, the sympy derivations and the plots all use it.
"""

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
    the off-diagonal the six relations of E-43 (``K[0][1] = m32 - m23 = 4 q_s q_i``).
    Row p is everything algorithm E.2.3 needs once q_p is the pivot:
    ``q = K[p] / (4 q_p)``.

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
