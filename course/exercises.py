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
>>> exercise("3.5").call
'check("3.5", fails, cube)'
"""

from collections.abc import Callable
from dataclasses import dataclass, field

from . import keys
from .checks import after_due, homework


@dataclass(frozen=True)
class Exercise:
    """One exercise.

    ``answers`` are the notebook's variables that hold the answer; ``given`` the names of what
    the check also takes, each the answer of an earlier exercise (``("cube", "2.1")``: notebook
    03's ``cube`` is the student's 2.1), so that grading carries errors forward. The check is
    called ``check(*answers, *given)``. ``key()`` is the answer (one value per answer variable)
    on the 24 in quatlib's order, ``show(*answers)`` the HTML the answer key prints for it (None:
    the matrix numbers with their names); ``hidden``, if any, tests a function the student
    wrote on cases they never saw (`course.keys.Hidden`); ``wrong`` holds ``(source of the
    answer cell, start of the check's message)`` pairs, for the tests."""

    id: str
    notebook: str
    answers: tuple
    check: Callable
    key: Callable
    show: Callable | None = None
    given: tuple = ()
    hidden: object = None
    wrong: tuple = field(default=())

    def __post_init__(self):
        if getattr(self.check, "exercise", None) != self.id:
            raise ValueError(f"exercise {self.id}: its check {self.check.__name__} is registered "
                             f"for {getattr(self.check, 'exercise', None)!r}")

    @property
    def call(self):
        """The self-check cell of the notebook: ``check("3.2", pivots, cube)``."""
        names = [*self.answers, *(name for name, _ in self.given)]
        return f'check("{self.id}", {", ".join(names)})'

    def shown(self, *answers):
        """The answer key's HTML for ``answers``."""
        return (self.show or keys.show_numbers)(*answers)


NB01, NB02, NB03, NB04, NB06, NB07 = (
    "01_relations.ipynb", "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb",
    "04_precision.ipynb", "06_omega_phi_kappa.ipynb", "07_library_audit.ipynb")

MY_24 = (("my_24", "2.1"),)
CUBE = (("cube", "2.1"),)
"""The student's own 24 of exercise 2.1: ``my_24`` in notebook 02, ``cube`` in notebook 03."""

EXERCISES = (
    Exercise("1.1", NB01, ("terms", "total"), homework.check_sum_of_terms, keys.key_sum_of_terms,
             keys.show_sum_of_terms,
             wrong=(("terms = [K[0, 0]] * 4\ntotal = 4", "terms[1] is not 4q_i²"),)),
    Exercise("2.1", NB02, ("my_24",), homework.check_24, keys.key_24, keys.show_24,
             wrong=(("my_24 = [ql.from_axis_images(['+y', '-x', '+z'])] * 24",
                     "matrix 0 appears again as matrix 1"),)),
    Exercise("2.2", NB02, ("products",), homework.check_orthogonal, keys.key_orthogonal,
             keys.show_orthogonal, given=MY_24,
             wrong=(("products = np.array(my_24) @ np.array(my_24)", "these are M M, not M Mᵀ"),)),
    Exercise("3.1", NB03, ("q_hand",), homework.check_quaternion_by_hand, keys.key_by_hand,
             keys.show_by_hand,
             wrong=(("q_hand = [np.nan] * 4", "q has NaN or infinity"),)),
    Exercise("3.2", NB03, ("pivots",), homework.check_pivots, keys.key_pivots, keys.show_pivots,
             given=CUBE, wrong=(("pivots = 'q_s'", "expected 24 pivots"),)),
    Exercise("3.3", NB03, ("four_way",), homework.check_four_way_ties, keys.key_four_way_ties,
             keys.show_four_way_ties, given=CUBE,
             wrong=(("four_way = {0: (1, 1, 1, 1)}", "matrix 0 does not tie four ways"),)),
    Exercise("3.4", NB03, ("e23", "q24"), homework.check_all_quaternions,
             keys.key_all_quaternions, keys.show_all_quaternions, given=CUBE,
             hidden=keys.HIDDEN_E23,
             wrong=(("e23 = lambda M: np.array([0.5, -0.5, -0.5, -0.5])\nq24 = None",
                     "e23 on Example E-4 as printed does not give the homework's q"),)),
    Exercise("3.5", NB03, ("fails",), homework.check_failing, keys.key_failing, given=CUBE,
             wrong=(("fails = [0]", "matrix 0 does not fail"),)),
    Exercise("4.1", NB04, ("flips",), after_due.check_sign_flips, keys.key_sign_flips,
             wrong=(("flips = [0]", "matrix 0 is not flipped"),)),
    Exercise("6.1", NB06, ("locked",), after_due.check_gimbal_locked, keys.key_gimbal_locked,
             wrong=(("locked = [0]", "matrix 0 is not locked"),)),
    Exercise("6.2", NB06, ("triples",), after_due.check_locked_angles, keys.key_locked_angles,
             keys.show_locked_angles,
             wrong=(("triples = [(0, 90, 0), (0, 90, 10)]", "triple 0 has φ = 90°"),)),
    Exercise("7.1", NB07, ("hughes_fails",), after_due.check_hughes_failures,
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


def judge(values, hidden=None):
    """Judge every exercise on the answer values of a student's notebooks: ``{id: (status,
    message)}``, for grading. ``values`` is ``{variable name: value}`` per notebook,
    ``{notebook: {name: value}}`` (absent notebook: "missing"; absent variable: "not
    attempted"); ``hidden`` is ``{id: [outcome of each hidden case]}`` (`course.keys.Hidden`).

    The public check is called on the answers and the given (an earlier exercise's answer,
    carried forward); an exercise with hidden cases is correct only if they pass too. A check
    that raises is "error". The statuses are those of `STATUSES`.
    """
    hidden = hidden or {}
    verdicts = {}
    for e in EXERCISES:
        if e.notebook not in values:
            verdicts[e.id] = ("missing", f"{e.notebook} was not handed in")
            continue
        names = values[e.notebook]
        absent = [name for name in e.answers if name not in names]
        if absent:
            verdicts[e.id] = ("not attempted",
                              f"not attempted yet: the notebook defines no {', '.join(absent)}")
            continue
        given = [values.get(exercise(source).notebook, {}).get(exercise(source).answers[0])
                 for _, source in e.given]
        try:
            verdict = e.check(*(names[name] for name in e.answers), *given)
            status, message = verdict.status, " ".join(verdict.message.split())
        except Exception as error:                       # a broken answer must not stop grading
            status, message = "error", (f"the check raised {type(error).__name__}: "
                                        f"{' '.join(str(error).split())}")
        if e.hidden is not None and status == "correct":
            failed = e.hidden.judge(hidden.get(e.id))
            if failed:
                status, message = "wrong", f"{message}; but {failed}"
        verdicts[e.id] = (status, message)
    return verdicts


STATUSES = ("correct", "wrong", "not attempted", "error", "missing")
"""The only statuses a gradebook holds."""
