"""The student edition: no solutions, valid nbformat, and it runs top to bottom with every
self-check saying "not attempted yet"."""

import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NAMES = [path.name for path in NOTEBOOKS]
DEMOS = {"05_live_demo.ipynb"}
"""Lecture demos: for the instructor to show, with no exercises. Their student edition is
the notebook without outputs; nbval and the browser test run them. (nbclient, used below,
now and then waits out its whole timeout on the widget demo with the kernel already idle.)"""
EXERCISED = [path for path in NOTEBOOKS if path.name not in DEMOS]


def tags(cell):
    return cell.metadata.get("tags", [])


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    """The student edition, built by the documented command into a fresh folder."""
    outdir = tmp_path_factory.mktemp("student")
    subprocess.run([sys.executable, str(ROOT / "scripts" / "student_edition.py"), str(outdir)],
                   check=True, capture_output=True)
    return outdir


@pytest.mark.parametrize("path", EXERCISED, ids=[path.name for path in EXERCISED])
def test_every_notebook_but_the_demos_has_an_exercise_with_a_solution(path):
    nb = nbformat.read(path, as_version=4)
    assert any(c.cell_type == "markdown" and "### Exercise" in c.source for c in nb.cells)
    assert any("solution" in tags(c) for c in nb.cells)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=NAMES)
def test_instructor_edition_not_attempted_then_correct(path):
    """Stored outputs: each self-check before its solution says 'not attempted yet', the
    solution's own check 'correct'."""
    cells = nbformat.read(path, as_version=4).cells
    solutions = [n for n, c in enumerate(cells) if "solution" in tags(c)]
    for n in solutions:
        check, solution = cells[n - 1], cells[n]
        assert "ql.checks.check_" in check.source
        assert check.outputs[-1].data["text/plain"].startswith("not attempted yet: ")
        assert solution.outputs[-1].data["text/plain"].startswith("correct: ")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=NAMES)
def test_solutions_removed_everything_else_kept(student, path):
    """Same cells in the same order, ids and metadata, minus the solutions; no outputs."""
    instructor = nbformat.read(path, as_version=4)
    nb = nbformat.read(student / path.name, as_version=4)
    nbformat.validate(nb)
    kept = [c for c in instructor.cells if "solution" not in tags(c)]
    assert [(c.id, c.cell_type, c.source, c.metadata) for c in nb.cells] == \
        [(c.id, c.cell_type, c.source, c.metadata) for c in kept]
    assert nb.metadata == instructor.metadata
    for cell in nb.cells:
        assert "solution" not in tags(cell)
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
    solutions = [c.source for c in instructor.cells if "solution" in tags(c)]
    assert solutions or path.name in DEMOS
    assert not any(s in c.source for s in solutions for c in nb.cells)


@pytest.mark.parametrize("name", [path.name for path in EXERCISED])
def test_student_edition_runs_and_every_check_is_not_attempted(student, name):
    """Executed top to bottom: no error, nothing on stderr, every self-check 'not attempted yet'."""
    nb = nbformat.read(student / name, as_version=4)
    NotebookClient(nb, timeout=300, kernel_name="python3",
                   resources={"metadata": {"path": str(student)}}).execute()
    checks = [c for c in nb.cells if c.cell_type == "code" and "ql.checks.check_" in c.source]
    assert checks
    for cell in checks:
        [output] = cell.outputs
        assert output.data["text/plain"].startswith("not attempted yet: ")
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            assert output.output_type != "error"
            assert output.get("name") != "stderr", output.text
