"""The browser of the build: one headless chromium (Playwright), where MathJax 2.7 typesets
each page's math, the fonts it uses are embedded, every script is dropped, and the pages are
printed to PDF; every request but a local file fails the build."""

import base64
import re
import shutil
from pathlib import Path

from ..notebooks import UsageError, write_atomic
from .pages import template_text


LAUNCH_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--no-first-run"]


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
