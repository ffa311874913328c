"""Every figure stored in a committed notebook carries its alt text: one sentence saying what it
shows, in the output's metadata ({"image/png": {"alt": ...}}, as ``plots.show`` stores it), which
the HTML handouts turn into the image's alt attribute."""

from pathlib import Path

import nbformat
import pytest
from course import plots

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))

def figures(nb):
    """(cell number, output metadata) of every image/png output of ``nb``."""
    for n, cell in enumerate(nb.cells):
        for output in cell.get("outputs", []):
            if "image/png" in output.get("data", {}):
                yield n, output.get("metadata", {})


def missing_alt(nb):
    """(cell number, alt) of every stored figure whose alt is not one sentence on one line."""
    bad = []
    for n, metadata in figures(nb):
        alt = metadata.get("image/png", {}).get("alt")
        if not (isinstance(alt, str) and alt.strip() and "\n" not in alt
                and alt.rstrip().endswith(".") and ". " not in alt):
            bad.append((n, alt))
    return bad


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_figure_has_one_sentence_of_alt_text(path):
    nb = nbformat.read(path, as_version=4)
    found = list(figures(nb))
    bad = missing_alt(nb)
    assert bad == [], f"{path.name}: figures without one sentence of alt text (cell, alt): {bad}"
    figure_cells = [n for n, cell in enumerate(nb.cells)
                    if cell.cell_type == "code" and "plt.subplots(" in cell.source]
    assert figure_cells == sorted({n for n, _ in found}), \
        f"{path.name}: a cell that draws a figure stores no image (run it), or vice versa"


def test_the_check_finds_a_figure_without_alt():
    """The test above can fail: a stored figure with no alt, or two sentences, is found; one
    sentence passes."""
    from nbformat.v4 import new_code_cell, new_notebook, new_output

    cell = new_code_cell("fig, ax = plt.subplots()\nplt.show()")
    cell.outputs = [new_output("display_data", data={"image/png": "iVBOR", "text/plain": "<Figure>"}),
                    new_output("display_data", data={"image/png": "iVBOR"},
                               metadata={"image/png": {"alt": "One thing. And another."}}),
                    new_output("display_data", data={"image/png": "iVBOR"},
                               metadata={"image/png": {"alt": "The 24 matrices, as axes."}})]
    nb = new_notebook(cells=[cell])
    assert missing_alt(nb) == [(0, None), (0, "One thing. And another.")]
