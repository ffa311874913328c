"""Give every cell of the course notebooks its RISE slide type, by one rule.

Run it on every notebook after changing one (it changes only cell metadata, never a
cell's source or outputs), and the test suite checks that it was run:

    .venv/bin/python -m course.slides notebooks/*.ipynb

To present, copy the notebooks elsewhere first (running a deck and opening its slideshow save
the notebook): ``python -m course.slides --present FOLDER``.

The rule, in order:

- a markdown cell tagged ``notes`` is a speaker-notes cell (``notes``): RISE shows it only in
  its speaker view, the student edition drops it, the instructor handout shows it as notes;
  for the rest of the rule it is not there (the cell after it follows the cell before it);
- a markdown cell starting with ``# `` or ``## `` (a title or a section) starts a slide;
- a markdown cell starting with ``### `` (an exercise, a step), or any other markdown
  cell that follows a shown code cell (the next idea), starts a subslide;
- a code cell that draws a figure (it calls ``plots.show``) and follows a shown code cell starts
  a subslide, so that a figure never shares a slide with another cell's output;
- a code cell of imports only (every notebook's second cell) is skipped, not shown;
- every other cell continues the slide it is on (``-``).

Cells are split, and ``notebooks/rise.css`` caps a figure's height, so that every slide fits
a 1280×720 projector (the browser test checks each one). The notebook's ``rise`` metadata
turns on scrolling, as a fallback for a slide taller than the screen, and sets reveal.js's
``white`` theme, which needs no web fonts; its other RISE settings are kept. Every notebook is read and validated before any is written,
and each is written atomically.
"""


import sys
from pathlib import Path

from .notebooks import (NOTEBOOKS, Parser, UsageError, is_notes, read_notebook, refuse_overlap,
                        run, write_atomic, write_notebook)

RISE = {"scroll": True, "theme": "white"}
"""The notebook-level RISE settings this sets (they override JupyterLab's RISE settings)."""


def slide_type(cell, previous=None):
    """The slide type of ``cell``, which follows the cell ``previous``, under the rule above.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_markdown_cell
    >>> slide_type(new_markdown_cell("## Example ①\\n\\nThe homework's first example:"))
    'slide'
    >>> slide_type(new_markdown_cell("### Exercise 2.1"))
    'subslide'
    >>> slide_type(new_markdown_cell("All four terms are 1."), previous=new_code_cell("terms"))
    'subslide'

    The import cell is skipped; other code stays on its slide:

    >>> slide_type(new_code_cell("import numpy as np\\n\\nimport quatlib as ql"))
    'skip'
    >>> slide_type(new_code_cell("ql.from_matrix(M1)"))
    '-'

    A figure after a code cell starts a subslide; a cell tagged ``notes`` is a speaker note:

    >>> slide_type(new_code_cell('plots.show(fig, "The 24.")'), previous=new_code_cell("print(t)"))
    'subslide'
    >>> slide_type(new_markdown_cell("Say: ...", metadata={"tags": ["notes"]}))
    'notes'
    """
    source = cell.source.lstrip()
    if is_notes(cell):
        return "notes"
    if cell.cell_type == "markdown":
        if source.startswith(("# ", "## ")):
            return "slide"
        shown_code = _shown_code(previous)
        if source.startswith("### ") or shown_code:
            return "subslide"
    elif _draws(cell) and _shown_code(previous):
        return "subslide"
    return "skip" if _imports(cell) else "-"


def slide_types(cells):
    """The slide type of each of ``cells``, in order: each cell follows the last cell before it
    that is not a notes cell."""
    types, previous = [], None
    for cell in cells:
        types.append(slide_type(cell, previous))
        if not is_notes(cell):
            previous = cell
    return types


def _shown_code(cell):
    """Whether ``cell`` is a code cell that the slides show (not the skipped imports)."""
    return cell is not None and cell.cell_type == "code" and not _imports(cell)


def _draws(cell):
    """Whether code cell ``cell`` draws a figure: it ends in ``plots.show(fig, alt)``."""
    return "plots.show(" in cell.source


def _imports(cell):
    """Whether ``cell`` is a code cell of import statements only."""
    lines = [line for line in cell.source.splitlines() if line.strip()]
    return cell.cell_type == "code" and bool(lines) and all(
        line.startswith(("import ", "from ")) for line in lines)


def apply(nb):
    """Set the slide type of every cell of ``nb`` and the `RISE` settings, in place."""
    for cell, kind in zip(nb.cells, slide_types(nb.cells)):
        cell.metadata.setdefault("slideshow", {})["slide_type"] = kind
    nb.metadata.setdefault("rise", {}).update(RISE)
    return nb


PRESENTED = ("*.ipynb", "*.css", "my_24.json")
"""What a copy to present from holds: the notebooks, their style sheets, notebook 02's 24."""


def present(folder):
    """Copy the instructor's notebooks, style sheets and ``my_24.json`` to ``folder``, to
    present from: running a deck and opening its slideshow save the notebook, which would
    leave the committed ones changed. Returns the files written."""
    folder = Path(folder)
    refuse_overlap(folder, "a copy to present from")
    files = sorted({path for pattern in PRESENTED for path in NOTEBOOKS.glob(pattern)})
    for path in files:
        if path.suffix == ".ipynb":
            read_notebook(path)                           # every one valid before writing any
    folder.mkdir(parents=True, exist_ok=True)
    for path in files:
        write_atomic(folder / path.name, path.read_bytes())
    return [folder / path.name for path in files]


def main(argv=None):
    parser = Parser(description=__doc__)
    parser.add_argument("notebooks", nargs="*", metavar="NOTEBOOK.ipynb",
                        help="the notebooks to give slide types (changed in place)")
    parser.add_argument("--present", metavar="FOLDER", type=Path,
                        help="instead, copy the notebooks to FOLDER to present from")
    args = parser.parse_args(argv)
    if args.present is not None:
        if args.notebooks:
            raise UsageError("--present copies every notebook: give no notebook with it")
        present(args.present)
        print(f"present from {args.present}: {sys.executable} -m jupyter lab {args.present}")
        return
    if not args.notebooks:
        raise UsageError("expected the notebooks to give slide types, or --present FOLDER")
    notebooks = [(path, read_notebook(path)) for path in args.notebooks]   # all, then write
    for path, nb in notebooks:
        write_notebook(path, apply(nb))


if __name__ == "__main__":
    run(main)
