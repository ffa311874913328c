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
import csv
import io
import os
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from . import edition, intake, sandbox, values
from .exercises import EXERCISES, STATUSES, exercise, judge
from .notebooks import NOTEBOOKS, Parser, UsageError, packages, run, write_atomic

MESSAGE = 600
"""Characters of a verdict's message kept in the feedback (the rest is cut, marked …)."""


class Replay:
    """The student's function as it ran in the sandbox: called on one of its hidden inputs,
    it gives what the student's function gave there (or raises what it raised). The public
    check of the exercise can then try it on the homework's examples, which are among them."""

    def __init__(self, name, inputs, outcomes):
        self.__name__ = name
        self._runs = list(zip(inputs, outcomes))

    def __call__(self, M):
        M = np.asarray(M)
        for given, outcome in self._runs:
            if np.shape(given) == M.shape and np.array_equal(given, M):
                if "value" in outcome:
                    return outcome["value"]
                raise RuntimeError(outcome.get("raised", "did not finish in time"))
        raise RuntimeError("this input was not among those run in the sandbox")


def _one_line(text, limit=MESSAGE):
    text = "".join(ch if ch.isprintable() else " " for ch in " ".join(str(text).split()))
    return text if len(text) <= limit else text[:limit - 1] + "…"


def _decoded(data):
    """An exported value decoded, or ValueError with why it cannot be read."""
    value = values.decode(data)
    if isinstance(value, values.Unsupported):
        raise ValueError(f"a value the grader cannot read ({value.description})")
    return value


def grade_student(student, release, library, limits, use_sandbox, packages=None):
    """``{exercise id: (status, message)}`` for one `course.intake.Student`; ``packages``:
    what the sandbox's Python can import (`course.sandbox.Packages`)."""
    names = [n for n in release.notebooks if n in student.notebooks]
    mine = [e for e in EXERCISES if e.notebook in release.notebooks]
    exports = {n: [a for e in mine if e.notebook == n for a in e.answers] for n in names}
    calls = {}
    for e in mine:
        if e.hidden is not None and e.notebook in names:
            calls.setdefault(e.notebook, []).append((e.hidden.function, e.hidden.inputs()))
    results = sandbox.run_notebooks([(n, student.notebooks[n]) for n in names], exports, calls,
                                    library, limits, sandbox=use_sandbox,
                                    packages=packages) if names else {}
    found, unreadable, hidden = {}, {}, {}
    for name, result in results.items():
        if not result.ran:
            continue
        found[name] = {}
        for variable, data in result.values.items():
            try:
                found[name][variable] = _decoded(data)
            except ValueError as error:
                unreadable[variable] = _one_line(error)
        for e in mine:
            if e.hidden is None or e.notebook != name or e.hidden.function not in result.calls:
                continue
            outcomes = []
            for outcome in result.calls[e.hidden.function]:
                if isinstance(outcome, dict) and "value" in outcome:
                    try:
                        outcome = {"value": _decoded(outcome["value"])}
                    except ValueError as error:
                        outcome = {"raised": f"a result the grader cannot read: {error}"}
                outcomes.append(outcome if isinstance(outcome, dict) else {"raised": "?"})
            hidden[e.id] = outcomes
            if isinstance(found[name].get(e.hidden.function), values.Function):
                found[name][e.hidden.function] = Replay(e.hidden.function, e.hidden.inputs(),
                                                        outcomes)
    verdicts = judge(found, hidden)
    for e in mine:
        result = results.get(e.notebook)
        if e.notebook not in student.notebooks:
            refused = [p for p in student.problems  # refused, not merely absent
                       if e.notebook in p and p != f"{e.notebook}: not found"]
            verdicts[e.id] = (("error", refused[0]) if refused else
                              ("missing", f"{e.notebook} was not handed in"))
        elif result is not None and not result.ran:
            verdicts[e.id] = ("error", f"{e.notebook}: {result.why}")
        else:
            bad = [a for a in e.answers if a in unreadable]
            if bad:
                verdicts[e.id] = ("error", f"{bad[0]} could not be read: {unreadable[bad[0]]}")
    return {e.id: (status if status in STATUSES else "error", _one_line(message))
            for e in mine for status, message in [verdicts[e.id]]}


def gradebook(grades, ids, sandboxed):
    """The gradebook as CSV text: student, one column per exercise, correct, of, sandbox."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["student", *ids, "correct", "of", "sandbox"])
    for student, verdicts in grades.items():
        statuses = [verdicts[i][0] for i in ids]
        writer.writerow([student, *statuses, statuses.count("correct"), len(ids),
                         "yes" if sandboxed.get(student, True) else "NO"])
    return out.getvalue()


def feedback(student, verdicts, use_sandbox):
    """One student's feedback, in plain text: every exercise's verdict and message."""
    correct = sum(status == "correct" for status, _ in verdicts.values())
    lines = [f"HW1 feedback: {student}", "", f"{correct} of {len(verdicts)} exercises correct.", ""]
    if not use_sandbox:
        lines += ["GRADED WITHOUT A SANDBOX (--no-sandbox).", ""]
    for id, (status, message) in verdicts.items():
        e = exercise(id)
        lines += [f"Exercise {id} ({e.notebook}): {status}", f"  {message}", ""]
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
            grades[row["student"]] = {i: (row[i], "(graded before; --resume)") for i in ids}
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
        view = sandbox.Packages.from_pins(release.environment)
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
            for student, verdicts in zip(todo, results):
                grades[student.safe] = verdicts
                sandboxed[student.safe] = use_sandbox
                correct = sum(status == "correct" for status, _ in verdicts.values())
                print(f"{student.safe}: {correct} of {len(verdicts)} correct", flush=True)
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
