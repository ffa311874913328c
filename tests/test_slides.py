"""Every notebook carries the slide metadata of scripts/slides.py's rule (run it after a change)."""

from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

import slides

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_slides_follow_the_rule(path):
    """If this fails: .venv/bin/python scripts/slides.py notebooks/*.ipynb"""
    nb = nbformat.read(path, as_version=4)
    stored = [cell.metadata.get("slideshow") for cell in nb.cells]
    assert stored == [{"slide_type": slides.slide_type(cell, previous)}
                      for previous, cell in zip([None, *nb.cells], nb.cells)]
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
    assert [c.metadata.slideshow.slide_type for c in nb.cells] == [
        "slide", "skip", "-", "-", "subslide", "subslide"]
    assert nbformat.writes(slides.apply(nb)) == once
