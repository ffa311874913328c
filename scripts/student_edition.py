"""Build the student edition of the course notebooks: solutions removed, outputs cleared.

    python scripts/student_edition.py [OUTDIR]        (default: student/, next to notebooks/)

Every notebook in notebooks/ is written to OUTDIR under the same name, without its cells
tagged "solution", and with the outputs and execution counts of the others cleared.
Everything else (markdown, the exercise and self-check cells, metadata, cell ids) is kept.
"""

import argparse
import copy
from pathlib import Path

import nbformat

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = ROOT / "notebooks"
SOLUTION = "solution"


def is_solution(cell):
    return SOLUTION in cell.metadata.get("tags", [])


def student_edition(nb):
    """The student edition of notebook ``nb`` (an nbformat v4 notebook), as a new notebook."""
    nb = copy.deepcopy(nb)
    nb.cells = [cell for cell in nb.cells if not is_solution(cell)]
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    nbformat.validate(nb)
    return nb


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", nargs="?", type=Path, default=ROOT / "student",
                        help="folder to write the student notebooks to (default: %(default)s)")
    outdir = parser.parse_args(argv).outdir
    outdir.mkdir(parents=True, exist_ok=True)
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        removed = sum(map(is_solution, nb.cells))
        nbformat.write(student_edition(nb), outdir / path.name)
        print(f"{outdir / path.name} (solution cells removed: {removed})")


if __name__ == "__main__":
    main()
