"""The printed handouts' pages, as HTML whose math is still TeX: the homework as a student gets
it, the instructor's answer key, and the reference card. The markup is in course/templates/;
this module computes what fills it, from quatlib and the exercises' declarations."""

import re
from functools import cache
from pathlib import Path

import numpy as np

import quatlib as ql
from quatlib.relations import COMPONENTS

from .. import exercises
from ..exercises import exercises_of
from ..keys import degrees, number, quaternion
from .pages import TEMPLATES
from .tex import e39_tex, e42_tex, e43_tex, pivot_relations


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
