"""The library audit: other libraries' matrix-to-quaternion conversions in quatlib's convention,
where they fail, and how far they are from 40-digit references.

`conversions` gives one adapter per library and method: ``f(M)`` takes one rotation matrix
(3, 3) and returns the quaternion ``(q_s, q_i, q_j, q_k)``, scalar first, of the rotation
that `quatlib.to_matrix` maps back to M, if the library gets it right. Each library has its
own order (scalar first or last), sense (active, ``v' = M v``, or passive, ``v' = Mᵀ v``) and
product (Hamilton's ``ij = k`` or JPL's ``ij = -k``); each adapter says in one line which
are its library's, and converts. The adapters only reorder; they never repair an answer,
so a library's failure shows as it is. `scipy_from_matrix` also takes a stack (..., 3, 3).

What is measured, and how:

- `outcome` says what one conversion does with one matrix ("ok", "raises ZeroDivisionError",
  "zero quaternion", "wrong rotation", ...): R(q) (E-39) against M, so a sign is never a
  failure; `failures` lists where each one fails, e.g. on the 24 cube rotations.
- `errors` measures a conversion against references known to `DIGITS` digits (mpmath, which
  ships with sympy; they are made in `course.references`, whose functions are imported here):
  a reference is a unit quaternion (`exact_quaternions`, `exact_near_half_turns`), the input
  is its rotation matrix rounded once to float64 (`rounded_matrices`), and the error is
  ``|q - q_exact|`` up to sign (q and -q are the same rotation), the largest of the four
  components, in units of machine epsilon; infinity where the conversion gave no answer.
  `error_table` shows them as text, for notebooks 04 and 07 alike.
- `time_per_call` times a conversion, `timing_table` shows the times.

The libraries are imported inside the adapters, when called: ``import course.audit`` imports
none of them.

Examples
--------
>>> f = conversions()["scipy Rotation.from_matrix"]
>>> f(np.diag([1.0, -1.0, -1.0]))                # a half-turn about x: q = (0, 1, 0, 0)
array([0., 1., 0., 0.])
>>> outcome(f, np.eye(3)), outcome(lambda M: [0.0, 0.0, 0.0, 0.0], np.eye(3))
('ok', 'zero quaternion')
>>> q_exact = exact_quaternions([1, 1, 1, 1])     # (1, 1, 1, 1) / 2, to 40 digits
>>> M = rounded_matrices(q_exact)
>>> M
array([[0., 0., 1.],
       [1., 0., 0.],
       [0., 1., 0.]])
>>> print(errors(f, M, q_exact))
0.0
"""

import importlib.metadata
import timeit
import warnings

import mpmath
import numpy as np

from quatlib.cube import KINDS, cube_kinds
from quatlib.extraction import from_matrix
from quatlib.relations import rotation_entries
from quatlib.validation import as_rotation, stack

from .references import DIGITS, exact, exact_near_half_turns, exact_quaternions, rounded_matrices

EPS = np.finfo(np.float64).eps
"""Machine epsilon of float64, 2⁻⁵², the unit of every error here."""

ATOL = 16 * EPS
"""How far ``|q|`` may be from 1, and R(q) from M (largest entry), for an answer to count as
right: a few eps, the rounding of E-39 itself."""

# --- the adapters, one per library and method ------------------------------------------
# Each returns what its library computes, as a float (or complex) array of shape (4,) in
# quatlib's order when the library returns four numbers; anything else is passed on as it is.

def _states(convention):
    """Mark an adapter with its library's convention, in one line (`conventions` lists them)."""
    def mark(f):
        f.convention = convention
        return f
    return mark


def _floats(M):
    """M as a fresh, C-contiguous float64 (3, 3) array: what every library accepts."""
    return np.array(M, dtype=np.float64)


@_states("scalar first, active, Hamilton: quatlib's own")
def quatlib_e23(M):
    """quatlib ``from_matrix``, algorithm E.2.3: scalar first, active, Hamilton (the reference)."""
    return from_matrix(M)


@_states("scalar first, active, Hamilton: quatlib's own")
def quatlib_always_q_s(M):
    """quatlib ``from_matrix(M, pivot=0)``, always dividing by q_s: scalar first, active, Hamilton."""
    return from_matrix(M, pivot=0)


@_states("scalar last (x, y, z, w), active, Hamilton: rolled to scalar first")
def scipy_from_matrix(M, *, canonical=False, assume_valid=False):
    """scipy ``Rotation.from_matrix``: scalar last ``(x, y, z, w)``, active, Hamilton; rolled.

    Takes one matrix (3, 3) or a stack (..., 3, 3) and returns (4,) or (..., 4). scipy pivots
    like E.2.3 but breaks ties towards the vector part (it tries q_i, q_j, q_k, then q_s);
    ``canonical=True`` asks it for the sign with ``q_s >= 0`` instead. ``assume_valid=True``
    is scipy's own option (scipy 1.16 and later): it skips scipy's orthogonalization.
    """
    from scipy.spatial.transform import Rotation
    options = {"assume_valid": True} if assume_valid else {}
    rotation = Rotation.from_matrix(np.array(M, dtype=np.float64), **options)
    return np.roll(rotation.as_quat(canonical=canonical), 1, axis=-1)


@_states("scalar first (a, b, c, d), active, Hamilton; symbolic, evaluated")
def sympy_from_rotation_matrix(M):
    """sympy ``Quaternion.from_rotation_matrix``: ``(a, b, c, d)`` scalar first, active
    (``to_rotation_matrix`` maps v to M v), Hamilton; evaluated to complex numbers, which
    stay complex where a square root is of a negative number."""
    import sympy as sp
    q = sp.Quaternion.from_rotation_matrix(sp.Matrix(_floats(M)))
    q = np.array([complex(x) for x in (q.a, q.b, q.c, q.d)])
    return q if (q.imag != 0).any() else q.real


@_states("scalar first (w, x, y, z), active on column vectors, Hamilton")
def transforms3d_mat2quat(M):
    """transforms3d ``quaternions.mat2quat``: ``(w, x, y, z)`` scalar first, active on column
    vectors, Hamilton."""
    from transforms3d.quaternions import mat2quat
    return mat2quat(_floats(M))


@_states("scalar first (w, x, y, z), active, Hamilton")
def pytransform3d_quaternion_from_matrix(M):
    """pytransform3d ``rotations.quaternion_from_matrix``: ``(w, x, y, z)`` scalar first,
    active, Hamilton."""
    from pytransform3d.rotations import quaternion_from_matrix
    return quaternion_from_matrix(_floats(M))


@_states("a quaternion dtype, as floats (w, x, y, z), active, Hamilton")
def numpy_quaternion_from_rotation_matrix(M, nonorthogonal=True):
    """numpy-quaternion ``from_rotation_matrix``: a quaternion dtype whose float array is
    ``(w, x, y, z)``, scalar first; active (``q v q̄ = M v``), Hamilton."""
    import quaternion
    q = quaternion.from_rotation_matrix(_floats(M), nonorthogonal=nonorthogonal)
    return quaternion.as_float_array(q)


@_states("a quaternion dtype, as floats (w, x, y, z), active, Hamilton")
def numpy_quaternion_markley(M):
    """numpy-quaternion ``from_rotation_matrix(M, nonorthogonal=False)`` (Markley 2008):
    the same convention."""
    return numpy_quaternion_from_rotation_matrix(M, nonorthogonal=False)


@_states("scalar first (w, x, y, z), active, Hamilton")
def pyquaternion_from_matrix(M):
    """pyquaternion ``Quaternion(matrix=M)``: ``.q`` is ``(w, x, y, z)``, scalar first, active
    (``rotate(v)`` is ``q v q*``), Hamilton."""
    from pyquaternion import Quaternion
    return np.array(Quaternion(matrix=_floats(M)).q)


@_states("scalar first (s, x, y, z) by default, active, Hamilton")
def spatialmath_r2q(M):
    """spatialmath-python ``base.r2q`` (Cayley's method, after Sarabandi and Thomas 2019):
    ``order="sxyz"``, scalar first, the default; active, Hamilton."""
    from spatialmath.base import r2q
    return r2q(_floats(M))


def ahrs_to_quaternion(M, method, **options):
    """ahrs ``DCM(M).to_quaternion(method=...)``: ``(w, x, y, z)`` scalar first, active
    (``DCM.from_quaternion`` gives quatlib's E-39), Hamilton; each method converts its
    source's own convention inside. DCM refuses an array that is not contiguous (ValueError):
    the adapter hands it a fresh copy."""
    from ahrs import DCM
    return np.asarray(DCM(_floats(M)).to_quaternion(method=method, **options))


AHRS_METHODS = {
    "shepperd": {}, "hughes": {}, "chiaverini": {}, "sarabandi": {},
    "itzhack version=1": {"version": 1}, "itzhack version=2": {"version": 2},
    "itzhack version=3": {"version": 3},
}
"""Every method ``ahrs.DCM.to_quaternion`` offers (ahrs 0.4), with each of Bar-Itzhack's three
versions: name -> keyword options. The default is shepperd; itzhack's default is version 3."""


AHRS_SOURCES = {
    "shepperd": "after Shepperd (1978)",
    "hughes": "after Hughes (1986), whose convention is passive: ahrs negates ε",
    "chiaverini": "after Chiaverini and Siciliano (1999)",
    "sarabandi": "after Sarabandi and Thomas (2019)",
    "itzhack": "after Bar-Itzhack (2000), scalar last and the inverse: ahrs reorders, conjugates",
}
"""The source ahrs cites for each method, and what ahrs converts from it."""


def _ahrs(method, options):
    """The adapter of one ahrs method, e.g. ``_ahrs("itzhack version=1", {"version": 1})``."""
    name = method.split()[0]

    def f(M):
        return ahrs_to_quaternion(M, name, **options)

    keywords = "".join(f", {k}={v!r}" for k, v in options.items())
    f.__name__ = f"ahrs_{name}"
    f.__doc__ = f"ahrs ``DCM(M).to_quaternion({name!r}{keywords})``: see `ahrs_to_quaternion`."
    f.convention = "scalar first (w, x, y, z), active, Hamilton; " + AHRS_SOURCES[name]
    return f


def conversions():
    """Every conversion audited, ``{name: f}``: the name says library and method.

    ``f(M)`` takes one rotation matrix (3, 3) and returns ``(q_s, q_i, q_j, q_k)``, scalar
    first, active, Hamilton (quatlib's convention), whatever the library's own.

    Examples
    --------
    >>> for name in conversions():
    ...     print(name)
    quatlib from_matrix (E.2.3)
    quatlib from_matrix pivot=0
    scipy Rotation.from_matrix
    sympy Quaternion.from_rotation_matrix
    transforms3d mat2quat
    pytransform3d quaternion_from_matrix
    numpy-quaternion from_rotation_matrix
    numpy-quaternion from_rotation_matrix nonorthogonal=False
    pyquaternion Quaternion(matrix=M)
    spatialmath-python r2q
    ahrs DCM.to_quaternion shepperd
    ahrs DCM.to_quaternion hughes
    ahrs DCM.to_quaternion chiaverini
    ahrs DCM.to_quaternion sarabandi
    ahrs DCM.to_quaternion itzhack version=1
    ahrs DCM.to_quaternion itzhack version=2
    ahrs DCM.to_quaternion itzhack version=3
    """
    table = {
        "quatlib from_matrix (E.2.3)": quatlib_e23,
        "quatlib from_matrix pivot=0": quatlib_always_q_s,
        "scipy Rotation.from_matrix": scipy_from_matrix,
        "sympy Quaternion.from_rotation_matrix": sympy_from_rotation_matrix,
        "transforms3d mat2quat": transforms3d_mat2quat,
        "pytransform3d quaternion_from_matrix": pytransform3d_quaternion_from_matrix,
        "numpy-quaternion from_rotation_matrix": numpy_quaternion_from_rotation_matrix,
        "numpy-quaternion from_rotation_matrix nonorthogonal=False": numpy_quaternion_markley,
        "pyquaternion Quaternion(matrix=M)": pyquaternion_from_matrix,
        "spatialmath-python r2q": spatialmath_r2q,
    }
    for method, options in AHRS_METHODS.items():
        table[f"ahrs DCM.to_quaternion {method}"] = _ahrs(method, options)
    return table


def conventions(convs=None):
    """``{name: its library's convention, in one line}``, each converted to quatlib's by the
    adapter."""
    convs = conversions() if convs is None else convs
    return {name: getattr(f, "convention", "not stated") for name, f in convs.items()}


DISTRIBUTIONS = ("sympy", "transforms3d", "pytransform3d", "numpy-quaternion", "pyquaternion",
                 "spatialmath-python", "ahrs")
"""Packages audited, each pinned to one version for every Python (environment.txt)."""

PER_PYTHON = ("numpy", "scipy")
"""Packages audited (scipy) or underneath all of them (numpy), pinned per Python version."""


def versions(distributions=DISTRIBUTIONS):
    """``{distribution: version}`` of the installed packages (importlib.metadata; imports none).

    Examples
    --------
    >>> import numpy
    >>> versions(["numpy"]) == {"numpy": numpy.__version__}
    True
    """
    return {name: importlib.metadata.version(name) for name in distributions}


# --- what a conversion does with one matrix ------------------------------------------------

def _call(f, M):
    """``(q, error)``: f's answer to M as an array, or the exception it raised. NumPy's
    warnings (0/0, sqrt of a negative) are silenced: the answer shows what they did."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            return np.asarray(f(M)), None
        except Exception as error:                      # what the library raises, shown
            return None, error


def _judge(q, M, atol):
    """What answer q is for M: 'ok' or how it fails."""
    if q.shape != (4,):
        return f"returns shape {q.shape}, not 4 numbers"
    if q.dtype.kind == "c":
        if (q.imag != 0).any():
            return "complex"
        q = q.real
    if q.dtype.kind not in "iuf":
        return f"returns dtype {q.dtype}"
    q = q.astype(np.float64)
    if np.isnan(q).any():
        return "NaN"
    if not np.isfinite(q).all():
        return "infinite"
    norm = np.sqrt(np.sum(q * q))
    if norm == 0:
        return "zero quaternion"
    if abs(norm - 1) > atol:
        return f"not unit (|q| = {norm:.3g})"
    if np.abs(stack(rotation_entries(*q)) - M).max() > atol:       # R(q) of E-39, no rescaling
        return "wrong rotation"
    return "ok"


def outcome(f, M, *, atol=ATOL):
    """What conversion f does with rotation matrix M: "ok", or how it fails.

    It fails when it raises ("raises ZeroDivisionError"), returns something that is not
    four real numbers, a NaN or infinite component ("NaN"), the zero quaternion, a
    quaternion with ``| |q| - 1 | > atol`` ("not unit (|q| = ...)"), or a unit q whose
    R(q) (E-39) differs from M by more than ``atol`` in some entry ("wrong rotation").
    q and -q are the same rotation: a sign is never a failure.

    Examples
    --------
    >>> M = np.diag([1.0, -1.0, -1.0])
    >>> outcome(lambda M: [0, -1, 0, 0], M), outcome(lambda M: [0, 0, 1, 0], M)
    ('ok', 'wrong rotation')
    >>> outcome(lambda M: [0, 0, 0, 0], M), outcome(lambda M: 1 / 0, M)
    ('zero quaternion', 'raises ZeroDivisionError')
    """
    M = as_rotation(M, 1e-6)
    if M.shape != (3, 3):
        raise ValueError(f"expected one 3×3 rotation matrix; got shape {M.shape}")
    q, error = _call(f, M)
    if error is not None:
        return f"raises {type(error).__name__}"
    return _judge(q, M, atol)


def outcomes(Ms, convs=None, *, atol=ATOL):
    """``{name: [outcome of each matrix]}`` for every conversion (default: all `conversions`).

    Parameters
    ----------
    Ms : array_like, shape (n, 3, 3)
        Rotation matrices, e.g. ``quatlib.cube_rotations()``.
    convs : dict, optional
        ``{name: f}``, as from `conversions`.
    atol : float
        See `outcome`.
    """
    Ms = as_rotation(Ms, 1e-6).reshape(-1, 3, 3)
    convs = conversions() if convs is None else convs
    return {name: [outcome(f, M, atol=atol) for M in Ms] for name, f in convs.items()}


def failures(Ms, convs=None, *, atol=ATOL):
    """``{name: [indices of the matrices it fails on]}``; an empty list: no failure.

    A conversion fails on M when it raises, returns a non-finite or non-unit result, or a
    q with R(q) ≠ M beyond ``atol`` (see `outcome`). A sign is never a failure.

    Examples
    --------
    >>> quarter_turn = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]       # about z
    >>> failures([np.eye(3), quarter_turn], {"identity": lambda M: [1, 0, 0, 0]})
    {'identity': [1]}
    """
    return {name: [n for n, result in enumerate(results) if result != "ok"]
            for name, results in outcomes(Ms, convs, atol=atol).items()}


# --- formatting for the audit notebook ------------------------------------------------------

SYMBOLS = {"ok": "·", "wrong rotation": "R≠M", "zero quaternion": "0", "NaN": "NaN",
           "complex": "i", "infinite": "inf"}
"""Short table entries for the common outcomes; others are shown by `symbol`."""


def symbol(result):
    """A table entry of at most 5 characters for an outcome: '·' for ok, 'R≠M', '0', ...

    Examples
    --------
    >>> symbol("ok"), symbol("raises ZeroDivisionError"), symbol("not unit (|q| = 0.5)")
    ('·', '÷0', '|q|')
    """
    if result in SYMBOLS:
        return SYMBOLS[result]
    if result.startswith("raises"):
        return "÷0" if result.endswith(("ZeroDivisionError", "SingularityError")) else "err"
    if result.startswith("not unit"):
        return "|q|"
    return "?"


def outcome_table(results, names):
    """The outcomes as text: one row per matrix (number and name), one column per conversion.

    Columns are lettered (a, b, ...) and named in a key above the table; each entry is
    `symbol` of the outcome, and a second key says what each symbol means.

    Parameters
    ----------
    results : dict
        ``{conversion name: [outcome of each matrix]}``, as from `outcomes`.
    names : sequence of str
        The matrices' names, e.g. ``quatlib.cube_names()``.
    """
    letters = "abcdefghijklmnopqrstuvwxyz"
    if len(results) > len(letters):
        raise ValueError(f"expected at most {len(letters)} conversions; got {len(results)}")
    width = max(map(len, names)) + 4
    lines = [f"{letter}  {name}" for letter, name in zip(letters, results)]
    seen = sorted({r for column in results.values() for r in column},
                  key=lambda r: (r != "ok", r))
    lines += ["", "   ".join(f"{symbol(r)} {r}" for r in seen), ""]
    lines.append(" " * width + "".join(f"{letter:>5}" for letter in letters[:len(results)]))
    for n, name in enumerate(names):
        lines.append(f"{n:2d} {name:<{width - 3}}"
                     + "".join(f"{symbol(column[n]):>5}" for column in results.values()))
    return "\n".join(lines)


def _kinds(indices):
    """What the cube rotations ``indices`` are, by kind: '1 identity and 2 quarter-turns' for 0, 1, 2."""
    kinds = [cube_kinds()[n] for n in indices]
    parts = [f"{kinds.count(kind)} {kind}{'s' if kinds.count(kind) > 1 else ''}"
             for kind in KINDS if kind in kinds]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def _ranges(indices):
    """'1, 2, 10–13' for 1, 2, 10, 11, 12, 13: runs of three or more joined by a dash."""
    runs, out = [], []
    for n in indices:
        if runs and n == runs[-1][-1] + 1:
            runs[-1].append(n)
        else:
            runs.append([n])
    for run in runs:
        out += [f"{run[0]}–{run[-1]}"] if len(run) >= 3 else [str(n) for n in run]
    return ", ".join(out)


def summary(results):
    """One line per conversion: where it fails on the 24 (numbers and kinds) and how.

    Parameters
    ----------
    results : dict
        ``{conversion name: [outcome of each of the 24 cube rotations]}``, as from `outcomes`.
    """
    width = max(map(len, results))
    lines = []
    for name, column in results.items():
        failed = [n for n, r in enumerate(column) if r != "ok"]
        if not failed:
            lines.append(f"{name:<{width}}  no failure")
            continue
        how = sorted({column[n] for n in failed})
        lines.append(f"{name:<{width}}  fails on {len(failed)}: {_ranges(failed)} "
                     f"({_kinds(failed)}): {', '.join(how)}")
    return "\n".join(lines)


# --- accuracy and speed ----------------------------------------------------------------------

def round_trip(f, Ms):
    """``max |R(q) − M|`` over the matrices, in eps, for conversion f (infinity if any fails to
    give four finite real numbers): a wrong convention (scalar last, passive) gives about
    10^15, a right one a few eps, on rotations far from any singularity.

    Examples
    --------
    >>> import quatlib as ql
    >>> Ms = ql.to_matrix(ql.from_axis_angle([[1, 2, 3], [-1, 0, 2]], [0.5, 2.0]))
    >>> print(round_trip(quatlib_e23, Ms) < 4, round_trip(lambda M: quatlib_e23(M.T), Ms) > 1e14)
    True True
    """
    worst = 0.0
    for M in np.asarray(Ms, dtype=np.float64).reshape(-1, 3, 3):
        q, error = _call(f, M)
        if error is not None or q.shape != (4,) or not np.isfinite(q).all() or (
                q.dtype.kind == "c" and (q.imag != 0).any()):
            return np.inf
        worst = max(worst, np.abs(stack(rotation_entries(*q.real)) - M).max() / EPS)
    return worst


def _answers(f, M, stacks):
    """f's answers to the matrices M (n, 3, 3), complex (n, 4); NaN where it gave none (it
    raised, or did not return four numbers). ``stacks``: f takes the whole stack at once."""
    answers = np.full((len(M), 4), np.nan, dtype=np.complex128)
    if stacks:
        q, error = _call(f, M)
        if error is None and q.shape == answers.shape and q.dtype.kind in "iufc":
            answers[:] = q
            return answers
    for n, m in enumerate(M):                             # one at a time
        q, error = _call(f, m)
        if error is None and q.shape == (4,) and q.dtype.kind in "iufc":
            answers[n] = q
    return answers


def errors(f, M, q_exact, *, stacks=False):
    """Error of conversion f on each matrix, in eps against its 40-digit reference, up to sign.

    The error of an answer q is ``max_c |q_c - q_exact_c|`` for the nearer of ``±q``, computed
    to `DIGITS` digits, in units of `EPS`. Infinity where f gave no answer: it raised, or
    returned something other than four finite real numbers (complex, NaN, infinite). A wrong
    or non-unit answer is measured as it is (the zero quaternion is off by about 1, some
    10^15 eps).

    Parameters
    ----------
    f : callable
        A conversion: ``f(M)`` of one matrix (3, 3) is ``(q_s, q_i, q_j, q_k)``, as from
        `conversions`.
    M : array_like, shape (..., 3, 3)
        The matrices, as from `rounded_matrices`.
    q_exact : ndarray of mpmath numbers, shape (..., 4)
        Their exact quaternions, as from `exact_quaternions` or `exact_near_half_turns`.
    stacks : bool
        f also takes the whole stack at once, (n, 3, 3) to (n, 4), as `quatlib.from_matrix`
        and `scipy_from_matrix` do: it is called once (one matrix at a time only if that
        raises). Else f is called on one matrix at a time.

    Returns
    -------
    errors : ndarray of float, shape (...)

    Examples
    --------
    >>> q_exact = exact_quaternions([[1, 0, 0, 0], [0, 1, 0, 0]])  # the identity, a half-turn
    >>> errors(quatlib_always_q_s, rounded_matrices(q_exact), q_exact)
    array([ 0., inf])
    """
    M = np.asarray(M, dtype=np.float64)
    shape = M.shape[:-2]
    M = M.reshape(-1, 3, 3)
    q_exact = np.broadcast_to(np.asarray(q_exact, dtype=object), shape + (4,)).reshape(-1, 4)
    q = _answers(f, M, stacks)
    answered = (np.isfinite(q) & (q.imag == 0)).all(axis=-1)
    result = np.full(len(M), np.inf)
    if answered.any():
        with mpmath.workdps(DIGITS):
            q, reference = exact(q.real[answered]), q_exact[answered]
            nearer = np.minimum(np.abs(q - reference).max(axis=-1),
                                np.abs(q + reference).max(axis=-1))
            result[answered] = np.asarray(nearer).astype(np.float64) / EPS
    return result.reshape(shape)


FEW = 8
"""An error of at most this many eps is rounding, shown as ``≤8`` in `error_table`: below it,
the digits depend on the LAPACK build under numpy (eigenvector methods), not on the method."""


def error_table(deltas, errs, *, label="δ", rounding=FEW):
    """The largest error at each δ, one row per conversion, one column per δ: text.

    Each entry is the largest error of the rotations at that δ: ``≤8`` for at most
    ``rounding`` eps (whose last digits may differ between numpy versions), else the error to
    one significant digit; ``k✗`` where k of them got no answer (infinity). A last line says so.

    Parameters
    ----------
    deltas : array_like, shape (n,)
        The column headings (δ, or whatever ``label`` names).
    errs : dict
        ``{name: errors of shape (n, rotations)}`` in eps, as from `errors`.
    label : str
        What the columns are.
    rounding : float
        Errors up to this many eps are shown as ``≤rounding``.

    Examples
    --------
    >>> print(error_table([1e-3, 1e-9], {"a": np.array([[0.5, 3.0], [1e5, np.inf]])}))
      δ =  1e-03  1e-09
    a       ≤8     1✗
    <BLANKLINE>
    largest of the 2 errors in each column, in eps; ≤8: at most 8 eps; k✗: k got no answer
    """
    deltas = np.asarray(deltas, dtype=float)
    width = max(map(len, errs))
    lines = [f"{label + ' =':>{width}}" + "".join(f"{d:>7.0e}" for d in deltas)]
    for name, e in errs.items():
        e = np.asarray(e, dtype=float).reshape(len(deltas), -1)
        cells = [f"{np.isinf(row).sum()}✗" if np.isinf(row).any()
                 else f"≤{rounding:g}" if row.max() <= rounding else f"{row.max():.1g}"
                 for row in e]
        lines.append(f"{name:<{width}}" + "".join(f"{cell:>7}" for cell in cells))
    lines += ["", f"largest of the {e.shape[1]} errors in each column, in eps; "
                  f"≤{rounding:g}: at most {rounding:g} eps; k✗: k got no answer"]
    return "\n".join(lines)


def timing_table(times):
    """``{name: seconds per call}`` as text, in microseconds, with each time over the fastest's.

    Examples
    --------
    >>> print(timing_table({"a": 2e-6, "b": 5e-5}))
    a   2.0 µs     1×
    b  50.0 µs    25×
    """
    width = max(map(len, times))
    fastest = min(times.values())
    return "\n".join(f"{name:<{width}} {t * 1e6:5.1f} µs {t / fastest:5.0f}×"
                     for name, t in times.items())


def time_per_call(f, M, *, number=20, repeat=5):
    """Seconds per call of f on each matrix of M in turn: the best of ``repeat`` runs of
    ``number`` passes (timeit's advice: the minimum is the least disturbed).

    Parameters
    ----------
    f : callable
        One conversion, as from `conversions`.
    M : ndarray, shape (n, 3, 3)
        The matrices, called one at a time (each adapter takes one).
    """
    M = [np.array(m, dtype=np.float64) for m in np.asarray(M).reshape(-1, 3, 3)]

    def run():
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for m in M:
                try:
                    f(m)
                except Exception:                         # a failure costs its time too
                    pass

    return min(timeit.repeat(run, number=number, repeat=repeat)) / (number * len(M))
