"""Algorithm E.2.3 (Horn 1987): the unit quaternion of a rotation matrix, on one item or a stack.

E-42 gives the four diagonal terms ``4q_p²``, the largest is the pivot (ties: the first), its
positive root is q_p, and the three E-43 relations that contain q_p give the rest. All ten are
the entries of ``K = 4 q qᵀ`` (`relation_matrix`), written once in `quatlib.relations`.
"""

import numpy as np

from .relations import COMPONENTS, relation_entries
from .validation import (
    TOL, SingularityError, as_array, as_rotation, check_flag, check_pivot, check_tol, defects,
    entries, items, rotations, scaled, stack, where,
)

__all__ = ["relation_matrix", "pivot_terms", "choose_pivot", "from_matrix"]


def relation_matrix(M, *, tol=TOL):
    """The symmetric ``K = 4 q qᵀ`` of rotation matrix M: E-42 on its diagonal, E-43 off it.

    Parameters
    ----------
    M : array_like, shape (..., 3, 3)
        Rotation matrices (orthogonal within ``tol``, det +1). Integers are fine.
    tol : float
        Largest accepted entry of ``|M Mᵀ - I|``.

    Returns
    -------
    K : ndarray, shape (..., 4, 4)
        ``K[p, p] = 4 q_p²`` (E-42) and ``K[p, r] = 4 q_p q_r`` (E-43), components
        ordered (q_s, q_i, q_j, q_k).

    Examples
    --------
    A quarter-turn about +z: only q_s and q_k are nonzero, and ``4 q_s q_k = m21 - m12 = 2``.

    >>> relation_matrix([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    array([[2., 0., 0., 2.],
           [0., 0., 0., 0.],
           [0., 0., 0., 0.],
           [2., 0., 0., 2.]])
    """
    M = as_rotation(M, tol)
    return stack(relation_entries(np.moveaxis(M, (-2, -1), (0, 1))))


def pivot_terms(M, *, tol=TOL):
    """The four E-42 terms ``(4q_s², 4q_i², 4q_j², 4q_k²)`` of rotation matrix M.

    Algorithm E.2.3 takes the root of the largest of them (ties: the first).

    Parameters
    ----------
    M : array_like, shape (..., 3, 3)
        Rotation matrices.
    tol : float
        Largest accepted entry of ``|M Mᵀ - I|``.

    Returns
    -------
    terms : ndarray, shape (..., 4)

    Examples
    --------
    Example ① of the homework: ``4q_s² = 1 + m11 + m22 + m33 = 1 + 0 + 0 + 0 = 1``, and so on.

    >>> pivot_terms([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    array([1., 1., 1., 1.])
    """
    return np.diagonal(relation_matrix(M, tol=tol), axis1=-2, axis2=-1).copy()


def choose_pivot(terms):
    """Which component algorithm E.2.3 takes the root of: the largest E-42 term.

    Ties go to the first (q_s, then q_i, q_j, q_k), as the homework does
    ("all the same, choose 1st one").

    Parameters
    ----------
    terms : array_like, shape (..., 4)
        E-42 terms, as from `pivot_terms`.

    Returns
    -------
    pivot : ndarray of int, shape (...)
        0 for q_s, 1 for q_i, 2 for q_j, 3 for q_k.

    Examples
    --------
    >>> choose_pivot([[1, 1, 1, 1], [0, 2, 2, 0]])
    array([0, 1])
    """
    return np.argmax(as_array(terms, "four E-42 terms", (4,)), axis=-1)


# --- the conversions -------------------------------------------------------------------

BLOCK = 8192
"""Matrices per block in `from_matrix`: few enough that a block's temporaries stay in the
CPU cache (about 2 MB), enough that numpy's per-call overhead is spread thin."""


def _e23(m, pivot):
    """Algorithm E.2.3 on one block: entries ``m[r][c]`` of shape (B,) -> q as a (4, B) array.

    Row p of K (E-42, E-43) is ``4 q_p q``; the pivot row is picked without branching by
    0/1 weights ``w``, which keeps every result bit for bit what ``K[p] / (4 q_p)`` gives.
    """
    K = relation_entries(m)
    terms = [K[p][p] for p in range(4)]
    if pivot is None:                             # the largest term; ties: the first
        best = np.maximum(np.maximum(terms[0], terms[1]), np.maximum(terms[2], terms[3]))
        w, taken = [], np.zeros(best.shape, bool)
        for t in terms:
            hit = (t == best) & ~taken
            taken |= hit
            w.append(hit.astype(np.float64))
    else:
        best, w = terms[pivot], [float(p == pivot) for p in range(4)]
    twice_root = 2 * np.sqrt(best)                # 4 q_p, exact double of the rounded root
    q = np.empty((4,) + best.shape)
    for c in range(4):                            # q_c = K[p][c] / (4 q_p); q_p = root / 2
        a, b, d = (p for p in range(4) if p != c)
        q[c] = (w[a] * K[a][c] + w[b] * K[b][c] + w[d] * K[d][c]) / twice_root
        q[c] += w[c] * (twice_root / 4)
    return q


NEAR = 1e-3
"""Up to this ``|M Mᵀ - I|`` (of M scaled by `_normalized`), ``orthogonalize=True`` refines
E.2.3's answer by power steps; beyond it, it starts from numpy's SVD."""


def _normalized(m):
    """The matrices of a block (entries ``m[r][c]``, shape (B,)) scaled to ``|M|² = 3``, the
    Frobenius norm of a rotation: a power of 2 first (exact), so nothing overflows or underflows.

    A positive scale does not change the nearest rotation, and after it the 1 of the E-42
    terms is in proportion to M, so E.2.3 and the power steps work on any scale alike.
    """
    m = scaled(m, (0, 1))[0]
    size = np.sqrt((m * m).sum(axis=(0, 1)) / 3)
    return m / np.where(size > 0, size, 1)


def _nearest(m, err, det):
    """Quaternions (4, B) of the rotations nearest the matrices of one block (Horn 1987),
    given entries ``m[r][c]`` scaled by `_normalized`, their ``|M Mᵀ - I|`` and ``det M``.

    ``qᵀ K q = |q|² + trace(R(q)ᵀ M)``, with K from the E-42/E-43 definitions, so the
    rotation R(q) nearest M in the Frobenius norm has q the top eigenvector of K
    (Bar-Itzhack 2000). E.2.3's q is that eigenvector's first guess; within `NEAR`
    each power step ``q <- K q / |K q|`` shrinks its error by ``|λ₂/λ₁| < 1.2 |M Mᵀ - I|``,
    so five leave rounding only. Farther off (or with det M < 0, which only ``check=False``
    lets through: a nearest rotation then), the polar factor ``U Vᵀ`` of numpy's SVD
    ``M = U S Vᵀ`` (with the sign of U's last column making it a rotation), E.2.3 on it, and
    three power steps: as accurate as the SVD where M is ill-conditioned (``λ₂ ≈ λ₁``, the
    steps change nothing), more accurate where it is not (each step divides the SVD's error
    by ``λ₁/λ₂``). The sign makes the component of M's E.2.3 pivot positive, as without
    orthogonalizing.
    """
    K = relation_entries(m)
    q = _e23(m, None)
    for _ in range(5):
        q = [sum(K[r][c] * q[c] for c in range(4)) for r in range(4)]
        q = np.array(q) / np.sqrt(sum(x * x for x in q))
    far = ~(err <= NEAR) | ~(det > 0)
    if far.any():
        U, _, Vt = np.linalg.svd(np.moveaxis(m, -1, 0)[far])
        R = U @ Vt
        flip = defects(entries(R))[1] < 0                       # det U Vᵀ = -1: a reflection
        R[flip] -= 2 * U[flip, :, 2:] @ Vt[flip, 2:, :]           # U diag(1, 1, -1) Vᵀ
        q_far = _e23(entries(R), None).T
        K_far = stack(K)[far]
        for _ in range(3):                                        # and three power steps
            q_far = np.einsum("...rc,...c->...r", K_far, q_far)
            q_far /= np.linalg.norm(q_far, axis=-1, keepdims=True)
        q[:, far] = q_far.T
    p = np.argmax([K[r][r] for r in range(4)], axis=0)[None]      # E.2.3's pivot (E-42)
    return q * np.where(np.take_along_axis(q, p, axis=0) < 0, -1, 1) + 0.0   # + 0.0: no -0.


def _check_forced_pivot(M, m, pivot):
    """SingularityError naming every item of M whose E-42 term for ``pivot`` is not positive,
    if one of block ``m``'s is not."""
    if (relation_entries(m)[pivot][pivot] > 0).all():
        return
    terms = relation_entries(entries(M))[pivot][pivot]
    bad, name = ~(terms > 0), COMPONENTS[pivot]
    raise SingularityError(
        f"pivot={pivot} forces {name}, but 4{name}² = {terms[bad].flat[0]:.3g} "
        f"(E-42) {where(bad)}: cannot divide by {name}",
        items(bad) if bad.ndim else [()])


def from_matrix(M, *, pivot=None, tol=TOL, orthogonalize=False, check=True):
    """The unit quaternion of rotation matrix M, by algorithm E.2.3 (Horn 1987).

    Compute the four E-42 terms, take the largest (ties: the first), take its
    positive root ``q_p = sqrt(4q_p²) / 2``, then the other three components from
    the three E-43 relations that contain q_p: ``q_r = (4 q_p q_r) / (4 q_p)``.

    Parameters
    ----------
    M : array_like, shape (..., 3, 3)
        Rotation matrices (orthogonal within ``tol``, det +1). Integers are fine.
    pivot : {None, 0, 1, 2, 3}, optional
        Force component ``pivot`` as the pivot instead of the largest;
        ``pivot=0`` is the "always q_s" method.
    tol : float
        Largest accepted entry of ``|M Mᵀ - I|``.
    orthogonalize : bool
        Return the quaternion of the rotation nearest M (least Frobenius norm
        ``|M - R|``, the orthogonal polar factor of M), for any M with det M > 0,
        instead of checking M Mᵀ = I. For a measured, slightly non-orthogonal M.
        It is the top eigenvector of the 4×4 matrix K of E-42/E-43 (Horn 1987;
        Bar-Itzhack 2000), with the sign of the pivot component of E.2.3. Any
        positive scale of M gives the same answer (M is scaled first), and an
        ill-conditioned M one as accurate as the polar factor of an SVD.
    check : bool
        ``check=False`` skips the checks that M is orthogonal and det M > 0, for
        matrices known to be rotations; anything else then gives a wrong answer
        (with ``orthogonalize``, det M <= 0 gives a nearest rotation, no error).
        The shape, the dtype and that the entries are finite are always checked.

    Returns
    -------
    q : ndarray, shape (..., 4)
        ``(q_s, q_i, q_j, q_k)`` with the pivot component positive.
        ``q`` and ``-q`` are the same rotation (E-39 is quadratic in q).

    Raises
    ------
    ValueError
        If M is not a stack of rotation matrices (with ``orthogonalize``: of finite
        matrices with det M > 0), or an option is not one of those above.
    SingularityError
        If a forced pivot has ``4q_p² <= 0`` for some item: E-43 would divide by zero.

    Notes
    -----
    Stacks are worked in blocks of `BLOCK` matrices, so the memory used beyond the
    input and the result stays a few MB.

    Examples
    --------
    Example ① of the homework (all four terms tie at 1, so q_s is the pivot):

    >>> from_matrix([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
    array([ 0.5, -0.5, -0.5, -0.5])

    A forced pivot whose E-42 term is 0 cannot be divided by: the identity has 4q_k² = 0.

    >>> from_matrix(np.eye(3), pivot=3)
    Traceback (most recent call last):
    ...
    quatlib.SingularityError: pivot=3 forces q_k, but 4q_k² = 0 (E-42) in the input: cannot divide by q_k

    A quarter-turn about +z, measured with errors of 0.001, is not orthogonal within
    ``tol``; ``orthogonalize=True`` gives the quaternion of the nearest rotation:

    >>> M = [[0.001, -1, 0], [1, -0.001, 0], [0, 0, 1]]
    >>> from_matrix(M, orthogonalize=True)
    array([0.70710678, 0.        , 0.        , 0.70710678])
    """
    orthogonalize = check_flag(orthogonalize, "orthogonalize")
    check = check_flag(check, "check")
    if pivot is not None:
        pivot = check_pivot(pivot)
        if orthogonalize:
            raise ValueError("expected pivot=None with orthogonalize=True (the nearest rotation "
                             f"is an eigenvector: there is no pivot); got pivot={pivot}")
    tol = check_tol(tol)
    M = as_array(M, "a 3×3 rotation matrix", (3, 3), finite=orthogonalize or not check)
    flat = M.reshape(-1, 3, 3)
    q = np.empty((len(flat), 4))
    for start in range(0, len(flat), BLOCK):
        block = slice(start, start + BLOCK)
        m = flat[block].reshape(-1, 9).T.copy().reshape(3, 3, -1)   # m[r][c]: (B,), contiguous
        if orthogonalize:
            m = _normalized(m)
        if check:
            fine, err, det = rotations(np.moveaxis(m, -1, 0), m, tol, not orthogonalize)
            if not fine.all():
                as_rotation(M, tol, orthogonal=not orthogonalize)    # raises, naming the item
        elif orthogonalize:
            err, det = defects(m)
        if orthogonalize:
            q[block] = _nearest(m, err, det).T
        else:
            if pivot is not None:
                _check_forced_pivot(M, m, pivot)
            q[block] = _e23(m, pivot).T
    return q.reshape(M.shape[:-2] + (4,))
