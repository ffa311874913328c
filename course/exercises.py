"""Every exercise of the course, declared once; grading, the editions, the handouts and the tests
all read `EXERCISES`. Instructor only: a release holds the public checks, never this module.

An exercise is, in its notebook: a heading ``### Exercise N.M: ...`` stating the question, a
cell where the student assigns the answer variables (``fails = None``), a cell that checks
them, ``check("N.M", fails)``, and the solution, in cells tagged ``solution``. Its
declaration says the rest: which notebook, which variables, its public self-check
(`course.checks`), its answer key (`course.keys`) and how the key shows it, and wrong
answers with the start of what the check says of each, for the tests. Adding an exercise is
its notebook cells, its check, and one `Exercise` here.

Examples
--------
>>> [e.id for e in exercises_of("02_the_24_matrices.ipynb")]
['2.1', '2.2']
>>> exercise("3.5").answers
('fails',)
"""

from collections.abc import Callable
from dataclasses import dataclass, field

from . import checks, keys


@dataclass(frozen=True)
class Exercise:
    """One exercise. ``check(*answers)`` is its public self-check, ``key()`` its answer (one
    value per answer variable), ``show(*answers)`` the HTML the answer key prints for it
    (None: the matrix numbers with their names); ``wrong`` holds ``(source of the answer
    cell, start of the check's message)`` pairs, for the tests."""

    id: str
    notebook: str
    answers: tuple
    check: Callable
    key: Callable
    show: Callable | None = None
    wrong: tuple = field(default=())

    def __post_init__(self):
        if getattr(self.check, "exercise", None) != self.id:
            raise ValueError(f"exercise {self.id}: its check {self.check.__name__} is registered "
                             f"for {getattr(self.check, 'exercise', None)!r}")

    def shown(self, *answers):
        """The answer key's HTML for ``answers``."""
        return (self.show or keys.show_numbers)(*answers)


NB01, NB02, NB03, NB04, NB06, NB07 = (
    "01_relations.ipynb", "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb",
    "04_precision.ipynb", "06_omega_phi_kappa.ipynb", "07_library_audit.ipynb")

EXERCISES = (
    Exercise("1.1", NB01, ("total",), checks.check_sum_of_terms, keys.key_sum_of_terms,
             keys.show_sum_of_terms,
             wrong=(("total = K[0, 0] + K[1, 1]", "the sum expands to 2*m11 + 2"),)),
    Exercise("2.1", NB02, ("my_24",), checks.check_24, keys.key_24, keys.show_24,
             wrong=(("my_24 = [np.eye(3)] * 24", "matrix 0 appears again as matrix 1"),)),
    Exercise("2.2", NB02, ("products",), checks.check_orthogonal, keys.key_orthogonal,
             keys.show_orthogonal,
             wrong=(("products = cube @ cube", "these are M M, not M Mᵀ"),)),
    Exercise("3.1", NB03, ("q18",), checks.check_quaternion_18, keys.key_quaternion_18,
             keys.show_quaternion_18,
             wrong=(("q18 = [np.nan] * 4", "q has NaN or infinity"),)),
    Exercise("3.2", NB03, ("pivots",), checks.check_pivots, keys.key_pivots, keys.show_pivots,
             wrong=(("pivots = 'q_s'", "expected 24 pivots"),)),
    Exercise("3.3", NB03, ("four_way",), checks.check_four_way_ties, keys.key_four_way_ties,
             keys.show_four_way_ties,
             wrong=(("four_way = {0: (1, 1, 1, 1)}", "matrix 0 does not tie four ways"),)),
    Exercise("3.4", NB03, ("q24",), checks.check_all_quaternions, keys.key_all_quaternions,
             keys.show_all_quaternions,
             wrong=(("q24 = -ql.from_matrix(cube)", "24 of your 24 are wrong"),)),
    Exercise("3.5", NB03, ("fails",), checks.check_failing, keys.key_failing,
             wrong=(("fails = [0]", "matrix 0 does not fail"),)),
    Exercise("4.1", NB04, ("flips",), checks.check_sign_flips, keys.key_sign_flips,
             wrong=(("flips = [0]", "matrix 0 is not flipped"),)),
    Exercise("6.1", NB06, ("locked",), checks.check_gimbal_locked, keys.key_gimbal_locked,
             wrong=(("locked = [0]", "matrix 0 is not locked"),)),
    Exercise("6.2", NB06, ("triples",), checks.check_locked_angles, keys.key_locked_angles,
             keys.show_locked_angles,
             wrong=(("triples = [(0, 90, 0), (0, 90, 10)]", "triple 0 has φ = 90°"),)),
    Exercise("7.1", NB07, ("hughes_fails",), checks.check_hughes_failures,
             keys.key_hughes_failures,
             wrong=(("hughes_fails = [0]", "matrix 0 is right"),)),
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


def notebooks():
    """The notebooks that have exercises, in order."""
    return list(dict.fromkeys(e.notebook for e in EXERCISES))


def judge(namespace, notebook):
    """Judge every exercise of ``notebook`` on the variables in ``namespace`` (a notebook's
    globals, after it ran): ``{id: (status, message)}``, for grading.

    A missing answer variable is "not attempted"; a check that raises is "error". The
    checks are called directly, without the hints of `course.checks.check`.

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
