"""The relations of the printed handouts in TeX, from quatlib's one definition of each: R(q)
(E-39), the four E-42 terms, the six E-43 relations, and which three go with each pivot."""

import sympy as sp

from quatlib.explanation import formula
from quatlib.relations import COMPONENTS


def e39_tex():
    """R(q), E-39, from quatlib's one definition, in TeX: each diagonal entry as the sum of
    ±q_c², the others as written there, 2(q_i q_j − q_s q_k)."""
    from quatlib.relations import rotation_entries
    q = sp.symbols("q_s q_i q_j q_k")
    R = rotation_entries(*q)
    with sp.evaluate(False):
        written = rotation_entries(*q)
    rows = []
    for r in range(3):
        entries = []
        for c in range(3):
            if r == c:
                poly = sp.Poly(R[r][c], *q)
                signs = [poly.coeff_monomial(x**2) for x in q]
                entries.append("".join(("-" if s < 0 else ("" if n == 0 else "+")) + f" {c_}^2 "
                                       for n, (s, c_) in enumerate(zip(signs, COMPONENTS))))
            else:
                entries.append(sp.latex(written[r][c], order="none"))
        rows.append(" & ".join(entries))
    return r"R(q) = \begin{bmatrix} " + r" \\ ".join(rows) + r" \end{bmatrix}"


E43_ORDER = ((0, 1), (0, 2), (0, 3), (1, 2), (2, 3), (1, 3))
"""The six relations of E-43 in the textbook's order (differences, then sums)."""



def aligned(pairs):
    """The E-42/E-43 relations ``K[p][r]`` for ``(p, r)`` in ``pairs``, aligned at "=", in TeX."""
    return r"\begin{aligned} " + r" \\ ".join(
        formula(p, r).replace(" = ", " &= ", 1) for p, r in pairs) + r" \end{aligned}"



def e42_tex():
    return aligned((p, p) for p in range(4))



def e43_tex():
    return aligned(E43_ORDER)



def pivot_relations():
    """For each pivot, the three E-43 relations that contain it: ``[(q_s, [TeX, ...]), ...]``."""
    return [(c, [formula(min(p, r), max(p, r)) for r in range(4) if r != p])
            for p, c in enumerate(COMPONENTS)]
