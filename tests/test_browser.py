"""Every notebook in JupyterLab, in a real browser: it runs, shows no error, draws its figures;
and in notebook 05, the arrow keys on the angle slider change the quaternion and the figure
shown, in JupyterLab and in the RISE slideshow (where the deck stays on its slide and every
slide fits 1280 × 720), and 20 slider steps are timed from the key press to the new figure.

JupyterLab serves a temporary copy of notebooks/ (running cells and autosaving there leave the
committed notebooks alone) on 127.0.0.1, a free port, with a random token. It is loaded once,
in one page, and each notebook is opened there in turn (``window.jupyterapp``, exposed for the
test) and closed with its kernel afterwards. Playwright drives
Debian's chromium (`apt-get install chromium`); no browser is ever downloaded. Screenshots go
to screenshots/ (ignored by git). Without chromium the test is skipped, unless
QUATLIB_BROWSER=required (as .ci/run sets it), when it fails.
"""

import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import quatlib as ql

pytestmark = pytest.mark.browser

ROOT = Path(__file__).parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
SCREENSHOTS = ROOT / "screenshots"
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]
SETTINGS = {   # JupyterLab user settings for the test: no news toast, every cell in the DOM
    "@jupyterlab/apputils-extension/notification": {"fetchNews": "false",
                                                    "checkForUpdates": False},
    "@jupyterlab/notebook-extension/tracker": {"windowingMode": "none"},
}
RUN_TIMEOUT_MS = 180_000
Q_LINE = re.compile(r"q by E\.2\.3 \(pivot q_[sijk]\): \(([^)]*)\)")


@pytest.fixture(scope="module")
def chromium():
    path = shutil.which("chromium")
    if path is None:
        reason = "Debian's chromium is not on PATH (apt-get install chromium)"
        if os.environ.get("QUATLIB_BROWSER") == "required":
            pytest.fail(f"QUATLIB_BROWSER=required, but {reason}")
        pytest.skip(f"{reason}; set QUATLIB_BROWSER=required to make this a failure")
    return path


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def lab(chromium, tmp_path_factory):
    """(base URL, token) of a JupyterLab serving a copy of the notebooks; stopped afterwards."""
    tmp = tmp_path_factory.mktemp("lab")
    root = tmp / "notebooks"
    shutil.copytree(ROOT / "notebooks", root, ignore=shutil.ignore_patterns(".ipynb_checkpoints"))
    for name, values in SETTINGS.items():
        path = tmp / "settings" / f"{name}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values), encoding="utf-8")
    env = {**os.environ, "JUPYTERLAB_SETTINGS_DIR": str(tmp / "settings"),
           "JUPYTERLAB_WORKSPACES_DIR": str(tmp / "workspaces"),
           "JUPYTER_RUNTIME_DIR": str(tmp / "runtime")}
    port, token = free_port(), secrets.token_hex(16)
    log = open(tmp / "lab.log", "w+", encoding="utf-8")
    server = subprocess.Popen(
        [sys.executable, "-m", "jupyter", "lab", "--no-browser", "--ip=127.0.0.1",
         f"--port={port}", f"--IdentityProvider.token={token}", "--allow-root",
         f"--ServerApp.root_dir={root}", "--LabApp.expose_app_in_browser=True"],
        stdout=log, stderr=subprocess.STDOUT, env=env)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                with urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2):
                    break
            except OSError:
                if server.poll() is not None or time.monotonic() > deadline:
                    log.seek(0)
                    pytest.fail(f"JupyterLab did not answer on {base} within 60 s:\n{log.read()}")
                time.sleep(0.25)
        yield base, token
    finally:
        server.terminate()
        try:
            server.wait(timeout=15)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()
        log.close()


@pytest.fixture(scope="module")
def browser(chromium):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=chromium, args=CHROMIUM_FLAGS)
        yield browser
        browser.close()


@pytest.fixture(scope="module")
def lab_page(browser, lab):
    """One browser page with JupyterLab loaded once; each test opens its notebook in it."""
    base, token = lab
    context = browser.new_context(viewport={"width": 1400, "height": 1000})
    page = context.new_page()
    page.goto(f"{base}/lab?reset&token={token}")             # reset: no tabs from before
    page.wait_for_function("() => window.jupyterapp !== undefined", timeout=RUN_TIMEOUT_MS)
    page.evaluate("() => window.jupyterapp.restored")
    yield page
    context.close()


@pytest.fixture
def page(lab_page, lab):
    """The JupyterLab page; afterwards every tab is closed and every kernel shut down."""
    yield lab_page
    lab_page.evaluate("""async () => {                      // saved first: no "save?" dialog
        await window.jupyterapp.commands.execute('docmanager:save-all');
        await window.jupyterapp.commands.execute('application:close-all');
    }""")
    lab_page.wait_for_selector(".jp-NotebookPanel", state="detached")
    base, token = lab
    for session in api(base, token, "sessions"):
        api(base, token, f"sessions/{session['id']}", method="DELETE")


def api(base, token, path, method="GET"):
    request = urllib.request.Request(f"{base}/api/{path}?token={token}", method=method)
    with urllib.request.urlopen(request, timeout=10) as response:
        return json.loads(response.read() or "null")


def menu(page, *labels):
    """Click through the menu bar, e.g. menu(page, "Run", "Run All Cells")."""
    page.locator(".lm-MenuBar-itemLabel", has_text=re.compile(f"^{labels[0]}$")).click()
    for label in labels[1:]:
        page.locator(".lm-Menu-itemLabel", has_text=re.compile(f"^{re.escape(label)}$")).click()


PROMPTS = """() => [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]
                   .map(p => p.textContent.trim())"""


def run_all_cells(page, base, token, name):
    """Open notebook ``name``, clear its stored outputs, run all its cells from the Run menu,
    and wait until every cell has run, or the run stopped at an error. Returns the prompts."""
    page.evaluate("name => window.jupyterapp.commands.execute('docmanager:open', {path: name})", name)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                           timeout=RUN_TIMEOUT_MS)
    deadline = time.monotonic() + 60           # the kernel may be replaced once while it starts
    while not [s for s in api(base, token, "sessions") if s["path"] == name
               and s["kernel"]["execution_state"] == "idle"] or len(api(base, token, "kernels")) != 1:
        assert time.monotonic() < deadline, f"the kernel of {name} did not settle in 60 s"
        time.sleep(0.25)
    menu(page, "Edit", "Clear Outputs of All Cells")
    menu(page, "Run", "Run All Cells")
    page.wait_for_function(
        """() => {
            const prompts = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]
                            .map(p => p.textContent);
            const stopped = document.querySelector('[data-mime-type="application/vnd.jupyter.stderr"]')
                            && !prompts.some(p => p.includes('*'));
            return stopped || (prompts.length > 0 && prompts.every(p => /\\[\\d+\\]/.test(p)));
        }""", timeout=RUN_TIMEOUT_MS)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']",
                           timeout=RUN_TIMEOUT_MS)
    return page.evaluate(PROMPTS)


def stored_figures(path):
    """How many figures the committed notebook stores in its outputs."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    return sum("image/png" in output.get("data", {})
               for cell in nb["cells"] for output in cell.get("outputs", []))


def shown_q(page):
    """The quaternion notebook 05 shows, as numbers, and the text it was read from."""
    text = page.locator(".quatlib-live-summary").inner_text()
    return np.array([float(x) for x in Q_LINE.search(text).group(1).split(",")]), text


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs_in_the_browser(page, lab, path, record_property):
    base, token = lab
    SCREENSHOTS.mkdir(exist_ok=True)
    try:
        prompts = run_all_cells(page, base, token, path.name)
    finally:
        page.screenshot(path=SCREENSHOTS / f"{path.stem}.png")
    stderr = page.locator('[data-mime-type="application/vnd.jupyter.stderr"]')
    assert stderr.count() == 0, f"{path.name} shows errors or warnings:\n" + "\n---\n".join(
        stderr.all_inner_texts())
    assert prompts == [f"[{n}]:" for n in range(1, len(prompts) + 1)]

    images = page.locator(".jp-RenderedImage img")
    assert images.count() >= stored_figures(path), f"{path.name} shows fewer figures than it stores"
    page.wait_for_function("""() => [...document.querySelectorAll('.jp-RenderedImage img')]
                                     .every(img => img.complete)""")
    widths = images.evaluate_all("images => images.map(img => img.naturalWidth)")
    assert all(w > 0 for w in widths), f"{path.name}: figures that did not render: {widths}"

    if path.name.startswith("05_"):
        check_the_live_demo(page, path)
        measure_the_live_demo(page, "JupyterLab", record_property)
        rise = open_the_slideshow(page)
        try:
            check_the_live_demo_in_the_slideshow(rise, path)
            measure_the_live_demo(rise, "the slideshow", record_property)
            check_the_demo_deck_fits(rise, path)
        finally:
            rise.close()


# --- notebook 05, the live demo -----------------------------------------------------------

DEMO_AXIS = (165, -32)
"""The sliders' azimuth and elevation, as notebook 05 sets them."""

LATENCY_CHANGES = 20
LATENCY_GOAL_MS = (150, 300)
"""The goal for a slider change to the updated figure in the browser: median, 95th percentile."""
LATENCY_BOUND_MS = 1000
"""What the test asserts, 95th percentile: only a broken in-place update (a full redraw, a
figure sent twice) is this slow; the goal is judged from the printed measurement."""

WATCH_THE_FIGURE = """() => {      // times each key press to the next new figure painted
    const watch = window.quatlibWatch = {pressed: null, times: []};
    window.addEventListener('keydown', () => { watch.pressed = performance.now(); }, true);
    document.addEventListener('load', event => {        // each figure is a new <img>
        if (!event.target.matches('img.quatlib-live-figure') || watch.pressed === null) return;
        const pressed = watch.pressed;
        watch.pressed = null;
        requestAnimationFrame(() => watch.times.push(performance.now() - pressed));
    }, true);
}"""


def angle_slider(page):
    return page.locator(".widget-slider", has=page.locator("label", has_text="angle θ"))


def expected_q(degrees):
    a, e = np.radians(DEMO_AXIS)
    axis = [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    return ql.demo_state(axis=axis, angle=np.radians(degrees))["q"]


def press_and_follow(page, presses, key="ArrowRight"):
    """Focus the angle slider, press ``key`` that many times; wait until the figure and the
    text show the new angle. Returns (angle before, after)."""
    slider = angle_slider(page)
    readout = slider.locator(".widget-readout")
    before = float(readout.inner_text())
    src = page.locator("img.quatlib-live-figure").get_attribute("src")
    slider.locator(".noUi-handle").focus()
    for _ in range(presses):
        page.keyboard.press(key)
    after = float(readout.inner_text())
    assert after != before, f"{presses} presses of {key} left the angle at {before}"
    page.wait_for_function("text => document.querySelector('.quatlib-live-summary')"
                           ".innerText.startsWith(text)", arg=f"{after:g}° about", timeout=30_000)
    page.wait_for_function("src => { const img = document.querySelector('img.quatlib-live-figure');"
                           " return img.src !== src && img.complete && img.naturalWidth > 0; }",
                           arg=src, timeout=30_000)
    return before, after


def check_the_live_demo(page, path):
    """In JupyterLab: the demo shows its figure, with alt text; three presses of → on the
    focused angle slider move it by 0.03°, and the quaternion and the figure follow."""
    figure = page.locator("img.quatlib-live-figure")
    assert figure.count() == 1
    assert figure.get_attribute("alt").startswith("Bar chart of the four E-42 terms")
    q_before, _ = shown_q(page)
    before, after = press_and_follow(page, 3)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']")
    q_after, text = shown_q(page)
    angle_slider(page).scroll_into_view_if_needed()
    page.screenshot(path=SCREENSHOTS / f"{path.stem}-slider.png")
    assert after == pytest.approx(before + 0.03)
    assert not np.allclose(q_after, q_before, rtol=0, atol=1e-6)
    np.testing.assert_allclose(q_after, expected_q(after), rtol=0, atol=5e-7)
    assert f"{after:g}°" in figure.get_attribute("alt")


def measure_the_live_demo(page, where, record_property):
    """20 presses of → on the focused angle slider, each timed in the page from the key
    press to the new figure loaded and painted; prints and records median and 95th percentile."""
    slider = angle_slider(page)
    slider.locator(".noUi-handle").focus()
    page.evaluate(WATCH_THE_FIGURE)
    for n in range(1, LATENCY_CHANGES + 1):
        page.keyboard.press("ArrowRight")
        page.wait_for_function("n => window.quatlibWatch.times.length >= n", arg=n,
                               timeout=30_000)
    times = np.array(page.evaluate("() => window.quatlibWatch.times"))
    median, p95 = np.median(times), np.percentile(times, 95)
    goal = "met" if median <= LATENCY_GOAL_MS[0] and p95 <= LATENCY_GOAL_MS[1] else "NOT met"
    line = (f"slider change to new figure in {where}, {len(times)} changes: median "
            f"{median:.0f} ms, 95th percentile {p95:.0f} ms (goal {LATENCY_GOAL_MS[0]} and "
            f"{LATENCY_GOAL_MS[1]} ms: {goal}; load average {os.getloadavg()[0]:.2f})")
    print(line)
    record_property(f"measured: demo latency in {where}", line)
    assert p95 < LATENCY_BOUND_MS, line


def open_the_slideshow(page):
    """The RISE slideshow of the open notebook, in a page of its own at 1280 × 720."""
    with page.context.expect_page() as opened:            # it saves the notebook, then opens
        page.evaluate("() => { window.jupyterapp.commands.execute('RISE:slideshow'); }")
    rise = opened.value
    rise.set_viewport_size({"width": 1280, "height": 720})
    rise.wait_for_selector(".reveal .slides", timeout=RUN_TIMEOUT_MS)
    rise.wait_for_function("() => [...document.querySelectorAll('img.quatlib-live-figure')]"
                           ".some(img => img.complete && img.naturalWidth > 0)", timeout=60_000)
    [demo] = [at for at in slide_indices(rise) if at[2]]
    go_to_slide(rise, demo, settle_ms=1000)
    angle_slider(rise).wait_for(timeout=60_000)
    return rise


PRESENT = """() => [...document.querySelectorAll('.reveal .slides > section')].flatMap((top, h) => {
    const inner = [...top.querySelectorAll(':scope > section')];
    return (inner.length ? inner : [top]).map((s, v) => [h, v, s.classList.contains('present')]);
}).filter(at => at[2]).map(at => at.slice(0, 2))"""

SLIDES = """() => [...document.querySelectorAll('.reveal .slides > section')].flatMap((top, h) => {
    const inner = [...top.querySelectorAll(':scope > section')];
    return (inner.length ? inner : [top]).map((s, v) =>
        [h, v, s.querySelector('img.quatlib-live-figure') !== null]);
})"""


def slide_indices(rise):
    """[(h, v, whether it is the demo's slide)] of every slide of the deck, in order."""
    return [tuple(at) for at in rise.evaluate(SLIDES)]


def go_to_slide(rise, at, settle_ms=100):
    """Show slide ``at`` = (h, v, ...), through the URL (reveal.js is not a global here), and
    wait ``settle_ms`` more (the slide transition takes about 1 s; sizes do not depend on it,
    positions on the page do)."""
    h, v = at[:2]
    rise.evaluate(f"() => {{ window.location.hash = '#/{h}/{v}'; }}")
    rise.wait_for_function("""([h, v]) => {
        const top = document.querySelectorAll('.reveal .slides > section')[h];
        const inner = top.querySelectorAll(':scope > section');
        const s = inner.length ? inner[v] : top;
        return s.classList.contains('present') && getComputedStyle(s).display !== 'none';
    }""", arg=[h, v], timeout=10_000)
    rise.wait_for_timeout(settle_ms)


def check_the_live_demo_in_the_slideshow(rise, path):
    """In the slideshow: the widgets render (not as text, rise#119); the focused angle slider
    takes the arrow keys (three presses of →: 0.03° more, and the deck stays on its slide);
    the quaternion and the figure follow."""
    assert rise.locator(".jp-OutputArea-output", has_text="HBox(children").count() == 0
    slide = rise.evaluate(PRESENT)
    before, after = press_and_follow(rise, 3)
    rise.wait_for_timeout(300)                 # a slide change, if any, has started by now
    assert rise.evaluate(PRESENT) == slide, "the deck moved"
    assert after == pytest.approx(before + 0.03)
    q, _ = shown_q(rise)
    np.testing.assert_allclose(q, expected_q(after), rtol=0, atol=5e-7)
    rise.screenshot(path=SCREENSHOTS / f"{path.stem}-slideshow.png")
    in_view(rise)
    rise.locator(".reveal .controls .navigate-right").click()   # the deck's › button moves on
    rise.wait_for_function(f"() => JSON.stringify(({PRESENT})()) !== '{json.dumps(slide)}'",
                           timeout=10_000)
    assert float(angle_slider(rise).locator(".widget-readout").inner_text()) == after


def in_view(rise):
    """The demo's controls and figure are within the 1280 × 720 page."""
    for selector in (".widget-dropdown", ".widget-slider", "img.quatlib-live-figure"):
        box = rise.locator(selector).first.bounding_box()
        assert box["y"] >= 0 and box["y"] + box["height"] <= 720, (selector, box)


FIT = """() => {
    const s = document.querySelector('.reveal .slides section.present:not(.stack)');
    return {text: s.innerText.slice(0, 60), height: [s.scrollHeight, s.clientHeight],
            width: [s.scrollWidth, s.clientWidth]};
}"""


def check_the_demo_deck_fits(rise, path):
    """Every slide of the deck, at 1280 × 720, needs no scrolling (its content is no taller
    or wider than the slide); the demo's slide shows the controls and the figure together."""
    slides, overflowing = slide_indices(rise), []
    for at in slides:
        go_to_slide(rise, at, settle_ms=1000 if at[2] else 100)
        fit = rise.evaluate(FIT)
        if fit["height"][0] > fit["height"][1] or fit["width"][0] > fit["width"][1]:
            overflowing.append(fit)
        if at[2]:                                  # the demo: controls and figure in view
            rise.screenshot(path=SCREENSHOTS / f"{path.stem}-slideshow-demo.png")
            in_view(rise)
    assert len(slides) >= 5
    assert not overflowing, f"slides that do not fit 1280 × 720: {overflowing}"
