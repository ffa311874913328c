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
import os
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from . import edition, gradebook, intake, sandbox, verdicts
from .exercises import exercises_of, of_release
from .notebooks import NOTEBOOKS, ROOT, Parser, UsageError, packages, run


def grade_student(student, release, library, limits, use_sandbox, packages=None):
    """The `Graded` of one `course.intake.Student`; ``packages``: what the sandbox's Python can
    import (`course.sandbox.Packages`)."""
    names = [n for n in release.notebooks if n in student.notebooks]
    mine = of_release(release)
    exports, calls = {n: [] for n in names}, {}
    for e in mine:
        if e.notebook in names:
            exports[e.notebook] += [*e.answers, *(name for name, _ in e.given)]
            if e.hidden is not None:
                exports[e.notebook] += [v for v in e.hidden.variables if v not in exports[e.notebook]]
                calls.setdefault(e.notebook, []).append((e.hidden.function, e.hidden.inputs()))
    results = sandbox.run_notebooks([(n, student.notebooks[n]) for n in names], exports, calls,
                                    library, limits, sandbox=use_sandbox,
                                    packages=packages) if names else {}
    handed = {n: verdicts.Handed(student.notebooks[n], results[n], exercises_of(n))
              for n in names}
    return verdicts.graded(student, handed, release)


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


def parser():
    """The command line (see the module's docstring)."""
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
    for option, kind, default, metavar, what in (
            ("--timeout", float, defaults.timeout, "SECONDS", "wall clock per notebook"),
            ("--memory", int, defaults.memory >> 20, "MiB", "memory per process"),
            ("--cpu", int, defaults.cpu, "SECONDS", "CPU time per process"),
            ("--processes", int, defaults.processes, "N", "processes at once"),
            ("--file-size", int, defaults.file_size >> 20, "MiB", "largest file written"),
            ("--output", int, defaults.output >> 20, "MiB", "output kept per notebook"),
            ("--scratch", int, defaults.scratch >> 20, "MiB", "size of the scratch folder")):
        group.add_argument(option, type=_positive(kind), default=default, metavar=metavar,
                           help=f"{what} (default: %(default)g)")
    return parser


def limits(args):
    """The `course.sandbox.Limits` the options ask for."""
    return sandbox.Limits(timeout=args.timeout, memory=args.memory << 20, cpu=args.cpu,
                          processes=args.processes, file_size=args.file_size << 20,
                          output=args.output << 20, scratch=args.scratch << 20)


def check_paths(args):
    """UsageError for a submissions folder that is not one, or outputs that would land in the
    instructor's files or on a folder."""
    if not args.submissions.is_dir():
        raise UsageError(f"{args.submissions}: expected a folder of student folders")
    _refuse_instructor_files(args.out, "the gradebook")
    if args.out.is_dir():
        raise UsageError(f"--out {args.out} is a folder; expected a file name such as gradebook.csv")
    if args.feedback is not None:
        _refuse_instructor_files(args.feedback, "--feedback files to")
        if args.feedback.exists() and not args.feedback.is_dir():
            raise UsageError(f"--feedback {args.feedback} exists and is not a folder")


def view_for(release, use_sandbox):
    """The release's pins as installed here (all the sandbox's Python can import), once the
    sandbox is known to start; UsageError saying why not and what to do."""
    try:
        view = sandbox.Packages.from_pins(ROOT / release.environment)
        if use_sandbox:
            sandbox.check_sandbox(view)
    except (sandbox.EnvironmentMismatch, sandbox.SandboxUnavailable) as error:
        raise UsageError(str(error)) from None
    if not use_sandbox:
        print("WARNING: grading WITHOUT A SANDBOX: the students' code runs with your "
              "permissions", file=sys.stderr)
    return view


@dataclass(frozen=True)
class Settings:
    """How a class is graded: ``jobs`` students at once, each within ``limits``, in a sandbox
    or not, with the ``view`` of the release's packages."""

    jobs: int
    limits: sandbox.Limits
    sandbox: bool
    view: sandbox.Packages


def grade_class(students, release, book, settings):
    """Grade ``students`` (`course.intake.Student`) ``settings.jobs`` at a time, each into the
    ``book`` as soon as they are graded; a student whose grading fails is that student's row,
    every exercise an error saying why, and the class goes on."""
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        library = Path(tmp) / "release"
        edition.build(library, release.name)
        with ThreadPoolExecutor(max_workers=settings.jobs) as pool:
            futures = {pool.submit(grade_student, student, release, library, settings.limits,
                                   settings.sandbox, settings.view): student
                       for student in students}
            for future in as_completed(futures):
                student = futures[future]
                try:
                    graded = future.result()
                except Exception as error:              # the grader's own failure
                    graded = verdicts.failed(release, error)
                book.add(student, graded, settings.sandbox)
                correct = sum(status == "correct" for status, _ in graded.verdicts.values())
                print(f"{student.safe}: {correct} of {len(graded.verdicts)} correct", flush=True)


def main(argv=None):
    args = parser().parse_args(argv)
    check_paths(args)
    release = edition.RELEASES[args.release]
    view = view_for(release, not args.no_sandbox)
    students, problems = intake.collect(args.submissions, list(release.notebooks))
    if not students:
        raise UsageError(f"{args.submissions}: no student folders in it")
    for problem in problems:
        print(f"not graded: {problem}", file=sys.stderr)
    ids = [e.id for e in of_release(release)]
    book = gradebook.Book(args.out, ids, args.feedback, resume=args.resume)
    todo = [s for s in students if s.safe not in book.grades]
    book.write()
    grade_class(todo, release, book, Settings(args.jobs, limits(args), not args.no_sandbox, view))
    print(f"gradebook: {args.out}" + ("" if not args.no_sandbox else
                                      " (graded WITHOUT A SANDBOX)"), file=sys.stderr)


if __name__ == "__main__":
    run(main)
