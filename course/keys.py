"""The answer keys: each exercise's answer, computed from quatlib the way a solution would, and
how the printed answer key shows it. Instructor only: no release ever holds this module.

Each ``key_*`` returns the answer values of one exercise, one per answer variable, in the form
a notebook would assign them; each ``show_*`` turns them into the HTML of the answer key
(`course.handouts`). `course.exercises` pairs them with their exercise.
"""

import html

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


def key_least_pivot_term():
    import sympy as sp
    return (sp.Integer(1),)


def show_least_pivot_term(least):
    return (f"<p><strong>{esc(least)}</strong>: the four terms are 4q_p² ≥ 0 and sum to 4, so "
            "the largest is at least their mean, 1; the eight third-turns (all four terms 1) "
            "reach it.</p>")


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


def key_determinants():
    return (ql.det_exact(ql.cube_rotations()),)


def show_determinants(dets):
    return f"<p>det M = +1 for each of the {len(dets)}: {esc(', '.join(map(str, dets)))}.</p>"


def key_kinds():
    return (list(ql.cube_kinds()),)


def show_kinds(kinds):
    counts = ", ".join(f"{kinds.count(k)} {k}" for k in ql.KINDS)
    return (f"<p>In quatlib's order: {esc(counts)} (the names in the table above).</p>")


def key_by_hand():
    from .checks.homework import M_HAND
    return (ql.from_matrix(M_HAND),)


def show_by_hand(q_hand):
    from .checks.homework import M_HAND
    steps = ql.explain(M_HAND)
    return (f"<p>q_hand = <strong>{esc(quaternion(steps.q))}</strong>, by these steps:</p>"
            f'<div class="math-display">{steps.latex()}</div>')


def key_pivots():
    terms = ql.pivot_terms(ql.cube_rotations())
    return terms, np.argmax(terms, axis=1)


def show_pivots(terms, pivots):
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


def _hidden_e23():
    from .checks.homework import drawn_cases, judge_e23
    from .hidden import Hidden
    return Hidden("e23", _e23_cases, judge_e23, drawn_cases, ("cube",),
                  "the two worked examples, the check's own rotations and your 24")


HIDDEN_E23 = _hidden_e23()
"""The hidden cases of a student's e23: random rotations, rotations 1e-9 short of and past a half-turn
about face, edge, diagonal and random axes, the homework's Example ① and Example E-4 as
printed, the 24 in another order, and a stack; judged as the public check judges (`judge_e23`).
The function also runs on the public check's own draws and on the notebook's ``cube``, so that
the grader can replay the public check."""


def key_failing():
    cube = ql.cube_rotations()
    return ([n for n, M in enumerate(cube) if 1 + np.trace(M) == 0],)    # 4q_s² = 0


def key_pivot_failing():
    return ([],)


def show_pivot_failing(pivot_fails):
    return ("<p><strong>None</strong>: the largest E-42 term is at least 1 for every rotation "
            "(exercise 1.2), so E.2.3 divides by 4q_p ≥ 2.</p>")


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
