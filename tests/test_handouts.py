"""The handouts (python -m course.handouts): every page works offline, every PDF has its pages and
its facts, the homework and the student pages state no answer, and building touches no
notebook.

The handouts are built once, by the documented command, into a temporary folder; one chromium
opens every page from disk with every network request blocked. Without chromium the browser
tests are skipped, unless QUATLIB_BROWSER=required (as .ci/run sets it), when they fail.
"""

import os
import html
import re
import shutil
import subprocess
import sys
import unicodedata
from pathlib import Path

import nbformat
import numpy as np
import pytest
from bs4 import BeautifulSoup

from course import handouts
from course import edition
from course import notebooks as nbtools
import quatlib as ql
from course import checks, exercises
from test_releases import giveaways_in

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
NO_ALT = "No description has been provided for this image"
"""What nbconvert writes where a figure has no alt text of its own."""

DUE = "Friday 14 March, 5 pm"

browser = pytest.mark.browser


def snapshot():
    return {p: p.read_bytes() for p in (ROOT / "notebooks").iterdir() if p.is_file()}


def need_chromium():
    if shutil.which("chromium") is None:
        reason = "chromium is not on PATH (apt-get install chromium)"
        if os.environ.get("QUATLIB_BROWSER") == "required":
            pytest.fail(f"QUATLIB_BROWSER=required, but {reason}")
        pytest.skip(f"{reason}; set QUATLIB_BROWSER=required to make this a failure")


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """The handouts, built by the README's command; the notebooks as they were before."""
    need_chromium()
    out = tmp_path_factory.mktemp("handouts") / "handouts"
    before = snapshot()
    result = subprocess.run([sys.executable, "-m", "course.handouts", str(out), "--due", DUE],
                            cwd=ROOT,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out, before, result


@pytest.fixture(scope="module")
def chromium(tmp_path_factory):
    """The build's own chromium (handouts.Browser): one for every page opened here, closed at
    the end of this module (a sync Playwright still open would refuse the browser tests')."""
    need_chromium()
    with handouts.Browser(tmp_path_factory.mktemp("typeset")) as b:
        yield b


@pytest.fixture(scope="module")
def chromium_page(chromium):
    return chromium.new_page()


def open_offline(page, path):
    """Open ``path`` from disk with every request but file:, data:, about: aborted; returns
    the problems seen (blocked or failed requests, console errors, page errors)."""
    problems = []

    def route(r):
        url = r.request.url
        if url.startswith(("file:", "data:", "about:")):
            if url.startswith("file:") and url != path.as_uri():
                problems.append(f"the page needs another file: {url}")
            r.continue_()
        else:
            problems.append(f"blocked {url}")
            r.abort()

    page.unroute("**/*")
    page.route("**/*", route)
    handlers = {"console": lambda m: m.type == "error" and problems.append(f"console {m.text}"),
                "pageerror": lambda e: problems.append(f"page error {e}"),
                "requestfailed": lambda r: problems.append(f"failed {r.url}")}
    for event, handler in handlers.items():
        page.on(event, handler)
    try:
        page.goto(path.as_uri(), wait_until="load")      # images are data: URLs, in by then
    finally:
        for event, handler in handlers.items():
            page.remove_listener(event, handler)
    return problems


RAW_TEX = re.compile(r"\$\$|\\begin\{|\\frac|\\mathsf|\\sqrt|\$\\|\\\(|\\\[")

PAGE_FACTS = """() => ({
  math: document.querySelectorAll('.MathJax, .MathJax_Display').length,
  text: (() => { const c = document.body.cloneNode(true);
                 for (const e of c.querySelectorAll('pre, code, .MathJax, .MathJax_Display, .MJX_Assistive_MathML, style')) e.remove();
                 return c.innerText; })(),
  images: [...document.images].map(i => ({src: i.src.slice(0, 30), ok: i.complete && i.naturalWidth > 0, alt: i.getAttribute('alt')})),
  scripts: document.scripts.length,
  notes: document.querySelectorAll('aside.speaker-notes').length,
})"""


def pages_of(out):
    return sorted(out.rglob("*.html"))


def image_alts(nb):
    """The alt text nbconvert's page should give each figure of ``nb``, in order."""
    return [(o.get("metadata", {}).get("image/png", {}) or {}).get("alt") or NO_ALT
            for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]


@browser
def test_the_documented_command_writes_every_handout(built):
    out, _, result = built
    where = handouts.FOLDERS
    expected = ({f"instructor/html/{p.stem}.html" for p in NOTEBOOKS}
                | {f"post/html/{Path(name).stem}.html"
                   for name in edition.RELEASES["homework"].notebooks}
                | {f"{where[name]}/html/{name}.html" for name in handouts.PDFS}
                | {f"{where[name]}/{name}{suffix}.pdf" for name in handouts.PDFS
                   for suffix in handouts.SIZES})
    assert (where["homework"], where["reference-card"], where["answer-key"]) == \
        ("post", "after-due", "instructor")            # nothing with an answer in post/
    files = {str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()}
    assert files == expected                                    # nor any temporary file
    assert "Alternative text is missing" not in result.stderr or any(
        NO_ALT in image_alts(nbtools.read_notebook(p)) for p in NOTEBOOKS)
    assert all(os.stat(out / f).st_mode & 0o044 == 0o044 for f in files)   # readable to post


@browser
def test_building_leaves_the_notebooks_as_they_were(built):
    _, before, _ = built
    assert snapshot() == before


@browser
def test_every_page_works_offline(built, chromium_page):
    """From disk, with the network blocked: math typeset (no TeX left), every figure loaded
    with its alt text, no script, no failed request, no console error, and nothing loaded
    but the page itself and data: URLs (so the build's --allow-file-access-from-files, which
    this chromium has, makes no difference)."""
    out, _, _ = built
    for path in pages_of(out):
        problems = open_offline(chromium_page, path)
        facts = chromium_page.evaluate(PAGE_FACTS)
        where = str(path.relative_to(out))
        assert problems == [], where
        assert facts["scripts"] == 0, where
        assert facts["math"] > 0, where
        assert not RAW_TEX.search(facts["text"]), (where, RAW_TEX.search(facts["text"]))
        for image in facts["images"]:
            assert image["ok"] and image["alt"] and image["alt"].strip(), (where, image)
        if path.parent.parent.name == "instructor" and path.stem != "answer-key":
            nb = nbtools.read_notebook(ROOT / "notebooks" / (path.stem + ".ipynb"))
            assert [i["alt"] for i in facts["images"]] == image_alts(nb), where
            notes = sum("notes" in c.metadata.get("tags", []) for c in nb.cells)
            assert facts["notes"] == notes, where
        else:
            assert facts["notes"] == 0, where


@browser
def test_the_student_pages_state_no_answer(built):
    out, _, _ = built
    for path in sorted((out / "post" / "html").glob("*.html")):
        soup = BeautifulSoup(path.read_text(encoding="utf-8"), "html.parser")
        for tag in soup(["style", "script"]):
            tag.decompose()
        assert giveaways_in(soup.get_text(" ")) == [], path.name
        assert not soup.select(".celltag_solution, .speaker-notes"), path.name


def pdf_text(path):
    """(pages, the first page's size, the text squeezed)."""
    from pypdf import PdfReader
    reader = PdfReader(path)
    return len(reader.pages), reader.pages[0].mediabox, \
        squeeze("".join(page.extract_text() for page in reader.pages))


def squeeze(text):
    """``text`` without whitespace (table cells and lines break anywhere), in NFKC (the PDF
    has ligatures, ﬁ, and math letters, 𝑞): what to compare."""
    return re.sub(r"\s+", "", unicodedata.normalize("NFKC", text))


def q_text(q):
    """An exact q as the handouts write it, independently of course.handouts: (1/2, −√2/2, 0, 0)."""
    def one(x):
        x = float(x)
        for value, text in ((0.5, "1/2"), (np.sqrt(0.5), "√2/2"), (1, "1"), (0, "0")):
            if abs(abs(x) - value) < 1e-12:
                return ("−" if x < 0 else "") + text
        raise AssertionError(x)
    return "(" + ",".join(one(x) for x in q) + ")"


@pytest.fixture(scope="session")
def pdfs(built):
    out, _, _ = built
    return {f"{name}{suffix}": pdf_text(out / handouts.FOLDERS[name] / f"{name}{suffix}.pdf")
            for name in handouts.PDFS for suffix in handouts.SIZES}


@browser
def test_each_pdf_in_a4_and_letter(pdfs):
    for name, (pages, box, _) in pdfs.items():
        size = (float(box.width), float(box.height))
        expected = (612, 792) if name.endswith("-letter") else (595.92, 842.88)
        assert np.allclose(size, expected, atol=1), name
        if name.startswith("reference-card"):
            assert pages == 1, name
        else:
            assert pages >= 2, name


@browser
def test_the_homework_asks_and_does_not_answer(pdfs, built):
    out, _, _ = built
    from pypdf import PdfReader
    raw = "\n".join(p.extract_text() for p in PdfReader(out / "post" / "homework.pdf").pages)
    assert giveaways_in(raw) == []
    soup = BeautifulSoup((out / "post" / "html" / "homework.html").read_text(encoding="utf-8"),
                         "html.parser")
    for tag in soup(["style", "script"]):
        tag.decompose()
    assert giveaways_in(soup.get_text(" ")) == []
    for suffix in handouts.SIZES:
        _, _, text = pdfs["homework" + suffix]
        assert squeeze("So Example ① has q = (1/2, −1/2, −1/2, −1/2).") in text
        assert squeeze(f"Due: {DUE}") in text
        for question in ("Find the 24", "by inspection", "by algorithm E.2.3",
                         "Do any of the 24 cases fail?", "scalar first", "Handing in"):
            assert squeeze(question) in text, question
        for e in exercises.EXERCISES:
            if e.notebook in edition.RELEASES["homework"].notebooks:
                assert squeeze(f'Exercise {e.id}:') in text and squeeze(e.call) in text, e.id


def answer_texts(e):
    """What the answer key must say for exercise ``e``: the words of its declared display of
    its declared answer (``Exercise.shown(*Exercise.key())``), outside its math, which the PDF
    holds typeset."""
    shown = e.shown(*e.key())
    shown = re.sub(r'<div class="math-display">.*?</div>|\$[^$]*\$', "|", shown, flags=re.S)
    words = html.unescape(re.sub(r"<[^>]+>", "|", shown))
    parts = (squeeze(p).strip(":;,.()") for p in words.split("|"))
    return [part for part in parts if len(part) >= 6]


@browser
def test_the_answer_key_holds_every_fact(pdfs):
    names, kinds, cube = ql.cube_names(), ql.cube_kinds(), ql.cube_rotations()
    fails = [n for n in range(24) if ql.pivot_terms(cube[n])[0] == 0]
    locked = []
    for n in range(24):
        try:
            ql.to_opk(cube[n])
        except ql.SingularityError:
            locked.append(n)
    assert exercises.exercise("3.5").key() == (fails,)
    assert exercises.exercise("6.1").key() == (locked,)
    half_turns = [n for n in range(24) if "half-turn" in kinds[n]]
    assert len(half_turns) == 9
    for suffix in handouts.SIZES:
        _, _, text = pdfs["answer-key" + suffix]
        for n in range(24):
            assert squeeze(f"{n}{names[n]}") in text, names[n]
            assert squeeze(q_text(ql.from_matrix(cube[n]))) in text, names[n]
        assert squeeze("Always dividing by q_s fails on 9: " + "; ".join(
            f"{n}: {names[n]}" for n in half_turns)) in text
        assert squeeze(f"Gimbal-locked in ω-φ-κ ({len(locked)}): " + "; ".join(
            f"{n}: {names[n]}" for n in locked)) in text
        for e in exercises.EXERCISES:
            for fact in answer_texts(e):
                assert squeeze(fact) in text, (e.id, fact)
            assert squeeze("The self-check says: correct:") in text


@browser
def test_the_reference_card_holds_the_method_and_the_24(pdfs):
    cube, names = ql.cube_rotations(), ql.cube_names()
    for suffix in handouts.SIZES:
        pages, _, text = pdfs["reference-card" + suffix]
        assert pages == 1
        for fact in ("E-39", "E-42", "E-43", "tie rule", "Scalar first", "Active",
                     "after HW1 is due", "the three E-43 relations"):
            assert squeeze(fact) in text, fact
        for n in range(24):
            assert squeeze(f"{n}{names[n]}{q_text(ql.from_matrix(cube[n]))}") in text, names[n]


# --- one small notebook: alt text, speaker notes, a widget ----------------------------

def small_notebook():
    nb = nbformat.v4.new_notebook()
    png = ("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8BQDwAEhQGAhKmMIQAAAABJRU"
           "5ErkJggg==")
    nb.cells = [
        nbformat.v4.new_markdown_cell("# A small test\n\nMath: $q_s^2 + q_i^2 = 1$."),
        nbformat.v4.new_markdown_cell("Say: *look at the pivot*.", metadata={"tags": ["notes"]}),
        nbformat.v4.new_code_cell("fig", outputs=[nbformat.v4.new_output(
            "display_data", data={"image/png": png, "text/plain": "<Figure>"},
            metadata={"image/png": {"alt": "A single dot, standing for a figure."}})]),
        nbformat.v4.new_code_cell("slider", outputs=[nbformat.v4.new_output(
            "display_data", data={"application/vnd.jupyter.widget-view+json":
                                  {"model_id": "abc", "version_major": 2, "version_minor": 0},
                                  "text/plain": "IntSlider(value=0)"})]),
    ]
    nb.metadata["widgets"] = {"application/vnd.jupyter.widget-state+json": {
        "state": {}, "version_major": 2, "version_minor": 0}}
    return nb


def test_a_notebook_page_has_alt_text_notes_and_a_note_for_the_widget(caplog):
    exporter = handouts.exporter()
    with caplog.at_level("WARNING"):
        text = handouts.notebook_page(exporter, small_notebook(), "small")
    assert "Alternative text is missing" not in caplog.text
    soup = BeautifulSoup(text, "html.parser")
    [img] = soup.find_all("img")
    assert img["alt"] == "A single dot, standing for a figure."
    [notes] = soup.select("aside.speaker-notes")
    assert "look at the pivot" in notes.get_text()
    assert "Interactive controls" in text and "widget-view+json" not in text
    assert not re.search(r"""(src|href)=["']?https?:""", text)       # nothing from a CDN
    assert not soup.find_all("script", src=True)


def test_nbconvert_warns_of_a_figure_without_alt_text(caplog):
    """The other side of the test above: the warning is seen where it is due."""
    nb = small_notebook()
    del nb.cells[2].outputs[0].metadata["image/png"]
    with caplog.at_level("WARNING"):
        text = handouts.notebook_page(handouts.exporter(), nb, "small")
    assert "Alternative text is missing on 1 image(s)" in caplog.text
    assert f'alt="{NO_ALT}"' in text


def test_the_student_pages_drop_speaker_notes():
    """The student pages are made from the student edition, which drops them."""
    nb = edition.student_edition(small_notebook())
    assert not any("notes" in c.metadata.get("tags", []) for c in nb.cells)
    assert len(nb.cells) == len(small_notebook().cells) - 1


@browser
def test_a_small_notebook_typesets_offline(chromium, chromium_page, tmp_path):
    """The small notebook through the browser pass: its page, opened from disk offline,
    shows the math, the figure with its alt, the notes, no script."""
    exporter = handouts.exporter()
    text = handouts.notebook_page(exporter, small_notebook(), "small")
    typeset = chromium.typeset(text, "small")
    path = tmp_path / "small.html"
    path.write_text(typeset, encoding="utf-8")
    assert open_offline(chromium_page, path) == []
    facts = chromium_page.evaluate(PAGE_FACTS)
    assert facts["math"] == 1 and facts["scripts"] == 0 and facts["notes"] == 1
    assert facts["images"] == [{"src": "data:image/png;base64,iVBORw0K", "ok": True,
                                "alt": "A single dot, standing for a figure."}]


@browser
@pytest.mark.parametrize("body, problem", [
    (r"<p>$\frac{1}{$</p>", "TeX error"),
    ('<p>$x$</p><img alt="a dot." src="https://cdn.example/dot.png">', "network request blocked"),
])
def test_a_page_that_needs_the_network_or_has_bad_tex_stops_the_build(chromium, body, problem):
    with pytest.raises(nbtools.UsageError, match=problem):
        chromium.typeset(handouts.page("bad", body), "bad.html")


# --- bad input and atomic writing (no browser) --------------------------------------------

@pytest.mark.parametrize("out", ["notebooks", "notebooks/sub", "quatlib", "."])
def test_refuses_the_instructor_folders(out, monkeypatch, capsys):
    monkeypatch.chdir(ROOT)
    before = snapshot()
    with pytest.raises(SystemExit) as exit:
        nbtools.run(handouts.main, [out])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: refusing to write the handouts to") and err.count("\n") == 1
    assert snapshot() == before and not (ROOT / "notebooks" / "sub").exists()


def test_refuses_a_file_as_the_folder(tmp_path, capsys):
    target = tmp_path / "handouts"
    target.write_text("not a folder", encoding="utf-8")
    with pytest.raises(SystemExit) as exit:
        nbtools.run(handouts.main, [str(target)])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert err == f"error: {target} exists and is not a folder\n"
    assert target.read_text(encoding="utf-8") == "not a folder"


def test_help_and_bad_arguments(capsys):
    with pytest.raises(SystemExit) as exit:
        nbtools.run(handouts.main, ["--help"])
    assert exit.value.code == 0 and "reference-card.pdf" in capsys.readouterr().out
    for bad in (["a", "b"], ["out", "--due", ""], ["out", "--due", "one\ntwo"]):
        with pytest.raises(SystemExit) as exit:
            nbtools.run(handouts.main, bad)
        assert exit.value.code == 2 and capsys.readouterr().err.count("\n") == 1, bad


class FailingBrowser:
    """A stand-in for the browser that fails on the third page it is given."""

    def __init__(self, workdir):
        self.count = 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def typeset(self, text, name):
        self.count += 1
        if self.count == 3:
            raise RuntimeError("the browser stopped")
        return text

    def pdf(self, path, paper):
        raise AssertionError("not reached")


def test_a_failed_build_leaves_every_file_whole(tmp_path, monkeypatch):
    """Pages written before the failure are complete, the one it failed on keeps its old
    content, and no temporary file is left."""
    out = tmp_path / "out"
    third = out / "instructor" / "html" / "03_extracting_quaternions.html"
    third.parent.mkdir(parents=True)
    third.write_text("old", encoding="utf-8")
    from course.handouts import command

    monkeypatch.setattr(command, "Browser", FailingBrowser)
    with pytest.raises(RuntimeError, match="the browser stopped"):
        handouts.build(out)
    assert third.read_text(encoding="utf-8") == "old"
    files = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert files == ["instructor/html/01_relations.html", "instructor/html/02_the_24_matrices.html",
                     "instructor/html/03_extracting_quaternions.html"]
    assert (out / files[0]).read_text(encoding="utf-8").rstrip().endswith("</html>")
