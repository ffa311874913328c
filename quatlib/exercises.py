"""The exercises of the course notebooks, in one table that grading, the student edition and
the tests all read.

An exercise is, in its notebook: a heading ``### Exercise N.M: ...`` stating the question, a
cell where the student assigns the answer variables (``fails = None``), a cell that checks
them, ``ql.check("N.M", fails)``, and the solution, in cells tagged ``solution``. A new
exercise registers by adding one line to `EXERCISES`, and its check function to
`quatlib.checks`.

Examples
--------
>>> check("3.5", None)
not attempted yet: replace the None with the list of matrix numbers n that fail
>>> [e.id for e in exercises_of("02_the_24_matrices.ipynb")]
['2.1', '2.2']
"""

import sys
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from . import checks


@dataclass(frozen=True)
class Exercise:
    """One exercise: ``check(*answers)`` judges the notebook variables named ``answers``;
    ``answer()`` is what its check counts as right, one value per variable (for an answer
    key, built by the instructor), computed the way the check computes it."""

    id: str
    notebook: str
    answers: tuple
    check: Callable
    answer: Callable


NB01, NB02, NB03, NB04, NB06, NB07 = (
    "01_relations.ipynb", "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb",
    "04_precision.ipynb", "06_omega_phi_kappa.ipynb", "07_library_audit.ipynb")

EXERCISES = (
    Exercise("1.1", NB01, ("total",), checks.check_sum_of_terms,
             checks.answer_sum_of_terms),
    Exercise("2.1", NB02, ("my_24",), checks.check_24,
             checks.answer_24),
    Exercise("2.2", NB02, ("products",), checks.check_orthogonal,
             checks.answer_orthogonal),
    Exercise("3.1", NB03, ("q18",), checks.check_quaternion_18,
             checks.answer_quaternion_18),
    Exercise("3.2", NB03, ("pivots",), checks.check_pivots,
             checks.answer_pivots),
    Exercise("3.3", NB03, ("four_way",), checks.check_four_way_ties,
             checks.answer_four_way_ties),
    Exercise("3.4", NB03, ("q24",), checks.check_all_quaternions,
             checks.answer_all_quaternions),
    Exercise("3.5", NB03, ("fails",), checks.check_failing,
             checks.answer_failing),
    Exercise("4.1", NB04, ("flips",), checks.check_sign_flips,
             checks.answer_sign_flips),
    Exercise("6.1", NB06, ("locked",), checks.check_gimbal_locked,
             checks.answer_gimbal_locked),
    Exercise("6.2", NB06, ("triples",), checks.check_locked_angles,
             checks.answer_locked_angles),
    Exercise("7.1", NB07, ("hughes_fails",), checks.check_hughes_failures,
             checks.answer_hughes_failures),
)
"""Every exercise, in the order of the notebooks."""


def exercise(id):
    """The `Exercise` with this id ("3.5"), or ValueError listing the ids there are."""
    for e in EXERCISES:
        if e.id == id:
            return e
    raise ValueError(f"expected an exercise id, one of {', '.join(e.id for e in EXERCISES)}; "
                     f"got {id!r}")


def exercises_of(notebook):
    """The exercises of one notebook (its file name), in order."""
    return [e for e in EXERCISES if e.notebook == notebook]


_last_wrong = {}
"""Exercise id -> a fingerprint of the last wrong answer checked, to notice a repeat."""


def _fingerprint(answers):
    with np.printoptions(threshold=sys.maxsize):
        return repr(answers)


def check(id, *answers, hint=False):
    """Check the answer to exercise ``id``: a `quatlib.checks.Verdict`, shown as one line.

    A wrong answer's message names the first wrong step. With ``hint=True``, or when the
    same wrong answer is checked again, the verdict adds the next hint (often which quatlib
    function prints the full solution).
    """
    e = exercise(id)
    if len(answers) != len(e.answers):
        raise ValueError(f"exercise {id} takes {len(e.answers)} answer(s), "
                         f"{', '.join(e.answers)}; got {len(answers)}")
    verdict = e.check(*answers)
    if verdict.status != "wrong":
        _last_wrong.pop(id, None)
        return verdict
    fingerprint = _fingerprint(answers)
    repeated = _last_wrong.get(id) == fingerprint
    _last_wrong[id] = fingerprint
    if verdict.hint and (hint or repeated):
        return replace(verdict, message=f"{verdict.message} (hint: {verdict.hint})")
    return verdict


def judge(namespace, notebook):
    """Judge every exercise of ``notebook`` on the variables in ``namespace`` (a notebook's
    globals, after it ran): ``{id: (status, message)}``, for grading.

    A missing answer variable is "not attempted"; a check that raises is "error". The
    checks are called directly, without `check`'s hints.

    Examples
    --------
    >>> judge({"my_24": None}, "02_the_24_matrices.ipynb")["2.2"]
    ('not attempted', 'not attempted yet: the notebook defines no products')
    """
    verdicts = {}
    for e in exercises_of(notebook):
        absent = [name for name in e.answers if name not in namespace]
        if absent:
            verdicts[e.id] = ("not attempted",
                              f"not attempted yet: the notebook defines no {', '.join(absent)}")
            continue
        try:
            verdict = e.check(*(namespace[name] for name in e.answers))
            verdicts[e.id] = (verdict.status, " ".join(verdict.message.split()))
        except Exception as error:                       # a broken answer must not stop grading
            verdicts[e.id] = ("error", f"the check raised {type(error).__name__}: "
                                       f"{' '.join(str(error).split())}")
    return verdicts
