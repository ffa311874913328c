"""The photogrammetric angles ω, φ, κ of a rotation matrix, beside its quaternion.

The convention of the Manual of Photogrammetry and of Wolf (*Elements of
Photogrammetry*): three sequential rotations of the object-space axes X, Y, Z,
ω about X, then φ about the once-rotated y, then κ about the twice-rotated z,

    M = M_κ M_φ M_ω,   M_ω = [[1, 0, 0], [0, cos ω, sin ω], [0, -sin ω, cos ω]],
                       M_φ = [[cos φ, 0, -sin φ], [0, 1, 0], [sin φ, 0, cos φ]],
                       M_κ = [[cos κ, sin κ, 0], [-sin κ, cos κ, 0], [0, 0, 1]],

so that ``m31 = sin φ``, ``m32 = -sin ω cos φ``, ``m33 = cos ω cos φ``,
``m11 = cos φ cos κ``, ``m21 = -cos φ sin κ`` (all nine in `opk_entries`).

How this M relates to quatlib's active convention
-------------------------------------------------
M maps coordinates from object space to image space, ``x_image = M @ X_object``:
it is passive, and its **rows** are the image axes x, y, z written in object
coordinates. Read in quatlib's active convention (``v' = M @ v``), the same matrix
is the rotation that carries the image axes back onto the object axes:

    M = R_z(-κ) R_y(-φ) R_x(-ω) = (R_x(ω) R_y(φ) R_z(κ))ᵀ,

with ``R_x(ω)`` the active turn by ω about x (``M_ω = R_x(ω)ᵀ``, and alike for φ, κ).
``R_x(ω) R_y(φ) R_z(κ)`` is the camera's attitude, which turns the object axes into
the image axes. So the quaternion of M, ``from_matrix(M)`` (E-39), is ± the conjugate
of the attitude's ``q_x(ω) q_y(φ) q_z(κ)``: for Example E-4, whose matrix is exactly
``M(45°, 0°, 30°)``, E-39 gives the seed's ``q = (0.892399, -0.369644, 0.0990458,
-0.239118)`` (notebook 06 checks all of this in sympy).

Gimbal lock
-----------
Where ``cos φ = 0`` (``|m31| = 1``), ω and κ turn about the same line and M holds only
``ω + κ`` (φ = +90°) or ``ω - κ`` (φ = -90°). That singularity is in the angles
themselves, not in a formula: no choice of formula removes it. Near it, an error δ in
the entries of M grows into errors of about ``δ / cos φ`` in ω and in κ, whatever the
formula.
`to_opk` keeps everything else at about δ: φ, the combination ``ω ± κ`` that M
determines, and the matrix ``from_opk(to_opk(M))``.

Examples
--------
>>> import quatlib as ql
>>> M = ql.from_opk(np.radians(45), 0, np.radians(30))     # Example E-4, to 8 digits
>>> M
array([[ 0.8660254 ,  0.35355339,  0.35355339],
       [-0.5       ,  0.61237244,  0.61237244],
       [ 0.        , -0.70710678,  0.70710678]])
>>> ql.from_matrix(M)
array([ 0.8923991 , -0.36964381,  0.09904576, -0.23911762])
>>> np.degrees(ql.to_opk(M))
array([45.,  0., 30.])
"""

import numpy as np

from .validation import TOL, SingularityError, as_array, as_rotation, entries, items, stack, where

__all__ = ["from_opk", "to_opk", "cos_phi", "opk_symbols", "opk_matrix", "elementary_rotations"]

_TWO_PI = 2 * np.pi


def opk_entries(sin_omega, cos_omega, sin_phi, cos_phi, sin_kappa, cos_kappa):
    """The nine entries of ``M = M_κ M_φ M_ω`` from the sines and cosines, as nested 3×3 tuples.

    Plain arithmetic, so the one definition serves numbers, numpy arrays and sympy
    symbols (`quatlib.symbolic.opk_matrix`). Manual of Photogrammetry; Wolf.

    Examples
    --------
    >>> opk_entries(0, 1, 1, 0, 0, 1)       # φ = 90°, ω = κ = 0: M = M_φ, m31 = sin φ = 1
    ((0, 0, -1), (0, 1, 0), (1, 0, 0))
    """
    so, co, sp_, cp, sk, ck = sin_omega, cos_omega, sin_phi, cos_phi, sin_kappa, cos_kappa
    return (
        (cp * ck, co * sk + so * sp_ * ck, so * sk - co * sp_ * ck),
        (-cp * sk, co * ck - so * sp_ * sk, so * ck + co * sp_ * sk),
        (sp_, -so * cp, co * cp),
    )


def _angles(*angles):
    """ω, φ, κ as float64 arrays of one broadcast shape, or ValueError naming the shapes."""
    names = ("omega (ω)", "phi (φ)", "kappa (κ)")
    arrays = [as_array(a, f"{name}, an angle in radians", ()) for a, name in zip(angles, names)]
    try:
        return np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(f"{name.split()[0]} {a.shape}" for name, a in zip(names, arrays))
        raise ValueError(f"expected angles omega, phi, kappa whose shapes broadcast; got "
                         f"shapes {shapes}") from None


def from_opk(omega, phi, kappa):
    """The rotation matrix ``M = M_κ M_φ M_ω`` of the angles ω, φ, κ (radians).

    The photogrammetric M of the Manual of Photogrammetry and Wolf: it maps object
    coordinates to image coordinates, ``x = M @ X`` (see the module docstring for how
    it reads in quatlib's active convention). ``m31 = sin φ``.

    Parameters
    ----------
    omega, phi, kappa : array_like
        Angles in radians; they broadcast against each other.

    Returns
    -------
    M : ndarray, shape (..., 3, 3)
        The broadcast shape of the angles, then 3×3; orthogonal to a few eps.

    Examples
    --------
    Example E-4 is ``M(45°, 0°, 30°)``: its quaternion by E.2.3 is the seed's.

    >>> M = from_opk(np.radians(45), 0, np.radians(30))
    >>> print(M.round(8))
    [[ 0.8660254   0.35355339  0.35355339]
     [-0.5         0.61237244  0.61237244]
     [ 0.         -0.70710678  0.70710678]]

    Angles broadcast: φ from 0° to 90° in three steps, one ω and κ.

    >>> from_opk(0.1, np.radians([0, 45, 90]), 0.2).shape
    (3, 3, 3)
    """
    omega, phi, kappa = _angles(omega, phi, kappa)
    return stack(opk_entries(np.sin(omega), np.cos(omega), np.sin(phi), np.cos(phi),
                              np.sin(kappa), np.cos(kappa)))


def _wrap(a):
    """Angles ``a`` (radians) moved by a multiple of 2π into (-π, π]; small ones unchanged."""
    a = a - _TWO_PI * np.round(a / _TWO_PI)
    return np.where(a <= -np.pi, a + _TWO_PI, a) + 0.0      # + 0.0: no -0.


def cos_phi(M, *, tol=TOL):
    """``cos φ`` of rotation matrices M, from the four entries that carry it.

    ``m11, m21`` (the first column) and ``m32, m33`` (the last row) have
    ``m11² + m21² = m32² + m33² = cos² φ``; this is the root mean square of the two
    lengths, which halves the effect of M's rounding. It is what `to_opk` compares with
    ``tol`` to decide gimbal lock.

    Parameters
    ----------
    M : array_like, shape (..., 3, 3)
        Rotation matrices (orthogonal within ``tol``, det +1).
    tol : float
        Largest accepted entry of ``|M Mᵀ - I|``.

    Returns
    -------
    c : ndarray, shape (...)
        In [0, 1] (up to M's own rounding).

    Examples
    --------
    >>> cos_phi(from_opk(0.3, np.radians(60), -0.2)).round(15)
    np.float64(0.5)
    """
    m = entries(as_rotation(M, tol))
    return _cos_phi(m)


def _cos_phi(m):
    return np.hypot(np.hypot(m[0][0], m[1][0]), np.hypot(m[2][1], m[2][2])) * np.sqrt(0.5)


def to_opk(M, *, tol=TOL, at_lock=None):
    """The angles (ω, φ, κ) of rotation matrix ``M = M_κ M_φ M_ω`` (radians), the inverse of
    `from_opk`.

    Formulas (with ``s = +1`` where ``m31 >= 0``, else ``-1``):

    - ``φ = atan2(m31, cos φ)``, with `cos_phi` from the four entries m11, m21, m32, m33:
      an error δ in M moves φ by about δ everywhere, where the textbook's
      ``φ = asin(m31)`` moves it by ``δ / cos φ``, and by ``√(2δ)`` at the lock.
    - ``ω = atan2(-m32, m33)`` and ``κ = atan2(-m21, m11)`` (Wolf), each off by about
      ``δ / cos φ``, since those entries are ``cos φ`` times ``-sin ω, cos ω`` and
      ``-sin κ, cos κ``. No formula does better: near the lock, M barely depends on
      ``ω - s κ``.
    - ``ω + s κ = atan2(s m12 + m23, m22 - s m13)``: these four entries are ``1 + |sin φ|``
      (between 1 and 2) times the sine and cosine of ``ω + s κ``, so it is off by about δ
      only, even at the lock. ω and κ above are corrected to agree with it (the
      difference split between them, weighted ``(1 + |m31|) / 2`` by least squares).
      So ``from_opk(to_opk(M))`` rebuilds M to about δ for every M, near the lock too.

    Parameters
    ----------
    M : array_like, shape (..., 3, 3)
        Rotation matrices (orthogonal within ``tol``, det +1). Integers are fine.
    tol : float
        How exactly M is known: the largest accepted entry of ``|M Mᵀ - I|`` (as in
        `from_matrix`), and also the gimbal-lock threshold. An item is locked where
        ``cos φ <= tol`` (`cos_phi`): the entries that carry ω and κ separately are then
        no larger than the inexactness M is allowed, so they say nothing. The default
        accepts a matrix printed to 8 digits (which is exactly locked, m11 = m21 = m32 =
        m33 = 0, once ``cos φ`` is below 5e-9); for a float64 M known to rounding, a
        ``tol`` of 1e-14 leaves only ``cos φ <= 1e-14`` locked.
    at_lock : float or array_like, optional
        κ (radians) to take for the locked items; broadcast against the stack. ω is
        then ``ω + s κ`` minus ``s κ``, so that `from_opk` rebuilds M. Without it, a
        locked item raises `SingularityError`.

    Returns
    -------
    angles : ndarray, shape (..., 3)
        (ω, φ, κ) in radians: φ in [-π/2, π/2], ω and κ in (-π, π].

    Raises
    ------
    ValueError
        If M is not a stack of rotation matrices within ``tol``, or ``at_lock`` is not
        a finite angle that broadcasts against the stack.
    SingularityError
        If an item is gimbal-locked (``cos φ <= tol``) and ``at_lock`` is None; its
        ``items`` lists every locked item (``[()]`` for a single matrix).

    Examples
    --------
    Example E-4, as printed (8 digits):

    >>> E4 = [[0.8660254, 0.35355339, 0.35355339],
    ...       [-0.5, 0.61237244, 0.61237244],
    ...       [0.0, -0.70710678, 0.70710678]]
    >>> np.degrees(to_opk(E4)).round(6)
    array([45.,  0., 30.])

    At φ = 90° only ω + κ is determined; ``at_lock`` picks κ:

    >>> M = from_opk(np.radians(50), np.pi / 2, np.radians(20))
    >>> to_opk(M)
    Traceback (most recent call last):
    ...
    quatlib.SingularityError: gimbal lock in the input: cos φ <= tol=1e-06, so ω and κ are not separately determined; M has m31 = 1, cos φ = 6.12e-17: only ω + κ is; pass at_lock=κ to choose κ
    >>> np.degrees(to_opk(M, at_lock=0)).round(9)
    array([70., 90.,  0.])
    """
    M = as_rotation(M, tol)
    m = entries(M)
    c = _cos_phi(m)
    if at_lock is not None:
        k = as_array(at_lock, "at_lock, the angle κ in radians for locked items", ())
        try:
            k = np.broadcast_to(k, c.shape)
        except ValueError:
            raise ValueError(f"expected at_lock to broadcast against the stack, shape {c.shape}; "
                             f"got shape {k.shape}") from None
    s = np.where(m[2][0] >= 0, 1.0, -1.0)
    phi = np.arctan2(m[2][0], c)
    omega = np.arctan2(-m[2][1], m[2][2])
    kappa = np.arctan2(-m[1][0], m[0][0])
    combined = np.arctan2(s * m[0][1] + m[1][2], m[1][1] - s * m[0][2])    # ω + s κ
    half = (1 + np.abs(m[2][0])) / 4 * _wrap(combined - omega - s * kappa)
    omega, kappa = omega + half, kappa + s * half

    locked = ~(c > tol)
    if locked.any():
        if at_lock is None:
            failed = items(locked) if locked.ndim else [()]
            first = "M" if locked.ndim == 0 else f"item {failed[0]}"
            sign = "+" if s[locked].flat[0] > 0 else "-"
            raise SingularityError(
                f"gimbal lock {where(locked)}: cos φ <= tol={tol:g}, so ω and κ are not "
                f"separately determined; {first} has m31 = {m[2][0][locked].flat[0]:.9g}, "
                f"cos φ = {c[locked].flat[0]:.3g}: only ω {sign} κ is; pass at_lock=κ to "
                "choose κ",
                failed)
        kappa = np.where(locked, k, kappa)
        omega = np.where(locked, combined - s * k, omega)
    return np.stack([_wrap(omega), phi + 0.0, _wrap(kappa)], axis=-1)


# --- the same in sympy, exactly ------------------------------------------------------------

def opk_symbols():
    """The angles ``(ω, φ, κ)`` as real sympy symbols ``omega, phi, kappa``."""
    import sympy as sp                     # only here: importing quatlib stays fast
    return sp.symbols("omega phi kappa", real=True)


def elementary_rotations(omega=None, phi=None, kappa=None):
    """The three rotations ``(M_ω, M_φ, M_κ)`` of the Manual of Photogrammetry and Wolf, in
    sympy; an angle not given is its symbol (`opk_symbols`).

    Each turns the coordinate axes about one of them (x, then the new y, then the newest
    z); ``M = M_κ M_φ M_ω``.

    Examples
    --------
    >>> elementary_rotations()[0]
    Matrix([
    [1,           0,          0],
    [0,  cos(omega), sin(omega)],
    [0, -sin(omega), cos(omega)]])
    """
    import sympy as sp
    omega, phi, kappa = (a if a is not None else s
                         for a, s in zip((omega, phi, kappa), opk_symbols()))
    c, s = sp.cos, sp.sin
    return (sp.Matrix([[1, 0, 0], [0, c(omega), s(omega)], [0, -s(omega), c(omega)]]),
            sp.Matrix([[c(phi), 0, -s(phi)], [0, 1, 0], [s(phi), 0, c(phi)]]),
            sp.Matrix([[c(kappa), s(kappa), 0], [-s(kappa), c(kappa), 0], [0, 0, 1]]))


def opk_matrix(omega=None, phi=None, kappa=None):
    """``M(ω, φ, κ)`` as `from_opk` computes it (`opk_entries`), in sympy; an angle not given
    is its symbol (`opk_symbols`).

    Examples
    --------
    >>> opk_matrix()[2, :]
    Matrix([[sin(phi), -sin(omega)*cos(phi), cos(omega)*cos(phi)]])
    """
    import sympy as sp
    omega, phi, kappa = (a if a is not None else s
                         for a, s in zip((omega, phi, kappa), opk_symbols()))
    s, c = sp.sin, sp.cos
    return sp.Matrix(opk_entries(s(omega), c(omega), s(phi), c(phi), s(kappa), c(kappa)))
