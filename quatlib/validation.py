"""Checking input, in one place: the contract every public function of quatlib keeps.

Internal to quatlib (its names are public to the other modules, not to users). Each public
function validates its arguments with the helpers here, once, at its boundary, and raises
``ValueError`` saying what it expected, what came, and which item of a stack it was
(``where``). Real numbers of any kind (ints of any size, floats of any precision, fractions,
exact sympy numbers) are taken as float64, each rounded once; what is not a real number, or
does not fit in float64, is refused, and so are masked entries. NaN and infinity are refused
unless a function says otherwise. Shapes are ``(..., 3, 3)`` for matrices and ``(..., 4)``
for quaternions; the leading shape is kept.

``TOL`` and ``SingularityError`` are quatlib's own (``quatlib.TOL``, ``quatlib.SingularityError``).
"""

import numbers

import numpy as np

from .relations import COMPONENTS

__all__ = ["TOL", "SingularityError"]

TOL = 1e-6
"""Default tolerance: accepts a matrix printed to 8 digits, like Example E-4."""


class SingularityError(ZeroDivisionError):
    """A division the input makes impossible: a forced pivot q_p whose E-42 term 4q_p² is
    not positive (E-43 would divide by zero), or gimbal lock of the angles ω, φ, κ,
    cos φ <= tol (ω and κ are not separately defined).

    ``items`` lists the items of the stack that failed (``[()]`` for a single matrix).
    """

    def __init__(self, message, items):
        super().__init__(message)
        self.items = items


SingularityError.__module__ = "quatlib"          # tracebacks say quatlib.SingularityError


def shown(x):
    """``repr(x)``, shortened to about 80 characters."""
    text = repr(x)
    return text if len(text) <= 80 else f"{text[:60]}... ({len(text)} characters)"


def digits(x, beyond, at_least=3):
    """``x`` with ``at_least`` significant digits, or as many more as it takes for the text
    itself to pass ``beyond``: a value just past a tolerance must not print as the tolerance."""
    for n in range(at_least, 18):
        text = f"{x:.{n}g}"
        if not np.isfinite(x) or beyond(float(text)):
            break
    return text


def items(bad):
    """Indices of the True entries of a mask over the stack: ints for a 1-D stack."""
    idx = [tuple(int(k) for k in i) for i in np.argwhere(bad)]
    return [i[0] for i in idx] if bad.ndim == 1 else idx


def where(bad, stack=None):
    """Say where a mask over the stack is True: 'in the input', 'in item 3',
    'in items 3, 7 (2 of 24)'; followed by the first such item of ``stack`` if given."""
    if bad.ndim == 0:
        text, first = "in the input", ()
    else:
        idx = items(bad)
        first = tuple(np.argwhere(bad)[0])
        text = f"in item {idx[0]}"
        if len(idx) > 1:
            listed = ", ".join(map(str, idx[:6])) + (", ..." if len(idx) > 6 else "")
            text = f"in items {listed} ({len(idx)} of {bad.size})"
            if stack is not None:
                text += f"; item {idx[0]} is"
    return text if stack is None else f"{text}:\n{stack[first]}"


def where_entry(shape, tail, flat):
    """'in the input' or 'in item ...' for entry ``flat`` (flat index) of an array of ``shape``."""
    bad = np.zeros(shape[:len(shape) - len(tail)], bool)
    bad[np.unravel_index(flat, shape)[:bad.ndim]] = True
    return where(bad)


def _from_objects(a, what, tail):
    """An object array of real numbers (int, float, Fraction, sympy, ...) as float64, or
    ValueError naming the first entry that is not one, and its item."""
    out = np.empty(a.shape)
    for n, x in enumerate(a.flat):
        problem = None
        if x is None or isinstance(x, (bool, np.bool_, str, bytes, list, tuple, dict, np.ndarray)):
            problem = "not a number"
        else:
            try:
                value = out.flat[n] = float(x)      # sympy.sqrt(2) and Fraction(1, 3) too
                if np.isinf(value) and not x == value:               # a longdouble 1e400
                    raise OverflowError
            except OverflowError:
                problem = "beyond the range of float64"
            except (TypeError, ValueError):
                problem = "not a real number"
        if problem:
            raise ValueError(f"expected {what} with real entries; got {shown(x)}, {problem}, "
                             f"{where_entry(a.shape, tail, n)}")
    return out


def as_array(x, what, tail, finite=True):
    """``x`` as float64 of shape ``(..., *tail)`` (no copy if it already is), or ValueError.

    Real numbers of any dtype or type are taken, rounded once to float64; bools, complex
    numbers, strings, masked entries and numbers beyond float64 are refused, naming the
    item. With ``finite`` (the default) NaN and infinity are refused too.
    """
    expected = (f"{what} (shape {tail}) or a stack of them (shape (..., {', '.join(map(str, tail))}))"
                if tail else f"{what} (a number or an array of them)")
    try:
        a = np.asarray(x)
    except (ValueError, TypeError):
        raise ValueError(f"expected {expected}; got {shown(x)}, not a rectangular array "
                         "of numbers") from None
    if a.dtype.kind not in "iufO":
        got = shown(x) if a.ndim == 0 else f"an array of dtype {a.dtype}"
        raise ValueError(f"expected {expected}, in real numbers; got {got}")
    if a.shape[a.ndim - len(tail):] != tail:
        got = shown(x) if a.ndim == 0 else f"shape {a.shape}"
        raise ValueError(f"expected {expected}; got {got}")
    if isinstance(x, np.ma.MaskedArray) and np.ma.getmaskarray(x).any():
        masked = np.ma.getmaskarray(x).any(axis=tuple(range(-len(tail), 0)))
        raise ValueError(f"expected {what} without masked entries; got a masked array with "
                         f"masked entries {where(masked)}")
    if a.dtype == object:
        a = _from_objects(a, what, tail)
    elif a.dtype.kind == "f" and a.dtype.itemsize > 8:          # longdouble: may not fit
        big = np.abs(a) > np.finfo(np.float64).max
        if big.any():
            raise ValueError(f"expected {what} with real entries; got {shown(a[big][0])}, beyond "
                             f"the range of float64, {where_entry(a.shape, tail, np.argmax(big))}")
    a = a.astype(np.float64, copy=False)
    if not finite:
        return a
    bad = ~np.isfinite(a).all(axis=tuple(range(-len(tail), 0)))
    if bad.any():
        raise ValueError(f"expected {what} with finite entries; got NaN or infinity "
                         f"{where(bad, a)}")
    return a


def real(x, what):
    """``x`` as a float if it is one finite real number (not a bool), else ValueError."""
    if isinstance(x, numbers.Real) and not isinstance(x, bool):
        try:
            value = float(x)
        except OverflowError:                     # 10**400
            value = np.inf
        if np.isfinite(value):
            return value
    raise ValueError(f"expected {what}; got {shown(x)}")


def check_tol(tol):
    """``tol`` as a float, if it is a finite number >= 0, else ValueError."""
    value = real(tol, "tol to be a number >= 0 and finite")
    if not value >= 0:
        raise ValueError(f"expected tol to be a number >= 0 and finite; got {shown(tol)}")
    return value


def check_flag(value, name):
    """``value`` as a bool if it is True or False (numpy's too), else ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"expected {name}=True or False; got {shown(value)}")


def entries(M):
    """The entries of a stack (..., 3, 3) as ``m[r][c]``, each of shape (...): a view."""
    return np.moveaxis(M, (-2, -1), (0, 1))


def defects(m):
    """``max |M Mᵀ - I|`` and ``det M`` from the entries ``m[r][c]`` (arrays of one shape).

    NaN or infinity in an entry makes the first NaN or infinite, so ``err <= tol`` fails;
    so does an overflow in M Mᵀ.
    """
    err = 0.0
    with np.errstate(invalid="ignore", over="ignore"):    # inf - inf: NaN, as it should be
        for r in range(3):
            for c in range(r, 3):
                dot = m[r][0] * m[c][0] + m[r][1] * m[c][1] + m[r][2] * m[c][2]
                err = np.maximum(err, np.abs(dot - (r == c)))
        det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
               - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
               + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    return err, det


SURE = 0.25
"""Up to this ``|M Mᵀ - I|`` the rounded ``det M`` cannot have the wrong sign: the eigenvalues
of M Mᵀ are then at least ``1 - 3 SURE`` (Gershgorin), so ``|det M| >= 0.125``, and the entries
are at most ``sqrt(1 + SURE)``, so rounding moves it by less than 1e-13."""


def scaled(x, axes=(-2, -1)):
    """``x`` divided by a power of 2 per item (over ``axes``), exactly, so that the item's
    largest entry lies in [0.5, 1), and those powers (kept as dimensions): nothing computed
    from it overflows or underflows."""
    e = np.frexp(np.abs(x).max(axis=axes, keepdims=True))[1]
    return np.ldexp(x, -e), e


def det_positive(M, err, det):
    """Whether ``det M > 0``, item by item, given `defects` ``err`` and ``det`` of M (..., 3, 3).

    Where ``err <= SURE`` the rounded ``det`` decides; elsewhere the sign of an LU factorization
    (``numpy.linalg.slogdet``) of M scaled by a power of 2: it neither overflows nor
    underflows, and is right unless M is within rounding of a singular matrix.
    """
    positive = np.asarray(det > 0)
    unsure = ~(err <= SURE) & np.isfinite(M).all(axis=(-2, -1))
    if unsure.any():
        positive[unsure] = np.linalg.slogdet(scaled(M[unsure])[0])[0] > 0
    return positive


def _det_text(M, err, det):
    """``det M`` of one matrix as text, 3 significant digits, even where it overflows."""
    if err <= SURE:
        return f"{det:.3g}"
    small, e = scaled(M)
    sign, log, e = *np.linalg.slogdet(small), e.item()
    with np.errstate(over="ignore", under="ignore"):
        value = np.ldexp(sign * np.exp(log), 3 * e)
    if value != 0 and np.isfinite(value) or sign == 0:
        return f"{value:.3g}"
    exponent, fraction = divmod((log + 3 * e * np.log(2)) / np.log(10), 1)   # beyond float64
    mantissa = float(f"{sign * 10 ** fraction:.3g}")
    if abs(mantissa) >= 10:                                          # 9.999 rounded up
        mantissa, exponent = mantissa / 10, exponent + 1
    return f"{mantissa:g}e{int(exponent):+d}"


def rotations(M, m, tol, orthogonal=True):
    """Which items of M (..., 3, 3), with entries ``m`` (`entries`, any layout of the same
    values), are rotations: orthogonal within ``tol`` (unless ``orthogonal=False``) and with
    det > 0. Also returns `defects` ``err`` and ``det``. The one test of what a rotation is:
    `as_rotation` uses it, and so does every function that checks rotations block by block."""
    err, det = defects(m)
    fine = (err <= tol) if orthogonal else np.isfinite(err)
    if not (fine & (det > 0) & (err <= SURE)).all():            # the rounded det is unsure
        fine = fine & det_positive(M, err, det)
    return fine, err, det


def as_rotation(M, tol, orthogonal=True):
    """``M`` as float64 (..., 3, 3), orthogonal within ``tol`` and with det > 0, or ValueError
    naming the first item that is not (`rotations`).

    With ``orthogonal=False`` only finite entries and det > 0 are required.
    """
    tol = check_tol(tol)
    M = as_array(M, "a 3×3 rotation matrix", (3, 3))
    fine, err, det = rotations(M, entries(M), tol, orthogonal)
    if fine.all():
        return M
    bad = ~(err <= tol)                           # NaN too: an overflow in M Mᵀ
    if orthogonal and bad.any():
        first = err[bad].flat[0]
        text = (digits(first, lambda x: x > tol) if np.isfinite(first)
                else "inf (M Mᵀ overflows)")
        raise ValueError(
            f"expected a rotation matrix (M Mᵀ = I within tol={tol:g}); got max |M Mᵀ - I| "
            f"= {text} {where(bad, M)}")
    bad = ~fine
    first = tuple(np.argwhere(bad)[0])
    text = _det_text(M[first], np.asarray(err)[first], np.asarray(det)[first])
    what = ", a reflection, not a rotation," if text.startswith("-") else ""
    raise ValueError(
        f"expected a rotation (det M {'= +1' if orthogonal else '> 0'}); got det M = "
        f"{text}{what} {where(bad, M)}")


def as_quaternion(q, tol):
    """``q`` (..., 4) with |q| = 1 within ``tol`` (and not 0), or ValueError; returned as float64
    divided by a power of 2 per item (exact; every use of q is blind to its scale), so that
    nothing computed from it overflows or underflows."""
    tol = check_tol(tol)
    q = as_array(q, "a quaternion (q_s, q_i, q_j, q_k)", (4,))
    small, e = scaled(q, -1)
    with np.errstate(over="ignore"):                  # a norm beyond float64 is inf
        norm = np.ldexp(np.linalg.norm(small, axis=-1), e[..., 0])
    bad = ~(np.abs(norm - 1) <= tol) | (norm == 0)
    if bad.any():
        first = norm[bad].flat[0]
        raise ValueError(
            f"expected a unit quaternion (|q| = 1 within tol={tol:g}); got |q| = "
            f"{digits(first, lambda x: abs(x - 1) > tol or x == 0, 6)} {where(bad, q)}")
    return small


def check_pivot(pivot):
    if isinstance(pivot, bool) or not isinstance(pivot, (int, np.integer)) or not 0 <= pivot <= 3:
        raise ValueError(f"expected pivot=None or 0, 1, 2, 3 (for {', '.join(COMPONENTS)}); "
                         f"got {shown(pivot)}")
    return int(pivot)


def unit(v):
    """``v / |v|`` and ``|v|`` over the last axis, safe from overflow and underflow; 0 stays 0."""
    scale = np.abs(v).max(axis=-1, keepdims=True)
    u = v / np.where(scale > 0, scale, 1)
    length = np.linalg.norm(u, axis=-1, keepdims=True)
    with np.errstate(over="ignore"):                  # a length beyond float64 is inf
        return u / np.where(length > 0, length, 1), (scale * length)[..., 0]


def stack(nested):
    """Nested r×c tuples of arrays of shape (...) -> one array (..., r, c)."""
    return np.moveaxis(np.array(nested), (0, 1), (-2, -1))
