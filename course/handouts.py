"""Build the handouts of HW1: pages to post and PDFs to print, all of which work offline.

    python scripts/handouts.py [OUT] [--due TEXT]     (default: handouts/, next to notebooks/)

OUT gets

- html/instructor/NN_name.html: every notebook as committed (solutions, outputs, figures,
  speaker notes), one standalone page each;
- html/student/NN_name.html: every notebook of the student edition (scripts/student_edition.py),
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
embedded, each with its alt text (the output metadata that ql.show stores); a widget (the
live demo's controls) cannot run in a static page and shows a note instead. Every request
the browser makes while building is checked: anything but a local file fails the build.

It refuses an OUT that is, contains or lies inside notebooks/ or quatlib/, reads and validates
every notebook before it writes anything, never writes to notebooks/, and writes each file
atomically. It needs `chromium` on PATH (Debian: apt-get install chromium).
"""

import base64
import copy
import html
import os
import re
import shutil
import tempfile
from pathlib import Path

import nbformat
import numpy as np
import sympy as sp

import quatlib as ql
from quatlib.relations import COMPONENTS, FORMULAS

from . import edition
from .exercises import EXERCISES, exercises_of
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

# --- notebooks to standalone pages ------------------------------------------------------

TEMPLATE = r"""{%- extends 'lab/index.html.j2' -%}
{%- block html_head_js -%}{%- endblock html_head_js -%}
{%- block jupyter_widgets -%}{%- endblock jupyter_widgets -%}
{%- block html_head_js_mathjax -%}{%- endblock html_head_js_mathjax -%}
{%- block html_head_js_mermaidjs -%}{%- endblock html_head_js_mermaidjs -%}
{%- block extra_css -%}<style type="text/css">{{ resources.handout_css }}</style>{%- endblock extra_css -%}
{% block data_png scoped %}
{%- set alt = output | get_metadata('alt', 'image/png') -%}
{%- if alt -%}
{{ super() | replace('<img ', '<img alt="' ~ (alt | escape_html) ~ '" ', 1) }}
{%- else -%}
{{ super() }}
{%- endif -%}
{% endblock data_png %}
{% block markdowncell scoped %}
{%- if 'notes' in cell.metadata.get('tags', []) -%}
<aside class="speaker-notes" aria-label="Speaker notes">
<p class="speaker-notes-label">Speaker notes</p>
{{ super() }}
</aside>
{%- else -%}
{{ super() }}
{%- endif -%}
{% endblock markdowncell %}
"""
"""nbconvert's lab template without its scripts (require.js, the widget manager, MathJax and
mermaid, all from CDNs), with each figure's alt text from its output metadata (the template
ignores it) and speaker notes set apart."""

NOTEBOOK_CSS = """
main { max-width: 60rem; margin: 0 auto; }
aside.speaker-notes { margin: 0.6em 0 0.6em 1.5em; padding: 0.3em 1em; background: #fff7d6;
  border-left: 4px solid #d9a400; font-size: 95%; }
.speaker-notes-label { font-weight: bold; font-variant: small-caps; color: #7a5c00; margin: 0; }
.celltag_solution { border-left: 4px solid #3c9a5f; }
.widget-note { padding: 0.5em 1em; border: 1px dashed #888; background: #f4f4f4; }
@media print { aside.speaker-notes { break-inside: avoid; } }
"""


def _exporter():
    from jinja2 import DictLoader
    from nbconvert import HTMLExporter

    exporter = HTMLExporter(template_name="lab", embed_images=True,
                            extra_loaders=[DictLoader({"handout.html.j2": TEMPLATE})])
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
    body, _ = exporter.from_notebook_node(nb, resources={"handout_css": NOTEBOOK_CSS})
    return body


# --- the printed handouts ---------------------------------------------------------------

PRINT_CSS = """
@page { margin: 15mm 16mm; }
html { font-family: "DejaVu Serif", "Liberation Serif", serif; font-size: 10.5pt; line-height: 1.4;
  color: #000; background: #fff; }
body { margin: 0 auto; max-width: 46rem; }
h1 { font-size: 1.6em; margin: 0 0 0.2em; }
h2 { font-size: 1.25em; margin: 1.2em 0 0.4em; border-bottom: 1px solid #999; break-after: avoid; }
h3 { font-size: 1.05em; margin: 1em 0 0.3em; break-after: avoid; }
h4 { font-size: 1em; margin: 0.8em 0 0.2em; break-after: avoid; }
p, li { orphans: 3; widows: 3; }
.sub { color: #333; margin-top: 0; }
code, pre { font-family: "DejaVu Sans Mono", "Liberation Mono", monospace; font-size: 0.88em; }
pre { background: #f3f3f3; padding: 0.4em 0.6em; white-space: pre-wrap; break-inside: avoid; }
table { border-collapse: collapse; width: 100%; font-size: 0.86em; }
th, td { border: 1px solid #aaa; padding: 0.15em 0.35em; text-align: left; vertical-align: top; }
thead { display: table-header-group; }
tr { break-inside: avoid; }
.exercise { break-inside: avoid-page; }
.answer-in { font-size: 0.92em; }
.note { border: 1px solid #999; padding: 0.4em 0.8em; background: #f6f6f6; }
.nowrap { white-space: nowrap; }
.math-display { overflow-x: auto; }
a.anchor-link { display: none; }
table.cube { font-size: 0.74em; }
td.matrix { font-family: "DejaVu Sans Mono", monospace; white-space: nowrap; line-height: 1.15; }
h3 small { font-weight: normal; color: #444; }
"""

CARD_CSS = """
@page { margin: 8mm 9mm; }
html { font-size: 9pt; line-height: 1.25; }
body { max-width: none; }
h1 { font-size: 1.45em; }
h2 { font-size: 1.08em; margin: 0.5em 0 0.2em; }
.columns { column-count: 2; column-gap: 6mm; }
.columns > section { break-inside: avoid; }
table { font-size: 0.95em; }
th, td { padding: 0.05em 0.3em; }
p { margin: 0.25em 0; }
ul { margin: 0.2em 0; padding-left: 1.2em; }
"""


def page(title, body, extra_css=""):
    """A printed handout's page: PRINT_CSS, then ``extra_css``; its math still TeX."""
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f'<title>{html.escape(title)}</title>\n<style>{PRINT_CSS}{extra_css}</style>\n'
            f'</head>\n<body>\n<main>\n{body}\n</main>\n</body>\n</html>\n')


def markdown(text):
    """Markdown (a notebook cell's, or the student README) to HTML, math kept for MathJax."""
    from nbconvert.filters.markdown_mistune import markdown2html_mistune
    return markdown2html_mistune(text)


def esc(text):
    return html.escape(str(text), quote=True)


def number(x):
    """An exact number as the handouts write it: 1/2, −√2/2, 0."""
    return sp.sstr(sp.nsimplify(x)).replace("sqrt(2)", "√2").replace("sqrt(3)", "√3") \
        .replace("-", "−")


def quaternion(q):
    return "(" + ", ".join(number(x) for x in q) + ")"


def _term(coefficient, entry, first):
    sign = "-" if coefficient < 0 else ("" if first else "+")
    body = "1" if entry is None else f"m_{{{entry[0] + 1}{entry[1] + 1}}}"
    return f"{sign} {body}".strip() if first else f" {sign} {body}"


def formula_tex(p, r):
    """E-42 (p == r) or E-43 as written: ``m_{32} - m_{23} = 4q_s q_i``, in TeX."""
    terms = FORMULAS[p][r]
    left = "".join(_term(c, e, n == 0) for n, (c, e) in enumerate(terms))
    a, b = COMPONENTS[p], COMPONENTS[r]
    right = f"4{a}^2" if p == r else f"4{a} {b}"
    return f"{left} = {right}"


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


def e42_tex():
    return r"\begin{aligned} " + r" \\ ".join(
        formula_tex(p, p).replace(" = ", " &= ", 1) for p in range(4)) + r" \end{aligned}"


E43_ORDER = ((0, 1), (0, 2), (0, 3), (1, 2), (2, 3), (1, 3))
"""The six relations of E-43 in the textbook's order (differences, then sums)."""


def e43_tex():
    return r"\begin{aligned} " + r" \\ ".join(
        formula_tex(p, r).replace(" = ", " &= ", 1) for p, r in E43_ORDER) + r" \end{aligned}"


def pivot_table():
    """Which three E-43 relations go with each pivot: an HTML table."""
    rows = []
    for p, c in enumerate(COMPONENTS):
        relations = "; ".join(f"${formula_tex(min(p, r), max(p, r))}$" for r in range(4) if r != p)
        rows.append(f"<tr><td>${c}$</td><td>{relations}</td></tr>")
    return ("<table><thead><tr><th>pivot</th>"
            "<th>the three E-43 relations that give the others</th></tr></thead><tbody>"
            + "".join(rows) + "</tbody></table>")


def student_readme(readme):
    """The student edition's README, without its title, headings one level down."""
    lines = readme.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return markdown("\n".join("##" + line if line.startswith("## ") else line for line in lines))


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
    """The assignment, as a student gets it: no answer."""
    M = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]
    example = ql.explain(M)
    parts = [
        "<h1>HW1: Looking for quaternion singularities</h1>",
        '<p class="sub">Unit quaternions from rotation matrices, algorithm E.2.3 (Horn, 1987), '
        "after the Manual of Photogrammetry, Appendix E</p>",
        f'<p class="due"><strong>Due:</strong> {esc(due) if due else "_" * 30}</p>',
        "<h2>The homework</h2>",
        "<p>The 24 rotation matrices $M$ that send the axes $X, Y, Z$ onto $\\pm$ axes "
        "(the rotations of a cube):</p>",
        "<ol>",
        "<li>Find the 24 $M$'s by inspection.</li>",
        "<li>Confirm $M M^\\mathsf{T} = I$.</li>",
        "<li>Extract $q_s, q_i, q_j, q_k$ by algorithm E.2.3.</li>",
        "<li>Do any of the 24 cases fail?</li>",
        "</ol>",
        "<p>The notebooks of the pack work these steps one exercise at a time; each exercise "
        "has a self-check that says whether your answer is right, never what it is.</p>",
        "<h2>Notation</h2>",
        "<ul>",
        "<li>$M$ acts on column vectors: "
        "$\\begin{bmatrix} X' \\\\ Y' \\\\ Z' \\end{bmatrix} = M \\begin{bmatrix} X \\\\ Y \\\\ Z"
        " \\end{bmatrix}$ (active); its columns are where $X$, $Y$, $Z$ go. "
        "$m_{rc}$ is the entry in row $r$, column $c$ (from 1).</li>",
        "<li>A quaternion is written scalar first, $q = (q_s, q_i, q_j, q_k) = q_s + q_i i + "
        "q_j j + q_k k$; a rotation is a unit quaternion, "
        "$q_s^2 + q_i^2 + q_j^2 + q_k^2 = 1$, and $q$ and $-q$ are the same rotation.</li>",
        "<li>A positive angle turns counterclockwise looking down the axis (right-hand rule).</li>",
        "</ul>",
        "<p>The rotation matrix of $q$ (E-39):</p>",
        f'<div class="math-display">$${e39_tex()}$$</div>',
        "<p>Its diagonal gives four terms (E-42), the pairs of entries across the diagonal six "
        "relations (E-43):</p>",
        f'<div class="math-display">$${e42_tex()} \\qquad {e43_tex()}$$</div>',
        "<p><strong>Algorithm E.2.3.</strong> Compute the four E-42 terms; take the component "
        "of the largest (on a tie, the first of $q_s, q_i, q_j, q_k$) as the pivot, its "
        "positive root; then the three E-43 relations that contain the pivot give the other "
        "three components.</p>",
        "<h2>Example ①, worked as the homework does</h2>",
        f'<div class="math-display">{example._repr_latex_()}</div>',
        f"<p>So Example ① has q = {esc(quaternion(example.q))}.</p>",
        "<h2>The exercises</h2>",
        "<p>As each notebook states them; “above” is in the notebook, which shows what the "
        "exercise refers to. Work them there, in order.</p>",
    ]
    for name, nb in students.items():
        title = notebook_title(nb, name)
        parts.append(f"<h3>{esc(title)} <small>(notebooks/{esc(name)})</small></h3>")
        for e in exercises_of(name):
            parts.append('<div class="exercise">')
            for kind, source in exercise_cells(nb, e):
                if kind == "markdown":
                    parts.append(markdown(source.replace("### Exercise", "#### Exercise", 1)))
                elif source.startswith(tuple(f"{a} = None" for a in e.answers)):
                    parts.append(f'<p class="answer-in">Your answer goes in: </p>'
                                 f"<pre><code>{esc(source)}</code></pre>")
                else:
                    parts.append(f"<pre><code>{esc(source)}</code></pre>")
            parts.append(f'<p class="answer-in">Check it: <code>ql.check("{e.id}", '
                         f'{esc(", ".join(e.answers))})</code></p></div>')
    parts += ["<h2>Open the pack, and hand it in</h2>",
              "<p>The pack is the folder you were given: <code>notebooks/</code>, "
              "<code>quatlib/</code> (the small library the notebooks use), "
              "<code>environment.txt</code> and a README, which says what follows.</p>",
              student_readme(readme)]
    return page("HW1: Looking for quaternion singularities", "\n".join(parts))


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


def matrix_html(M):
    """M's rows, one a line, entries right-aligned: ``&nbsp;0 -1&nbsp;0``."""
    return "<br>".join("&nbsp;".join(f"{int(x):d}".rjust(2).replace(" ", "&nbsp;") for x in row)
                       for row in M)


def names_of(ns, facts):
    return "; ".join(f"{n}: {facts[n]['name']}" for n in ns)


def degrees(x):
    x = round(float(x), 9) + 0.0
    return f"{x:g}°".replace("-", "−")


def answer_html(e, answer, facts):
    """One exercise's answer, as the key writes it."""
    [value] = answer
    if e.id == "1.1":
        return (f"<p>$K_{{00}} + K_{{11}} + K_{{22}} + K_{{33}} = {sp.latex(value)}$, which "
                f"sympy expands to <strong>{esc(sp.expand(value))}</strong>.</p>")
    if e.id == "2.1":
        return (f"<p>The {len(value)} matrices of the table above (<code>ql.cube_rotations()"
                "</code>), in any order.</p>")
    if e.id == "2.2":
        identity = all((P == np.eye(3, dtype=int)).all() for P in value)
        return (f"<p>M Mᵀ = I for each of the {len(value)}: "
                f"{'every product is exactly the identity' if identity else 'NOT ALL I'}.</p>")
    if e.id == "3.1":
        M = ql.cube_rotations()[18]
        return (f"<p>q18 = <strong>{esc(quaternion(ql.explain(M).q))}</strong>, by these "
                f"steps:</p><div class=\"math-display\">{ql.explain(M)._repr_latex_()}</div>")
    if e.id == "3.2":
        groups = [f"{c}: {', '.join(str(n) for n in range(24) if value[n] == p)}"
                  for p, c in enumerate(COMPONENTS)]
        return "<p>" + "<br>".join(esc(g) for g in groups) + "</p>"
    if e.id == "3.3":
        rows = [f"{n}: ({', '.join(f'{s:+d}' for s in signs)})" for n, signs in value.items()]
        return "<p>" + "<br>".join(esc(r) for r in rows) + "</p>"
    if e.id == "3.4":
        return "<p>The q column of the table above, in <code>cube</code>'s order.</p>"
    if e.id == "6.2":
        return "<p>" + " and ".join(
            esc("(ω, φ, κ) = (" + ", ".join(degrees(a) for a in t) + ")") for t in value) + "</p>"
    return f"<p>{esc(', '.join(map(str, value)))} ({esc(names_of(value, facts))})</p>"


def answer_key_page(students, facts):
    rows = []
    for f in facts:
        tied = {1: "—", 4: "all four"}.get(len(f["tied"]), ", ".join(f["tied"]))
        opk = ("locked" if f["opk"] is None else
               "(" + ", ".join(degrees(a) for a in f["opk"]) + ")")
        rows.append(
            f"<tr><td>{f['n']}</td><td class=\"nowrap\">{esc(f['name'])}</td>"
            f"<td class=\"matrix\">{matrix_html(f['M'])}</td>"
            f"<td class=\"nowrap\">{esc(', '.join(number(t) for t in f['terms']))}</td>"
            f"<td>{esc(f['pivot'])}</td><td>{esc(tied)}</td>"
            f"<td class=\"nowrap\">{esc(quaternion(f['q']))}</td>"
            f"<td>{'fails' if f['fails'] else 'ok'}</td><td class=\"nowrap\">{esc(opk)}</td></tr>")
    fails = [f["n"] for f in facts if f["fails"]]
    locked = [f["n"] for f in facts if f["opk"] is None]
    parts = [
        "<h1>HW1 answer key</h1>",
        '<p class="sub">For the instructor. Every number here is computed by quatlib when the '
        "handouts are built.</p>",
        "<h2>The 24 matrices</h2>",
        "<p>M (its rows); the E-42 terms 4q_s², 4q_i², 4q_j², 4q_k²; the pivot algorithm E.2.3 "
        "takes (largest term, ties to the first) and the components tied for the largest; q "
        "with its pivot positive; whether dividing always by q_s fails (4q_s² = 0); and "
        "(ω, φ, κ) of the photogrammetric M = M_κ M_φ M_ω, or “locked” where cos φ = 0.</p>",
        "<table class=\"cube\"><thead><tr><th>n</th><th>name</th><th>M</th><th>E-42 terms</th>"
        "<th>pivot</th><th>tied</th><th>q = (q_s, q_i, q_j, q_k)</th><th>always q_s</th>"
        "<th>(ω, φ, κ)</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>",
        f"<p><strong>Always dividing by q_s fails on {len(fails)}:</strong> "
        f"{esc(names_of(fails, facts))}.</p>",
        f"<p><strong>Gimbal-locked in ω-φ-κ ({len(locked)}):</strong> "
        f"{esc(names_of(locked, facts))}.</p>",
        "<h2>The exercises</h2>",
    ]
    for e in EXERCISES:
        nb = students[e.notebook]
        heading = exercise_cells(nb, e)[0][1].splitlines()[0].lstrip("#").strip()
        answer = e.answer()
        verdict = e.check(*answer)
        if not verdict.ok:
            raise RuntimeError(f"exercise {e.id}: its check does not accept its own answer: "
                               f"{verdict.message}")
        parts += ['<div class="exercise">', markdown("#### " + heading),
                  answer_html(e, answer, facts),
                  f"<p>The self-check says: <em>{esc(verdict.message)}</em></p></div>"]
    return page("HW1 answer key", "\n".join(parts))


def reference_card_page(facts):
    rows = "".join(f"<tr><td>{f['n']}</td><td class=\"nowrap\">{esc(f['name'])}</td>"
                   f"<td class=\"nowrap\">{esc(quaternion(f['q']))}</td></tr>" for f in facts)
    body = f"""
<h1>HW1 reference card: unit quaternions from rotation matrices</h1>
<p class="sub">Algorithm E.2.3 (Horn, 1987), after the Manual of Photogrammetry, Appendix E.
Hand this card out after HW1 is due: it states the method and the 24 quaternions.</p>
<section><h2>E-39: the rotation matrix of a unit quaternion</h2>
<div class="math-display">$${e39_tex()}$$</div></section>
<div class="columns">
<section><h2>E-42: the four diagonal terms</h2>
<div class="math-display">$${e42_tex()}$$</div></section>
<section><h2>E-43: the six relations</h2>
<div class="math-display">$${e43_tex()}$$</div></section>
<section><h2>Algorithm E.2.3</h2>
<p>1. Compute the four E-42 terms. 2. The pivot is the component of the largest;
<strong>tie rule</strong>: on a tie, the first of $q_s, q_i, q_j, q_k$.
3. $q_p = \\sqrt{{4q_p^2}} / 2$, the positive root ($q$ and $-q$ are the same rotation).
4. The three E-43 relations that contain $q_p$ give the rest, each divided by $4q_p$:</p>
{pivot_table()}
<p>The largest term is never 0, so the pivot never divides by zero; dividing always by
$q_s$ does, where $4q_s^2 = 0$.</p></section>
<section><h2>Conventions</h2>
<ul><li><strong>Scalar first</strong>: $q = (q_s, q_i, q_j, q_k)$.</li>
<li><strong>Active</strong>, on column vectors: $v' = M v$, the same as $q v q^*$; the columns
of $M$ are the images of $X, Y, Z$; $m_{{32}} = 2(q_j q_k + q_s q_i)$.</li>
<li>$m_{{rc}}$: row $r$, column $c$, from 1. A positive angle turns counterclockwise
looking down the axis.</li></ul></section>
<section><h2>The 24 rotations of the cube, and their q</h2>
<table><thead><tr><th>n</th><th>rotation</th><th>q = (q_s, q_i, q_j, q_k)</th></tr></thead>
<tbody>{rows}</tbody></table></section>
</div>
"""
    return page("HW1 reference card", body, CARD_CSS)


# --- the browser: typesetting and printing ----------------------------------------------

MATHJAX_CONFIG = r"""<script type="text/x-mathjax-config">
window.__texErrors = [];
MathJax.Hub.Config({
  jax: ["input/TeX", "output/HTML-CSS"],
  extensions: ["tex2jax.js", "AssistiveMML.js"],
  TeX: { extensions: ["AMSmath.js", "AMSsymbols.js"] },
  tex2jax: { inlineMath: [["$", "$"], ["\\(", "\\)"]], displayMath: [["$$", "$$"], ["\\[", "\\]"]],
             processEscapes: true, processEnvironments: true },
  "HTML-CSS": { availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null,
                EqnChunk: 100000, EqnChunkFactor: 1, EqnChunkDelay: 0 },
  "fast-preview": { disabled: true },
  menuSettings: { renderer: "HTML-CSS", CHTMLpreview: false },
  messageStyle: "none", showMathMenu: false, showProcessingMessages: false
});
MathJax.Hub.Register.MessageHook("TeX Jax - parse error", function (m) {
  window.__texErrors.push(String(m[1])); });
MathJax.Hub.Register.MessageHook("Math Processing Error", function (m) {
  window.__texErrors.push(String(m[2] && m[2].message || m[2])); });
MathJax.Hub.Register.StartupHook("End", function () { window.__typeset = true; });
</script>
"""
"""MathJax 2.7 as jupyter-server-mathjax ships it: its one combined configuration, HTML-CSS
output with the STIX-Web fonts (the only ones it has), assistive MathML for screen readers."""

FINISH = """() => {
  for (const s of document.querySelectorAll('script')) s.remove();
  for (const id of ['MathJax_Message', 'MathJax_Hidden', 'MathJax_SVG_Hidden', 'MathJax_Font_Test'])
    { const e = document.getElementById(id); if (e) e.remove(); }
  for (const e of document.querySelectorAll('div[style*="visibility: hidden"]'))
    if (!e.closest('main')) e.remove();
  return '<!DOCTYPE html>\\n' + document.documentElement.outerHTML + '\\n';
}"""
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
                       "answer-key": lambda: answer_key_page(students, facts),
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
