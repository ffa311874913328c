"""The student edition: it states no answer, as shipped and once run; it keeps everything else;
and building it never touches the instructor's notebooks.

It is built once, by the documented command, into a temporary folder; `test_grade.py` runs it
top to bottom (as a blank submission) and hands the executed notebooks to the tests here.
"""

import ast
import json
import os
import re
from pathlib import Path

import nbformat
import pytest

from course import notebooks as nbtools
from course import edition as student_edition
from course.exercises import EXERCISES, exercises_of
from course import checks, demo

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
HANDED_OUT = [p for p in NOTEBOOKS if exercises_of(p.name)]

GIVEAWAYS = {
    # What would tell a student the answer of an exercise before they solve it: its result,
    # or the fact that gives it at once. Matched case-insensitively.
    "1.1": [r"sums? to (exactly )?4", r"add up to 4", r"sum is (exactly )?4", r"= 4 for (every|any)",
            r"largest (term |one )?is (at least|never below) 1", r"cannot all be below 1",
            r"never divides by zero"],
    "2.1": [r"\+x \+z -y", r"\+y \+z \+x", r"-x -z -y", r"\+z -y \+x"],
    "2.2": [r"M Mᵀ = I for all 24", r"every (one|M) (is )?orthogonal", r"all 24 are orthogonal"],
    "3.1": [r"√2/2, √2/2, 0\)", r"sqrt\(2\)/2, sqrt\(2\)/2, 0\)", r"0\.70710678\s*,?\s+0\.70710678\s*,?\s+0"],
    "3.2": [r"q_s for 15", r"q_i for 5"],
    "3.3": [r"third-turns? .{0,40}tie four ways", r"tie four ways.{0,40}third-turn",
            r"\b(8|eight) third-turns", r"10: \(1, 1, 1, 1\)"],
    "3.4": [r"\bnone (of the 24 )?fails", r"no case fails", r"never fails", r"with the pivot, no\b",
            r"all 24 give R\(q\) = M"],
    "3.5": [r"\b(9|nine) half-turns", r"(every|each|all) half-turns?", r"the half-turns",
            r"7, 8, 9, 18", r"7[–-]9", r"18[–-]23", r"(fails?|breaks? down) (on|at) (a |the )?(half-turn|180)",
            r"cos\s*90°\s*=\s*0", r"breaks? down at 180", r"q_s = 0 at"],
    "4.1": [r"\b(7|seven) of the 24", r"each of the seven", r"2, 4, 6, 11", r"disagree in sign on",
            r"negative quarter-turns"],
    "6.1": [r"3, 4, 11, 12", r"\b(8|eight) of (the )?24\b", r"these (8|eight) have",
            r"onto (\$\\pm |±)Z"],
    "6.2": [r"ω\s*[−-]\s*κ\s*=\s*60", r"κ\s*\+\s*60", r"\(60(\.0*)?, -90", r"sin\(kappa - omega\)"],
    "7.1": [r"\b19,\s*21,?\s*(and\s*)?23\b", r"\+x\s*[-−]\s*y,\s*\+x\s*[-−]\s*z,?\s*(and\s*)?\+y\s*[-−]\s*z",
            r"fails on 3\b", r"mixed signs", r"opposite signs", r"mirrored axis",
            r"prediction = table"],
}


def test_every_exercise_has_giveaways():
    assert set(GIVEAWAYS) == {e.id for e in EXERCISES}


def giveaways_in(text):
    """(exercise id, the phrase found) for every giveaway in ``text``."""
    return [(i, m.group(0)) for i, patterns in GIVEAWAYS.items() for p in patterns
            for m in [re.search(p, text, re.IGNORECASE)] if m]


def notebook_texts(nb):
    """(where, text) for every cell's source and every text output of a notebook."""
    for n, cell in enumerate(nb.cells):
        yield f"cell {n} source", cell.source
        for output in cell.get("outputs", []):
            text = output.get("text", "") + "".join(
                v if isinstance(v, str) else "".join(v) for k, v in output.get("data", {}).items()
                if k.startswith("text/") or k == "application/json")
            yield f"cell {n} output", text


def docstrings(path):
    """Every docstring of a Python file: what help() shows a student."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node)
            if doc:
                yield getattr(node, "name", "module"), doc


def test_the_giveaways_would_be_found_in_the_instructor_edition():
    """The phrases are real: each exercise's giveaways match its instructor notebook, where the
    solutions are (so a test that finds nothing in the student edition means something)."""
    found = {i for path in HANDED_OUT for _, text in notebook_texts(nbtools.read_notebook(path))
             for i, _ in giveaways_in(text)}
    assert found == set(GIVEAWAYS)


def test_the_student_edition_states_no_answer(student):
    """Notebooks, README and every docstring of the quatlib it ships: no giveaway."""
    leaks = []
    for path in sorted(student.rglob("*")):
        if path.suffix == ".ipynb":
            texts = notebook_texts(nbformat.read(path, as_version=4))
        elif path.suffix == ".py":
            texts = docstrings(path)
        elif path.suffix == ".md":
            texts = [("text", path.read_text(encoding="utf-8"))]
        else:
            continue
        leaks += [(path.relative_to(student), where, found) for where, text in texts
                  for found in giveaways_in(text)]
    assert leaks == []


def test_the_student_edition_run_top_to_bottom_states_no_answer(blank_run):
    """Every handed-out notebook, executed as a student would (test_grade.py runs them): no
    error, nothing on stderr, every self-check 'not attempted yet', and no giveaway in any output."""
    executed = blank_run
    assert sorted(p.name for p in executed.glob("*.ipynb")) == [p.name for p in HANDED_OUT]
    for path in sorted(executed.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        checks = [c for c in nb.cells if c.cell_type == "code" and "checks.check(" in c.source]
        assert len(checks) == len(exercises_of(path.name))
        for cell in checks:
            [output] = cell.outputs
            assert output.data["text/plain"].startswith("not attempted yet: ")
        for cell in nb.cells:
            for output in cell.get("outputs", []):
                assert output.output_type != "error"
                assert output.get("name") != "stderr", output.text
        leaks = [(where, found) for where, text in notebook_texts(nb) for found in giveaways_in(text)]
        assert leaks == [], path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_instructor_edition_not_attempted_then_correct(path):
    """Stored outputs: each exercise's check cell says 'not attempted yet', the last cell of its
    solution 'correct: '; the solution cells come right after the check cell."""
    cells = nbtools.read_notebook(path).cells
    for e in exercises_of(path.name):
        call = f'checks.check("{e.id}", {", ".join(e.answers)})'
        [check] = [n for n, c in enumerate(cells) if c.source.strip() == call]
        assert cells[check].outputs[-1].data["text/plain"].startswith("not attempted yet: ")
        assert cells[check - 1].source.startswith(tuple(f"{a} = None" for a in e.answers))
        end = check + 1
        while end < len(cells) and "solution" in tags(cells[end]):
            end += 1
        solved = [c for c in cells[check + 1:end] if c.cell_type == "code" and call in c.source]
        assert solved, f"exercise {e.id}: no solution cell right after its check"
        assert solved[-1].outputs[-1].data["text/plain"].startswith("correct: ")


def test_every_exercise_heading_is_registered():
    headings = {m.group(1): path.name for path in NOTEBOOKS for c in nbtools.read_notebook(path).cells
                if c.cell_type == "markdown" for m in re.finditer(r"^### Exercise (\d+\.\d+)", c.source, re.M)}
    assert headings == {e.id: e.notebook for e in EXERCISES}


def tags(cell):
    return cell.metadata.get("tags", [])


@pytest.mark.parametrize("path", HANDED_OUT, ids=[p.name for p in HANDED_OUT])
def test_solutions_removed_everything_else_kept(student, path):
    """Same cells in the same order, ids and metadata, minus the solutions and the speaker
    notes; no outputs."""
    instructor = nbtools.read_notebook(path)
    nb = nbtools.read_notebook(student / "notebooks" / path.name)
    kept = [c for c in instructor.cells if "solution" not in tags(c)
            and not (c.cell_type == "markdown" and "notes" in tags(c))]
    assert [(c.id, c.cell_type, c.source, c.metadata) for c in nb.cells] == \
        [(c.id, c.cell_type, c.source, c.metadata) for c in kept]
    assert nb.metadata == {k: v for k, v in instructor.metadata.items() if k != "widgets"}
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


def test_speaker_notes_are_dropped():
    """A notes cell is dropped, in a solution or not; a code cell tagged notes is no notes
    cell and stays; every other cell stays, in order."""
    from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

    nb = new_notebook(cells=[
        new_markdown_cell("# Title"),
        new_markdown_cell("Say: start with the picture.", metadata={"tags": ["notes"]}),
        new_code_cell("answer = None"),
        new_markdown_cell("Say: the answer is 7.", metadata={"tags": ["notes", "solution"]}),
        new_code_cell("x = 1", metadata={"tags": ["notes"]}),
        new_markdown_cell("The end.")])
    edition = student_edition.student_edition(nb)
    assert [c.source for c in edition.cells] == ["# Title", "answer = None", "x = 1", "The end."]
    assert len(nb.cells) == 6                      # the instructor's notebook is left alone


def test_the_folder_stands_on_its_own(student):
    """The notebooks with exercises, a student README, and what they need to run; no demo."""
    assert sorted(p.name for p in (student / "notebooks").iterdir()) == [p.name for p in HANDED_OUT]
    assert (student / "quatlib" / "__init__.py").is_file()
    assert (student / "environment.txt").read_text(encoding="utf-8") == \
        (ROOT / "environment.txt").read_text(encoding="utf-8")
    readme = (student / "README.md").read_text(encoding="utf-8")
    assert "checks.check(" in readme and "not attempted yet" in readme and "jupyter lab" in readme
    assert not list(student.rglob("__pycache__"))


# --- never touching the instructor's notebooks ------------------------------------------

def snapshot():
    return {p: p.read_bytes() for p in (ROOT / "notebooks").iterdir() if p.is_file()}


@pytest.mark.parametrize("outdir", ["notebooks", ".", "notebooks/../notebooks/", "notebooks/sub",
                                    "quatlib", "link"])
def test_refuses_the_instructor_folders(outdir, tmp_path, monkeypatch, capsys):
    """notebooks/, the folder above it, the same reached another way, a folder inside it, a
    symlink to it: refused with one line and exit status 2, nothing written."""
    monkeypatch.chdir(ROOT)
    before = snapshot()
    if outdir == "link":
        outdir = tmp_path / "link"
        outdir.symlink_to(ROOT / "notebooks", target_is_directory=True)
    with pytest.raises(SystemExit) as exit:
        nbtools.run(student_edition.main, [str(outdir)])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: refusing to write the student edition") and err.count("\n") == 1
    assert snapshot() == before
    assert not (ROOT / "notebooks" / "sub").exists()


def test_a_bad_notebook_stops_everything_before_anything_is_written(tmp_path, monkeypatch, capsys):
    source = tmp_path / "notebooks"
    source.mkdir()
    for path in HANDED_OUT:
        (source / path.name).write_bytes(path.read_bytes())
    (source / "05_broken.ipynb").write_text("{not json", encoding="utf-8")
    monkeypatch.setattr(student_edition, "NOTEBOOKS", source)
    with pytest.raises(SystemExit) as exit:
        nbtools.run(student_edition.main, [str(tmp_path / "out")])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "05_broken.ipynb: not a valid notebook" in err
    assert err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_a_notebook_that_cannot_be_written_leaves_the_old_file(tmp_path):
    """A lone surrogate cannot be encoded as UTF-8: the write fails, the old file stays whole."""
    target = tmp_path / "nb.ipynb"
    target.write_text("old", encoding="utf-8")
    nb = nbtools.read_notebook(HANDED_OUT[0])
    nb.cells[0].source = "\ud800"
    with pytest.raises(UnicodeEncodeError):
        nbtools.write_notebook(target, nb)
    assert target.read_text(encoding="utf-8") == "old"
    assert os.listdir(tmp_path) == ["nb.ipynb"]


def test_reading_refuses_a_notebook_that_cannot_be_written(tmp_path):
    path = tmp_path / "bad.ipynb"
    nb = json.loads(HANDED_OUT[0].read_text(encoding="utf-8"))
    nb["cells"][0]["source"] = "\ud800"                  # json.dumps writes it as \ud800
    path.write_text(json.dumps(nb), encoding="utf-8")
    with pytest.raises(nbtools.UsageError, match="bad.ipynb: not a valid notebook"):
        nbtools.read_notebook(path)


@pytest.mark.parametrize("args, code, text", [
    (["--help"], 0, "refuses an OUTDIR"), (["a", "b"], 2, "unrecognized arguments: b"),
])
def test_help_and_bad_arguments(args, code, text, capsys):
    with pytest.raises(SystemExit) as exit:
        nbtools.run(student_edition.main, args)
    assert exit.value.code == code
    out, err = capsys.readouterr()
    assert text in (out if code == 0 else err)
    assert code == 0 or err.count("\n") == 1
