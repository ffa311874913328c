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
    K = ql.symbolic.relation_matrix()
    return (K[0, 0] + K[1, 1] + K[2, 2] + K[3, 3],)


def show_sum_of_terms(total):
    import sympy as sp
    return (f"<p>$K_{{00}} + K_{{11}} + K_{{22}} + K_{{33}} = {sp.latex(total)}$, which "
            f"sympy expands to <strong>{esc(sp.expand(total))}</strong>.</p>")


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


def key_quaternion_18():
    return (ql.from_matrix(ql.cube_rotations()[18]),)


def show_quaternion_18(q18):
    steps = ql.explain(ql.cube_rotations()[18])
    return (f"<p>q18 = <strong>{esc(quaternion(steps.q))}</strong>, by these steps:</p>"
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
    return (ql.from_matrix(ql.cube_rotations()),)


def show_all_quaternions(q24):
    return "<p>The q column of the table above, in <code>cube</code>'s order.</p>"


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
    from .checks import LOCKED_MATRIX
    return ([tuple(float(a) for a in np.degrees(ql.to_opk(LOCKED_MATRIX, at_lock=kappa)))
             for kappa in (0, np.pi / 2)],)


def show_locked_angles(triples):
    return "<p>" + " and ".join(
        esc("(ω, φ, κ) = (" + ", ".join(degrees(a) for a in t) + ")") for t in triples) + "</p>"


def key_hughes_failures():
    from .audit import conversions, failures
    from .checks import HUGHES
    return (failures(ql.cube_rotations(), {HUGHES: conversions()[HUGHES]})[HUGHES],)
