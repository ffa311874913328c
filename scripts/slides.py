"""Give every cell of the course notebooks its RISE slide type, by one rule.

Run it on every notebook after changing one (it changes only cell metadata, never a
cell's source or outputs), and the test suite checks that it was run:

    .venv/bin/python scripts/slides.py notebooks/*.ipynb

The rule, in order:
- a markdown cell tagged ``notes`` is speaker notes (RISE's ``notes``: on the speaker view only);
- a markdown cell starting with ``# `` or ``## `` (a title or a section) starts a slide;
- a markdown cell starting with ``### `` (an exercise, a step), or any other markdown
  cell that follows a shown code cell (the next idea), starts a subslide;
- a code cell of imports only (every notebook's second cell) is skipped, not shown;
- every other cell continues the slide it is on (``-``).

The notebook's ``rise`` metadata turns on scrolling, for slides taller than the screen; its
other RISE settings are kept. Every notebook is read and validated before any is written,
and each is written atomically.
"""


from nbtools import Parser, read_notebook, run, write_notebook

RISE = {"scroll": True}
"""The notebook-level RISE settings this sets (they override JupyterLab's RISE settings)."""


def slide_type(cell, previous=None):
    """The slide type of ``cell``, which follows the cell ``previous``, under the rule above.

    Examples
    --------
    >>> from nbformat.v4 import new_code_cell, new_markdown_cell
    >>> slide_type(new_markdown_cell("## Example ①\\n\\nThe homework's first example:"))
    'slide'
    >>> slide_type(new_markdown_cell("Say: ...", metadata={"tags": ["notes"]}))
    'notes'
    >>> slide_type(new_markdown_cell("### Exercise 2.1"))
    'subslide'
    >>> slide_type(new_markdown_cell("All four terms are 1."), previous=new_code_cell("terms"))
    'subslide'
    >>> slide_type(new_code_cell("import numpy as np\\n\\nimport quatlib as ql"))
    'skip'
    >>> slide_type(new_code_cell("ql.from_matrix(M1)"))
    '-'
    """
    source = cell.source.lstrip()
    if cell.cell_type == "markdown":
        if "notes" in cell.metadata.get("tags", []):
            return "notes"
        if source.startswith(("# ", "## ")):
            return "slide"
        shown_code = previous is not None and previous.cell_type == "code" and not _imports(previous)
        if source.startswith("### ") or shown_code:
            return "subslide"
    return "skip" if _imports(cell) else "-"


def _imports(cell):
    """Whether ``cell`` is a code cell of import statements only."""
    lines = [line for line in cell.source.splitlines() if line.strip()]
    return cell.cell_type == "code" and bool(lines) and all(
        line.startswith(("import ", "from ")) for line in lines)


def apply(nb):
    """Set the slide type of every cell of ``nb`` and the `RISE` settings, in place."""
    for previous, cell in zip([None, *nb.cells], nb.cells):
        cell.metadata.setdefault("slideshow", {})["slide_type"] = slide_type(cell, previous)
    nb.metadata.setdefault("rise", {}).update(RISE)
    return nb


def main(argv=None):
    parser = Parser(description=__doc__)
    parser.add_argument("notebooks", nargs="+", metavar="NOTEBOOK.ipynb",
                        help="the notebooks to give slide types (changed in place)")
    paths = parser.parse_args(argv).notebooks
    notebooks = [(path, read_notebook(path)) for path in paths]       # all, before writing any
    for path, nb in notebooks:
        write_notebook(path, apply(nb))


if __name__ == "__main__":
    run(main)
