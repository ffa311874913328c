"""Build the handouts of HW1: pages to post and PDFs to print, all of which work offline.

    python -m course.handouts [OUT] [--due TEXT]     (default: handouts/, next to notebooks/)

OUT gets three folders, by who may see what (`FOLDERS`):

- post/, to post when HW1 is set: homework.pdf, the assignment as a student gets it (its due
  date, --due, or a line for it; the four questions, the notation, Example ① worked, the
  exercises of each notebook, how to open the pack and hand it in; it states no answer), and
  html/NN_name.html, every notebook of the student edition (course.edition) as handed out:
  no solutions, no outputs, no speaker notes;
- after-due/, to post once HW1 is due: reference-card.pdf, one page, the method (E-39, E-42,
  E-43, the pivots, the tie rule, the conventions) and the 24 with their q;
- instructor/, never posted: answer-key.pdf, the 24 matrices with their q, pivot and ties,
  which fail with "always q_s", which are gimbal-locked in ω-φ-κ, and the answer to every
  exercise, computed by quatlib; and html/NN_name.html, every notebook as committed
  (solutions, outputs, figures, speaker notes), one standalone page each;
- each PDF in A4 (NAME.pdf) and US Letter (NAME-letter.pdf), and beside it the page it is
  printed from, html/NAME.html.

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
takes the typeset page). This package computes what fills them, from quatlib: E-42 and E-43
by `quatlib.explanation.formula`, Example ① and matrix 18 by `ql.explain`, each exercise's
answer by its declaration (`course.exercises`).

It refuses an OUT that is, contains or lies inside notebooks/ or quatlib/, reads and validates
every notebook before it writes anything, never writes to notebooks/, and writes each file
atomically. It needs `chromium` on PATH (Debian: apt-get install chromium).

The package, one concern a module: :mod:`~course.handouts.pages` (notebooks to pages, with
nbconvert), :mod:`~course.handouts.tex` (the relations in TeX), :mod:`~course.handouts.printed`
(the printed pages), :mod:`~course.handouts.browser` (typesetting and printing in chromium)
and :mod:`~course.handouts.command` (the build and its command line).
"""

from .browser import Browser
from .command import FOLDERS, PDFS, SIZES, build, main
from .pages import exporter, notebook_page
from .printed import answer_key_page, cube_facts, page

__all__ = ["Browser", "FOLDERS", "PDFS", "SIZES", "answer_key_page", "build", "cube_facts", "exporter",
           "main", "notebook_page", "page"]
