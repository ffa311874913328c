"""Review the class's code for the instructor, without running any of it: the calls that
compute what the homework asks for and are not the student's own, and whose code is most alike.

    python -m course.review SUBMISSIONS --out DIR [--release homework|after-due]

SUBMISSIONS/<student>/ holds one student's notebooks, as for grading (any layout below that
folder). They are read through the intake (`course.intake`: no link followed, sizes capped,
names made safe) and only parsed, with `ast`: nothing a student wrote is run, imported or
evaluated. A cell that does not parse is shown as such; IPython magics and ! lines are read
as IPython rewrites them. A student's own code is their code cells minus those identical to
the release's.

DIR gets, each written atomically:

- review.csv: one row per student: student (the intake's safe name), flagged (what, and
  where: the notebook and the cell's first line), most_similar (the other student whose code
  holds the largest part of this student's own), similarity (that part, in percent) and
  notes (a hand-in missing, refused or unreadable; no code of their own);
- index.html: one page that loads nothing (no script, no style sheet, no network): the
  students, each one's own code (the functions they wrote, their answer cells, their flags),
  and the pairs of students ranked by similarity, with the passages they share marked.

Flags are looked for in the homework's notebooks (01-03) by the rules of `RULES`; the other
notebooks of the after-due release use those libraries by design. Similarity is copydetect's
(winnowed fingerprints of the tokens, with names replaced, as MOSS does), with the release's
cells as boilerplate. docs/review.md says what the numbers mean and what a review cannot see.

It refuses a DIR that is, contains or lies inside notebooks/, quatlib/ or course/, or that
lies inside SUBMISSIONS. Exit status: 0 when the review was written, 2 on a usage error.
"""

import ast
import csv
import fnmatch
import io
import itertools
import math
import operator
import re
import sys
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from . import downloads, edition
from .notebooks import nbformat
from . import exercises
from .notebooks import NOTEBOOKS, Parser, UsageError, read_notebook, refuse_overlap, run, \
    write_atomic

TEMPLATES = Path(__file__).parent / "templates"

NOISE = 40
"""copydetect's noise threshold: the shortest run of filtered characters (names replaced by V,
strings by S, blanks and comments dropped) that counts as shared. Longer than the lines every
student writes alike: one of the 24 as a literal 3x3 matrix is 26 of them, the usual two lines
for a stack of matrices 33, the four E-42 terms assigned to a name 35; about two lines of code
in common (some 140 characters) count. docs/review.md has the measurements."""

GUARANTEE = NOISE
"""copydetect's guarantee threshold. Equal to `NOISE`, the winnowing window is 1: every k-gram
is kept, so every shared run of `NOISE` characters or more is found, and the numbers do not
depend on Python's salted string hash (a wider window picks its fingerprints by hash value,
which changes from run to run). Notebook-sized code makes that cheap."""

MAX_CODE = 200_000
"""Characters of a student's own code compared at most (a notebook's answers are a few
thousand); the rest is left out of the comparison, and the notes say so."""

MAX_CELL = 100_000
"""Characters of one cell read at most: a longer cell is not hand-written code; the page says
it was not read (reading it would take seconds per megabyte)."""

SHOWN = 20_000
"""Characters of one cell's source the page shows at most."""

MIN_ROWS = 4
"""Literal unit quaternions in one list, tuple, set or dict that make it a flagged table."""

UNIT = 0.02
"""How far from 1 the sum of a literal row's squares may be for it to be a unit quaternion
(0.707 for √2/2, rounded to 3 places, gives 0.9997; 0.71 gives 1.008)."""

PAIRS_LISTED = 100
"""Pairs of students listed on the page, most alike first."""

PAIRS_SHOWN = 20
"""Of those, the pairs whose code the page shows with the shared passages marked."""

COLUMNS = ("student", "flagged", "most_similar", "similarity", "notes")

HOMEWORK = edition.RELEASES["homework"].notebooks
"""The notebooks whose code is flagged: the homework's (01-03)."""


# --- the rules ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Rule:
    """A flag rule: a dotted name (``*`` stands for any characters) and why it is flagged.
    It matches the name and every name below it: ``transforms3d`` matches
    ``transforms3d.quaternions.mat2quat``."""

    pattern: str
    why: str

    def matches(self, name):
        """Whether the dotted ``name`` is the pattern's, or below it."""
        return (fnmatch.fnmatchcase(name, self.pattern)
                or fnmatch.fnmatchcase(name, self.pattern + ".*"))


MATRIX = "a rotation matrix to a quaternion: E.2.3 done by a library"
EIGEN = "an eigenvector of K = 4 q qᵀ is ±q: the quaternion without E.2.3"
SINGULAR = "a singular vector of K = 4 q qᵀ is ±q: the quaternion without E.2.3"
E23 = "quatlib's own E.2.3 (quatlib.extraction), which the homework release leaves out"
CUBE = "quatlib's list of the 24, their names and kinds (quatlib.cube), not in the homework release"
EXPLAIN = "the steps of E.2.3 for any matrix (quatlib.explanation), not in the homework release"
OPK = "rotation matrices from angles (quatlib.opk), not in the homework release"
STRING = "runs code held in a string, which a review does not read"
HELPERS = ("the self-checks' own helpers, which judge answers: an answer from the check, not "
           "the work")

RULES = (
    Rule("scipy.spatial.transform", f"scipy's Rotation.from_matrix (from_dcm) converts {MATRIX}"),
    Rule("transforms3d", f"transforms3d's quaternions.mat2quat converts {MATRIX}"),
    Rule("pyquaternion", f"pyquaternion's Quaternion(matrix=M) converts {MATRIX}"),
    Rule("quaternion", f"numpy-quaternion's from_rotation_matrix converts {MATRIX}"),
    Rule("pytransform3d", f"pytransform3d's quaternion_from_matrix converts {MATRIX}"),
    Rule("spatialmath", f"spatialmath's UnitQuaternion(M) converts {MATRIX}"),
    Rule("ahrs", f"ahrs's DCM.to_quaternion and Quaternion(dcm=M) convert {MATRIX}"),
    Rule("sympy.*Quaternion.from_rotation_matrix",
         f"sympy's Quaternion.from_rotation_matrix converts {MATRIX}"),
    Rule("numpy.linalg.eig", EIGEN),
    Rule("numpy.linalg.eigh", EIGEN),
    Rule("numpy.linalg.svd", SINGULAR),
    Rule("scipy.linalg.eig*", EIGEN),
    Rule("scipy.linalg.svd", SINGULAR),
    Rule("scipy.sparse.linalg.eigs*", EIGEN),
    Rule("quatlib.extraction", E23),
    Rule("quatlib.from_matrix", E23),
    Rule("quatlib.pivot_terms", E23),
    Rule("quatlib.choose_pivot", E23),
    Rule("quatlib.relation_matrix", E23),
    Rule("quatlib.cube*", CUBE),
    Rule("quatlib.signed_permutations", CUBE),
    Rule("quatlib.KINDS", CUBE),
    Rule("quatlib.explanation", EXPLAIN),
    Rule("quatlib.explain", EXPLAIN),
    Rule("quatlib.Explanation", EXPLAIN),
    Rule("quatlib.formula", EXPLAIN),
    Rule("quatlib.*opk*", OPK),
    Rule("quatlib.cos_phi", OPK),
    Rule("quatlib.elementary_rotations", OPK),
    Rule("course.keys", "the answer keys and hidden cases"),
    Rule("course.exercises", "the declarations of the exercises, with their answer keys"),
    Rule("course.audit", "other libraries' conversions, wrapped in quatlib's convention"),
    Rule("course.demo", "the lecture demo: the steps of E.2.3 for any matrix"),
    Rule("course.handouts", "builds the answer key"),
    Rule("course.checks.after_due", "the after-due checks, which compare with all of quatlib"),
    Rule("course.checks.homework._*", HELPERS),
    Rule("course.checks.homework.diagnose", HELPERS),
    Rule("course.checks.homework.judge_e23", HELPERS),
    Rule("course.checks.homework.pivots_allowed", HELPERS),
    Rule("course.checks.homework.drawn_cases", HELPERS),
    Rule("course.checks.CHECKS", HELPERS),
    Rule("builtins.exec", STRING),
    Rule("builtins.eval", STRING),
    Rule("builtins.compile", STRING),
)
"""Every name rule, in one table (docs/review.md prints it, through `rules_table`)."""

TABLE = (f"a list, tuple, set or dict of {MIN_ROWS} or more literal unit quaternions",
         "the quaternions typed in, not computed: 4 numbers each (0.5, √2/2 as np.sqrt(2) / 2, "
         "a name bound to such a number...) whose squares sum to 1")
"""The rule that is not a name: a table of literal quaternions (`tables_of`)."""


def rule_for(name):
    """The first rule of `RULES` that matches the dotted ``name``, or None."""
    return next((rule for rule in RULES if rule.matches(name)), None)


def rules_table():
    """`RULES` and `TABLE` as the Markdown table that docs/review.md holds."""
    lines = ["| flagged | why |", "|---|---|"]
    lines += [f"| `{rule.pattern}` | {rule.why} |" for rule in RULES]
    lines.append(f"| {TABLE[0]} | {TABLE[1]} |")
    return "\n".join(lines)


# --- cells -------------------------------------------------------------------------------

@dataclass
class Cell:
    """One code cell of a hand-in: where it is (its number counts every cell of the notebook,
    from 1), its source, whether it is the student's own (not identical to a cell of the
    release), and its syntax tree (None when it does not parse: ``error`` says why)."""

    notebook: str
    number: int
    source: str
    own: bool
    code: str = ""
    tree: ast.Module | None = None
    error: str = ""
    lines: list = field(default_factory=list)

    @property
    def first_line(self):
        """The cell's first line that is not blank, shortened: how a flag says where it is."""
        return next((shorten(line.strip(), 60) for line in self.source.splitlines()
                     if line.strip()), "(blank)")

    @property
    def where(self):
        """The notebook, the cell's number and its first line."""
        return f"{self.notebook}, cell {self.number}: {self.first_line}"


def shorten(text, limit):
    """``text`` on one line, printable characters only, cut to ``limit`` with …"""
    text = " ".join(str(text)[:4 * limit + 100].split())
    text = "".join(c if c.isprintable() else " " for c in text)
    return text if len(text) <= limit else text[:limit - 1] + "…"


def clean(text):
    """``text`` with any lone surrogate (JSON can hold one: ``"\\ud800"``) replaced by �, so
    that it can be written as UTF-8."""
    return text.encode("utf-8", "surrogatepass").decode("utf-8", "replace")


def normal(source):
    """A cell's source as compared with the release's: trailing blanks dropped."""
    return "\n".join(line.rstrip() for line in source.strip().splitlines())


def read_handin(text):
    """The notebook (nbformat v4) held in ``text``, or ValueError saying why it is none."""
    try:
        nb = nbformat.reads(text, as_version=4)
        nbformat.validate(nb)
    except (ValueError, KeyError, TypeError, AttributeError, RecursionError,
            nbformat.ValidationError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise ValueError(f"not a valid notebook ({shorten(first or type(error).__name__, 120)})"
                         ) from None
    return nb


PYTHON_CELL_MAGICS = ("time", "timeit", "capture", "prun")
"""Cell magics whose body is Python: the body is read as the cell's code."""

TIMED_LINE = re.compile(r"^(\s*)%(?:time|timeit|prun)((?:\s+-\w+(?:\s+\d\S*)?)*)\s+(\S.*)$")
"""A line magic that runs the Python after it (``%timeit -n 10 e23(M)``): read as that Python."""


def python_of(source):
    """The Python of a cell as IPython would run it, or None for a cell in another language
    (``%%bash``, ``%%html``...). The body of a ``%%time`` cell and the statement of a ``%time``
    line are read as Python; other magics and ``!`` lines become IPython's calls of
    ``get_ipython()``, their text a string."""
    from IPython.core.inputtransformer2 import TransformerManager

    lines = source.splitlines()
    words = lines[0].strip()[2:].split() if lines and lines[0].lstrip().startswith("%%") else None
    if words is not None:
        if not words or words[0] not in PYTHON_CELL_MAGICS:
            return None
        lines[0] = ""                                     # keeps the line numbers
    text = "\n".join(TIMED_LINE.sub(r"\1\3", line) for line in lines) + "\n"
    try:
        return TransformerManager().transform_cell(text)
    except Exception:                       # IPython's rewriting of a hostile cell must not
        return text                         # stop the review: ast then says it does not parse


def parse(cell):
    """Give ``cell`` its Python (lines ending in \\n only), its lines and its syntax tree, or say
    in ``cell.error`` why it has none."""
    if len(cell.source) > MAX_CELL:
        cell.error = f"{len(cell.source)} characters, more than the {MAX_CELL} read: not read"
        return
    try:
        code = python_of(cell.source)
        if code is None:
            cell.error = f"a {cell.first_line.split()[0]} cell, not Python: not read"
            return
        cell.code = code.replace("\r\n", "\n").replace("\r", "\n")
        cell.lines = cell.code.split("\n")
        cell.tree = ast.parse(cell.code)
    except SyntaxError as error:
        cell.error = f"does not parse: {shorten(error.msg, 100)} (line {error.lineno})"
    except (RecursionError, MemoryError):
        cell.error = "too deeply nested to read"
    except ValueError as error:
        cell.error = f"cannot be read: {shorten(error, 100)}"


def segment(cell, node):
    """The source of ``node`` in ``cell`` (what ast.get_source_segment gives, which takes
    quadratic time on a long line)."""
    lines = [line.encode("utf-8", "surrogatepass")
             for line in cell.lines[node.lineno - 1:node.end_lineno]]
    if not lines or node.end_col_offset is None:
        return ""
    lines[-1] = lines[-1][:node.end_col_offset]
    lines[0] = lines[0][node.col_offset:]
    return b"\n".join(lines).decode("utf-8", "replace")


# --- what a notebook's names stand for ---------------------------------------------------

BUILTINS = ("__import__", "exec", "eval", "compile", "getattr")
IMPORTERS = ("importlib.import_module", "builtins.__import__")


class Names:
    """What the names of one notebook stand for, as dotted names, learnt from its imports and
    simple assignments: ``{"T": "scipy.spatial.transform", "m":
    "transforms3d.quaternions.mat2quat"}``; and the names bound to literal numbers
    (``s = np.sqrt(2) / 2``). One namespace for the whole notebook, every cell learnt before
    any is read (a name bound in a function counts everywhere, cells may run in any order):
    a review would rather resolve too much than too little."""

    def __init__(self):
        self.aliases = {}
        self.stars = []
        self.constants = {}

    def learn(self, tree):
        """Take in one cell's bindings, in the order they are written."""
        nodes = [node for node in ast.walk(tree)
                 if isinstance(node, (ast.Import, ast.ImportFrom, ast.Assign))]
        for node in sorted(nodes, key=lambda node: (node.lineno, node.col_offset)):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    top = alias.name.split(".")[0]
                    self.aliases[alias.asname or top] = alias.name if alias.asname else top
            elif isinstance(node, ast.ImportFrom):
                module = "." * node.level + (node.module or "")
                for alias in node.names:
                    if alias.name == "*":
                        self.stars.append(module)
                    else:
                        self.aliases[alias.asname or alias.name] = f"{module}.{alias.name}"
            else:
                self._assign(node)

    def _assign(self, node):
        """``R = T.Rotation`` is an alias, ``s = np.sqrt(2) / 2`` a constant."""
        for name, value in assigned(node):
            resolved = self.resolve(value)
            if resolved:
                self.aliases[name] = resolved
                continue
            number = literal_number(value, self)
            if number is not None:
                self.constants[name] = number

    def resolve(self, node):
        """The dotted name an expression stands for (``T.Rotation.from_matrix``:
        ``scipy.spatial.transform.Rotation.from_matrix``; ``getattr(T, "Rotation")`` too), or
        None."""
        attributes = []
        while True:
            if isinstance(node, ast.Attribute):
                attributes.append(node.attr)
                node = node.value
            elif self._literal_getattr(node):
                attributes.append(node.args[1].value)
                node = node.args[0]
            else:
                break
        if isinstance(node, ast.Name):
            base = self._name(node.id)
        else:
            base = self.imported(node, whole=False)
        return ".".join([base, *reversed(attributes)]) if base else None

    def _literal_getattr(self, node):
        return (isinstance(node, ast.Call) and len(node.args) == 2 and _is_text(node.args[1])
                and self.resolve(node.func) == "builtins.getattr")

    def _name(self, name):
        """A bare name: an alias, a builtin, or a name a star import brings that a rule flags."""
        if name in self.aliases:
            return self.aliases[name]
        if name in BUILTINS:
            return f"builtins.{name}"
        return next((f"{module}.{name}" for module in self.stars
                     if rule_for(f"{module}.{name}")), None)

    def imported(self, node, whole=True):
        """For ``importlib.import_module("...")`` or ``__import__("...")`` with a literal name:
        the module named (``whole``), or the module the call returns (``__import__("a.b")``
        returns ``a`` unless given a fromlist). None for any other expression."""
        if not (isinstance(node, ast.Call) and node.args and _is_text(node.args[0])):
            return None
        function = self.resolve(node.func)
        if function not in IMPORTERS:
            return None
        name = node.args[0].value
        fromlist = len(node.args) >= 4 or any(k.arg == "fromlist" for k in node.keywords)
        if whole or function == "importlib.import_module" or fromlist:
            return name
        return name.split(".")[0]


def _is_text(node):
    return isinstance(node, ast.Constant) and isinstance(node.value, str)


def assigned(node):
    """``[(name, value expression)]`` of an assignment to names: ``a = b = v``, and
    ``a, b = v, w`` item by item; other targets (attributes, items, starred) give nothing."""
    pairs = []
    for target in node.targets:
        if isinstance(target, ast.Name):
            pairs.append((target.id, node.value))
        elif (isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple)
              and len(target.elts) == len(node.value.elts)):
            pairs += [(t.id, v) for t, v in zip(target.elts, node.value.elts)
                      if isinstance(t, ast.Name)]
    return pairs


# --- literal numbers and tables of quaternions -------------------------------------------

SQRT = ("math.sqrt", "numpy.sqrt", "sympy.sqrt", "cmath.sqrt")
RATIONAL = ("sympy.Rational", "fractions.Fraction")
ROWS = ("numpy.array", "numpy.asarray", "sympy.Matrix", "sympy.Quaternion",
        "sympy.algebras.quaternion.Quaternion", "quaternion.quaternion")
"""Calls that hold one row of numbers: ``np.array([...])`` or ``sp.Quaternion(a, b, c, d)``."""

ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
              ast.Div: operator.truediv, ast.Pow: operator.pow}


def literal_number(node, names, depth=0):
    """The value of an expression made only of number literals, names bound to them, + - * /
    **, square roots and rationals (``-np.sqrt(2) / 2``, ``2 ** -0.5``), as a float; None for
    anything else. Never evaluates code: it reads the tree, with small exponents only."""
    if depth > 12:
        return None
    if isinstance(node, ast.Constant):
        ok = isinstance(node.value, (int, float)) and not isinstance(node.value, bool)
        return _finite(operator.pos, node.value) if ok else None
    if isinstance(node, ast.Name):
        return names.constants.get(node.id)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        value = literal_number(node.operand, names, depth + 1)
        return None if value is None else (-value if isinstance(node.op, ast.USub) else value)
    if isinstance(node, ast.BinOp) and type(node.op) in ARITHMETIC:
        left = literal_number(node.left, names, depth + 1)
        right = literal_number(node.right, names, depth + 1)
        if left is None or right is None or (isinstance(node.op, ast.Pow) and abs(right) > 64):
            return None
        return _finite(ARITHMETIC[type(node.op)], left, right)
    if isinstance(node, ast.Call) and not node.keywords:
        function = names.resolve(node.func)
        args = [literal_number(arg, names, depth + 1) for arg in node.args]
        if None in args:
            return None
        if function in SQRT and len(args) == 1 and args[0] >= 0:
            return math.sqrt(args[0])
        if function in RATIONAL and len(args) == 2:
            return _finite(operator.truediv, *args)
    return None


def _finite(function, *args):
    """``function(*args)`` on floats, if that is a finite float; else None."""
    try:
        value = function(*(float(a) for a in args))
    except (ArithmeticError, ValueError):
        return None
    return value if isinstance(value, float) and math.isfinite(value) else None


def is_literal_quaternion(node, names):
    """Whether ``node`` is 4 literal numbers (a list, a tuple, or one of `ROWS`) whose squares
    sum to 1, within `UNIT`."""
    items = None
    if isinstance(node, (ast.List, ast.Tuple)):
        items = node.elts
    elif isinstance(node, ast.Call) and names.resolve(node.func) in ROWS:
        one = len(node.args) == 1 and isinstance(node.args[0], (ast.List, ast.Tuple))
        items = node.args[0].elts if one else node.args
    if items is None or len(items) != 4:
        return False
    values = [literal_number(item, names) for item in items]
    return None not in values and abs(sum(v * v for v in values) - 1) <= UNIT


def tables_of(cell, names):
    """A flag for each list, tuple, set or dict (its values) of the cell that holds `MIN_ROWS`
    or more literal unit quaternions."""
    flags = []
    for node in ast.walk(cell.tree):
        if isinstance(node, (ast.List, ast.Tuple, ast.Set)):
            items = node.elts
        elif isinstance(node, ast.Dict):
            items = node.values
        else:
            continue
        rows = sum(is_literal_quaternion(item, names) for item in items)
        if rows >= MIN_ROWS:
            flags.append(flag(cell, f"a table of {rows} literal quaternions", TABLE[1], node))
    return flags


# --- flags -------------------------------------------------------------------------------

@dataclass
class Flag:
    """What was flagged (a dotted name, or a table), why, where (the cell, the line in it)
    and how the student wrote it."""

    what: str
    why: str
    cell: Cell
    line: int
    written: str

    def __str__(self):
        """The flag in the CSV: what, the notebook and the cell's first line."""
        return f"{self.what} ({self.cell.notebook}: {self.cell.first_line})"


def flag(cell, what, why, node):
    """A `Flag` of ``what`` at ``node`` of ``cell``."""
    return Flag(what, why, cell, node.lineno, shorten(segment(cell, node), 100))


def names_used(node, names):
    """The dotted names one node uses: what an import imports, what an import call with a
    literal name imports, what a name or attribute read stands for."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if isinstance(node, ast.ImportFrom) and not node.level and node.module:
        return [node.module] + [f"{node.module}.{a.name}" for a in node.names if a.name != "*"]
    if isinstance(node, ast.Call):                    # import_module("..."), getattr(x, "...")
        return [name for name in [names.imported(node), names.resolve(node)] if name]
    if isinstance(node, (ast.Name, ast.Attribute)) and isinstance(node.ctx, ast.Load):
        return [name for name in [names.resolve(node)] if name]
    return []


def flags_of(cell, names):
    """The flags of one of the student's own cells: each name a rule flags, once per cell and
    at its fullest (``...Rotation.from_matrix``, not also ``...Rotation``), and each table of
    literal quaternions; in the order of the lines."""
    found = {}
    for node in ast.walk(cell.tree):
        for name in names_used(node, names):
            rule = rule_for(name)
            if rule and name not in found:
                found[name] = (rule.why, node)
    flags = [flag(cell, name, why, node) for name, (why, node) in found.items()
             if not any(other.startswith(name + ".") for other in found)]
    return sorted(flags + tables_of(cell, names) + searches_of(cell, names),
                  key=lambda f: f.line)


SEARCH = ("the self-check called from the student's own code, in a loop or on its verdict: an "
          "answer searched for by trial with its messages")
REPEATED = (ast.For, ast.AsyncFor, ast.While, ast.ListComp, ast.SetComp, ast.DictComp,
            ast.GeneratorExp, ast.Lambda, ast.FunctionDef, ast.AsyncFunctionDef)


def searches_of(cell, names):
    """A flag for each call of the self-check (``check(...)``) in a loop, a comprehension or
    a function, or whose verdict the code reads (``.ok``, ``.message``...): a search by trial.
    A check called once, to show its verdict, is not flagged."""
    parents = {child: node for node in ast.walk(cell.tree) for child in ast.iter_child_nodes(node)}
    found = []
    for node in ast.walk(cell.tree):
        if not (isinstance(node, ast.Call) and names.resolve(node.func) in (
                "course.check", "course.checks.check")):
            continue
        chain, above = [], parents.get(node)
        while above is not None:
            chain.append(above)
            above = parents.get(above)
        read = isinstance(parents.get(node), ast.Attribute)
        if read or any(isinstance(a, REPEATED) for a in chain):
            found.append(flag(cell, "course.check", SEARCH, node))
    return found[:1]


# --- what the student wrote --------------------------------------------------------------

def statements(tree):
    """The statements of a cell outside any function or class: those at its top level and in
    the blocks of its if, for, while, with, try and match statements."""
    todo = deque(tree.body)
    while todo:
        node = todo.popleft()
        yield node
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            for name in ("body", "orelse", "finalbody", "handlers", "cases"):
                todo.extend(getattr(node, name, ()))


def bound(node):
    """The names a statement binds: assigned, defined or imported."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return {node.name}
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return {(alias.asname or alias.name).split(".")[0] for alias in node.names}
    if isinstance(node, ast.Assign):
        targets = node.targets
    elif isinstance(node, (ast.AnnAssign, ast.AugAssign, ast.For, ast.AsyncFor)):
        targets = [node.target]
    elif isinstance(node, (ast.With, ast.AsyncWith)):
        targets = [item.optional_vars for item in node.items if item.optional_vars]
    else:
        return set()
    return {n.id for target in targets for n in ast.walk(target) if isinstance(n, ast.Name)}


def functions_of(cell):
    """``[(name, source)]`` of the functions a cell defines outside any other: ``def``, and a
    lambda assigned to a name."""
    found = []
    for node in statements(cell.tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            found.append((node.name, segment(cell, node)))
        elif isinstance(node, ast.Assign) and isinstance(node.value, ast.Lambda):
            found += [(name, segment(cell, node)) for name in sorted(bound(node))]
    return found


def answer_variables(notebook):
    """``{variable: [exercise ids]}``: the answer variables of a notebook's exercises."""
    variables = {}
    for e in exercises.EXERCISES:
        if e.notebook == notebook:
            for name in e.answers:
                variables.setdefault(name, []).append(e.id)
    return variables


def answers_of(cell, variables):
    """The ids of the exercises whose answer variables the cell assigns, in order."""
    names = set().union(*(bound(node) for node in statements(cell.tree)))
    ids = {id for name in names & set(variables) for id in variables[name]}
    return sorted(ids, key=lambda id: [int(part) for part in id.split(".")])


# --- one student -------------------------------------------------------------------------

@dataclass
class Review:
    """What the review found in one student's hand-in: notes (notebooks missing, refused or
    unreadable), their own code cells, flags, functions (name, cell, source), answer cells
    (exercise ids, cell), and their own code as one text, for the comparison."""

    student: str
    notes: list
    cells: list = field(default_factory=list)
    flags: list = field(default_factory=list)
    functions: list = field(default_factory=list)
    answers: list = field(default_factory=list)
    text: str = ""

    @property
    def unparsed(self):
        """Own cells that were not read (they do not parse, or are not Python)."""
        return [cell for cell in self.cells if cell.error]

    def holds_function(self, cell):
        """Whether one of the functions shown is defined in ``cell``."""
        return any(where is cell for _, where, _ in self.functions)

    @property
    def others(self):
        """Own cells that parse and are neither answer cells nor hold a function."""
        shown = {id(cell) for _, cell in self.answers} | {id(c) for _, c, _ in self.functions}
        return [cell for cell in self.cells if not cell.error and id(cell) not in shown]


def given_cells(release):
    """``{notebook: [sources of its code cells]}`` of the release as the students got it
    (`course.edition.student_edition` of the instructor's notebooks)."""
    given = {}
    for name in release.notebooks:
        nb = edition.student_edition(read_notebook(NOTEBOOKS / name), release.worked_as_code)
        given[name] = [cell.source for cell in nb.cells if cell.cell_type == "code"]
    return given


def review_student(student, release, given):
    """Review one `course.intake.Student`: their notebooks of the release, in its order."""
    review = Review(student.safe, list(student.problems))
    read = 0
    for name in release.notebooks:
        if name in student.notebooks:
            try:
                nb = read_handin(student.notebooks[name])
            except ValueError as error:
                review.notes.append(f"{name}: {error}")
                continue
            review_notebook(review, name, nb, given[name])
            read += 1
    if not student.notebooks:
        review.notes = ["no notebook of the release handed in"] + [
            note for note in review.notes if not note.endswith(": not found")]
    elif read and not review.cells:
        review.notes.append("no code of their own: the release's cells only")
    review.text = own_text(review.cells)
    if len(review.text) > MAX_CODE:
        review.text = review.text[:MAX_CODE]
        review.notes.append(f"only the first {MAX_CODE} characters of their code compared")
    return review


def review_notebook(review, name, nb, given):
    """Add one notebook's own cells to ``review``: every cell parsed and its names learnt,
    then the own cells read (flags only in the homework's notebooks)."""
    given = {normal(source) for source in given}
    names = Names()
    cells = []
    for number, item in enumerate(nb.cells, 1):
        if item.cell_type == "code":
            source = clean(item.source)
            cell = Cell(name, number, source, own=normal(source) not in given
                        and bool(source.strip()))
            parse(cell)
            cells.append(cell)
    for cell in cells:
        if cell.tree is not None:
            try:
                names.learn(cell.tree)
            except RecursionError:
                cell.tree, cell.error = None, "too deeply nested to read"
    variables = answer_variables(name)
    for cell in cells:
        if cell.own:
            review.cells.append(cell)
            if cell.tree is not None:
                read_own(review, cell, names, name in HOMEWORK, variables)


def read_own(review, cell, names, flagged, variables):
    """Add what one own cell holds to ``review``: its flags, functions and answers."""
    try:
        flags = flags_of(cell, names) if flagged else []
        functions = functions_of(cell)
        ids = answers_of(cell, variables)
    except RecursionError:
        cell.tree, cell.error = None, "too deeply nested to read"
        return
    review.flags += flags
    review.functions += [(function, cell, source) for function, source in functions]
    if ids:
        review.answers.append((ids, cell))


def own_text(cells):
    """A student's own cells as one Python text, each after a comment saying where it is
    (comments do not count in the comparison); a cell too long to read is left out."""
    return "".join(f"# {cell.notebook}, cell {cell.number}\n{cell.source.rstrip()}\n\n"
                   for cell in cells if len(cell.source) <= MAX_CELL)


# --- similarity --------------------------------------------------------------------------

@dataclass
class Pair:
    """Two students compared: the part of each one's own code that the other's also holds
    (0 to 1), and copydetect's slices of the shared passages in each one's text."""

    a: Review
    b: Review
    a_share: float
    b_share: float
    a_slices: list
    b_slices: list

    @property
    def score(self):
        """How the pairs are ranked: the larger of the two shares."""
        return max(self.a_share, self.b_share)

    def marked(self):
        """Both texts cut into (passage, shared?) pieces, for the page."""
        return marked(self.a.text, self.a_slices), marked(self.b.text, self.b_slices)


def fingerprint(text, boilerplate=frozenset()):
    """copydetect's fingerprint of a Python text, with `NOISE` and `GUARANTEE`, less the
    hashes of ``boilerplate`` (a set).

    The boilerplate is taken out here, not by copydetect: 0.5.0 removes it with
    ``np.intersect1d(..., assume_unique=True)`` on a list of hashes that repeats one whenever a
    passage occurs twice in the text, so it also drops the first occurrence of every repeated
    passage (which then is neither counted nor marked)."""
    from copydetect import CodeFingerprint
    from copydetect.utils import get_token_coverage

    found = CodeFingerprint("own.py", NOISE, GUARANTEE - NOISE + 1, language="python",
                            fp=io.StringIO(text))
    if boilerplate:
        found.hashes = found.hashes - boilerplate
        found.hash_idx = {h: idx for h, idx in found.hash_idx.items() if h not in boilerplate}
        found.token_coverage = get_token_coverage(found.hash_idx, NOISE,
                                                  len(found.filtered_code))
    return found


def compare_class(reviews, given):
    """Every pair of students with code of their own that share a passage, compared by
    copydetect, most alike first. The release's code cells are the boilerplate: a passage
    they hold counts for no one."""
    from copydetect import compare_files

    release = "\n\n".join(source for sources in given.values() for source in sources)
    boilerplate = set(fingerprint(release).hashes)
    prints = {r.student: (r, fingerprint(r.text, boilerplate)) for r in reviews if r.text}
    pairs = []
    for (a, first), (b, second) in itertools.combinations(prints.values(), 2):
        overlap, shares, slices = compare_files(first, second)
        if overlap > 0:
            pairs.append(Pair(a, b, min(float(shares[0]), 1.0), min(float(shares[1]), 1.0),
                              _spans(slices[0]), _spans(slices[1])))
    pairs.sort(key=lambda p: (-p.score, p.a.student, p.b.student))
    return pairs


def _spans(slices):
    """copydetect's slices (starts, ends) as sorted [(start, end)]."""
    if len(slices) == 0 or len(slices[0]) == 0:
        return []
    return sorted(zip((int(s) for s in slices[0]), (int(e) for e in slices[1])))


def marked(text, spans):
    """``text`` cut into ``(passage, shared?)`` pieces at the spans, overlaps merged."""
    pieces, at = [], 0
    for start, end in spans:
        start, end = max(start, at), min(end, len(text))
        if start >= end:
            continue
        if start > at:
            pieces.append((text[at:start], False))
        pieces.append((text[start:end], True))
        at = end
    if at < len(text):
        pieces.append((text[at:], False))
    return pieces


def most_similar(pairs):
    """``{student: (other, share)}``: for each student, the other whose code holds the
    largest part of theirs (the first in name order among equals)."""
    best = {}
    for pair in pairs:
        for me, other, share in ((pair.a, pair.b, pair.a_share), (pair.b, pair.a, pair.b_share)):
            if share > 0 and (me.student not in best or share > best[me.student][1]):
                best[me.student] = (other.student, share)
    return best


def clip(text, limit=SHOWN):
    """``text`` cut to ``limit`` characters for the page, saying how many more there are."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}\n… ({len(text) - limit} more characters)"


def percent(share):
    """A share (0 to 1) as a whole percent."""
    return int(round(100 * share))


# --- what is written ---------------------------------------------------------------------

def _csv_cell(text):
    """A CSV cell on one line that a spreadsheet does not read as a formula."""
    text = shorten(text, 10_000)
    return "'" + text if text.startswith(("=", "+", "-", "@")) else text


def csv_text(reviews, best):
    """review.csv: one row per student, `COLUMNS`."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(COLUMNS)
    for review in reviews:
        other, share = best.get(review.student, ("", 0))
        writer.writerow([review.student, _csv_cell("; ".join(str(f) for f in review.flags)),
                         other, percent(share), _csv_cell("; ".join(review.notes))])
    return out.getvalue()


def page(release, reviews, pairs, best, problems):
    """index.html: `TEMPLATES`/review.html.j2 filled, everything a student wrote escaped."""
    from jinja2 import Environment, FileSystemLoader, StrictUndefined

    env = Environment(loader=FileSystemLoader(TEMPLATES), autoescape=True,
                      undefined=StrictUndefined, keep_trailing_newline=True)
    env.filters["percent"] = percent
    env.filters["clip"] = clip
    shown = [(pair, *pair.marked()) for pair in pairs[:PAIRS_SHOWN]]
    return env.get_template("review.html.j2").render(
        release=release, reviews=reviews, best=best, pairs=pairs[:PAIRS_LISTED],
        shown=shown, problems=problems, rules=RULES, table=TABLE, noise=NOISE,
        homework=", ".join(HOMEWORK))


def _refuse_inside(out, submissions):
    """UsageError if ``out`` is or lies inside the submissions (it would be read as a student)."""
    resolved, folder = Path(out).resolve(), Path(submissions).resolve()
    if resolved == folder or folder in resolved.parents:
        raise UsageError(f"refusing to write the review to {out}: it lies in {submissions}, "
                         "where it would be read as a student's folder")


def main(argv=None):
    """The command: read the class, review it, write DIR/review.csv and DIR/index.html."""
    parser = Parser(description=__doc__,
                    epilog="Nothing a student wrote is run: the review only parses it.")
    parser.add_argument("submissions", type=Path,
                        help="a folder with one folder per student, or an LMS's download "
                             "(Canvas's or Moodle's zip, or the zip unpacked), as course.grade "
                             "reads it")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="the folder to write review.csv and index.html to")
    parser.add_argument("--release", default="homework", choices=list(edition.RELEASES),
                        help="the release the students worked in (default: %(default)s)")
    args = parser.parse_args(argv)
    if not args.submissions.exists():
        raise UsageError(f"{args.submissions}: expected a folder of student folders or an "
                         "LMS's zip download; there is no such file or folder")
    refuse_overlap(args.out, "the review")
    _refuse_inside(args.out, args.submissions)
    release = edition.RELEASES[args.release]
    given = given_cells(release)
    try:
        students, problems = downloads.read_class(args.submissions, list(release.notebooks))
    except (ValueError, OSError) as error:
        raise UsageError(str(error)) from None
    for problem in problems:
        print(f"not reviewed: {problem}", file=sys.stderr)
    reviews = [review_student(student, release, given) for student in students]
    pairs = compare_class(reviews, given)
    best = most_similar(pairs)
    args.out.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out / "review.csv", csv_text(reviews, best))
    write_atomic(args.out / "index.html", page(release.name, reviews, pairs, best, problems))
    print(args.out / "review.csv")
    print(args.out / "index.html")


if __name__ == "__main__":
    run(main)
