"""Notebooks to standalone pages, with nbconvert: its lab template without scripts, each
figure with its alt text, speaker notes set apart, a widget's output a note (a static page
cannot run it); their math is left as TeX, for the browser to typeset."""

import copy
from pathlib import Path

from ..notebooks import nbformat


WIDGET_NOTE = ("<div class=\"widget-note\" role=\"note\"><strong>Interactive controls.</strong> "
               "In JupyterLab this output is a set of live controls (ipywidgets). A static page "
               "cannot run them: open the notebook in JupyterLab and run it to use them.</div>")


TEMPLATES = Path(__file__).resolve().parent.parent / "templates"
"""The handouts' templates, style sheets and scripts, filled and used by this module:
handout.html.j2 (a notebook's page, nbconvert's lab template without its scripts) with
notebook.css; page.html.j2 with print.css, and the printed pages that extend it
(homework.html.j2, answer-key.html.j2, reference-card.html.j2 with card.css);
mathjax-config.html and finish.js for the browser."""



def template_text(name):
    """A file of `TEMPLATES`, as text."""
    return (TEMPLATES / name).read_text(encoding="utf-8")



def exporter():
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
