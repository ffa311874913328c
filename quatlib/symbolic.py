"""The relations of E.2.3 in sympy, exactly: R(q) from q v q*, and K = 4 q qᵀ.

The matrices come from the same definitions (`quatlib.relations`) as the numeric functions, so
checking them here checks what those compute. Used by its own name,
``quatlib.symbolic.relation_matrix``.
"""

import sympy as sp

from .relations import relation_entries, rotation_entries

Q = sp.symbols("q_s q_i q_j q_k", real=True)
"""The quaternion components (q_s, q_i, q_j, q_k) as real symbols."""

M = sp.Matrix(3, 3, lambda r, c: sp.Symbol(f"m{r + 1}{c + 1}", real=True))
"""A general 3×3 matrix of symbols m11 ... m33."""


def rotate(q, v):
    """The vector part of the quaternion product ``q v q*``: v rotated by q.

    Examples
    --------
    >>> rotate((0, 0, 0, 1), (1, 2, 3))    # a half-turn about z
    Matrix([
    [-1],
    [-2],
    [ 3]])
    """
    q = sp.Quaternion(*q)
    p = q * sp.Quaternion(0, *v) * sp.conjugate(q)
    return sp.Matrix([p.b, p.c, p.d]).expand()


def rotation_matrix(q=Q):
    """R(q) times ``|q|²`` (E-39), the definition `quatlib.to_matrix` uses, as a sympy Matrix.

    Examples
    --------
    >>> rotation_matrix()[2, 1]
    2*q_i*q_s + 2*q_j*q_k
    """
    return sp.Matrix(rotation_entries(*q))


def relation_matrix(m=M):
    """``K = 4 q qᵀ`` from the entries of m: E-42 on the diagonal, E-43 off it.

    Examples
    --------
    >>> relation_matrix()[0, :]
    Matrix([[m11 + m22 + m33 + 1, -m23 + m32, m13 - m31, -m12 + m21]])
    """
    return sp.Matrix(relation_entries(sp.Matrix(m).tolist()))


def on_unit_sphere(expr, q=Q):
    """Expand ``expr`` using ``q_s² + q_i² + q_j² + q_k² = 1`` (q_s² is replaced).

    Examples
    --------
    >>> on_unit_sphere(Q[0]**2 + Q[1]**2 + Q[2]**2 + Q[3]**2)
    1
    """
    return sp.sympify(expr).subs(q[0] ** 2, 1 - q[1] ** 2 - q[2] ** 2 - q[3] ** 2).expand()


def pivot_formulas(p, m=M):
    """The relations for q once q_p is known: its root from E-42, and the three E-43
    relations of row p solved for the other components. Which p to take (the largest E-42
    term, ties to the first) is the choice algorithm E.2.3 makes, not this function.

    Examples
    --------
    >>> for eq in pivot_formulas(0):
    ...     print(eq)
    Eq(q_s, sqrt(m11 + m22 + m33 + 1)/2)
    Eq(q_i, (-m23 + m32)/(4*q_s))
    Eq(q_j, (m13 - m31)/(4*q_s))
    Eq(q_k, (-m12 + m21)/(4*q_s))
    """
    K = relation_matrix(m)
    return [sp.Eq(Q[p], sp.sqrt(K[p, p]) / 2)] + [
        sp.Eq(Q[r], K[p, r] / (4 * Q[p])) for r in range(4) if r != p]
