"""Grade the notebooks students handed in: each student's run in a sandbox, every verdict here.

    python -m course.grade SUBMISSIONS [--out gradebook.csv] [--feedback DIR] [--release NAME]
                           [--jobs N] [--timeout SECONDS] [--resume] [--no-sandbox] [limits]

SUBMISSIONS/<student>/ holds one student's notebooks of the release (same file names, anywhere
below that folder; some may be missing). For each student, in a sandbox of their own
(`course.sandbox`: no network, its own processes, a private size-capped scratch holding only
their notebooks, a read-only view of the release's library and Python, and limits on memory,
CPU time, processes, file size and output), the notebooks run in order, each in a fresh
kernel; then only the answer variables leave the sandbox, as data (`course.values`), and the
student's functions with hidden cases are called there on cases they never saw. Here, outside
the student's code, the data is read strictly and every exercise is judged by its public
check and its hidden cases (`course.exercises.judge`): printed output, patched functions,
hooks or a module of the student's own change only the student's own answer values.

Each exercise is "correct", "wrong", "not attempted", "error" (the notebook raised, hung, was
refused, or its answer could not be read) or "missing" (no such notebook handed in). The
gradebook has one row per student (a name safe for a spreadsheet), one column per exercise,
then correct, of and sandbox; DIR/<student>.txt gives each verdict with its message, in plain
text. Both are written atomically. --resume keeps the rows of students already in the
gradebook. Exit status: 0 when every submission was graded, 2 on a usage error (or when no
sandbox can start here and --no-sandbox was not given).
"""

import argparse
import ast
import csv
import io
import os
import re
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import nbformat
import numpy as np

from . import edition, intake, sandbox, values
from .exercises import EXERCISES, STATUSES, exercise, exercises_of, judge
from .notebooks import NOTEBOOKS, ROOT, Parser, UsageError, packages, run, write_atomic

MESSAGE = 600
"""Characters of a verdict's message kept in the feedback (the rest is cut, marked …)."""


class Replay:
    """The student's function as it ran in the sandbox: called on one of the inputs it ran on
    there, it gives what the student's function gave (or raises what it raised). The public
    check of the exercise can then try it on its own inputs, which are among them.

    ``inputs`` may hold a `course.sandbox.Variable`: ``variables`` gives its value, as the
    notebook exported it."""

    def __init__(self, name, inputs, outcomes, variables=None):
        self.__name__ = name
        variables = variables or {}
        self._runs = [(variables.get(x.name) if isinstance(x, sandbox.Variable) else x, outcome)
                      for x, outcome in zip(inputs, outcomes)]

    def __call__(self, M):
        for given, outcome in self._runs:
            if given is not None and _same(given, M):
                if "value" in outcome:
                    return outcome["value"]
                raise RuntimeError(outcome.get("raised", "did not finish in time"))
        raise RuntimeError("this input was not among those run in the sandbox")


def _same(a, b):
    try:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == b.shape and np.array_equal(a, b)


def _one_line(text, limit=MESSAGE):
    return values.one_line(text, limit)


def _decoded(data):
    """An exported value decoded, or ValueError with why it cannot be read."""
    value = values.decode(data)
    if isinstance(value, values.Unsupported):
        raise ValueError(f"a value the grader cannot read ({value.description})")
    return value


MISSING_MODULE = re.compile(r"No module named '([\w.]+)'")


def missing_package(text):
    """The package a "No module named 'X'" in ``text`` names (its top-level name), or None."""
    found = MISSING_MODULE.search(str(text))
    return found.group(1).split(".")[0] if found else None


class Handed:
    """One notebook of a student as graded: what its run gave, read strictly, and where each
    of its cells stands (under which heading, in which exercise's section)."""

    def __init__(self, text, result, exercises):
        self.result = result
        self.values, self.unreadable, self.outcomes = {}, {}, {}
        for variable, data in result.values.items():
            try:
                self.values[variable] = _decoded(data)
            except ValueError as error:
                self.unreadable[variable] = _one_line(error)
        for e in exercises:
            if e.hidden is not None and e.hidden.function in result.calls:
                self.outcomes[e.id] = [self._outcome(o) for o in result.calls[e.hidden.function]]
                if isinstance(self.values.get(e.hidden.function), values.Function):
                    self.values[e.hidden.function] = Replay(
                        e.hidden.function, e.hidden.inputs(), self.outcomes[e.id], self.values)
        self.cells = _cells(text)

    @staticmethod
    def _outcome(outcome):
        if isinstance(outcome, dict) and "value" in outcome:
            try:
                return {"value": _decoded(outcome["value"])}
            except ValueError as error:
                return {"raised": f"a result the grader cannot read: {error}"}
        return outcome if isinstance(outcome, dict) else {"raised": "?"}

    def everything_raised(self):
        """``(where, error)`` of every cell that raised, in order."""
        return [(self._where(index), error) for index, error in self.result.errors]

    def _where(self, index):
        cell = self.cells[index] if index < len(self.cells) else None
        return f"the cell `{cell.first}` under “{cell.heading}”" if cell else f"cell {index}"

    def raised(self, e=None, assigning=None):
        """``(where, error)`` of the first cell that raised among exercise ``e``'s own cells
        (its section, or a cell that assigns one of its answers), or among the cells that
        assign the name ``assigning``; None if none did."""
        for index, error in self.result.errors:
            cell = self.cells[index] if index < len(self.cells) else None
            if cell is None:
                continue
            if e is not None and (cell.section == e.id or set(e.answers) & cell.assigns) or \
                    assigning in cell.assigns:
                return self._where(index), error
        return None


@dataclass(frozen=True)
class Cell:
    """A code cell as the grader reads it: its first line, the heading it is under, the
    exercise whose section it is in (None: no exercise's), the names it assigns."""

    first: str
    heading: str
    section: str | None
    assigns: frozenset


EXERCISE_HEADING = re.compile(r"^###\s+Exercise\s+(\d+\.\d+)")


def _cells(text):
    """The notebook's cells as `Cell` (markdown cells as None), in order; [] if unreadable."""
    try:
        nb = nbformat.reads(text, as_version=4)
    except Exception:                                    # the runner said why already
        return []
    cells, heading, section = [], "the top of the notebook", None
    for cell in nb.cells:
        lines = [line.strip() for line in cell.source.splitlines() if line.strip()]
        if cell.cell_type == "markdown":
            headings = [line for line in lines if re.match(r"#{1,3}\s", line)]
            if headings:
                heading = headings[-1].lstrip("#").strip()
                found = EXERCISE_HEADING.match(headings[-1])
                section = found.group(1) if found else None
            cells.append(None)
            continue
        cells.append(Cell(_one_line(lines[0] if lines else "", 80), _one_line(heading, 100),
                          section, _assigned(cell.source)))
    return cells


def _assigned(source):
    """The names a cell's code assigns or defines at its top level (empty if it does not parse)."""
    try:
        tree = ast.parse(source)
    except (SyntaxError, ValueError):
        return frozenset()
    names = set()
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else \
            [node.target] if isinstance(node, (ast.AugAssign, ast.AnnAssign)) else []
        for target in targets:
            names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
    return frozenset(names)


@dataclass(frozen=True)
class Graded:
    """One student's grading: ``verdicts`` ``{exercise id: (status, message)}``, and ``notes``,
    a line for each cell that raised (whether or not an exercise was its)."""

    verdicts: dict
    notes: tuple = ()


def grade_student(student, release, library, limits, use_sandbox, packages=None):
    """The `Graded` of one `course.intake.Student`; ``packages``: what the sandbox's Python can
    import (`course.sandbox.Packages`)."""
    names = [n for n in release.notebooks if n in student.notebooks]
    mine = [e for e in EXERCISES if e.notebook in release.notebooks]
    exports, calls = {n: [] for n in names}, {}
    for e in mine:
        if e.notebook in names:
            exports[e.notebook] += e.answers
            if e.hidden is not None:
                exports[e.notebook] += e.hidden.variables
                calls.setdefault(e.notebook, []).append((e.hidden.function, e.hidden.inputs()))
    results = sandbox.run_notebooks([(n, student.notebooks[n]) for n in names], exports, calls,
                                    library, limits, sandbox=use_sandbox,
                                    packages=packages) if names else {}
    handed = {n: Handed(student.notebooks[n], results[n], exercises_of(n)) for n in names}
    notes = tuple(_one_line(f"{n}: {where} raised {error}") for n, notebook in handed.items()
                  for where, error in notebook.everything_raised())
    return Graded({e.id: _final(*verdict(e, student, handed), release) for e in mine}, notes)


def verdict(e, student, handed):
    """``(status, message)`` of exercise ``e``: the one place that decides "missing" and
    "error" (the notebook was not handed in, was refused, stopped, or the exercise's own cell
    raised, or what it needs was never defined because a cell raised), then judges it."""
    if e.notebook not in handed:
        refused = [p for p in student.problems  # refused, not merely absent
                   if e.notebook in p and p != f"{e.notebook}: not found"]
        return ("error", refused[0]) if refused else ("missing", f"{e.notebook} was not handed in")
    notebook = handed[e.notebook]
    if not notebook.result.ran:
        return "error", f"{e.notebook}: {notebook.result.why}"
    own = notebook.raised(e)
    if own:
        return "error", f"{own[0]} raised {own[1]}"
    bad = [a for a in e.answers if a in notebook.unreadable]
    if bad:
        return "error", f"{bad[0]} could not be read: {notebook.unreadable[bad[0]]}"
    absent = [a for a in e.answers if a not in notebook.values]
    if absent:
        return _undefined(absent[0], notebook)
    given = []
    for _, source in e.given:
        earlier, name = handed.get(exercise(source).notebook), exercise(source).answers[0]
        if earlier is not None and name not in earlier.values and earlier.raised(assigning=name):
            return _undefined(name, earlier)
        given.append(earlier.values.get(name) if earlier else None)
    return judge(e, [notebook.values[a] for a in e.answers], given, notebook.outcomes.get(e.id))


def _undefined(name, notebook):
    """The verdict when ``name`` is not defined in ``notebook``: an error if a cell that
    assigns it raised, else not attempted."""
    raised = notebook.raised(assigning=name)
    if raised:
        return "error", f"{name} was never defined: {raised[0]} raised {raised[1]}"
    return "not attempted", f"not attempted yet: the notebook defines no {name}"


def _final(status, message, release):
    """The verdict as the gradebook keeps it: a known status, one line, and a package the
    release does not have named as such (an error, whatever the check said)."""
    package = missing_package(message)
    if package:
        status, message = "error", (f"{package} is not part of the {release.name} release's "
                                    f"environment: grading runs only the packages it installs "
                                    f"(its environment.txt); {message}")
    return (status if status in STATUSES else "error"), _one_line(message)


def gradebook(grades, ids, sandboxed):
    """The gradebook as CSV text: student, one column per exercise, correct, of, sandbox."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["student", *ids, "correct", "of", "sandbox"])
    for student, graded in grades.items():
        statuses = [graded.verdicts[i][0] for i in ids]
        writer.writerow([student, *statuses, statuses.count("correct"), len(ids),
                         "yes" if sandboxed.get(student, True) else "NO"])
    return out.getvalue()


def feedback(student, graded, use_sandbox):
    """One student's feedback, in plain text: every exercise's verdict and message, then the
    cells that raised."""
    verdicts = graded.verdicts
    correct = sum(status == "correct" for status, _ in verdicts.values())
    lines = [f"HW1 feedback: {student}", "", f"{correct} of {len(verdicts)} exercises correct.", ""]
    if not use_sandbox:
        lines += ["GRADED WITHOUT A SANDBOX (--no-sandbox).", ""]
    for id, (status, message) in verdicts.items():
        e = exercise(id)
        lines += [f"Exercise {id} ({e.notebook}): {status}", f"  {message}", ""]
    if graded.notes:
        lines += ["Cells that raised an error (the cells after each still ran):",
                  *(f"  {note}" for note in graded.notes), ""]
    return "\n".join(lines)


def _previous(out, ids):
    """The rows of an earlier gradebook at ``out``, ``{student: {id: (status, "")}}`` (--resume)."""
    try:
        with open(out, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        return {}, {}
    grades, sandboxed = {}, {}
    for row in rows:
        if set(ids) <= set(row) and all(row[i] in STATUSES for i in ids):
            grades[row["student"]] = Graded({i: (row[i], "(graded before; --resume)")
                                             for i in ids})
            sandboxed[row["student"]] = row.get("sandbox") != "NO"
    return grades, sandboxed


def _refuse_instructor_files(path, what):
    resolved = path.resolve()
    for folder in (NOTEBOOKS, *packages()):
        if resolved == folder.resolve() or folder.resolve() in resolved.parents:
            raise UsageError(f"refusing to write {what} {path} inside {folder}, which holds the "
                             "instructor's files")


def _positive(kind):
    def parse(text):
        try:
            value = kind(text)
        except ValueError:
            value = 0
        if not 0 < value < float("inf"):
            raise argparse.ArgumentTypeError(f"expected a number > 0; got {text!r}")
        return value
    return parse


def main(argv=None):
    parser = Parser(description=__doc__,
                    epilog="Each student's code runs in a sandbox of its own; --no-sandbox "
                           "runs it with your permissions.")
    defaults = sandbox.Limits()
    parser.add_argument("submissions", type=Path, help="a folder with one folder per student")
    parser.add_argument("--out", type=Path, default=Path("gradebook.csv"),
                        help="the gradebook to write (default: %(default)s)")
    parser.add_argument("--feedback", type=Path, metavar="DIR",
                        help="also write DIR/<student>.txt, each verdict with its message")
    parser.add_argument("--release", default="homework", choices=list(edition.RELEASES),
                        help="the release the students worked in (default: %(default)s)")
    parser.add_argument("--jobs", type=_positive(int), default=os.cpu_count() or 1, metavar="N",
                        help="students graded at once (default: the number of cores, %(default)s)")
    parser.add_argument("--resume", action="store_true",
                        help="keep the students already in the gradebook; grade the others")
    parser.add_argument("--no-sandbox", action="store_true",
                        help="run the students' code without a sandbox, with your permissions")
    group = parser.add_argument_group("limits, per student and notebook")
    group.add_argument("--timeout", type=_positive(float), default=defaults.timeout,
                       metavar="SECONDS", help="wall clock per notebook (default: %(default)g)")
    group.add_argument("--memory", type=_positive(int), default=defaults.memory >> 20,
                       metavar="MiB", help="memory per process (default: %(default)s)")
    group.add_argument("--cpu", type=_positive(int), default=defaults.cpu, metavar="SECONDS",
                       help="CPU time per process (default: %(default)s)")
    group.add_argument("--processes", type=_positive(int), default=defaults.processes,
                       metavar="N", help="processes at once (default: %(default)s)")
    group.add_argument("--file-size", type=_positive(int), default=defaults.file_size >> 20,
                       metavar="MiB", help="largest file written (default: %(default)s)")
    group.add_argument("--output", type=_positive(int), default=defaults.output >> 20,
                       metavar="MiB", help="output kept per notebook (default: %(default)s)")
    group.add_argument("--scratch", type=_positive(int), default=defaults.scratch >> 20,
                       metavar="MiB", help="size of the scratch folder (default: %(default)s)")
    args = parser.parse_args(argv)
    if not args.submissions.is_dir():
        raise UsageError(f"{args.submissions}: expected a folder of student folders")
    _refuse_instructor_files(args.out, "the gradebook")
    if args.out.is_dir():
        raise UsageError(f"--out {args.out} is a folder; expected a file name such as gradebook.csv")
    if args.feedback is not None:
        _refuse_instructor_files(args.feedback, "--feedback files to")
        if args.feedback.exists() and not args.feedback.is_dir():
            raise UsageError(f"--feedback {args.feedback} exists and is not a folder")
    use_sandbox = not args.no_sandbox
    release = edition.RELEASES[args.release]
    try:  # the release's pins, as installed here: all the sandbox's Python can import
        view = sandbox.Packages.from_pins(ROOT / release.environment)
    except sandbox.EnvironmentMismatch as error:
        raise UsageError(str(error)) from None
    if use_sandbox:
        try:
            sandbox.check_sandbox(view)
        except sandbox.SandboxUnavailable as error:
            raise UsageError(str(error)) from None
    else:
        print("WARNING: grading WITHOUT A SANDBOX: the students' code runs with your "
              "permissions", file=sys.stderr)
    limits = sandbox.Limits(timeout=args.timeout, memory=args.memory << 20, cpu=args.cpu,
                            processes=args.processes, file_size=args.file_size << 20,
                            output=args.output << 20, scratch=args.scratch << 20)
    ids = [e.id for e in EXERCISES if e.notebook in release.notebooks]
    students, problems = intake.collect(args.submissions, list(release.notebooks))
    if not students:
        raise UsageError(f"{args.submissions}: no student folders in it")
    for problem in problems:
        print(f"not graded: {problem}", file=sys.stderr)
    grades, sandboxed = _previous(args.out, ids) if args.resume else ({}, {})
    todo = [s for s in students if s.safe not in grades]
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        library = Path(tmp) / "release"
        edition.build(library, release.name)
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            results = pool.map(lambda s: grade_student(s, release, library, limits, use_sandbox,
                                                       view), todo)
            for student, graded in zip(todo, results):
                grades[student.safe] = graded
                sandboxed[student.safe] = use_sandbox
                correct = sum(status == "correct" for status, _ in graded.verdicts.values())
                print(f"{student.safe}: {correct} of {len(graded.verdicts)} correct", flush=True)
    grades = dict(sorted(grades.items()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, gradebook(grades, ids, sandboxed))
    if args.feedback is not None:
        args.feedback.mkdir(parents=True, exist_ok=True)
        for student in todo:
            write_atomic(args.feedback / f"{student.safe}.txt",
                         feedback(student.safe, grades[student.safe], use_sandbox))
    print(f"gradebook: {args.out}" + ("" if use_sandbox else " (graded WITHOUT A SANDBOX)"),
          file=sys.stderr)


if __name__ == "__main__":
    run(main)
