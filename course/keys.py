"""The answer keys: each exercise's answer, computed from quatlib the way a solution would, and
how the printed answer key shows it. Instructor only: no release ever holds this module.

Each ``key_*`` returns the answer values of one exercise, one per answer variable, in the form
a notebook would assign them; each ``show_*`` turns them into the HTML of the answer key
(`course.handouts`). `course.exercises` pairs them with their exercise.
"""

import html
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import quatlib as ql

# --- how the key writes things --------------------------------------------------------------


def esc(text):
    return html.escape(str(text), quote=True)


def number(x):
    """An exact number as the key writes it: 1/2, −√2/2, 0."""
    import sympy as sp
    return sp.sstr(sp.nsimplify(x)).replace("sqrt(2)", "√2").replace("sqrt(3)", "√3") \
        .replace("-", "−")


def quaternion(q):
    return "(" + ", ".join(number(x) for x in q) + ")"


def degrees(x):
    x = round(float(x), 9) + 0.0
    return f"{x:g}°".replace("-", "−")


def show_numbers(numbers):
    """Matrix numbers with their names: ``7, 8 (7: face half-turn 180° about +x; ...)``."""
    names = ql.cube_names()
    listed = "; ".join(f"{n}: {names[n]}" for n in numbers)
    return f"<p>{esc(', '.join(map(str, numbers)))} ({esc(listed)})</p>"


# --- the keys, by notebook --------------------------------------------------------------------


def key_sum_of_terms():
    import sympy as sp
    K = ql.symbolic.relation_matrix()
    terms = [K[p, p] for p in range(4)]
    return terms, sp.expand(sum(terms))


def show_sum_of_terms(terms, total):
    import sympy as sp
    return (f"<p>${' + '.join(f'({sp.latex(x)})' for x in terms)} = {sp.latex(total)}$: the "
            f"four E-42 terms sum to <strong>{esc(total)}</strong>.</p>")


def key_24():
    P = ql.signed_permutations()
    return (P[ql.det_exact(P) == 1],)


def show_24(matrices):
    return (f"<p>The {len(matrices)} matrices of the table above (<code>ql.cube_rotations()"
            "</code>), in any order.</p>")


def key_orthogonal():
    cube = ql.cube_rotations()
    return (cube @ cube.transpose(0, 2, 1),)


def show_orthogonal(products):
    identity = all((P == np.eye(3, dtype=int)).all() for P in products)
    return (f"<p>M Mᵀ = I for each of the {len(products)}: "
            f"{'every product is exactly the identity' if identity else 'NOT ALL I'}.</p>")


def key_by_hand():
    from .checks.homework import M_HAND
    return (ql.from_matrix(M_HAND),)


def show_by_hand(q_hand):
    from .checks.homework import M_HAND
    steps = ql.explain(M_HAND)
    return (f"<p>q_hand = <strong>{esc(quaternion(steps.q))}</strong>, by these steps:</p>"
            f'<div class="math-display">{steps.latex()}</div>')


def key_pivots():
    return (np.argmax(ql.pivot_terms(ql.cube_rotations()), axis=1),)


def show_pivots(pivots):
    groups = [f"{c}: {', '.join(str(n) for n in range(24) if pivots[n] == p)}"
              for p, c in enumerate(ql.COMPONENTS)]
    return "<p>" + "<br>".join(esc(g) for g in groups) + "</p>"


def key_four_way_ties():
    cube = ql.cube_rotations()
    terms = ql.pivot_terms(cube)
    tied = np.flatnonzero((terms == terms[:, [0]]).all(axis=1))
    return ({int(n): tuple(int(s) for s in np.sign(ql.from_matrix(cube[n]))) for n in tied},)


def show_four_way_ties(signs):
    rows = [f"{n}: ({', '.join(f'{s:+d}' for s in each)})" for n, each in signs.items()]
    return "<p>" + "<br>".join(esc(r) for r in rows) + "</p>"


def key_all_quaternions():
    return ql.from_matrix, ql.from_matrix(ql.cube_rotations())


def show_all_quaternions(e23, q24):
    return ("<p>Algorithm E.2.3 as a function (<code>ql.from_matrix</code>), and the q column "
            "of the table above, in <code>cube</code>'s order.</p>")


# --- the hidden tests of a student's E.2.3 -----------------------------------------------------

@dataclass(frozen=True)
class Hidden:
    """Cases a student never saw, for a function they wrote: ``function`` is its variable
    in the notebook; ``cases()`` gives ``(description, input)`` pairs, each input one call;
    `judge` says in words which kind of case failed, never the expected value."""

    function: str
    cases: Callable

    def inputs(self):
        return [x for _, x in self.cases()]

    def judge(self, outcomes):
        """None if every case passed, else what failed, in one line. ``outcomes`` holds, per
        case, ``{"value": q}``, ``{"raised": "TypeError: ..."}`` or ``{"timeout": True}``; None
        if the cases could not be run."""
        cases = self.cases()
        if outcomes is None or len(outcomes) != len(cases):
            return f"its hidden cases could not be run on {self.function}"
        failed = [(what, problem) for (what, M), outcome in zip(cases, outcomes)
                  for problem in [_judge_e23(M, outcome)] if problem]
        if not failed:
            return None
        what, problem = failed[0]
        return (f"{len(failed)} of the {len(cases)} hidden cases of {self.function} fail; the "
                f"first, {what}: {problem}")


def _judge_e23(M, outcome):
    """What is wrong with one outcome of e23 on M (one matrix or a stack), in words; None if right."""
    if "timeout" in outcome:
        return "it did not finish in time"
    if "raised" in outcome:
        return f"it raised {outcome['raised'][:80]}"
    expected = ql.from_matrix(M)
    try:
        q = np.asarray(outcome.get("value"), dtype=float)
    except (TypeError, ValueError):
        return "it returned something that is not numbers"
    if q.shape != expected.shape:
        return f"it returned shape {q.shape}, not {expected.shape}"
    if not np.isfinite(q).all():
        return "it returned NaN or infinity (a division by zero?)"
    for q1, e1 in zip(q.reshape(-1, 4), expected.reshape(-1, 4)):
        if np.abs(q1 - e1).max() <= 1e-6:
            continue
        if np.abs(q1 + e1).max() <= 1e-6:
            return "right up to sign: E.2.3 takes the pivot's root positive"
        if np.abs(np.abs(q1) - np.abs(e1)).max() <= 1e-6:
            c = ql.COMPONENTS[int(np.flatnonzero(np.sign(q1) != np.sign(e1))[0])]
            return f"the sign of {c} is wrong"
        c = ql.COMPONENTS[int(np.argmax(np.abs(np.abs(q1) - np.abs(e1))))]
        return f"{c} is wrong by more than rounding (is the pivot the largest term?)"
    return None


def _e23_cases():
    rng = np.random.default_rng(20130)
    cases = [("a random rotation", ql.to_matrix(q / np.linalg.norm(q)))
             for q in rng.standard_normal((5, 4))]
    axes = [("a face axis", [1, 0, 0]), ("an edge axis", [1, 1, 0]), ("an edge axis", [0, 1, -1]),
            ("a body diagonal", [1, -1, 1]), ("a random axis", rng.standard_normal(3))]
    for name, axis in axes:
        for how, angle in (("short of", np.pi - 1e-9), ("past", np.pi + 1e-9)):
            M = ql.to_matrix(ql.from_axis_angle(axis, angle))
            cases.append((f"a rotation 1e-9 {how} a half-turn about {name}", M))
    from .checks.homework import EXAMPLE_1, EXAMPLE_E4
    cases.append(("Example ① of the homework", EXAMPLE_1))
    cases.append(("Example E-4 as printed (8 digits, not exactly orthogonal)", EXAMPLE_E4))
    cube = ql.cube_rotations()
    cases += [("one of the 24, given in another order", M) for M in cube[rng.permutation(24)]]
    stack = ql.to_matrix(ql.from_axis_angle(rng.standard_normal((5, 3)), [0.3, 3.1, 1.0, 2.0,
                                                                        np.pi]))
    cases.append(("a stack of 5 rotations, shape (5, 3, 3)", stack))
    return cases


HIDDEN_E23 = Hidden("e23", _e23_cases)
"""Exercise 3.4's hidden cases: random rotations, rotations 1e-9 short of and past a half-turn
about face, edge, diagonal and random axes, the homework's Example ① and Example E-4 as
printed (so that the public check can try them on what the student's function gave), the 24
in another order, and a stack."""


def key_failing():
    cube = ql.cube_rotations()
    return ([n for n, M in enumerate(cube) if 1 + np.trace(M) == 0],)    # 4q_s² = 0


def key_sign_flips():
    from .audit import scipy_from_matrix
    cube = ql.cube_rotations()
    ours, theirs = ql.from_matrix(cube), scipy_from_matrix(cube)
    return ([int(n) for n in np.flatnonzero((ours * theirs).sum(axis=-1) < 0)],)


def key_gimbal_locked():
    return ([int(n) for n in np.flatnonzero(np.abs(ql.cube_rotations()[:, 2, 0]) == 1)],)


def key_locked_angles():
    from .checks.after_due import LOCKED_MATRIX
    return ([tuple(float(a) for a in np.degrees(ql.to_opk(LOCKED_MATRIX, at_lock=kappa)))
             for kappa in (0, np.pi / 2)],)


def show_locked_angles(triples):
    return "<p>" + " and ".join(
        esc("(ω, φ, κ) = (" + ", ".join(degrees(a) for a in t) + ")") for t in triples) + "</p>"


def key_hughes_failures():
    from .audit import conversions, failures
    from .checks.after_due import HUGHES
    return (failures(ql.cube_rotations(), {HUGHES: conversions()[HUGHES]})[HUGHES],)
