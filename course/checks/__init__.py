"""Self-checks for the notebooks' exercises, one function per exercise, each registered under
its exercise's id (`exercise`); a notebook calls ``check("3.5", fails, cube)``.

Each module of this package holds the checks of some notebooks, and says how they judge;
`check` finds those this release has. This module holds what they share.

Each takes the student's answer and returns a `Verdict`, shown as one line:

- ``not attempted yet: ...`` while the answer is still ``None`` or ``...``;
- ``correct: ...``;
- otherwise what is wrong with the answer given: the first wrong step of the student's own
  work (which term, which relation, which sign, which item), never the right answer. For an
  answer that is a set, it names a given item that does not belong and why, or says that
  some are missing, no more. ``Verdict.hint`` is the next step, shown on request.

A wrong answer is not an error, so a check never raises for one. It raises ValueError only
when misused (a bad ``tol``, or invalid data that the exercise itself provides). "matrix n"
is item n of a list of matrices, numbered from 0, as each check says.

The checks are public: they ship with a release, and hold no answer.

Examples
--------
>>> check("3.5", None, None)
not attempted yet: replace the None with the list of matrix numbers n that fail
"""

import inspect
import numbers
import sys
from dataclasses import dataclass, replace

import importlib
import pkgutil

import numpy as np



@dataclass(frozen=True)
class Verdict:
    """The outcome of a self-check: ``status`` is "correct", "wrong" or "not attempted".

    ``message`` is one line; ``hint``, if any, is the next step for a wrong answer.
    """

    status: str
    message: str
    hint: str | None = None

    @property
    def ok(self):
        return self.status == "correct"

    def __repr__(self):
        return self.message


CHECKS = {}
"""Exercise id -> its self-check, filled by `exercise`."""


def exercise(id):
    """Register the decorated function as the self-check of exercise ``id`` ("3.5")."""
    def register(check):
        if id in CHECKS:
            raise ValueError(f"exercise {id} has a check already: {CHECKS[id].__name__}")
        CHECKS[id] = check
        check.exercise = id
        return check
    return register


def _load():
    """Import every module of checks this release holds: each registers its exercises."""
    for module in pkgutil.iter_modules(__path__):
        importlib.import_module(f"{__name__}.{module.name}")


_last_wrong = {}
"""Exercise id -> a fingerprint of the last wrong answer checked, to notice a repeat."""


def check(id, *answers, hint=False):
    """Check the answer to exercise ``id`` with its self-check: a `Verdict`, shown as one line.

    A wrong answer's message names the first wrong step. With ``hint=True``, or when the
    same wrong answer is checked again, the verdict adds the next hint.
    """
    _load()
    if id not in CHECKS:
        raise ValueError(f"expected an exercise id, one of {', '.join(sorted(CHECKS))}; got {id!r}")
    names = [p.name for p in inspect.signature(CHECKS[id]).parameters.values()
             if p.default is p.empty]
    if len(answers) != len(names):
        raise ValueError(f"exercise {id} takes {len(names)} answer(s), {', '.join(names)}; "
                         f"got {len(answers)}")
    try:
        verdict = CHECKS[id](*answers)
    except (RecursionError, MemoryError, OverflowError) as error:   # a value too deep or big
        verdict = wrong(f"your answer is too deeply nested or too large to judge "
                        f"({type(error).__name__}): give it as the exercise asks")
    if verdict.status != "wrong":
        _last_wrong.pop(id, None)
        return verdict
    with np.printoptions(threshold=sys.maxsize):
        fingerprint = repr(answers)
    repeated = _last_wrong.get(id) == fingerprint
    _last_wrong[id] = fingerprint
    if verdict.hint and (hint or repeated):
        return replace(verdict, message=f"{verdict.message} (hint: {verdict.hint})")
    return verdict


def joined(names):
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def correct(message):
    return Verdict("correct", "correct: " + message)


def wrong(message, hint=None):
    return Verdict("wrong", message, hint)


def not_attempted(answer, what):
    """The verdict for an answer still None or ``...``; None once there is an answer."""
    if answer is None or answer is Ellipsis:
        return Verdict("not attempted", f"not attempted yet: replace the None with {what}")
    return None


def got(x):
    """What came, for a message, in one short line: a shape, or a type and value."""
    a = floats(x) if isinstance(x, (list, tuple, np.ndarray)) else None
    if a is not None:
        return f"shape {a.shape}"
    if isinstance(x, np.generic):
        x = x.item()                                    # 'float nan', not 'np.float64(nan)'
    text = " ".join(repr(x).split())
    return f"{type(x).__name__} {text[:40]}" + ("…" if len(text) > 40 else "")


def is_int(x):
    """A whole number: int, numpy or sympy integer, or a float with no fraction (7.0)."""
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, numbers.Integral) or type(x).__name__ == "Integer":     # sympy's too
        return True
    return isinstance(x, (float, np.floating)) and float(x).is_integer()


def floats(x):
    """``x`` as a float array, or None if it is not a rectangular array of real numbers."""
    if type(x).__name__ == "Quaternion":                 # sympy's
        x = [x.a, x.b, x.c, x.d]
    try:
        with np.errstate(all="ignore"):
            return np.asarray(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        return None


def index_set(answer, expected, why_not, what, count=24, ignore=()):
    """Compare an answer that is a set of matrix numbers (0 to ``count - 1``) with ``expected``:
    None if they are equal, else what is wrong with the answer, in one line.

    Accepts lists, tuples, sets, ranges, numpy arrays (also a column, as from ``np.argwhere``),
    the tuple that ``np.where`` returns, and numpy or sympy integers. ``why_not(n)`` says why
    matrix n does not belong; ``what`` is what the listed matrices should do ("fail"); numbers
    in ``ignore`` are not judged. The message names a wrong item, or says that some are
    missing: never which, or how many.
    """
    last = count - 1
    if isinstance(answer, tuple) and len(answer) == 1 and isinstance(answer[0], np.ndarray):
        answer = answer[0]                              # np.where(...) of a 1-D condition
    if isinstance(answer, np.ndarray):
        if answer.dtype == bool:
            return ("expected the matrix numbers n, not True/False for each; "
                    "np.flatnonzero(mask) turns a mask into numbers")
        if answer.ndim == 2 and answer.shape[1:] == (1,):
            answer = answer[:, 0]                       # np.argwhere(...) of a 1-D condition
        if answer.ndim != 1:
            return f"expected a list of matrix numbers n (0 to {last}); got shape {answer.shape}"
        answer = answer.tolist()
    if not isinstance(answer, (list, tuple, set, frozenset, range)):
        return f"expected a list of matrix numbers n (0 to {last}); got {got(answer)}"
    values = list(answer)
    for x in values:
        if isinstance(x, (bool, np.bool_)):
            return ("expected the matrix numbers n, not True/False for each; "
                    "np.flatnonzero(mask) turns a mask into numbers")
        if not is_int(x) or not 0 <= x < count:
            return f"expected matrix numbers n from 0 to {last}; got {got(x)}"
    values = [int(x) for x in values if int(x) not in ignore]
    for n in values:
        if values.count(n) > 1:
            return f"matrix {n} is listed {values.count(n)} times"
    for n in values:
        if n not in expected:
            return f"matrix {n} {why_not(n)}"
    if any(n not in values for n in expected):
        return f"every matrix you listed {what}, but some are missing"
    return None
