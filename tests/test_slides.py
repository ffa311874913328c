"""Every notebook carries the slide metadata of course/slides.py's rule (run it after a change)."""

from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from course import slides

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))

@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_slides_follow_the_rule(path):
    """If this fails: .venv/bin/python -m course.slides notebooks/*.ipynb"""
    nb = nbformat.read(path, as_version=4)
    stored = [cell.metadata.get("slideshow") for cell in nb.cells]
    assert stored == [{"slide_type": kind} for kind in slides.slide_types(nb.cells)]
    assert nb.metadata.get("rise") == slides.RISE
    assert stored[0] == {"slide_type": "slide"}          # a deck opens with its title


def test_apply_changes_metadata_only_and_is_idempotent():
    cells = [new_markdown_cell("# Title"), new_code_cell("import quatlib as ql"),
             new_markdown_cell("What to look at:"), new_code_cell("ql.cube_names()"),
             new_markdown_cell("Now this:"), new_markdown_cell("### Exercise 1")]
    cells[3].outputs = [nbformat.v4.new_output("stream", text="...")]
    nb = new_notebook(cells=cells)
    before = [(c.cell_type, c.source, c.get("outputs")) for c in nb.cells]
    once = nbformat.writes(slides.apply(nb))
    assert [(c.cell_type, c.source, c.get("outputs")) for c in nb.cells] == before
    assert [c.metadata["slideshow"]["slide_type"] for c in nb.cells] == [
        "slide", "skip", "-", "-", "subslide", "subslide"]
    assert nbformat.writes(slides.apply(nb)) == once


def test_apply_keeps_other_rise_settings_and_slideshow_keys():
    nb = new_notebook(cells=[new_markdown_cell("# Title")])
    nb.metadata["rise"] = {"theme": "serif", "scroll": False}
    nb.cells[0].metadata["slideshow"] = {"slide_type": "-", "note": "kept"}
    slides.apply(nb)
    assert nb.metadata["rise"] == {"theme": "serif", **slides.RISE}
    assert nb.cells[0].metadata["slideshow"] == {"slide_type": "slide", "note": "kept"}


def test_command_line(tmp_path, capsys):
    """--help answers; no argument or a bad notebook is one line, exit 2, and nothing is
    written, not even the good notebooks given before the bad one."""
    from course.notebooks import run

    with pytest.raises(SystemExit) as exit:
        run(slides.main, ["--help"])
    assert exit.value.code == 0 and "slide type" in capsys.readouterr().out
    good, bad = tmp_path / "good.ipynb", tmp_path / "bad.ipynb"
    nbformat.write(new_notebook(cells=[new_markdown_cell("# Title")]), good)
    bad.write_text("{", encoding="utf-8")
    before = good.read_bytes()
    for args in ([], [good, bad], [tmp_path / "missing.ipynb"]):
        with pytest.raises(SystemExit) as exit:
            run(slides.main, [str(a) for a in args])
        err = capsys.readouterr().err
        assert exit.value.code == 2 and err.count("\n") == 1 and err.startswith("error: "), err
    assert good.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ipynb", "good.ipynb"]


def test_notes_cells_are_notes_and_invisible_to_the_rule():
    """A markdown cell tagged notes is a notes cell, even with a heading; the cell after it is
    typed as if it followed the cell before the notes."""
    notes = {"tags": ["notes"]}
    cells = [new_markdown_cell("# Title"), new_code_cell("ql.cube_names()"),
             new_markdown_cell("Say: the names come from the axis and angle.", metadata=notes),
             new_markdown_cell("Now this:"), new_markdown_cell("## Not a slide", metadata=notes),
             new_code_cell("x = 1", metadata=notes)]
    assert slides.slide_types(cells) == ["slide", "-", "notes", "subslide", "notes", "-"]


def test_a_copy_to_present_from_leaves_the_notebooks_alone(tmp_path):
    """--present copies the notebooks, their style sheets and my_24.json, and touches nothing
    in notebooks/; it refuses a folder inside the instructor's."""
    import subprocess
    import sys

    from course.notebooks import NOTEBOOKS

    before = {p.name: p.read_bytes() for p in NOTEBOOKS.iterdir() if p.is_file()}
    done = subprocess.run([sys.executable, "-m", "course.slides", "--present",
                           str(tmp_path / "lectures")], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    copied = {p.name: p.read_bytes() for p in (tmp_path / "lectures").iterdir()}
    assert copied == {n: b for n, b in before.items()
                      if n.endswith((".ipynb", ".css")) or n == "my_24.json"}
    assert {p.name: p.read_bytes() for p in NOTEBOOKS.iterdir() if p.is_file()} == before
    refused = subprocess.run([sys.executable, "-m", "course.slides", "--present",
                              str(NOTEBOOKS / "copy")], capture_output=True, text=True)
    assert refused.returncode == 2 and "refusing to write a copy to present from" in refused.stderr
