"""Whatever a hostile user passes, every public function returns a result that an independent
check confirms, or raises ValueError (SingularityError where documented) whose message names
the argument and the item of the stack: never another exception, a warning, or a changed input.

How it is built:

- Each argument is drawn as an `Arg`: the value passed, and either what it stands for
  (``clean``, the float64 array quatlib should read it as, or an option's meaning) or the
  patterns its error message must contain (``bad``: the argument's name, and the item).
  The strategies (`matrices`, `quaternions`, ... and `dressed`, which gives a clean array
  some dtype, layout, container or subclass, or spoils one entry of one item) know by
  construction which is which.
- `TABLE` holds one `Entry` per function and option: how to call it, a strategy per argument,
  ``problems`` (what in the good arguments must or may be refused: found by exact arithmetic
  or numpy, never by quatlib), and ``confirm`` (the independent check of a result).
- `test_every_input_gets_a_confirmed_result_or_a_clear_error` runs every entry with warnings
  turned into errors, and checks that the inputs come back unchanged.

Adding a function is adding one `Entry` to `TABLE` (see "Adding a function" at its end).
The examples per entry scale with the hypothesis profile: ``QUATLIB_HYPOTHESIS=thorough``
(tests/conftest.py) runs 20 times as many.
"""

import math
import re
import warnings
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable

import matplotlib.pyplot as plt
import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import quatlib as ql
from course import demo, pictures, plots
from conftest import CUBE, EPS, NAMES, axis_angle_from_name, raises

ABSENT = object()
"""An option left out of the call."""


@dataclass
class Arg:
    """One argument: what is passed, and what it stands for, or why it must be refused."""

    value: object
    clean: object = None      # float64 ndarray (an array argument) or the option's meaning
    bad: tuple = ()           # regular expressions its error message must all contain
    lead: tuple = ()          # the leading (stack) shape of an array argument


def good(*args):
    return all(not a.bad for a in args)


@dataclass(frozen=True)
class Problem:
    """An acceptable error: its type, and patterns its message contains (all of them)."""

    patterns: tuple
    error: type = ValueError
    items: tuple = None       # SingularityError: (items it must list, items it may list)

    def matches(self, exc):
        if not (isinstance(exc, self.error) and all(re.search(p, str(exc)) for p in self.patterns)):
            return False
        if self.items is None:
            return True
        required, allowed = self.items
        return set(required) <= set(exc.items) <= set(allowed)


@dataclass
class Verdict:
    """``must``: problems one of which has to be raised; ``may``: ones that may be (rounding
    decides); with neither, the call must return a result that ``confirm`` accepts."""

    must: list
    may: list

    def __add__(self, other):
        return Verdict(self.must + other.must, self.may + other.may)


FINE = Verdict([], [])


def item(lead, flat):
    """The pattern that names item ``flat`` (C order) of a stack of leading shape ``lead``."""
    if lead == ():
        return "in the input"
    index = [int(i) for i in np.unravel_index(flat, lead)]
    text = str(index[0]) if len(lead) == 1 else f"({', '.join(map(str, index))})"
    return rf"\bitems? {re.escape(text)}(?!\d)"


def per_item(lead, verdicts, *patterns, error=ValueError):
    """A Verdict from ``verdicts``, one of "ok", "bad", "either" per item (C order): the first
    certain "bad" item must be named, or an "either" item before it."""
    bad = [n for n, v in enumerate(verdicts) if v == "bad"]
    either = [n for n, v in enumerate(verdicts) if v == "either"]
    named = lambda n: Problem(patterns + (item(lead, n),), error)
    if bad:
        return Verdict([named(n) for n in either if n < bad[0]] + [named(bad[0])], [])
    return Verdict([], [named(n) for n in either])


# --- independent arithmetic: exact (fractions) or numpy, never quatlib ----------------------

def exact(M):
    """The entries of one matrix (3, 3) as fractions: every float is one, exactly."""
    return [[Fraction(float(x)) for x in row] for row in M]


def exact_orthogonality(M):
    """max |M Mᵀ - I| of one matrix, exactly, and how far rounding may move it (in computing
    M Mᵀ): 8 eps times the largest row's square norm, or 1."""
    F = exact(M)
    MMt = [[sum(F[r][k] * F[c][k] for k in range(3)) for c in range(3)] for r in range(3)]
    err = max(abs(MMt[r][c] - (r == c)) for r in range(3) for c in range(3))
    return err, 8 * Fraction(EPS) * max(1, *(MMt[r][r] for r in range(3)))


def exact_det(M):
    (a, b, c), (d, e, f), (g, h, i) = exact(M)
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def power_of_2_scaled(A):
    """A / 2^k, exactly, with its largest entry in [0.5, 1) (A itself if it is all 0)."""
    top = np.abs(A).max()
    return A if top == 0 else np.ldexp(A, -math.frexp(top)[1])


def singular_values(M):
    return np.linalg.svd(power_of_2_scaled(M), compute_uv=False)


def k_matrix(M):
    """K = 4 q qᵀ written from E-42 (diagonal, by the trace) and E-43 (M - Mᵀ and M + Mᵀ)."""
    t = np.trace(M)
    A, S = M - M.T, M + M.T
    return np.array([
        [1 + t, A[2, 1], A[0, 2], A[1, 0]],
        [A[2, 1], 1 + 2 * M[0, 0] - t, S[0, 1], S[0, 2]],
        [A[0, 2], S[0, 1], 1 + 2 * M[1, 1] - t, S[1, 2]],
        [A[1, 0], S[0, 2], S[1, 2], 1 + 2 * M[2, 2] - t]])


def rounding(M):
    """The rounding error of a sum of entries of M, generously: 16 eps times its size."""
    return 16 * EPS * max(1.0, float(np.abs(M).max()))


def matrix_of(q):
    """R(q) by scipy (scalar first), from q scaled by a power of 2 first: no overflow."""
    q = power_of_2_scaled(np.asarray(q, float))
    return Rotation.from_quat(q, scalar_first=True).as_matrix()


def items_of(clean, tail):
    return clean.reshape((-1,) + tail)


# --- what is refused in good arguments --------------------------------------------------------

def rotation_problems(M, tol, orthogonal=True):
    """M Mᵀ = I within tol (exactly, give or take rounding) and det M > 0 (exactly, unless M is
    within rounding of singular), item by item."""
    if not good(M, tol):
        return FINE
    orth, det = [], []
    for A in items_of(M.clean, (3, 3)):
        if orthogonal:
            err, size = exact_orthogonality(A)
            tol_ = Fraction(tol.clean)
            orth.append("bad" if err > tol_ + size else "ok" if err < tol_ - size else "either")
        s = singular_values(A)
        sign = exact_det(A)
        det.append("either" if s[2] <= 64 * EPS * s[0] else "ok" if sign > 0 else "bad")
    return (per_item(M.lead, orth, r"M Mᵀ = I within tol") if orthogonal else FINE) + \
        per_item(M.lead, det, r"det M")


def forced_pivot_problems(M, p):
    """A forced pivot whose E-42 term is not positive: SingularityError listing those items."""
    if not good(M, p) or p.clean is None:
        return FINE
    terms = [k_matrix(A)[p.clean, p.clean] for A in items_of(M.clean, (3, 3))]
    sizes = [rounding(A) for A in items_of(M.clean, (3, 3))]
    bad = [n for n, (t, s) in enumerate(zip(terms, sizes)) if t < -s]
    either = [n for n, (t, s) in enumerate(zip(terms, sizes)) if -s <= t <= s]
    index = lambda n: n if len(M.lead) <= 1 else tuple(int(i) for i in np.unravel_index(n, M.lead))
    if not bad and not either:
        return FINE
    allowed = [index(n) for n in bad + either]
    if M.lead == ():
        allowed = [()]
    problem = Problem((rf"pivot={p.clean} forces",), ql.SingularityError,
                      ([index(n) for n in bad] if M.lead else ([()] if bad else []), allowed))
    return Verdict([problem], []) if bad else Verdict([], [problem])


def quaternion_problems(q, tol):
    """| |q| - 1 | <= tol (give or take rounding), and q not 0, item by item."""
    if not good(q, tol):
        return FINE
    verdicts = []
    for v in items_of(q.clean, (4,)):
        top = np.abs(v).max()
        norm = 0.0 if top == 0 else (math.sqrt(math.fsum(power_of_2_scaled(v) ** 2))
                                     * 2.0 ** math.frexp(top)[1])
        off, size = abs(norm - 1), 8 * EPS * max(1.0, norm)
        verdicts.append("bad" if norm == 0 or off > tol.clean + size else
                        "ok" if off < tol.clean - size else "either")
    return per_item(q.lead, verdicts, r"unit quaternion")


def axis_problems(axis):
    if not good(axis):
        return FINE
    zero = ["bad" if not v.any() else "ok" for v in items_of(axis.clean, (3,))]
    return per_item(axis.lead, zero, r"nonzero axis")


def one_matrix(M):
    """A function that takes one matrix refuses a stack, naming its shape."""
    if good(M) and M.lead != ():
        shape = f"{re.escape(str(M.clean.shape))}|{re.escape(str(M.lead))}"
        return Verdict([Problem((r"one (rotation )?matrix", shape))], [])
    return FINE


# --- the independent checks of a result -----------------------------------------------------

def confirm_e23(M, q, pivot=None):
    """q is algorithm E.2.3 of each item of M: for its pivot p (the largest E-42 term, give or
    take rounding, or the forced one), q_p > 0, 4q_p² = K[p, p] and 4 q_p q_r = K[p, r]."""
    assert isinstance(q, np.ndarray) and q.dtype == np.float64 and q.shape == M.lead + (4,)
    for A, x in zip(items_of(M.clean, (3, 3)), q.reshape(-1, 4)):
        K, size = k_matrix(A), rounding(A)
        candidates = ([pivot] if pivot is not None else
                      [p for p in range(4) if K[p, p] >= K.diagonal().max() - size])
        assert any(x[p] > 0 and np.allclose(4 * x[p] * x, K[p], rtol=4 * EPS, atol=size)
                   for p in candidates), f"not E.2.3 of\n{A}: {x}"


def confirm_nearest(M, q):
    """R(q) is the rotation nearest each item: U diag(1, 1, d) Vᵀ of numpy's SVD, d = det U Vᵀ
    (the polar factor where det M > 0), within 32 eps (1 + s1 / (s2 + d s3)): the SVD's own
    error reaches 20 eps where the singular values are close. Where s2 + d s3 = 0 (det M < 0
    and s2 = s3) the nearest rotation is not unique: only |q| = 1 is checked."""
    assert q.dtype == np.float64 and q.shape == M.lead + (4,)
    for A, x in zip(items_of(M.clean, (3, 3)), q.reshape(-1, 4)):
        assert abs(np.linalg.norm(x) - 1) <= 4 * EPS, x
        U, s, Vt = np.linalg.svd(power_of_2_scaled(A))
        d = np.sign(np.linalg.det(U @ Vt))
        U[:, 2] *= d
        gap = s[1] + d * s[2]
        tolerance = 32 * EPS * (1 + s[0] / gap) if gap > 0 else np.inf
        assert np.abs(matrix_of(x) - U @ Vt).max() <= tolerance, f"not the rotation nearest\n{A}"


def confirm_rotation_matrices(q, R):
    assert R.dtype == np.float64 and R.shape == q.lead + (3, 3)
    for v, A in zip(items_of(q.clean, (4,)), R.reshape(-1, 3, 3)):
        assert np.abs(A - matrix_of(v)).max() <= 4 * EPS, f"R({v}) is not\n{A}"


def confirm_axis_angle(q, result):
    axis, angle = result
    assert axis.shape == q.lead + (3,) and np.shape(angle) == q.lead
    for v, n, theta in zip(items_of(q.clean, (4,)), axis.reshape(-1, 3), np.ravel(angle)):
        u = power_of_2_scaled(v)
        u = u / np.linalg.norm(u)
        assert abs(np.linalg.norm(n) - 1) <= 4 * EPS and 0 <= theta <= 2 * np.pi
        assert abs(np.cos(theta / 2) - u[0]) <= 4 * EPS
        assert np.abs(np.sin(theta / 2) * n - u[1:]).max() <= 4 * EPS
        if not u[1:].any():
            assert (n == [1, 0, 0]).all()


def unit_axes(axis):
    return np.array([(lambda u: u / np.linalg.norm(u))(power_of_2_scaled(v))
                     for v in items_of(axis, (3,))]).reshape(axis.shape)


def confirm_from_axis_angle(axis, angle, q):
    shape = np.broadcast_shapes(axis.lead, angle.lead)
    assert q.shape == shape + (4,)
    n = np.broadcast_to(unit_axes(axis.clean), shape + (3,))
    half = np.broadcast_to(angle.clean, shape)[..., None] / 2
    expected = np.concatenate([np.cos(half), np.sin(half) * n], axis=-1)
    assert np.abs(q - expected).max(initial=0) <= 4 * EPS


def confirm_first_largest(terms, p):
    assert p.shape == terms.lead
    for t, chosen in zip(items_of(terms.clean, (4,)), np.ravel(p)):
        assert chosen == [r for r in range(4) if t[r] == t.max()][0]


def confirm_terms(M, terms):
    assert terms.shape == M.lead + (4,)
    for A, t in zip(items_of(M.clean, (3, 3)), terms.reshape(-1, 4)):
        assert np.allclose(t, k_matrix(A).diagonal(), rtol=0, atol=rounding(A))


def confirm_k(M, K):
    assert K.shape == M.lead + (4, 4) and (K == np.swapaxes(K, -1, -2)).all()
    for A, k in zip(items_of(M.clean, (3, 3)), K.reshape(-1, 4, 4)):
        assert np.allclose(k, k_matrix(A), rtol=0, atol=rounding(A))


# --- strategies: the arguments ------------------------------------------------------------------

def rotation(rng):
    """A random rotation matrix, by scipy (not quatlib)."""
    return Rotation.from_quat(rng.standard_normal(4), scalar_first=True).as_matrix()


def unit(v):
    return v / np.linalg.norm(v)


SCALES = [1e-300, 1e-200, 1e-110, 1e-16, 1e-8, 0.01, 0.5, 3.0, 1e8, 1e155, 1e200, 1e300,
          1e-310, 2.2250738585072014e-308]
"""Scales from 1e-300 to 1e300, the smallest normal number and a subnormal one."""

CONDITIONED = [(1, 1e-10, 1e-10), (1, 1, 1e-12), (1, 1e-5, 1e-8), (1, 0.5, 0.2), (1, 1e-15, 1e-15),
               (1, 1, 0), (1, 1e-10, -1e-10), (1, 1, -1e-12), (1, 0.9, 0.8)]
"""Singular values (the last one's sign that of det M) of ill-conditioned and singular matrices."""

MATRICES = {
    "rotation": rotation,
    "cube": lambda rng: CUBE[rng.integers(24)].astype(float),
    "near a half-turn": lambda rng: matrix_of(np.r_[rng.choice([0, 1e-9, 1e-5]),
                                                    unit(rng.standard_normal(3))]),
    "scaled rotation": lambda rng: rng.choice(SCALES) * rotation(rng),
    "measured": lambda rng: rotation(rng) + rng.choice([1e-9, 1e-7, 1e-6, 1e-4, 1e-2, 0.3])
                            * rng.uniform(-1, 1, (3, 3)),
    "just beyond tol": lambda rng: rotation(rng) * np.sqrt(1 + 1e-6),
    "ill-conditioned": lambda rng: rotation(rng) @ np.diag(CONDITIONED[rng.integers(9)])
                                   @ rotation(rng),
    "reflection": lambda rng: rotation(rng) @ np.diag([1, 1, -1]),
    "arbitrary": lambda rng: rng.uniform(-2, 2, (3, 3)),
    "zero": lambda rng: np.zeros((3, 3)),
}

QUATERNIONS = {
    "unit": lambda rng: unit(rng.standard_normal(4)),
    "axis-aligned": lambda rng: np.eye(4)[rng.integers(4)] * rng.choice([1, -1]),
    "nearly unit": lambda rng: unit(rng.standard_normal(4)) * (1 + rng.choice([1e-9, -1e-7, 9e-7])),
    "not unit": lambda rng: unit(rng.standard_normal(4)) * rng.choice(
        [0, 1 + 2e-6, 1 - 2e-6, 2, 0.5, 1e-300, 1e300, 1e-310]),
}

AXES = {
    "random": lambda rng: rng.standard_normal(3),
    "axis-aligned": lambda rng: np.eye(3)[rng.integers(3)] * rng.choice([1, -1]),
    "scaled": lambda rng: rng.choice(SCALES) * rng.standard_normal(3),
    "zero": lambda rng: np.zeros(3),
}

ANGLES = {
    "any": lambda rng: rng.uniform(-10, 10),
    "special": lambda rng: rng.choice([0.0, np.pi, 2 * np.pi, -np.pi / 2, 1e-300, 1e300, 5e-324,
                                       -1e8]),
}

TERMS = {
    "any": lambda rng: rng.uniform(-4, 4, 4),
    "ties": lambda rng: rng.choice([0.0, 1.0, 2.0], 4),
    "extreme": lambda rng: rng.choice([-1e300, 1e-310, 0.0, 1e300, 5e-324], 4),
}

LEADING = {(): 4, (1,): 1, (3,): 3, (0,): 1, (2, 2): 2, (0, 3): 1, (2, 0): 1}
"""Stack shapes, and how often each comes: one item, 1-D and 2-D stacks, empty ones."""


def pick(rng, weights):
    """One key of ``weights`` (a dict key: weight), at random."""
    keys = list(weights)
    p = np.array(list(weights.values()), float)
    return keys[rng.choice(len(keys), p=p / p.sum())]


def seeded(make):
    """A strategy of ``make(rng)``: hypothesis draws the seed of a numpy Generator, so that every
    example is as varied as the next (hypothesis's own choices favour the simplest ones)."""
    return st.integers(0, 2**64 - 1).map(lambda seed: make(np.random.default_rng(seed)))


def stacks(kinds, tail, name, single=0.3, weights=None):
    """A clean float64 stack of items of the given kinds (mostly one kind per stack; how often
    each: ``weights``), one item with probability ``single``, then `dressed`."""
    return seeded(lambda rng: stack(rng, kinds, tail, name, single, weights))


def stack(rng, kinds, tail, name, single, weights):
    lead = () if rng.random() < single else pick(rng, LEADING)
    weights = weights or dict.fromkeys(kinds, 1)
    one = rng.random() < 0.75
    kind = pick(rng, weights)
    clean = np.zeros((math.prod(lead),) + tail)
    for n in range(len(clean)):
        clean[n] = kinds[kind if one else pick(rng, weights)](rng)
    return dressed(rng, clean.reshape(lead + tail), lead, tail, name)


ROTATIONS = {"rotation": 4, "cube": 3, "near a half-turn": 3, "measured": 1, "just beyond tol": 1,
             "scaled rotation": 1, "ill-conditioned": 1, "reflection": 1, "arbitrary": 1, "zero": 1}
"""Mostly rotations (or nearly), for the functions that take nothing else."""

ANY_MATRICES = {"scaled rotation": 3, "measured": 3, "ill-conditioned": 3, "arbitrary": 2,
                "rotation": 1, "cube": 1, "near a half-turn": 1, "reflection": 1, "zero": 1,
                "just beyond tol": 1}
"""Mostly matrices that are not rotations, for orthogonalize=True and check=False."""


def matrices(single=0.3, weights=ROTATIONS, name=r"rotation matrix"):
    return stacks(MATRICES, (3, 3), name, single, weights)


def one_or_more_matrices():
    """Mostly one matrix, for the functions that take no stack."""
    return matrices(single=0.8)


def quaternions():
    return stacks(QUATERNIONS, (4,), r"quaternion")


def axes(single=0.3):
    return stacks(AXES, (3,), r"axis", single)


def angles(single=0.3):
    return stacks(ANGLES, (), r"angle", single)


def terms():
    return stacks(TERMS, (4,), r"E-42 terms")


def with_matrix_warning_ignored(f, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PendingDeprecationWarning)     # np.matrix says so
        return f(*args)


def cast(clean, dtype):
    with np.errstate(over="ignore"):
        return clean.astype(dtype)


def objects(clean, convert):
    entries = [convert(float(x)) for x in clean.flat]
    return np.array(entries or [], dtype=object).reshape(clean.shape)


LAYOUTS = {   # a clean array as something quatlib must read as the same numbers; None: not here
    "float64": lambda c: c.copy(),
    "nested lists": lambda c: c.tolist() if c.size else None,        # [] has lost the shape
    "Fortran order": np.asfortranarray,
    "strided view": lambda c: np.repeat(c, 2, axis=-1)[..., ::2] if c.ndim else None,
    "reversed view": lambda c: c[..., ::-1] if c.ndim else None,
    "read-only": lambda c: (lambda a: (a.setflags(write=False), a)[1])(c.copy()),
    "broadcast": lambda c: np.broadcast_to(c[:1], c.shape) if c.ndim and len(c) else None,
    "float32": lambda c: cast(c, np.float32),
    "float16": lambda c: cast(c, np.float16),                        # 1e300 becomes inf
    "longdouble": lambda c: c.astype(np.longdouble),
    "int64": lambda c: c.astype(np.int64) if (c == np.round(c)).all() and (abs(c) < 2**62).all()
                       else None,
    "extreme ints": lambda c: (c.astype(np.int64) * np.iinfo(np.int64).max
                               if np.isin(c, [-1, 0, 1]).all() else None),
    "fractions": lambda c: objects(c, Fraction),
    "sympy numbers": lambda c: objects(c, sp.Rational),
    "python floats": lambda c: objects(c, float),
    "np.matrix": lambda c: with_matrix_warning_ignored(np.matrix, c) if c.ndim == 2 else None,
    "masked, none masked": lambda c: np.ma.masked_array(c, mask=False),
    "sympy.Matrix": lambda c: sp.Matrix(objects(c, sp.Rational).tolist()) if c.ndim == 2 and c.size
                              else None,
}


def as_float(value):
    """What a LAYOUTS value stands for, as float64: read without quatlib."""
    if isinstance(value, sp.MatrixBase):
        value = np.array(value.tolist(), dtype=object)
    a = np.asarray(value)
    if a.dtype == object:
        return np.array([float(x) for x in a.flat] or [], dtype=np.float64).reshape(a.shape)
    with np.errstate(over="ignore"):
        return a.astype(np.float64)


SPOILT_ENTRIES = {   # one entry of one item replaced: (the entry, what the message must say)
    "NaN": (np.nan, r"NaN or infinity"),
    "infinity": (-np.inf, r"NaN or infinity"),
    "a string": ("1", r"'1'"),
    "None": (None, r"None"),
    "a complex number": (1 + 2j, r"\(1\+2j\)"),
    "a bool": (True, r"True"),
    "a symbol": (sp.Symbol("x"), r"\bx\b"),
    "an int beyond float64": (10**400, r"float64"),
    "a longdouble beyond float64": (np.longdouble("1e400") if np.finfo(np.longdouble).max > 1e400
                                    else 10**400, r"float64"),
    "a masked entry": (np.ma.masked, r"masked"),
}

SPOILT_WHOLES = {   # the whole argument replaced: (how, what the message must say)
    "bools": (lambda c, t: np.zeros(c.shape, bool), r"real numbers"),
    "complex": (lambda c, t: c.astype(complex), r"real numbers"),
    "strings": (lambda c, t: c.astype(str), r"real numbers"),
    "datetimes": (lambda c, t: np.zeros(c.shape, "datetime64[s]"), r"real numbers"),
    "timedeltas": (lambda c, t: np.zeros(c.shape, "timedelta64[s]"), r"real numbers"),
    "a wrong shape": (lambda c, t: np.zeros(c.shape[:c.ndim - len(t)] + (t[:-1] + (t[-1] + 1,)
                                                                        if t else (2,))), r"shape"),
    "ragged lists": (lambda c, t: [[0.0] * 3, [0.0] * 2] if t else [[0.0], []], r"rectangular"),
    "a word": (lambda c, t: "abc", r"'abc'"),
    "None": (lambda c, t: None, r"None"),
}


def dressed(rng, clean, lead, tail, name):
    """``clean`` in one of the `LAYOUTS` (3 in 4), or with one entry spoilt (`SPOILT_ENTRIES`),
    or replaced whole (`SPOILT_WHOLES`): an `Arg` that knows which."""
    how = pick(rng, {"layout": 12, "entry": 3, "whole": 1})
    if how == "entry" and clean.size:
        entry, says = SPOILT_ENTRIES[rng.choice(sorted(SPOILT_ENTRIES))]
        flat = int(rng.integers(clean.size))
        n = flat // max(1, math.prod(tail))
        if entry is np.ma.masked:
            mask = np.arange(clean.size).reshape(clean.shape) == flat
            value = np.ma.masked_array(clean, mask=mask)
        else:
            dtype = (np.longdouble if isinstance(entry, np.longdouble) else
                     np.float64 if isinstance(entry, float) else object)
            value = clean.astype(dtype)
            value.flat[flat] = entry
        return Arg(value, bad=(name, says, item(lead, n)), lead=lead)
    if how == "whole":
        spoilt = rng.choice(sorted(SPOILT_WHOLES))
        make, says = SPOILT_WHOLES["bools" if spoilt == "a wrong shape" and not tail else spoilt]
        return Arg(make(clean, tail), bad=(name, says), lead=lead)
    value = LAYOUTS[rng.choice(sorted(LAYOUTS))](clean)
    if value is None:
        value = clean.copy()
    seen = as_float(value)
    lead = seen.shape[:seen.ndim - len(tail)]                   # a 0-d angle may come as (1,)
    spoilt = ~np.isfinite(seen).reshape((-1,) + tail).all(axis=tuple(range(1, len(tail) + 1)))
    if spoilt.any():                           # float16 overflowed: infinity
        return Arg(value, bad=(name, r"NaN or infinity", item(lead, int(np.argmax(spoilt)))),
                   lead=lead)
    return Arg(value, clean=seen, lead=lead)


def options(name, good, bad, says=None):
    """An option drawn from values that are good (their meaning: the value itself, or
    ``(value, meaning)``), or now and then bad (refused, the message naming ``says``)."""
    says = says or rf"\b{re.escape(name)}\b"
    goods = [Arg(*g) if isinstance(g, tuple) else Arg(g, clean=g) for g in good]
    bads = [Arg(b, bad=(says,)) for b in bad]
    return seeded(lambda rng: bads[rng.integers(len(bads))] if bads and rng.random() < 0.1
                  else goods[rng.integers(len(goods))])


TOLS = options("tol", [(ABSENT, ql.TOL), (0, 0.0), (1e-12, 1e-12), (1e-6, 1e-6), (1e-3, 1e-3),
                       (0.3, 0.3), (10, 10.0), (1e300, 1e300), (Fraction(1, 10**6), 1e-6),
                       (np.float32(1e-6), float(np.float32(1e-6))), (np.int64(1), 1.0)],
               [-1, -1e-9, np.nan, np.inf, "1e-6", None, [1e-6], True, 10**400, 1j,
                np.array(1e-6)])
TOLS_ORDINARY = options("tol", [(ABSENT, ql.TOL), (1e-6, 1e-6), (1e-3, 1e-3)], [np.nan, "1e-6"])
PIVOTS = options("pivot", [0, 1, 2, 3, (np.int64(2), 2)],
                 [4, -1, True, 1.5, "0", np.float64(2), 10**400, [0]])
PIVOTS_OR_NONE = st.one_of(options("pivot", [None, (ABSENT, None)], []), PIVOTS)
BAD_FLAGS = [None, "yes", "no", 0, 1, 1.0, np.array([1, 0]), [True]]


def flags(name, value=None):
    good = [True, False, (np.True_, True), (np.False_, False)] if value is None else [value]
    return options(name, good, BAD_FLAGS, rf"{name}=True or False")


DIGITS = options("digits", [(ABSENT, None), None, 0, 8, 16, (np.int64(8), 8)],
                 [-1, 17, 2.5, "8", True])
DEGREES = [0, 120, -90.0, 180, 1e300, np.float32(45), np.int64(30), Fraction(1, 2)]
NOT_DEGREES = ["90", None, 1j, np.inf, np.nan, True, [1.0], 10**400]


# --- the table -----------------------------------------------------------------------------------

@dataclass
class Entry:
    """One function (or option of one) in the suite.

    ``call(**values)`` calls it; ``args`` maps each argument to a strategy of `Arg`;
    ``problems(**args)`` is the `Verdict` on the good arguments' values; ``confirm(**args,
    result=...)`` asserts that a result is right. ``examples`` is the default profile's
    number of examples.
    """

    name: str
    call: Callable
    args: dict
    problems: Callable
    confirm: Callable
    examples: int = 30
    known_defect: str = None          # why the entry fails today (a strict xfail until fixed)


def values(args):
    return {name: a.value for name, a in args.items() if a.value is not ABSENT}


def from_matrix_problems(M, tol, pivot=None, orthogonalize=None, check=None):
    if orthogonalize is not None and good(orthogonalize) and orthogonalize.clean:
        return rotation_problems(M, tol, orthogonal=False) if check.clean else FINE
    if pivot is not None and good(pivot) and pivot.clean is not None and good(M):
        return rotation_problems(M, tol) + forced_pivot_problems(M, pivot)
    return rotation_problems(M, tol)


def demo_problems(M, tol, digits):
    if M.value is None:                                   # None is "not given"
        return Verdict([Problem((r"either M, or both axis and angle",))], [])
    verdict = rotation_problems(M, tol) + one_matrix(M)
    if good(M, tol, digits) and M.lead == () and not verdict.must and digits.clean is not None:
        rounded = Arg(M.clean.round(digits.clean), clean=M.clean.round(digits.clean))
        after = rotation_problems(rounded, tol)
        verdict += Verdict([Problem(p.patterns + (r"digits=",)) for p in after.must],
                           [Problem(p.patterns + (r"digits=",)) for p in after.may])
    return verdict


def confirm_demo(M, tol, digits, result):
    expected = M.clean if digits.clean is None else M.clean.round(digits.clean)
    assert np.array_equal(result["M"], expected)
    one = Arg(None, clean=expected, lead=())
    confirm_e23(one, result["q"])
    if result["q_s"] is None:
        assert k_matrix(expected)[0, 0] <= rounding(expected)
        assert "cannot divide" in result["q_s_failure"]
    else:
        confirm_e23(one, result["q_s"], pivot=0)
    assert all(isinstance(line, str) for line in result["steps"] + result["q_s_steps"])


def demo_axis_problems(axis, angle, digits):
    if axis.value is None or angle.value is None:         # None is "not given"
        return Verdict([Problem((r"either M, or both axis and angle",))], [])
    verdict = axis_problems(axis)
    if good(axis, angle) and (axis.lead, angle.lead) != ((), ()):
        verdict += Verdict([Problem((r"one axis, shape \(3,\), and one angle",))], [])
    elif good(axis, angle, digits) and not verdict.must and digits.clean is not None:
        n = unit_axes(axis.clean)
        R = matrix_of(np.r_[np.cos(angle.clean / 2), np.sin(angle.clean / 2) * n])
        R = R.round(digits.clean)
        after = rotation_problems(Arg(None, clean=R), Arg(ql.TOL, clean=ql.TOL))
        verdict += Verdict([Problem(p.patterns + (r"digits=",)) for p in after.must],
                           [Problem(p.patterns + (r"digits=",)) for p in after.may])
    return verdict


def confirm_demo_axis(axis, angle, digits, result):
    q = np.r_[np.cos(angle.clean / 2), np.sin(angle.clean / 2) * unit_axes(axis.clean)]
    if digits.clean is None:
        assert np.abs(result["M"] - matrix_of(q)).max() <= 8 * EPS
        assert min(np.abs(result["q"] - q).max(), np.abs(result["q"] + q).max()) <= 8 * EPS
    else:                     # rounded: to the nearest 10^-digits (either way at a tie)
        assert (result["M"] == result["M"].round(digits.clean)).all()
        assert np.abs(result["M"] - matrix_of(q)).max() <= 10.0 ** -digits.clean + 8 * EPS
    confirm_e23(Arg(None, clean=result["M"], lead=()), result["q"])


def live_state_problems(name, azimuth, elevation, degrees, printed):
    return FINE


LIVE_FIGURE = []
"""One LiveFigure for every live_state example (drawn once, updated in place, as in the demo)."""


def confirm_live_state(name, azimuth, elevation, degrees, printed, result):
    text = "\n".join(result["summary"])
    if name.clean == demo.SLIDERS:
        a, e = np.radians(float(azimuth.clean)), np.radians(float(elevation.clean))
        axis = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        angle = np.radians(float(degrees.clean))
    else:
        axis, angle = axis_angle_from_name(name.clean)
    q = np.r_[np.cos(angle / 2), np.sin(angle / 2) * unit(np.asarray(axis, float))]
    shown = re.search(r"q by E\.2\.3 \(pivot q_\w\): \(([^)]*)\)", text).group(1)
    shown = np.array(shown.split(", "), dtype=float)
    assert min(np.abs(shown - q).max(), np.abs(shown + q).max()) <= 2e-6, text
    if not LIVE_FIGURE:
        LIVE_FIGURE.append(demo.LiveFigure())
    LIVE_FIGURE[0].update(result)
    assert [bar.get_height() for bar in LIVE_FIGURE[0].bars] == list(result["terms"])


def explain_problems(M, pivot, tol):
    return rotation_problems(M, tol) + one_matrix(M)


def confirm_explain(M, pivot, tol, result):
    assert str(result) and result._repr_latex_().startswith("$$")
    if result.q is None:
        p = pivot.clean
        assert p is not None and k_matrix(M.clean)[p, p] <= rounding(M.clean)
        return
    q = np.array([float(x) for x in result.q])
    confirm_e23(M, q, pivot.clean)


def confirm_det(M, result):
    """det M, exactly for integer entries (det_exact's promise), else within rounding; where
    det M is beyond float64, infinity of its sign."""
    assert np.shape(result) == M.lead
    for A, d in zip(items_of(M.clean, (3, 3)), np.ravel(result)):
        exact_value, top = exact_det(A), Fraction(float(np.abs(A).max()))
        if abs(exact_value) > Fraction(np.finfo(float).max):
            assert d == np.sign(exact_value) * np.inf
        else:
            underflow = 8 * Fraction(2) ** -1074
            assert abs(Fraction(float(d)) - exact_value) <= 96 * Fraction(EPS) * top**3 + underflow


def call_with_figure(f, projection=None):
    def call(**kwargs):
        ax = plt.figure().add_subplot(projection=projection)
        return f(ax, **kwargs), ax
    return call


def confirm_pivot_bars(M, result):
    ax, given = result
    assert ax is given
    heights = [bar.get_height() for bar in ax.patches]
    assert np.allclose(heights, k_matrix(M.clean).diagonal(), rtol=0, atol=rounding(M.clean))


def confirm_triad(M, result):
    ax, given = result
    assert ax is given and len(ax.collections) == 3          # the three arrows


def opk_matrix(omega, phi, kappa):
    """M = M_κ M_φ M_ω (Manual of Photogrammetry; Wolf), written out from the three rotations."""
    co, so, cp, sp_, ck, sk = (np.cos(omega), np.sin(omega), np.cos(phi), np.sin(phi),
                               np.cos(kappa), np.sin(kappa))
    Mw = np.array([[1, 0, 0], [0, co, so], [0, -so, co]])
    Mp = np.array([[cp, 0, -sp_], [0, 1, 0], [sp_, 0, cp]])
    Mk = np.array([[ck, sk, 0], [-sk, ck, 0], [0, 0, 1]])
    return Mk @ Mp @ Mw


def cos_phi(A):
    """cos φ of one matrix, from the entries that carry it: (m11, m21) and (m32, m33)."""
    return math.sqrt((A[0, 0] ** 2 + A[1, 0] ** 2 + A[2, 1] ** 2 + A[2, 2] ** 2) / 2)


def opk_problems(M, tol, at_lock):
    """As from_matrix, and gimbal lock (cos φ <= tol, give or take rounding) unless at_lock."""
    verdict = rotation_problems(M, tol)
    if not good(M, tol, at_lock) or verdict.must or at_lock.clean is not None:
        return verdict
    flat = items_of(M.clean, (3, 3))
    index = lambda n: n if len(M.lead) <= 1 else tuple(int(i) for i in np.unravel_index(n, M.lead))
    c = [cos_phi(A) for A in flat]
    bad = [n for n, x in enumerate(c) if x < tol.clean - 4 * EPS]
    either = [n for n, x in enumerate(c) if abs(x - tol.clean) <= 4 * EPS]
    if not bad and not either:
        return verdict
    allowed = [()] if M.lead == () else [index(n) for n in bad + either]
    required = ([()] if bad else []) if M.lead == () else [index(n) for n in bad]
    problem = Problem((r"gimbal lock",), ql.SingularityError, (required, allowed))
    return verdict + (Verdict([problem], []) if bad else Verdict([], [problem]))


def confirm_opk(M, tol, at_lock, result):
    """Angles in range that rebuild each item by the textbook formula, to a few eps plus how far
    the item is from a rotation; κ = at_lock where locked."""
    assert result.dtype == np.float64 and result.shape == M.lead + (3,)
    for A, (omega, phi, kappa) in zip(items_of(M.clean, (3, 3)), result.reshape(-1, 3)):
        assert -np.pi / 2 <= phi <= np.pi / 2 and -np.pi < omega <= np.pi and -np.pi < kappa <= np.pi
        err = float(exact_orthogonality(A)[0])
        assert np.abs(opk_matrix(omega, phi, kappa) - A).max() <= 4 * err + 64 * EPS, A


TABLE = [
    Entry("from_matrix", ql.from_matrix, {"M": matrices(), "tol": TOLS},
          from_matrix_problems, lambda M, tol, result: confirm_e23(M, result), examples=60),
    Entry("from_matrix pivot=", ql.from_matrix, {"M": matrices(), "pivot": PIVOTS, "tol": TOLS},
          from_matrix_problems, lambda M, pivot, tol, result: confirm_e23(M, result, pivot.clean)),
    Entry("from_matrix orthogonalize=True", ql.from_matrix,
          {"M": matrices(weights=ANY_MATRICES), "tol": TOLS,
           "orthogonalize": flags("orthogonalize", True),
           "check": flags("check")},
          from_matrix_problems, lambda M, tol, orthogonalize, check, result: confirm_nearest(M, result),
          examples=60),
    Entry("from_matrix check=False", ql.from_matrix,
          {"M": matrices(weights=ANY_MATRICES), "tol": TOLS, "check": flags("check", False),
           "pivot": PIVOTS_OR_NONE},
          lambda M, tol, check, pivot: forced_pivot_problems(M, pivot),
          lambda M, tol, check, pivot, result: confirm_e23(M, result, pivot.clean)),
    Entry("from_matrix orthogonalize=, check=", ql.from_matrix,
          {"M": matrices(), "orthogonalize": flags("orthogonalize"), "check": flags("check")},
          lambda M, orthogonalize, check: (
              from_matrix_problems(M, Arg(ABSENT, clean=ql.TOL), None, orthogonalize, check)
              if check.clean else FINE),
          lambda M, orthogonalize, check, result: (
              confirm_nearest(M, result) if orthogonalize.clean else confirm_e23(M, result))),
    Entry("to_matrix", ql.to_matrix, {"q": quaternions(), "tol": TOLS},
          quaternion_problems, lambda q, tol, result: confirm_rotation_matrices(q, result)),
    Entry("to_axis_angle", ql.to_axis_angle, {"q": quaternions(), "tol": TOLS},
          quaternion_problems, lambda q, tol, result: confirm_axis_angle(q, result)),
    Entry("from_axis_angle", ql.from_axis_angle, {"axis": axes(), "angle": angles()},
          lambda axis, angle: axis_problems(axis) + (
              Verdict([Problem((r"axis shape", r"angle shape"))], [])
              if good(axis, angle) and not broadcastable(axis.lead, angle.lead) else FINE),
          lambda axis, angle, result: confirm_from_axis_angle(axis, angle, result)),
    Entry("choose_pivot", ql.choose_pivot, {"terms": terms()},
          lambda terms: FINE, lambda terms, result: confirm_first_largest(terms, result)),
    Entry("pivot_terms", ql.pivot_terms, {"M": matrices(), "tol": TOLS_ORDINARY},
          rotation_problems, lambda M, tol, result: confirm_terms(M, result)),
    Entry("relation_matrix", ql.relation_matrix, {"M": matrices(), "tol": TOLS_ORDINARY},
          rotation_problems, lambda M, tol, result: confirm_k(M, result)),
    Entry("explain", ql.explain, {"M": one_or_more_matrices(), "pivot": PIVOTS_OR_NONE,
                                  "tol": TOLS_ORDINARY},
          explain_problems, confirm_explain, examples=15),
    Entry("demo_state(M)", demo.demo_state,
          {"M": one_or_more_matrices(), "tol": TOLS_ORDINARY, "digits": DIGITS},
          demo_problems, confirm_demo, examples=20),
    Entry("demo_state(axis=, angle=)", demo.demo_state,
          {"axis": axes(single=0.9), "angle": angles(single=0.9), "digits": DIGITS},
          demo_axis_problems, confirm_demo_axis, examples=20),
    Entry("live_state", demo.live_state,
          {"name": options("name", [demo.SLIDERS, *NAMES[::5]], ["nope", None, 3, ["identity"]]),
           "azimuth": options("azimuth", DEGREES, NOT_DEGREES),
           "elevation": options("elevation", DEGREES, NOT_DEGREES),
           "degrees": options("degrees", DEGREES, NOT_DEGREES),
           "printed": flags("printed")},
          live_state_problems, confirm_live_state, examples=6),
    Entry("plot_pivot_terms", call_with_figure(pictures.plot_pivot_terms), {"M": one_or_more_matrices()},
          lambda M: rotation_problems(M, Arg(ql.TOL, clean=ql.TOL)) + one_matrix(M),
          confirm_pivot_bars, examples=8),
    Entry("plot_triad", call_with_figure(pictures.plot_triad, "3d"), {"M": one_or_more_matrices()},
          lambda M: rotation_problems(M, Arg(ql.TOL, clean=ql.TOL)) + one_matrix(M),
          confirm_triad, examples=6),
    Entry("to_opk", ql.to_opk,
          {"M": matrices(weights={"rotation": 4, "cube": 3, "near a half-turn": 2}),
           "tol": TOLS_ORDINARY,
           "at_lock": options("at_lock", [(ABSENT, None), None, 0, 0.5, (np.float32(1), 1.0)],
                              ["0", np.nan, 1j, True])},
          opk_problems, confirm_opk, examples=40),
    Entry("det_exact", ql.det_exact, {"M": matrices(weights=ANY_MATRICES, name=r"3×3 matrix")},
          lambda M: FINE, confirm_det),
]
# Adding a function: append Entry(name, the function, {argument: a strategy of Arg, ...},
# problems, confirm). Reuse the strategies (matrices(), quaternions(), axes(), angles(), TOLS,
# flags(...), options(...)) and the Verdict helpers (rotation_problems, quaternion_problems,
# per_item); write ``confirm`` from the definitions (exact fractions, numpy, scipy), not from
# quatlib. E.g. for ω-φ-κ angles:
#     Entry("to_opk", ql.to_opk, {"M": matrices(), "tol": TOLS}, rotation_problems,
#           lambda M, tol, result: <R(ω, φ, κ) by the photogrammetry formula == M>)


def arrays_in(result):
    """The numpy arrays a function returned (in a tuple or dict, or alone)."""
    parts = result.values() if isinstance(result, dict) else \
        result if isinstance(result, tuple) else [result]
    return [x for x in parts if isinstance(x, np.ndarray)]


def broadcastable(a, b):
    try:
        np.broadcast_shapes(a, b)
        return True
    except ValueError:
        return False


PROFILE_SCALE = settings().max_examples / 100
"""1 under the default profile, 20 under QUATLIB_HYPOTHESIS=thorough (tests/conftest.py)."""


@pytest.mark.parametrize("entry", [
    pytest.param(entry, marks=pytest.mark.xfail(strict=True, reason=entry.known_defect))
    if entry.known_defect else entry for entry in TABLE], ids=lambda entry: entry.name)
def test_every_input_gets_a_confirmed_result_or_a_clear_error(entry):
    @settings(max_examples=max(1, int(entry.examples * PROFILE_SCALE)),
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(st.fixed_dictionaries(entry.args))
    def run(args):
        for name, a in args.items():
            note(f"{name} = {a!r}")
        verdict = entry.problems(**args)
        if any(a.bad for a in args.values()):
            verdict = Verdict([Problem(a.bad) for a in args.values() if a.bad], []) + \
                Verdict(verdict.must + verdict.may, [])
        before = {name: repr(a.value) for name, a in args.items()}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                result = entry.call(**values(args))
        except Exception as error:
            assert verdict.must or verdict.may, f"unexpected {type(error).__name__}: {error}"
            assert any(p.matches(error) for p in verdict.must + verdict.may), (
                f"{type(error).__name__}: {error}\ndoes not say any of: "
                f"{[p.patterns for p in verdict.must + verdict.may]}")
        else:
            assert not verdict.must, f"returned instead of raising one of " \
                                     f"{[p.patterns for p in verdict.must]}: {result!r:.300}"
            entry.confirm(**args, result=result)
            for name, a in args.items():
                assert not any(np.shares_memory(out, a.value) for out in arrays_in(result)
                               if isinstance(a.value, np.ndarray)), f"the result aliases {name}"
        finally:
            plt.close("all")
        for name, a in args.items():
            assert repr(a.value) == before[name], f"{name} was changed"

    run()


# --- the reproducers: each defect the suite was built to find, as a plain test -------------------

I = np.eye(3)


@pytest.mark.parametrize("option", ["orthogonalize", "check"])
@pytest.mark.parametrize("value", [None, "yes", "no", np.array([1, 0]), 0])
def test_a_flag_is_true_or_false(option, value):
    """orthogonalize=None or "yes" raised TypeError from deep inside; check="no" meant True."""
    with raises(f"expected {option}=True or False", "got"):
        ql.from_matrix(I, **{option: value})


@pytest.mark.parametrize("call", [
    lambda: ql.from_matrix([[10**400, 0, 0], [0, 1, 0], [0, 0, 1]]),
    lambda: ql.to_matrix([10**400, 0, 0, 0]),
    lambda: ql.from_matrix(I, tol=10**400),
], ids=["in M", "in q", "as tol"])
def test_an_int_beyond_float64_is_a_value_error(call):
    """10**400 raised OverflowError."""
    with raises("(401 characters)"):
        call()


def test_the_norm_shown_is_not_the_tolerance_it_fails():
    """|q| = 1 + 2e-6 printed as "|q| = 1"; max |M Mᵀ - I| just above 1e-6 as "1e-06"."""
    with raises("|q| = 1.000002 ", "tol=1e-06"):
        ql.to_matrix([1 + 2e-6, 0, 0, 0])
    with raises("|M Mᵀ - I| = 1.0000000001e-06 ", "tol=1e-06"):
        ql.from_matrix(np.diag([np.sqrt(1 + 1e-6)] * 3))


def test_a_string_in_an_object_array_is_not_a_number():
    """An object array holding "1" was taken as 1."""
    M = np.array([I, I], dtype=object)
    M[1, 2, 2] = "1"
    with raises("got '1', not a number", "item 1"):
        ql.from_matrix(M)


def test_masked_entries_are_refused_naming_the_item():
    """The mask was ignored: 2I with its diagonal masked passed as a matrix."""
    mask = np.zeros((3, 3, 3), bool)
    mask[2, 1, 1] = True
    with raises("without masked entries", "item 2"):
        ql.from_matrix(np.ma.masked_array([I, I, I], mask=mask))
    assert (ql.from_matrix(np.ma.masked_array(I, mask=False)) == [1, 0, 0, 0]).all()


@pytest.mark.parametrize("kwargs, named", [
    ({"degrees": "90"}, "degrees"), ({"degrees": None}, "degrees"), ({"azimuth": 1j}, "azimuth"),
    ({"azimuth": np.inf}, "azimuth"), ({"elevation": np.nan}, "elevation"),
    ({"printed": "yes"}, "printed=True or False"), ({"name": np.array(["identity"])}, "name="),
])
def test_live_state_names_its_bad_argument(kwargs, named):
    """degrees="90" or azimuth=1j raised TypeError; azimuth=inf blamed an axis [nan nan ...]."""
    with raises(named):
        demo.live_state(**kwargs)


def test_demo_state_never_aliases_its_input():
    R = I.copy()
    assert demo.demo_state(R)["M"] is not R
    assert not np.shares_memory(demo.demo_state(R)["M"], R)


def test_check_false_still_checks_the_entries_are_finite():
    """The docstring said check=False skips the finite check; the code did it. Now both say it."""
    M = I.copy()
    M[0, 0] = np.nan
    with raises("finite entries", "the input"):
        ql.from_matrix(M, check=False)
    assert "finite are always checked" in " ".join(ql.from_matrix.__doc__.split())
