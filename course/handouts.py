"""Build the handouts of HW1: pages to post and PDFs to print, all of which work offline.

    python -m course.handouts [OUT] [--due TEXT]     (default: handouts/, next to notebooks/)

OUT gets

- html/instructor/NN_name.html: every notebook as committed (solutions, outputs, figures,
  speaker notes), one standalone page each;
- html/student/NN_name.html: every notebook of the student edition (course.edition),
  as handed out: no solutions, no outputs, no speaker notes;
- homework.pdf: the assignment as a student gets it (its due date, --due, or a line for it;
  the four questions, the notation,
  Example ① worked, the exercises of each notebook, how to open the pack and hand it in);
  it states no answer;
- answer-key.pdf: the 24 matrices with their q, pivot and ties, which fail with "always q_s",
  which are gimbal-locked in ω-φ-κ, and the answer to every exercise, computed by quatlib;
- reference-card.pdf: one page, the method (E-39, E-42, E-43, the pivots, the tie rule, the
  conventions) and the 24 with their q: hand it out after HW1 is due;
- each PDF in A4 (NAME.pdf) and US Letter (NAME-letter.pdf), and the page it is printed
  from, html/NAME.html.

The math is typeset at build time, by the MathJax 2.7 that jupyter-server-mathjax ships
(HTML-CSS output, its STIX-Web fonts), in the system chromium (Playwright); the pages keep the
result, with the fonts it uses embedded, and no script, so they load nothing: no MathJax,
require.js or widget manager from a CDN, no file beside them. Figures are
embedded, each with its alt text (the output metadata that plots.show stores); a widget (the
live demo's controls) cannot run in a static page and shows a note instead. Every request
the browser makes while building is checked: anything but a local file fails the build.

The markup is in files next to this module, in course/templates/ (`TEMPLATES`): the
notebook pages' nbconvert template and style, the printed pages as Jinja templates with
their style sheets, and what the browser is given (MathJax's configuration, the script that
takes the typeset page). This module computes what fills them, from quatlib: E-42 and E-43
by `quatlib.explanation.formula`, Example ① and matrix 18 by `ql.explain`, each exercise's
answer by its declaration (`course.exercises`).

It refuses an OUT that is, contains or lies inside notebooks/ or quatlib/, reads and validates
every notebook before it writes anything, never writes to notebooks/, and writes each file
atomically. It needs `chromium` on PATH (Debian: apt-get install chromium).
"""

import base64
import copy
import os
import re
import shutil
import tempfile
from functools import cache
from pathlib import Path

import nbformat
import numpy as np
import sympy as sp

import quatlib as ql
from quatlib.explanation import formula
from quatlib.relations import COMPONENTS

from . import edition
from . import exercises
from .exercises import exercises_of
from .keys import degrees, number, quaternion
from .notebooks import NOTEBOOKS, Parser, UsageError, read_notebook, refuse_overlap, run, write_atomic

SIZES = {"": "A4", "-letter": "Letter"}
"""The PDF paper sizes, by the suffix of the file name."""

PDFS = ("homework", "answer-key", "reference-card")

ONE_PAGE = ("reference-card",)
"""PDFs that must fit on one page, in every size: the build fails otherwise."""

WIDGET_NOTE = ("<div class=\"widget-note\" role=\"note\"><strong>Interactive controls.</strong> "
               "In JupyterLab this output is a set of live controls (ipywidgets). A static page "
               "cannot run them: open the notebook in JupyterLab and run it to use them.</div>")

LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run"]

TEMPLATES = Path(__file__).parent / "templates"
"""The handouts' templates, style sheets and scripts, filled and used by this module:
handout.html.j2 (a notebook's page, nbconvert's lab template without its scripts) with
notebook.css; page.html.j2 with print.css, and the printed pages that extend it
(homework.html.j2, answer-key.html.j2, reference-card.html.j2 with card.css);
mathjax-config.html and finish.js for the browser."""


def template_text(name):
    """A file of `TEMPLATES`, as text."""
    return (TEMPLATES / name).read_text(encoding="utf-8")


# --- notebooks to standalone pages ------------------------------------------------------

def _exporter():
    """nbconvert's HTML exporter with handout.html.j2: the lab template without its scripts
    (require.js, the widget manager, MathJax and mermaid, all from CDNs), each figure with the
    alt text of its output metadata (the lab template ignores it), speaker notes set apart."""
    from jinja2 import FileSystemLoader
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", embed_images=True,
                            extra_loaders=[FileSystemLoader(TEMPLATES)])
    exporter.template_file = "handout.html.j2"
    return exporter


def static_notebook(nb):
    """A copy of ``nb`` for a static page: widget outputs become a note, widget state goes."""
    nb = copy.deepcopy(nb)
    nb.metadata.pop("widgets", None)
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            if "application/vnd.jupyter.widget-view+json" in output.get("data", {}):
                output.data = nbformat.from_dict({"text/html": WIDGET_NOTE})
                output.metadata = nbformat.from_dict({})
    return nb


def notebook_page(exporter, nb, title):
    """The page of one notebook, its math still TeX (typeset later in the browser)."""
    nb = static_notebook(nb)
    nb.metadata["title"] = title
    body, _ = exporter.from_notebook_node(nb)
    return body


# --- the printed handouts ---------------------------------------------------------------

@cache
def _pages():
    """The Jinja environment of the printed pages: `TEMPLATES`, HTML autoescaped, and the
    filters the templates write with (markdown, and number, quaternion and degrees as the
    answer keys write them)."""
    from jinja2 import Environment, FileSystemLoader, StrictUndefined
    from markupsafe import Markup

    env = Environment(loader=FileSystemLoader(TEMPLATES), autoescape=True,
                      undefined=StrictUndefined, keep_trailing_newline=True)
    env.filters.update(markdown=lambda text: Markup(markdown(text)), number=number,
                       quaternion=quaternion, degrees=degrees)
    return env


def render(template, **facts):
    """A printed page: ``template`` of `TEMPLATES` filled with ``facts``; its math still TeX."""
    return _pages().get_template(template).render(**facts)


def page(title, body):
    """A printed page of ``body`` (HTML) under print.css: what the printed handouts extend."""
    from markupsafe import Markup
    return render("page.html.j2", title=title, body=Markup(body))


def markdown(text):
    """Markdown (a notebook cell's, or the student README) to HTML, math kept for MathJax."""
    from nbconvert.filters.markdown_mistune import markdown2html_mistune
    return markdown2html_mistune(text)


def e39_tex():
    """R(q), E-39, from quatlib's one definition, in TeX: each diagonal entry as the sum of
    ±q_c², the others as written there, 2(q_i q_j − q_s q_k)."""
    from quatlib.relations import rotation_entries
    q = sp.symbols("q_s q_i q_j q_k")
    R = rotation_entries(*q)
    with sp.evaluate(False):
        written = rotation_entries(*q)
    rows = []
    for r in range(3):
        entries = []
        for c in range(3):
            if r == c:
                poly = sp.Poly(R[r][c], *q)
                signs = [poly.coeff_monomial(x**2) for x in q]
                entries.append("".join(("-" if s < 0 else ("" if n == 0 else "+")) + f" {c_}^2 "
                                       for n, (s, c_) in enumerate(zip(signs, COMPONENTS))))
            else:
                entries.append(sp.latex(written[r][c], order="none"))
        rows.append(" & ".join(entries))
    return r"R(q) = \begin{bmatrix} " + r" \\ ".join(rows) + r" \end{bmatrix}"


E43_ORDER = ((0, 1), (0, 2), (0, 3), (1, 2), (2, 3), (1, 3))
"""The six relations of E-43 in the textbook's order (differences, then sums)."""


def aligned(pairs):
    """The E-42/E-43 relations ``K[p][r]`` for ``(p, r)`` in ``pairs``, aligned at "=", in TeX."""
    return r"\begin{aligned} " + r" \\ ".join(
        formula(p, r).replace(" = ", " &= ", 1) for p, r in pairs) + r" \end{aligned}"


def e42_tex():
    return aligned((p, p) for p in range(4))


def e43_tex():
    return aligned(E43_ORDER)


def pivot_relations():
    """For each pivot, the three E-43 relations that contain it: ``[(q_s, [TeX, ...]), ...]``."""
    return [(c, [formula(min(p, r), max(p, r)) for r in range(4) if r != p])
            for p, c in enumerate(COMPONENTS)]


def student_readme(readme):
    """The student edition's README (markdown), without its title, headings one level down."""
    lines = readme.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return "\n".join("##" + line if line.startswith("## ") else line for line in lines)


def exercise_cells(nb, e):
    """The cells that state exercise ``e`` in (student) notebook ``nb``: from its heading to
    the cell where the answer goes (included), as (markdown or code, source)."""
    cells = nb.cells
    [start] = [n for n, c in enumerate(cells) if c.cell_type == "markdown"
               and re.search(rf"^### Exercise {re.escape(e.id)}\b", c.source, re.M)]
    found = []
    for n in range(start, len(cells)):
        cell = cells[n]
        source = cell.source
        if n == start:
            source = source[re.search(rf"^### Exercise {re.escape(e.id)}\b", source, re.M).start():]
        found.append((cell.cell_type, source))
        if cell.cell_type == "code" and source.startswith(tuple(f"{a} = None" for a in e.answers)):
            return found
    raise ValueError(f"exercise {e.id}: no answer cell ({e.answers[0]} = None) after its heading")


def homework_page(students, readme, due=None):
    """The assignment, as a student gets it: no answer. Example ① is worked by `ql.explain`."""
    notebooks = []
    for name, nb in students.items():
        stated = []
        for e in exercises_of(name):
            cells = []
            for kind, source in exercise_cells(nb, e):
                if kind == "markdown":
                    cells.append(dict(kind="markdown",
                                      source=source.replace("### Exercise", "#### Exercise", 1)))
                elif source.startswith(tuple(f"{a} = None" for a in e.answers)):
                    cells.append(dict(kind="answer", source=source))
                else:
                    cells.append(dict(kind="code", source=source))
            stated.append(dict(id=e.id, answers=e.answers, call=e.call, cells=cells))
        notebooks.append(dict(name=name, title=notebook_title(nb, name), exercises=stated))
    return render("homework.html.j2", due=due, e39=e39_tex(), e42=e42_tex(), e43=e43_tex(),
                  example=ql.explain([[0, 1, 0], [0, 0, 1], [1, 0, 0]]), notebooks=notebooks,
                  readme=student_readme(readme))


def notebook_title(nb, name):
    """The first heading of a notebook, or its file name."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            m = re.search(r"^#\s+(.+)$", cell.source, re.M)
            if m:
                return m.group(1).strip()
    return Path(name).stem


def cube_facts():
    """For each of the 24: n, name, kind, M, E-42 terms, pivot, tied, exact q, whether
    always-q_s fails, and (ω, φ, κ) in degrees or None where gimbal-locked. All from quatlib."""
    cube, names, kinds = ql.cube_rotations(), ql.cube_names(), ql.cube_kinds()
    facts = []
    for n, M in enumerate(cube):
        e = ql.explain(M)
        q = ql.from_matrix(M)
        if not np.allclose(np.array(e.q, dtype=float), q, atol=1e-12):
            raise RuntimeError(f"matrix {n}: explain and from_matrix disagree")
        try:
            ql.from_matrix(M, pivot=0)
            fails = False
        except ql.SingularityError:
            fails = True
        try:
            opk = tuple(float(a) for a in np.degrees(ql.to_opk(M)))
        except ql.SingularityError:
            opk = None
        facts.append(dict(n=n, name=names[n], kind=kinds[n], M=M, terms=e.terms,
                          pivot=COMPONENTS[e.pivot], tied=[COMPONENTS[p] for p in e.tied],
                          q=e.q, fails=fails, opk=opk))
    return facts


def matrix_rows(M):
    """M's rows as text, entries right-aligned (``" 0 -1  0"``), the spaces no-break ones."""
    return [" ".join(f"{int(x):2d}" for x in row).replace(" ", "\xa0") for row in M]


def answer_key_page(notebooks, facts):
    """The instructor's key: the 24 with their facts, and each exercise's answer (`Exercise.key`)
    as `Exercise.shown` writes it, with what its self-check says of it. A check that does not
    accept its own key stops the build."""
    from markupsafe import Markup
    answered = []
    cube = ql.cube_rotations()                  # what the key's answers are on: quatlib's order
    for e in exercises.EXERCISES:
        heading = exercise_cells(notebooks[e.notebook], e)[0][1].splitlines()[0].lstrip("#").strip()
        answer = e.key()
        verdict = e.check(*answer, *[cube for _ in e.given])
        if not verdict.ok:
            raise RuntimeError(f"exercise {e.id}: its check does not accept its own answer: "
                               f"{verdict.message}")
        answered.append(dict(heading=heading, shown=Markup(e.shown(*answer)),
                             verdict=verdict.message))
    return render("answer-key.html.j2", facts=[dict(f, rows=matrix_rows(f["M"])) for f in facts],
                  fails=[f["n"] for f in facts if f["fails"]],
                  locked=[f["n"] for f in facts if f["opk"] is None], exercises=answered)


def reference_card_page(facts):
    """One page: the method (E-39, E-42, E-43, the pivots, the tie rule, the conventions) and
    the 24 with their q."""
    return render("reference-card.html.j2", e39=e39_tex(), e42=e42_tex(), e43=e43_tex(),
                  pivots=pivot_relations(), facts=facts)


# --- the browser: typesetting and printing ----------------------------------------------

MATHJAX_CONFIG = template_text("mathjax-config.html")
"""MathJax 2.7 as jupyter-server-mathjax ships it: its one combined configuration, HTML-CSS
output with the STIX-Web fonts (the only ones it has), assistive MathML for screen readers."""

FINISH = template_text("finish.js").strip()
"""Drop every script (MathJax's source TeX too) and MathJax's hidden helpers: what is left is
the typeset page."""


def mathjax_dir():
    """MathJax 2.7's files, as jupyter-server-mathjax ships them."""
    import jupyter_server_mathjax
    folder = Path(jupyter_server_mathjax.__file__).parent / "static"
    if not (folder / "MathJax.js").is_file():
        raise UsageError(f"MathJax not found in {folder}: pip install jupyter-server-mathjax")
    return folder


BLANK = "about:blank"
"""MathJax's font MathJax_Blank, which it uses to tell when a web font has loaded; chromium
refuses it (a font from about:blank), harmlessly. The pages written drop its @font-face."""

FONT_FACE = re.compile(r"@font-face\s*\{[^}]*\}")
FONT_URL = re.compile(r"""url\((['"]?)(file://[^'")]+)\1\)""")


def embed_fonts(text, folder):
    """``text`` with each @font-face rule of a font MathJax has in ``folder`` embedded as a
    data: URL, and the other rules (about:blank, fonts MathJax refers to but does not
    ship) dropped, so that the page needs no file beside it and requests nothing."""
    from urllib.parse import unquote, urlsplit

    def embedded(rule):
        urls = FONT_URL.findall(rule.group(0))
        if not urls:
            return ""
        path = Path(unquote(urlsplit(urls[0][1]).path))
        if folder.resolve() not in path.resolve().parents or not path.is_file():
            return ""
        kind = {".woff": "font/woff", ".otf": "font/otf", ".ttf": "font/ttf"}[path.suffix]
        data = f"url(data:{kind};base64,{base64.b64encode(path.read_bytes()).decode('ascii')})"
        return FONT_URL.sub(lambda m: data if m.group(2) == urls[0][1] else "", rule.group(0))

    return FONT_FACE.sub(embedded, text)


class Browser:
    """One headless chromium for the whole build; every request but a local file fails it."""

    def __init__(self, workdir):
        self.workdir = Path(workdir)
        self.mathjax_folder = mathjax_dir()
        self.mathjax = (self.mathjax_folder / "MathJax.js").as_uri()

    def __enter__(self):
        from playwright.sync_api import sync_playwright
        executable = shutil.which("chromium")
        if executable is None:
            raise UsageError("chromium not found on PATH (Debian: apt-get install chromium)")
        self._playwright = sync_playwright().start()
        try:
            # MathJax loads its fonts from its folder: file: to file:, which chromium allows
            # only with this flag; the pages written embed them, and need no flag
            self._browser = self._playwright.chromium.launch(
                executable_path=executable, args=LAUNCH_ARGS + ["--allow-file-access-from-files"])
        except Exception:
            self._playwright.stop()
            raise
        self.page = self._browser.new_page()
        self.problems = []
        self.page.route("**/*", self._route)
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.problems.append(f"page error: {e}"))
        self.page.on("requestfailed", lambda r: r.url == BLANK or self.problems.append(
            f"request failed: {r.url} ({r.failure})"))
        return self

    def new_page(self):
        """Another page of this chromium, with none of the build's handlers."""
        return self._browser.new_page()

    def __exit__(self, *exc):
        self._browser.close()
        self._playwright.stop()

    def _console(self, message):
        if message.type == "error" and BLANK not in message.text and \
                message.location.get("url") != BLANK:
            self.problems.append(f"console error: {message.text}")

    def _route(self, route):
        if route.request.url.startswith(("file:", "data:", "about:")):
            route.continue_()
        else:
            self.problems.append(f"network request blocked: {route.request.url}")
            route.abort()

    def typeset(self, text, name):
        """``text`` (a page whose math is TeX) with its math typeset, its fonts embedded, and
        no script. A TeX error, a request for anything but a local file, a failed request or
        a console error is a UsageError naming the page."""
        head = MATHJAX_CONFIG + (f'<script src="{self.mathjax}?config='
                                 'TeX-AMS-MML_HTMLorMML-full"></script>\n')
        if "</head>" not in text:
            raise RuntimeError(f"{name}: no </head>")
        text = text.replace("</head>", head + "</head>", 1)
        source = self.workdir / (re.sub(r"[^\w.-]", "_", name) + ".html")
        source.write_text(text, encoding="utf-8")
        self.problems.clear()
        self.page.goto(source.as_uri(), wait_until="load")
        self.page.wait_for_function("window.__typeset === true", timeout=120_000)
        errors = self.page.evaluate("window.__texErrors")
        result = self.page.evaluate(FINISH)
        problems = list(self.problems) + [f"TeX error: {e}" for e in errors]
        if problems:                     # a notebook's output or TeX is at fault: one line
            raise UsageError(f"{name}: " + "; ".join(problems))
        return embed_fonts(result, self.mathjax_folder)

    def pdf(self, path, paper):
        """Print the page now open to ``path`` (atomically)."""
        data = self.page.pdf(format=paper, print_background=True,
                             margin=None, prefer_css_page_size=False)
        write_atomic(path, data)


def page_count(path):
    from pypdf import PdfReader
    return len(PdfReader(path).pages)


# --- the build -------------------------------------------------------------------------

def build(out, due=None):
    """Write the handouts to ``out``; returns the files written, relative to ``out``.
    ``due`` is the homework's due date as it should read, or None for a line to fill in."""
    out = Path(out)
    refuse_overlap(out, "the handouts", "handouts/")
    instructor = {path.name: read_notebook(path) for path in sorted(NOTEBOOKS.glob("*.ipynb"))}
    with tempfile.TemporaryDirectory(prefix="handouts-") as tmp:
        tmp = Path(tmp)
        exporter = _exporter()
        written = []
        (tmp / "pages").mkdir()

        def notebook_pages(edition, notebooks):
            (out / "html" / edition).mkdir(parents=True, exist_ok=True)
            for name, nb in notebooks.items():
                target = f"html/{edition}/{Path(name).stem}.html"
                title = f"{notebook_title(nb, name)} ({edition} edition)"
                text = notebook_page(exporter, nb, title)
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
                target = f"html/{name}.html"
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
                    write_atomic(out / pdf, staged.read_bytes())
                    written.append(pdf)
    return written


def main(argv=None):
    parser = Parser(description=__doc__,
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


if __name__ == "__main__":
    run(main)
