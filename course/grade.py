"""Grade the notebooks students handed back: run each one, then judge every exercise.

    python -m course.grade SUBMISSIONS [--out gradebook.csv] [--feedback DIR] [--timeout SECONDS]

SUBMISSIONS/<student>/ holds one student's copies of the student-edition notebooks (same file
names, anywhere below that folder; some may be missing). Each notebook runs in a fresh kernel,
in a temporary copy of the student's folder, for at most SECONDS (default 120). Then, in the
same kernel, every exercise of that notebook (`course.exercises`) is judged by its self-check,
called on the student's answer variables from a freshly loaded copy of the course package, so that
printed output, or a check redefined in the notebook, counts for nothing.

Each exercise is "correct", "wrong", "not attempted", "error" (the notebook raised, hung, or
is not a valid notebook) or "missing" (no such notebook handed in). The gradebook has one row
per student: student, one column per exercise id, then correct (how many) and of (how many
exercises). With --feedback, DIR/<student>.md gives each verdict with its message.

Grading runs the students' code: do it in a container or a throwaway account.
Exit status: 0 when every submission was graded, 2 on a usage error.
"""

import argparse
import asyncio
import csv
import io
import json
import secrets
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError, CellTimeoutError
from nbformat.v4 import new_code_cell

from .exercises import EXERCISES, exercises_of
from .notebooks import (
    NOTEBOOKS, Parser, UsageError, packages, read_notebook, run, write_atomic, write_notebook,
)

STATUSES = ("correct", "wrong", "not attempted", "error", "missing")

JUDGE = """\
import importlib as _importlib, importlib.util as _util, json as _json, sys as _sys
_spec = _util.spec_from_file_location({name!r}, {init!r}, submodule_search_locations=[{package!r}])
_sys.modules[{name!r}] = _util.module_from_spec(_spec)
_spec.loader.exec_module(_sys.modules[{name!r}])
_exercises = _importlib.import_module({name!r} + ".exercises")
print({marker!r} + _json.dumps(_exercises.judge(globals(), {notebook!r})))
"""
"""The cell run after a student's notebook: a fresh copy of the course package judges the answers."""


def _one_line(text):
    return " ".join(str(text).split())


def _judge_cell(notebook, marker):
    package = packages()[1]
    return new_code_cell(JUDGE.format(name=f"_course_grader_{marker}", init=str(package / "__init__.py"),
                                      package=str(package), marker=marker, notebook=notebook))


def _failed_cell(nb):
    """The number (from 1, as the student sees it) of the first code cell showing an error."""
    code = [c for c in nb.cells if c.cell_type == "code"]
    for n, cell in enumerate(code, 1):
        if any(o.output_type == "error" for o in cell.get("outputs", [])):
            return n
    return None


async def run_notebook(path, folder, timeout, executed=None):
    """Run the notebook ``path`` (inside a student's ``folder``) in a fresh kernel, in a
    temporary copy of the folder, and judge its exercises: ``{id: (status, message)}``.

    With ``executed`` (a path), the notebook is written there as it ran, outputs included."""
    name = path.name
    ids = [e.id for e in exercises_of(name)]
    try:
        nb = read_notebook(path)
    except UsageError as error:
        return {i: ("error", _one_line(str(error).replace(str(path), name))) for i in ids}
    marker = secrets.token_hex(8)
    nb.cells.append(_judge_cell(name, marker))
    with tempfile.TemporaryDirectory(prefix="grade-") as tmp:
        copy = Path(tmp) / "submission"
        shutil.copytree(folder, copy, symlinks=True)
        workdir = copy / path.parent.relative_to(folder)
        deadline = time.monotonic() + timeout
        client = NotebookClient(nb, kernel_name="python3", allow_errors=False,
                                timeout_func=lambda cell: max(1, round(deadline - time.monotonic())),
                                record_timing=False, resources={"metadata": {"path": str(workdir)}})
        try:
            await client.async_execute(stderr=subprocess.DEVNULL)    # the kernel's own log
        except CellTimeoutError:
            why = f"the notebook did not finish within {timeout:g} s (an endless loop?)"
        except CellExecutionError as error:
            where = _failed_cell(nb)
            cell = f"code cell {where}" if where else "a cell"
            why = (f"{cell} raised {error.ename}: {_one_line(error.evalue)}; the notebook must run "
                   "top to bottom without an error")
        except Exception as error:                        # the kernel died, would not start, ...
            why = f"the notebook could not be run: {type(error).__name__}: {_one_line(error)}"
        else:
            why = None
    judged = nb.cells.pop()
    if executed is not None:
        executed.parent.mkdir(parents=True, exist_ok=True)
        write_notebook(executed, nb)
    if why is None:
        lines = [line for output in judged.outputs if output.get("name") == "stdout"
                 for line in output.text.splitlines() if line.startswith(marker)]
        if lines:
            verdicts = json.loads(lines[-1][len(marker):])
            return {i: tuple(verdicts[i]) for i in ids}
        why = "the notebook ran, but its answers could not be judged (was print redefined?)"
    return {i: ("error", why) for i in ids}


def find_notebook(folder, name):
    """The student's copy of notebook ``name``: the shallowest file of that name, or None."""
    found = sorted((p for p in folder.rglob(name) if ".ipynb_checkpoints" not in p.parts),
                   key=lambda p: (len(p.parts), str(p)))
    return found[0] if found else None


async def grade_all(submissions, timeout=120, jobs=1, executed=None):
    """``{student: {exercise id: (status, message)}}`` for every student folder; with
    ``executed`` (a folder), each notebook as it ran goes to ``executed/<student>/``."""
    notebooks = list(dict.fromkeys(e.notebook for e in EXERCISES))
    students = sorted(p for p in Path(submissions).iterdir()
                      if p.is_dir() and not p.name.startswith("."))
    slots = asyncio.Semaphore(jobs)

    async def one(folder, name):
        path = find_notebook(folder, name)
        if path is None:
            return {e.id: ("missing", f"{name} was not handed in") for e in exercises_of(name)}
        async with slots:
            return await run_notebook(path, folder, timeout, executed and
                                      Path(executed) / folder.name / name)

    results = await asyncio.gather(*(one(folder, name) for folder in students
                                     for name in notebooks))
    grades = {}
    for n, folder in enumerate(students):
        verdicts = {}
        for result in results[n * len(notebooks):(n + 1) * len(notebooks)]:
            verdicts.update(result)
        grades[folder.name] = {e.id: verdicts[e.id] for e in EXERCISES}
    return grades


def gradebook(grades):
    """The gradebook as CSV text: student, one column per exercise, correct, of."""
    ids = [e.id for e in EXERCISES]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["student", *ids, "correct", "of"])
    for student, verdicts in grades.items():
        statuses = [verdicts[i][0] for i in ids]
        writer.writerow([student, *statuses, statuses.count("correct"), len(ids)])
    return out.getvalue()


def feedback(student, verdicts):
    """One student's feedback, in Markdown: every exercise's verdict and message."""
    correct = sum(status == "correct" for status, _ in verdicts.values())
    lines = [f"# HW1 feedback: {student}", "", f"{correct} of {len(verdicts)} exercises correct.", ""]
    for e in EXERCISES:
        status, message = verdicts[e.id]
        lines += [f"## Exercise {e.id} ({e.notebook}): {status}", "", message, ""]
    return "\n".join(lines)


def _refuse_instructor_files(path, what):
    resolved = path.resolve()
    for folder in (NOTEBOOKS, *packages()):
        if resolved == folder.resolve() or folder.resolve() in resolved.parents:
            raise UsageError(f"refusing to write {what} {path} inside {folder}, which holds the "
                             "instructor's files")


def _positive(text):
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a number of seconds > 0; got {text!r}")
    return value


def main(argv=None):
    parser = Parser(description=__doc__,
                                     epilog="Grading runs students' code: use a container or a "
                                            "throwaway account.")
    parser.add_argument("submissions", type=Path, help="a folder with one folder per student")
    parser.add_argument("--out", type=Path, default=Path("gradebook.csv"),
                        help="the gradebook to write (default: %(default)s)")
    parser.add_argument("--feedback", type=Path, metavar="DIR",
                        help="also write DIR/<student>.md, each verdict with its message")
    parser.add_argument("--timeout", type=_positive, default=120.0, metavar="SECONDS",
                        help="the most one notebook may run (default: %(default)g)")
    parser.add_argument("--executed", type=Path, metavar="DIR",
                        help="also keep each notebook as it ran, in DIR/<student>/, to read")
    parser.add_argument("--jobs", type=int, default=1, choices=range(1, 65), metavar="N",
                        help="notebooks to run at once (default: %(default)s)")
    args = parser.parse_args(argv)
    if not args.submissions.is_dir():
        raise UsageError(f"{args.submissions}: expected a folder of student folders")
    if not any(p.is_dir() and not p.name.startswith(".") for p in args.submissions.iterdir()):
        raise UsageError(f"{args.submissions}: no student folders in it")
    _refuse_instructor_files(args.out, "the gradebook")
    if args.out.is_dir():
        raise UsageError(f"--out {args.out} is a folder; expected a file name such as gradebook.csv")
    for option, folder in (("--feedback", args.feedback), ("--executed", args.executed)):
        if folder is not None:
            _refuse_instructor_files(folder, f"{option} files to")
            if folder.exists() and not folder.is_dir():
                raise UsageError(f"{option} {folder} exists and is not a folder")

    grades = asyncio.run(grade_all(args.submissions, args.timeout, args.jobs, args.executed))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, gradebook(grades))
    if args.feedback is not None:
        args.feedback.mkdir(parents=True, exist_ok=True)
        for student, verdicts in grades.items():
            write_atomic(args.feedback / f"{student}.md", feedback(student, verdicts))
    for student, verdicts in grades.items():
        correct = sum(status == "correct" for status, _ in verdicts.values())
        print(f"{student}: {correct} of {len(verdicts)} correct")
    print(f"gradebook: {args.out}", file=sys.stderr)


if __name__ == "__main__":
    run(main)
