"""Algorithm E.2.3 shown step by step for one matrix, the way the homework works Example ①.

The lines' formulas (which m's, in which order, with which signs) are the one definition of
E-42 and E-43 as written, `quatlib.relations.FORMULAS`, and so are the numbers: exact (sympy)
for integer or exact sympy entries, decimals for floats. An `Explanation` is written three
ways: plain text (``str``), LaTeX (`Explanation.latex`, which JupyterLab shows) and HTML
(`Explanation.html`, for a page or a widget).
"""

import re
import sys
from dataclasses import dataclass
from fractions import Fraction
from types import SimpleNamespace

import numpy as np

from .relations import COMPONENTS, FORMULAS, relation_entries
from .validation import TOL, as_rotation, check_pivot

__all__ = ["DIGITS", "Explanation", "explain", "formula"]

DIGITS = 8
"""Significant digits of the decimals shown for a float matrix."""


def _is_exact(x):
    """Whether ``x`` is an exact number: an int, a Fraction or an exact sympy number."""
    if isinstance(x, (bool, np.bool_)):
        return False
    if isinstance(x, (int, np.integer, Fraction)):
        return True
    sp = sys.modules.get("sympy")           # a sympy number comes only from an imported sympy
    return sp is not None and isinstance(x, sp.Expr) and x.is_number and not x.has(sp.Float)


def _exact(x):
    """An exact number (`_is_exact`) as sympy's."""
    import sympy as sp                      # only for exact entries: importing stays fast
    if isinstance(x, Fraction):
        return sp.Rational(x.numerator, x.denominator)
    return sp.Integer(int(x)) if isinstance(x, (int, np.integer)) else x


def _is_positive(x):
    if isinstance(x, (float, int, np.number)):
        return x > 0
    import sympy as sp
    return bool(sp.simplify(x).is_positive)


def _tidy(x):
    """An exact result in a readable form: √2/2, not 1/√2; √(4 + …)/4, not √(1 + …)/2."""
    import sympy as sp
    return sp.simplify(sp.radsimp(sp.sqrtdenest(x)))


@dataclass(frozen=True, repr=False)
class Explanation:
    """The steps of algorithm E.2.3 for one matrix: plain text by `str`, LaTeX in Jupyter.

    ``M`` holds the entries, ``terms`` the four E-42 terms, ``tied`` the components that
    share the largest term, ``pivot`` the component chosen (or forced), ``row`` the
    E-43 values ``4 q_p q_r`` (``row[pivot]`` is the E-42 term), ``root`` and ``q``
    the results: None when a forced pivot's term is not positive.
    """

    M: tuple
    exact: bool
    terms: tuple
    tied: tuple
    pivot: int
    forced: bool
    row: tuple
    root: object
    q: tuple | None

    def __str__(self):
        return "\n".join(_lines(self, style(self.exact, "text")))

    __repr__ = __str__

    @property
    def choice(self):
        """Which component is the pivot, and why (largest, tie rule, forced): one line of text."""
        return _choice(self, style(self.exact, "text"))

    def latex(self):
        """The steps as one LaTeX display, ``$$\\begin{aligned} ... \\end{aligned}$$``."""
        lines = _lines(self, style(self.exact, "latex"))
        body = " \\\\\n".join("& " + line for line in lines)
        return f"$$\\begin{{aligned}}\n{body}\n\\end{{aligned}}$$"

    _repr_latex_ = latex

    def lines(self, writer=None):
        """The steps, one line each, written by ``writer`` (a `style`, or one made from it):
        plain text by default."""
        return list(_lines(self, writer or style(self.exact, "text")))


def explain(M, *, pivot=None, tol=TOL):
    """The steps of algorithm E.2.3 (Horn 1987) for one rotation matrix, as the homework does.

    The four E-42 terms with the entries of M substituted, which is largest and how a
    tie is broken (the first wins), its positive root, the three E-43 relations that
    contain it with numbers substituted, and q. The numbers are those of `from_matrix`.

    Parameters
    ----------
    M : array_like or sympy.Matrix, shape (3, 3)
        One rotation matrix. Integers, fractions and exact sympy entries
        (``sympy.sqrt(3) / 2``) give exact steps; floats give decimals
        (`DIGITS` significant digits).
    pivot : {None, 0, 1, 2, 3}, optional
        Force a pivot, as in `from_matrix`. If its E-42 term is not positive, the
        steps end there, saying why ("cannot divide by q_s"), and ``q`` is None.
    tol : float
        Largest accepted entry of ``|M Mᵀ - I|``.

    Returns
    -------
    Explanation
        Plain text by ``str()``; JupyterLab shows it as LaTeX.

    Raises
    ------
    ValueError
        If M is not one rotation matrix, as `from_matrix` raises it.

    Examples
    --------
    Example ① of the homework:

    >>> print(explain([[0, 1, 0], [0, 0, 1], [1, 0, 0]]))
    Algorithm E.2.3, exact, for M = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    E-42, the four terms:
      4q_s² = 1 + m11 + m22 + m33 = 1 + 0 + 0 + 0 = 1
      4q_i² = 1 + m11 − m22 − m33 = 1 + 0 − 0 − 0 = 1
      4q_j² = 1 − m11 + m22 − m33 = 1 − 0 + 0 − 0 = 1
      4q_k² = 1 − m11 − m22 + m33 = 1 − 0 − 0 + 0 = 1
    all four equal 1: the tie rule takes the first, q_s
    q_s = √1 / 2 = 1/2   (the positive root: q and −q are the same rotation)
    E-43, the three relations with q_s:
      4q_s q_i = m32 − m23 = 0 − 1 = −1  ⇒  q_i = −1 / (4·1/2) = −1/2
      4q_s q_j = m13 − m31 = 0 − 1 = −1  ⇒  q_j = −1 / (4·1/2) = −1/2
      4q_s q_k = m21 − m12 = 0 − 1 = −1  ⇒  q_k = −1 / (4·1/2) = −1/2
    q = (q_s, q_i, q_j, q_k) = (1/2, −1/2, −1/2, −1/2)
    """
    floats = as_rotation(M, tol)
    if pivot is not None:
        pivot = check_pivot(pivot)
    if floats.shape != (3, 3):
        raise ValueError(f"explain shows the steps for one matrix, shape (3, 3); got shape "
                         f"{floats.shape}: pass one item of the stack, e.g. M[0]")
    given = list(np.asarray(M, dtype=object).flat)
    exact = all(map(_is_exact, given))
    entries = [_exact(x) for x in given] if exact else None
    m = [entries[3 * r:3 * r + 3] for r in range(3)] if exact else floats.tolist()
    K = relation_entries(m)
    terms = tuple(K[p][p] for p in range(4))
    best = 0
    for p in range(1, 4):
        if _is_positive(terms[p] - terms[best]):
            best = p
    tied = tuple(p for p in range(4) if not _is_positive(terms[best] - terms[p]))
    p = best if pivot is None else pivot
    if exact:
        import sympy as sp
        tidy, sqrt = _tidy, sp.sqrt
    else:
        tidy, sqrt = (lambda x: x), np.sqrt
    root = q = None
    if _is_positive(terms[p]):
        root = tidy(sqrt(terms[p]) / 2)                                   # q_p > 0
        q = tuple(root if r == p else tidy(K[p][r] / (4 * root)) for r in range(4))  # E-43 row
    return Explanation(M=tuple(map(tuple, m)), exact=exact, terms=terms, tied=tied, pivot=p,
                       forced=pivot is not None, row=tuple(K[p]), root=root, q=q)


# --- writing the steps ---------------------------------------------------------------

def _decimal(x):
    return f"{float(x) + 0.0:.{DIGITS}g}"          # + 0.0: no "-0"


def _plain(x):
    """An exact sympy number as plain text: √2/2, −1/2, √(√6 + 2·√2 + 4)/4."""
    text = re.sub(r"sqrt\((\d+)\)", r"√\1", str(x)).replace("sqrt(", "√(")
    return text.replace("*", "·").replace("-", "−")


def _is_sum(text):
    """Whether plain ``text`` has a space outside parentheses: a sum, which needs them to divide."""
    depth = 0
    for char in text:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if char == " " and depth == 0:
            return True
    return False


def style(exact, kind="text"):
    """How the pieces of a step are written: ``kind`` "text" or "latex", numbers ``exact``
    (sympy) or decimals. The namespace's functions (``number``, ``square``, ``over``...) are
    what `Explanation.lines` writes with; a writer of another markup starts from "text" and
    replaces some (the lecture demo's HTML does)."""
    if kind == "latex":
        import sympy as sp

        def number(x, exact=exact):
            if exact:
                return sp.latex(x)
            mantissa, _, exponent = _decimal(x).partition("e")
            return mantissa + (rf" \cdot 10^{{{int(exponent)}}}" if exponent else "")
        return SimpleNamespace(
            kind=kind, number=number, decimal=lambda x: number(x, False),
            text=lambda s: rf"\text{{{s}}}", minus="-", dot=r" \cdot ",
            name=lambda c: c, square=lambda c: f"4{c}^2", product=lambda a, b: f"4{a} {b}",
            m=lambda r, c: f"m_{{{r + 1}{c + 1}}}", sqrt=lambda s: rf"\sqrt{{{s}}}",
            over=lambda a, b: rf"\frac{{{a}}}{{{b}}}", implies=r" \;\Rightarrow\; ",
            le=r"\le", indent=r"\quad ", gap=r"\quad", approx=r" \approx ",
            matrix=lambda rows: r"\begin{bmatrix} " + r" \\ ".join(
                " & ".join(number(x) for x in row) for row in rows) + r" \end{bmatrix}")
    if kind != "text":
        raise ValueError(f'expected kind "text" or "latex"; got {kind!r}')
    decimal = lambda x: _decimal(x).replace("-", "−")                   # noqa: E731
    text = SimpleNamespace(
        kind=kind, number=_plain if exact else decimal, decimal=decimal, text=lambda s: s,
        minus="−", dot="·", name=lambda c: c, square=lambda c: f"4{c}²",
        product=lambda a, b: f"4{a} {b}", m=lambda r, c: f"m{r + 1}{c + 1}",
        sqrt=lambda s: f"√{s}" if re.fullmatch(r"[\d.]+", s) else f"√({s})",
        over=lambda a, b: ((f"({a})" if _is_sum(a) else a)
                           + (f" / ({b})" if "·" in b else f" / {b}")),
        implies="  ⇒  ", le="≤", indent="  ", gap="   ", approx=" ≈ ",
        matrix=lambda rows: "[" + ", ".join(
            "[" + ", ".join(text.number(x) for x in row) + "]" for row in rows) + "]")
    return text



def formula(p, r, kind="latex"):
    """Entry ``K[p][r]`` of E-42 (``p == r``) or E-43 as written, with what it equals, e.g.
    ``m_{32} - m_{23} = 4q_s q_i`` (``kind`` "latex" or "text").

    Examples
    --------
    >>> formula(0, 1, "text"), formula(1, 1)
    ('m32 − m23 = 4q_s q_i', '1 + m_{11} - m_{22} - m_{33} = 4q_i^2')
    """
    s = style(exact=True, kind=kind)
    a, b = COMPONENTS[min(p, r)], COMPONENTS[max(p, r)]
    return f"{_formula(FORMULAS[p][r], s)} = {s.square(a) if p == r else s.product(a, b)}"


def _formula(terms, s, values=None):
    """One E-42/E-43 entry written out: with the m's, or with ``values`` (the matrix) put in."""
    out = ""
    for n, (coefficient, entry) in enumerate(terms):
        if entry is None:
            piece = s.number(abs(coefficient))
        elif values is None:
            piece = s.m(*entry)
        else:
            x = values[entry[0]][entry[1]]
            piece = f"({s.number(x)})" if n and _is_positive(-x) else s.number(x)
        sign = "" if coefficient > 0 else s.minus
        out += sign + piece if n == 0 else f" {'+' if coefficient > 0 else s.minus} {piece}"
    return out


def _and(names):
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _choice(e, s):
    """Which term is the pivot, and why: largest, tie rule, or forced."""
    raw, largest = COMPONENTS[e.pivot], s.number(e.terms[e.tied[0]])
    name = s.name(raw)
    if e.forced:
        why = (s.text(" (also the largest)") if e.pivot in e.tied else
               s.text("; the largest term is ") + f"{s.square(COMPONENTS[e.tied[0]])} = {largest}")
        return s.text(f"pivot={e.pivot} forces ") + name + why
    if len(e.tied) == 1:
        return (s.text("the largest is ") + f"{s.square(raw)} = {largest}"
                + s.text(": pivot ") + name)
    rule = s.text(": the tie rule takes the first, ") + name
    if len(e.tied) == 4:
        return s.text("all four equal ") + largest + rule
    return (_and([s.square(COMPONENTS[p]) for p in e.tied]) + s.text(" tie at ") + largest
            + s.text(", the largest") + rule)


def _lines(e, s):
    """The steps of Explanation ``e``, one line each, in style ``s``."""
    C, N, p = COMPONENTS, [s.name(c) for c in COMPONENTS], e.pivot
    arithmetic = "exact" if e.exact else f"decimals to {DIGITS} digits"
    yield s.text(f"Algorithm E.2.3, {arithmetic}, for ") + "M = " + s.matrix(e.M)
    yield s.text("E-42, the four terms:")
    for r in range(4):
        yield (s.indent + f"{s.square(C[r])} = {_formula(FORMULAS[r][r], s)} = "
               f"{_formula(FORMULAS[r][r], s, e.M)} = {s.number(e.terms[r])}")
    yield _choice(e, s)
    term = s.number(e.terms[p])
    if e.q is None:
        zero = not _is_positive(-e.terms[p])
        yield (f"{s.square(C[p])} = {term}" + ("" if zero else f" {s.le} 0")
               + s.text(": cannot divide by ") + N[p])
        return
    yield (f"{N[p]} = {s.over(s.sqrt(term), '2')} = {s.number(e.root)}"
           + s.gap + s.text("(the positive root: ") + "q" + s.text(" and ") + s.minus + "q"
           + s.text(" are the same rotation)"))
    yield s.text("E-43, the three relations with ") + N[p] + s.text(":")
    for r in range(4):
        if r != p:
            a, b = sorted((p, r))
            value = s.number(e.row[r])
            divisor = f"4{s.dot}{s.number(e.root)}"
            yield (s.indent + f"{s.product(C[a], C[b])} = {_formula(FORMULAS[p][r], s)} = "
                   f"{_formula(FORMULAS[p][r], s, e.M)} = {value}{s.implies}"
                   f"{N[r]} = {s.over(value, divisor)} = {s.number(e.q[r])}")
    result = f"q = ({', '.join(N)}) = ({', '.join(s.number(x) for x in e.q)})"
    if e.exact and not all(x.is_Rational for x in e.q):          # irrational: show decimals too
        result += f"{s.approx}({', '.join(s.decimal(x) for x in e.q)})"
    yield result
