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
['2.1', '2.2', '2.3', '2.4']
>>> exercise("3.5").call
'check("3.5", fails, cube)'
"""

from collections.abc import Callable
from dataclasses import dataclass

from . import keys
from .checks import after_due, homework


@dataclass(frozen=True)
class Exercise:
    """One exercise.

    ``answers`` are the notebook's variables that hold the answer; ``given`` the variables of
    the same notebook that the check also takes, each the answer of an earlier exercise
    (``("cube", "2.1")``: notebook 03's ``cube`` is the student's 2.1, as notebook 02 saved it),
    so that grading carries errors forward, and judges what the notebook's own self-check
    judged. The check is called ``check(*answers, *given)``. ``key()`` is the answer (one
    value per answer variable) on the 24 in quatlib's order, ``show(*answers)`` the HTML the
    answer key prints for it (None: the matrix numbers with their names); ``hidden``, if any,
    tests a function the student wrote on cases they never saw (`course.hidden.Hidden`).
    ``giveaways`` are what would tell a student the answer before they solve it (its result,
    or the fact that gives it at once):
    regular expressions, matched case-insensitively, that the tests look for in everything a
    release holds and find in the instructor's notebooks. ``right`` and ``wrong`` hold
    ``(source of the answer cell, start of the check's message)`` pairs: forms of a right
    answer a student writes, and wrong answers, for the tests. ``points`` is what the exercise is worth (`credit`
    says how much of it a verdict earns)."""

    id: str
    notebook: str
    answers: tuple
    check: Callable
    key: Callable
    show: Callable | None = None
    given: tuple = ()
    hidden: object = None
    giveaways: tuple = ()
    right: tuple = ()
    wrong: tuple = ()
    points: float = 1

    def __post_init__(self):
        if not (isinstance(self.points, (int, float)) and 0 < self.points < float("inf")):
            raise ValueError(f"exercise {self.id}: expected points > 0; got {self.points!r}")
        if getattr(self.check, "exercise", None) != self.id:
            raise ValueError(f"exercise {self.id}: its check {self.check.__name__} is registered "
                             f"for {getattr(self.check, 'exercise', None)!r}")

    @property
    def call(self):
        """The self-check cell of the notebook: ``check("3.2", terms, pivots, cube)``."""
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

E23_LISTS = """\
from quatlib.relations import relation_entries

def e23(M):
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        return [e23(m) for m in M]
    K = np.array(relation_entries(M.tolist()))
    p = int(np.argmax(np.diag(K)))
    return list(K[p] / (2 * np.sqrt(K[p, p])))

q24 = [list(q) for q in e23(cube)]"""
"""Exercise 3.4 with the release's E-42/E-43 table and lists, not arrays: a right answer in
another form."""

EXERCISES = (
    Exercise("1.1", NB01, ("terms", "total"), homework.check_sum_of_terms, keys.key_sum_of_terms,
             keys.show_sum_of_terms,
             right=(("terms = K.diagonal()\ntotal = sp.simplify(sum(terms))", "correct: your four"),
                    ("m11, m22, m33 = sp.symbols('m11 m22 m33')\n"
                     "terms = [1 + m11 + m22 + m33, 1 + m11 - m22 - m33, 1 - m11 + m22 - m33, "
                     "1 - m11 - m22 + m33]\ntotal = 4", "correct: your four"),
                    ("import numpy as np\nterms = np.array([K[p, p] for p in range(4)])\n"
                     "total = sp.expand(terms.sum())", "correct: your four"),
                    ("terms = tuple(K[p, p] for p in range(4))\ntotal = K.trace()", "correct")),
             giveaways=(r"sums? to (exactly )?4", r"add up to 4", r"sum is (exactly )?4",
                        r"= 4 for (every|any)"),
             wrong=(("terms = [K[0, 0]] * 4\ntotal = 4", "terms[1] is not 4q_i²"),)),
    Exercise("1.2", NB01, ("least",), homework.check_least_pivot_term, keys.key_least_pivot_term,
             keys.show_least_pivot_term,
             right=(("least = total / 4", "correct: four terms"), ("least = 1.0", "correct"),
                    ("least = sp.Rational(4, 4)", "correct")),
             giveaways=(r"largest (term |one )?is (at least|never below) 1",
                        r"cannot all be below 1", r"never divides by zero", r"least = 1\b"),
             wrong=(("least = 0", "if the largest term were 0"),
                    ("least = 4", "the largest term can be less than 4"))),
    Exercise("2.1", NB02, ("my_24",), homework.check_24, keys.key_24, keys.show_24,
             giveaways=(r"\+x \+z -y", r"\+y \+z \+x", r"-x -z -y", r"\+z -y \+x"),
             wrong=(("my_24 = [ql.from_axis_images(['+y', '-x', '+z'])] * 24",
                     "matrix 0 appears again as matrix 1"),)),
    Exercise("2.2", NB02, ("products",), homework.check_orthogonal, keys.key_orthogonal,
             keys.show_orthogonal, given=MY_24,
             right=(("products = [np.array(M) @ np.array(M).T for M in my_24]",
                     "correct: M Mᵀ = I for all 24, exactly"),
                    ("products = np.einsum('nij,nkj->nik', np.array(my_24, dtype=float), "
                     "np.array(my_24, dtype=float))",
                     "correct: M Mᵀ = I for all 24, to rounding")),
             giveaways=(r"M Mᵀ = I for all 24", r"every (one|M) (is )?orthogonal",
                        r"all 24 are orthogonal"),
             wrong=(("products = np.array(my_24) @ np.array(my_24)",
                     "these are M M, not M Mᵀ"),)),
    Exercise("2.3", NB02, ("dets",), homework.check_determinants, keys.key_determinants,
             keys.show_determinants, given=MY_24,
             right=(("dets = ql.det_exact(np.array(my_24))",
                     "correct: det M = +1 for each of your 24, exactly"),
                    ("dets = [round(np.linalg.det(M)) for M in my_24]",
                     "correct: det M = +1 for each"),
                    ("dets = np.linalg.det(np.array(my_24, dtype=float))",
                     "correct: det M = +1 for each of your 24, to rounding")),
             giveaways=(r"\[1( 1){23}\]", r"det M = \+1 for (all|each of the) 24"),
             wrong=(("dets = [1] * 23 + [-1]", "det 23 is not det M of your matrix 23"),)),
    Exercise("2.4", NB02, ("kinds",), homework.check_kinds, keys.key_kinds, keys.show_kinds,
             given=MY_24,
             giveaways=(r"\b1 identity, 6 quarter-turns?",
                        r"'identity', 'quarter-turn', 'quarter-turn'"),
             wrong=(("kinds = ['identity'] * 24", "matrix 1 is no identity"),)),
    Exercise("3.1", NB03, ("q_hand",), homework.check_quaternion_by_hand, keys.key_by_hand,
             keys.show_by_hand,
             right=(("q_hand = sp.Matrix([0, sp.sqrt(2) / 2, sp.sqrt(2) / 2, 0])", "correct"),
                    ("q_hand = np.array([[0], [0.707], [0.707], [0]])", "correct"),
                    ("q_hand = [0, 0.707, 0.707, 0]", "correct"),
                    ("q_hand = sp.Quaternion(0, sp.sqrt(2) / 2, sp.sqrt(2) / 2, 0)", "correct")),
             giveaways=(r"√2/2, √2/2, 0\)", r"sqrt\(2\)/2, sqrt\(2\)/2, 0\)",
                        r"0\.70710678\s*,?\s+0\.70710678\s*,?\s+0"),
             wrong=(("q_hand = [np.nan] * 4", "q has NaN or infinity"),)),
    Exercise("3.2", NB03, ("terms", "pivots"), homework.check_pivots, keys.key_pivots,
             keys.show_pivots, given=CUBE,
             right=(("terms = [[1 + M[0][0] + M[1][1] + M[2][2], 1 + M[0][0] - M[1][1] - M[2][2], "
                     "1 - M[0][0] + M[1][1] - M[2][2], 1 - M[0][0] - M[1][1] + M[2][2]] "
                     "for M in cube]\n"
                     "pivots = [['q_s', 'q_i', 'q_j', 'q_k'][t.index(max(t))] for t in terms]",
                     "correct: q_s for 15"),),
             giveaways=(r"q_s for 15", r"q_i for 5"),
             wrong=(("terms = np.ones((24, 4))\npivots = 'q_s'", "terms[0, 0] is not 4q_s²"),
                    ("terms = np.array([[1 + M[0, 0] + M[1, 1] + M[2, 2], 1 + M[0, 0] - M[1, 1] - "
                     "M[2, 2], 1 - M[0, 0] + M[1, 1] - M[2, 2], 1 - M[0, 0] - M[1, 1] + M[2, 2]] "
                     "for M in cube])\npivots = 'q_s'", "expected 24 pivots"))),
    Exercise("3.3", NB03, ("four_way",), homework.check_four_way_ties, keys.key_four_way_ties,
             keys.show_four_way_ties, given=CUBE,
             giveaways=(r"third-turns? .{0,40}tie four ways", r"tie four ways.{0,40}third-turn",
                        r"\b(8|eight) third-turns", r"10: \(1, 1, 1, 1\)"),
             wrong=(("four_way = {0: (1, 1, 1, 1)}", "matrix 0 does not tie four ways"),)),
    Exercise("3.4", NB03, ("e23", "q24"), homework.check_all_quaternions,
             keys.key_all_quaternions, keys.show_all_quaternions, given=CUBE,
             hidden=keys.HIDDEN_E23,
             right=((E23_LISTS, "correct: e23 gives the homework's q"),),
             giveaways=(r"all 24 give R\(q\) = M",),
             wrong=(("e23 = lambda M: np.array([0.5, -0.5, -0.5, -0.5])\nq24 = None",
                     "e23 on Example E-4 as printed does not give the homework's q"),)),
    Exercise("3.5", NB03, ("fails",), homework.check_failing, keys.key_failing, given=CUBE,
             right=(("fails = {int(n) for n in np.flatnonzero(1 + np.trace(cube, axis1=1, axis2=2)"
                     " == 0)}", "correct: dividing by q_s fails"),),
             giveaways=(r"\b(9|nine) half-turns", r"(every|each|all) half-turns?",
                        r"the half-turns", r"7, 8, 9, 18", r"7[–-]9", r"18[–-]23",
                        r"(fails?|breaks? down) (on|at) (a |the )?(half-turn|180)",
                        r"cos\s*90°\s*=\s*0", r"breaks? down at 180", r"q_s = 0 at"),
             wrong=(("fails = [0]", "matrix 0 does not fail"),)),
    Exercise("3.6", NB03, ("pivot_fails",), homework.check_pivot_failing, keys.key_pivot_failing,
             keys.show_pivot_failing, given=CUBE,
             right=(("pivot_fails = np.array([], dtype=int)", "correct: the largest E-42 term"),
                    ("pivot_fails = set()", "correct")),
             giveaways=(r"\bnone (of the 24 )?fails", r"no case fails", r"never fails",
                        r"with the pivot, no\b"),
             wrong=(("pivot_fails = [7]", "matrix 7 does not fail"),)),
    Exercise("4.1", NB04, ("flips",), after_due.check_sign_flips, keys.key_sign_flips,
             giveaways=(r"\b(7|seven) of the 24", r"each of the seven", r"2, 4, 6, 11",
                        r"disagree in sign on", r"negative quarter-turns"),
             wrong=(("flips = [0]", "matrix 0 is not flipped"),)),
    Exercise("6.1", NB06, ("locked",), after_due.check_gimbal_locked, keys.key_gimbal_locked,
             giveaways=(r"3, 4, 11, 12", r"\b(8|eight) of (the )?24\b", r"these (8|eight) have",
                        r"onto (\$\\pm |±)Z"),
             wrong=(("locked = [0]", "matrix 0 is not locked"),)),
    Exercise("6.2", NB06, ("triples",), after_due.check_locked_angles, keys.key_locked_angles,
             keys.show_locked_angles,
             giveaways=(r"ω\s*[−-]\s*κ\s*=\s*60", r"κ\s*\+\s*60", r"\(60(\.0*)?, -90",
                        r"sin\(kappa - omega\)"),
             wrong=(("triples = [(0, 90, 0), (0, 90, 10)]", "triple 0 has φ = 90°"),)),
    Exercise("7.1", NB07, ("hughes_fails",), after_due.check_hughes_failures,
             keys.key_hughes_failures,
             giveaways=(r"\b19,\s*21,?\s*(and\s*)?23\b",
                        r"\+x\s*[-−]\s*y,\s*\+x\s*[-−]\s*z,?\s*(and\s*)?\+y\s*[-−]\s*z",
                        r"fails on 3\b", r"mixed signs", r"opposite signs", r"mirrored axis",
                        r"prediction = table"),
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


def of_release(release):
    """The exercises of the notebooks of a release (`course.edition.Release`), in order."""
    return [e for e in EXERCISES if e.notebook in release.notebooks]


PARTIAL_CREDIT = ("an exercise with hidden cases whose public check passes but some hidden "
                  "cases fail earns half its points, plus the other half in proportion to the "
                  "hidden cases passed")
"""The one rule of partial credit; every other verdict earns all of an exercise's points
(correct) or none."""


def credit(e, status, hidden=None):
    """The fraction of exercise ``e``'s points a verdict earns (`PARTIAL_CREDIT`): 1 when
    ``status`` is "correct"; for ``hidden`` ``(failed, total)``, the count of hidden cases
    that failed where the public check passed, one half plus half the share passed; else 0.

    >>> credit(exercise("3.4"), "wrong", (10, 40))
    0.875
    """
    if status == "correct":
        return 1.0
    if hidden is not None and e.hidden is not None:
        failed, total = hidden
        return 0.5 + 0.5 * (total - failed) / total if total else 0.5
    return 0.0


def judge(e, answers, given, outcomes=None):
    """The verdict ``(status, message, credit)`` of exercise ``e`` on the student's answer
    values (``credit``: the fraction of its points it earns, `credit`), for
    grading: ``answers`` holds one value per answer variable, ``given`` one per `given` (the
    earlier exercise's answer, carried forward), ``outcomes`` what the student's function did
    on the exercise's hidden inputs (`course.keys.Hidden`), if it has them.

    The public check judges first; an exercise with hidden cases is correct only if they pass
    too, and its message then says what held and what did not. A check that raises is
    "error". Whether the exercise can be judged at all (its notebook handed in, its cells run,
    its variables defined) is the grader's to decide (`course.grade`).
    """
    try:
        verdict = e.check(*answers, *given)
        status, message = verdict.status, " ".join(verdict.message.split())
    except Exception as error:                       # a broken answer must not stop grading
        return "error", (f"the check raised {type(error).__name__}: "
                         f"{' '.join(str(error).split())}"), 0.0
    if e.hidden is not None and status == "correct":
        failed, total = e.hidden.judge(outcomes)
        if failed:
            what, problem = failed[0]
            message = (f"{e.hidden.checked}: right; hidden cases: {len(failed)} of {total} "
                       f"wrong; the first, {what}: {problem}")
            return "wrong", message, credit(e, "wrong", (len(failed), total))
    return status, message, credit(e, status)


STATUSES = ("correct", "wrong", "not attempted", "error", "missing")
"""The only statuses a gradebook holds."""
