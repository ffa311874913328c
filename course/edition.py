"""Build the student edition of HW1: a folder that can be handed to students on its own.

    python -m course.edition [OUTDIR]        (default: student/, next to notebooks/)

OUTDIR gets every notebook of notebooks/ that has an exercise (`quatlib.exercises`), without
its cells tagged "solution" and its speaker notes (markdown cells tagged "notes", which are
the instructor's, whether or not they are in a solution), and with every output, execution count and stored widget state
cleared; a short student README (how to install and open, how the self-checks work); and
what the notebooks need to run: quatlib, pyproject.toml and environment.txt. Notebooks with
no exercise (the lecture demo) are left out: they are the instructor's to show.

It refuses an OUTDIR that is, contains or lies inside notebooks/ or quatlib/ (the instructor's
files), reads and validates every notebook before it writes anything, and writes each file
atomically.
"""

import copy
import shutil
from pathlib import Path

from .exercises import exercises_of
from .notebooks import (
    NOTEBOOKS, Parser, is_notes, packages, read_notebook, refuse_overlap, run, write_atomic,
    write_notebook,
)

SOLUTION = "solution"

README = """\
# HW1: Looking for quaternion singularities (student edition)

These notebooks work the homework step by step. Each exercise has a cell for your answer
(`... = None`), and a self-check cell below it, `ql.check("N.M", answer)`.

## Open the notebooks

In this folder, once (Python 3.10 or newer; on Debian or Ubuntu also `apt install python3-venv`):

```bash
python3 -m venv .venv
.venv/bin/python -m pip install -r environment.txt
```

then, every time:

```bash
.venv/bin/python -m jupyter lab notebooks
```

(On Windows: `.venv\\Scripts\\python` instead of `.venv/bin/python`.) Work through them
in order: {notebooks}.

## The self-checks

Replace the `None` in an answer cell, run it, then run the check below it. The check
answers in one line:

- `not attempted yet: ...` while the answer is still `None`;
- `correct: ...` once it is right;
- otherwise what is wrong with the answer you gave: the first step that went wrong, never
  the answer itself. Run the check again with the same answer, or with `hint=True`
  (`ql.check("3.1", q18, hint=True)`), for a further hint.

Any reasonable form of an answer counts: a list, a tuple, a set, a range or a numpy array
of matrix numbers; numpy, sympy or plain numbers; decimals rounded by hand where a
quaternion is asked for.

## Handing in

Before you hand in, run every notebook top to bottom in a fresh kernel ("Kernel", "Restart
Kernel and Run All Cells") and save it. Your instructor grades the answers by running your
notebooks and checking the answer variables, not the printed output, so an answer counts
only if the notebook runs without an error and leaves it in its variable.
"""


def is_solution(cell):
    return SOLUTION in cell.metadata.get("tags", [])


def student_edition(nb):
    """The student edition of notebook ``nb`` (an nbformat v4 notebook), as a new notebook."""
    nb = copy.deepcopy(nb)
    nb.cells = [cell for cell in nb.cells if not (is_solution(cell) or is_notes(cell))]
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nb.metadata.pop("widgets", None)                  # widget state of the last run
    return nb


def _refuse_overlap(outdir):
    """UsageError if ``outdir`` is, contains or lies inside a folder of the instructor's."""
    refuse_overlap(outdir, "the student edition", "student/")


RELEASE = ("quatlib", "course/__init__.py", "course/checks.py", "course/plots.py",
           "course/references.py", "course/audit.py")
"""What the student edition copies of the library, whole modules and packages: quatlib, and of
the course package the self-checks and what the notebooks use. Never the declarations, the
answer keys, the tools or the demo."""


def build(outdir):
    """Write the student edition to ``outdir``; returns the notebooks written, by name."""
    outdir = Path(outdir)
    _refuse_overlap(outdir)
    notebooks = {path.name: read_notebook(path) for path in sorted(NOTEBOOKS.glob("*.ipynb"))}
    editions = {name: student_edition(nb) for name, nb in notebooks.items()
                if exercises_of(name)}
    (outdir / "notebooks").mkdir(parents=True, exist_ok=True)
    for name, nb in editions.items():
        write_notebook(outdir / "notebooks" / name, nb)
    names = ", ".join(Path(name).stem for name in editions)
    write_atomic(outdir / "README.md", README.format(notebooks=names))
    for name in ("pyproject.toml", "environment.txt"):
        write_atomic(outdir / name, Path(name).read_text(encoding="utf-8"))
    sources = {p.name: p for p in packages()}
    for item in RELEASE:
        package, _, module = item.partition("/")
        source, target = sources[package] / module, outdir / item
        if source.is_dir():
            staging = outdir / f".{package}.tmp"
            shutil.rmtree(staging, ignore_errors=True)
            shutil.copytree(source, staging, ignore=shutil.ignore_patterns("__pycache__"))
            shutil.rmtree(target, ignore_errors=True)
            staging.rename(target)
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(target, source.read_text(encoding="utf-8"))
    return list(editions)


def main(argv=None):
    parser = Parser(description=__doc__,
                                     epilog="Notebooks are read from notebooks/ and never written.")
    parser.add_argument("outdir", nargs="?", type=Path, default=Path("student"),
                        help="folder to write the student edition to (default: %(default)s)")
    outdir = parser.parse_args(argv).outdir
    for name in build(outdir):
        print(outdir / "notebooks" / name)
    print(outdir / "README.md")


if __name__ == "__main__":
    run(main)
