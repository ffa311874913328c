"""The build of the handouts and its command line (`course.handouts`' docstring)."""

import os
import tempfile
from pathlib import Path

from .. import edition
from ..notebooks import NOTEBOOKS, Parser, UsageError, read_notebook, refuse_overlap, write_atomic
from . import pages
from .browser import Browser, page_count
from .printed import answer_key_page, cube_facts, homework_page, notebook_title, reference_card_page


SIZES = {"": "A4", "-letter": "Letter"}
"""The PDF paper sizes, by the suffix of the file name."""


PDFS = ("homework", "answer-key", "reference-card")


ONE_PAGE = ("reference-card",)
"""PDFs that must fit on one page, in every size: the build fails otherwise."""

FOLDERS = {"homework": "post", "student": "post", "reference-card": "after-due",
           "answer-key": "instructor", "instructor": "instructor"}
"""Where each handout goes, by who may see it: ``post/`` when HW1 is set (the homework, the
student pages), ``after-due/`` once it is due (the reference card, which states the answers),
``instructor/`` never posted (the answer key, the instructor's pages)."""



def build(out, due=None):
    """Write the handouts to ``out``; returns the files written, relative to ``out``.
    ``due`` is the homework's due date as it should read, or None for a line to fill in."""
    out = Path(out)
    refuse_overlap(out, "the handouts", "handouts/")
    instructor = {path.name: read_notebook(path) for path in sorted(NOTEBOOKS.glob("*.ipynb"))}
    with tempfile.TemporaryDirectory(prefix="handouts-") as tmp:
        tmp = Path(tmp)
        exporter = pages.exporter()
        written = []
        (tmp / "pages").mkdir()

        def notebook_pages(edition, notebooks):
            (out / FOLDERS[edition] / "html").mkdir(parents=True, exist_ok=True)
            for name, nb in notebooks.items():
                target = f"{FOLDERS[edition]}/html/{Path(name).stem}.html"
                title = f"{notebook_title(nb, name)} ({edition} edition)"
                text = pages.notebook_page(exporter, nb, title)
                write_atomic(out / target, browser.typeset(text, target))
                written.append(target)

        with Browser(tmp / "pages") as browser:
            notebook_pages("instructor", instructor)
            edition.build(tmp / "student")
            students = {name: read_notebook(tmp / "student" / "notebooks" / name)
                        for name in sorted(os.listdir(tmp / "student" / "notebooks"))}
            notebook_pages("student", students)
            readme = (tmp / "student" / "README.md").read_text(encoding="utf-8")
            facts = cube_facts()
            printed = {"homework": lambda: homework_page(students, readme, due),
                       "answer-key": lambda: answer_key_page(instructor, facts),
                       "reference-card": lambda: reference_card_page(facts)}
            for name, make in printed.items():
                target = f"{FOLDERS[name]}/html/{name}.html"
                (out / FOLDERS[name] / "html").mkdir(parents=True, exist_ok=True)
                write_atomic(out / target, browser.typeset(make(), target))
                written.append(target)
                for suffix, paper in SIZES.items():
                    pdf = f"{name}{suffix}.pdf"
                    staged = tmp / pdf
                    browser.pdf(staged, paper)
                    pages_printed = page_count(staged)
                    if name in ONE_PAGE and pages_printed != 1:
                        raise UsageError(f"{pdf} runs to {pages_printed} pages in {paper}; "
                                         "it must fit on one")
                    write_atomic(out / FOLDERS[name] / pdf, staged.read_bytes())
                    written.append(f"{FOLDERS[name]}/{pdf}")
    return written



def main(argv=None):
    from course import handouts

    parser = Parser(description=handouts.__doc__,
                    epilog="Notebooks are read from notebooks/ and never written.")
    parser.add_argument("out", nargs="?", type=Path, default=Path("handouts"),
                        help="folder to write the handouts to (default: %(default)s)")
    parser.add_argument("--due", metavar="TEXT",
                        help='the due date as the homework should state it ("Friday 14 March, '
                             '5 pm"); without it, a line to write it on')
    args = parser.parse_args(argv)
    out = args.out
    if args.due is not None and (not args.due.strip() or "\n" in args.due):
        raise UsageError(f"--due: expected a date on one line; got {args.due!r}")
    for name in build(out, args.due):
        print(out / name)
