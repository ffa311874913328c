"""The docs name only what exists: README.md, every page of docs/ and pyproject.toml's comments.

Each test reads them all and fails on a name that is stale: a path of the repository that is
not there, a `course.X` or `quatlib.X` (or `ql.X`) that does not import, a command-line
option that the tool it is given to does not take, or a keyboard key that is not the one the
code (JupyterLab's and RISE's shortcuts, or the browser test) says."""

import importlib
import io
import json
import re
import subprocess
import sys
from contextlib import redirect_stdout
from pathlib import Path

import pytest

from conftest import ROOT

PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
TEXTS = {path.relative_to(ROOT).as_posix(): path.read_text(encoding="utf-8") for path in PAGES}
TEXTS["pyproject.toml"] = "\n".join(line.split("#", 1)[1] for line in (
    ROOT / "pyproject.toml").read_text(encoding="utf-8").splitlines() if "#" in line)

CODE = re.compile(r"`([^`\n]+)`")
BLOCK = re.compile(r"```[a-z]*\n(.*?)```", re.S)


def snippets():
    """(page, text) of every inline code span and every line of a code block."""
    for page, text in TEXTS.items():
        for block in BLOCK.findall(text):
            for line in block.splitlines():
                yield page, line
        for span in CODE.findall(BLOCK.sub("", text)):
            yield page, span


# --- paths -------------------------------------------------------------------------------

PATH = re.compile(r"(?<![\w./$-])((?:\.ci|course|quatlib|tests|notebooks|environments|docs|scripts)/"
                  r"[\w./*-]*[\w*]|[\w-]+\.(?:ipynb|toml|txt|md|py|css)\b)")
NOT_OURS = {"environment.txt", "pyproject.toml", "README.md", "results.json", "review.csv",
            "gradebook.csv", "index.html", "requirements.txt"}
"""File names the docs mention that live in a release, an output folder, the autograder's zip
or the root."""


def test_every_path_named_exists():
    missing = []
    for page, snippet in snippets():
        for path in PATH.findall(snippet):
            if "<" in path or path in NOT_OURS and (ROOT / path).exists():
                continue
            if path.endswith((".ipynb", ".css")) and "/" not in path:
                path = f"notebooks/{path}"
            elif "/" not in path and not (ROOT / path).exists():
                found = list(ROOT.glob(f"*/{path}")) + list(ROOT.glob(f"*/*/{path}"))
                if found or path in NOT_OURS:
                    continue
            if not list(ROOT.glob(path.rstrip("/"))):
                missing.append((page, path))
    assert missing == []


def test_every_link_between_pages_exists():
    missing = [(page, link) for page, text in TEXTS.items()
               for link in re.findall(r"\]\(([\w./-]+\.md)\)", text)
               if not ((ROOT / page).parent / link).exists()]
    assert missing == []


# --- modules and names -------------------------------------------------------------------

ALIASES = {"ql": "quatlib", "audit": "course.audit", "demo": "course.demo",
           "plots": "course.plots", "pictures": "course.pictures"}
NAME = re.compile(r"(?<![\w./])((?:course|quatlib|ql|audit|demo|plots|pictures)"
                  r"(?:\.[A-Za-z_]\w*)+)(?![\w/*])")


def resolves(dotted):
    """Whether ``dotted`` (``course.grade``, ``ql.from_matrix``) is a module or a name in one."""
    head, *rest = dotted.split(".")
    parts = ALIASES.get(head, head).split(".") + rest
    for n in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:n]))
        except ImportError:
            continue
        for attribute in parts[n:]:
            if not hasattr(obj, attribute):
                return False
            obj = getattr(obj, attribute)
        return True
    return False


def test_every_module_and_name_imports():
    stale = sorted({(page, name) for page, snippet in snippets()
                    for name in NAME.findall(snippet) if not resolves(name.rstrip("."))})
    assert stale == []


# --- command-line options ----------------------------------------------------------------

TOOLS = ("course.grade", "course.edition", "course.handouts", "course.slides", "course.review",
         "course.export", "course.gradescope")
SCRIPTS = ("tests/benchmark.py", "tests/benchmark_grading.py")
OTHERS = {
    # jupyter, nbconvert, uv, pip, docker, sysctl: other programs' options the docs pass on
    "--allow-root", "--to", "--execute", "--inplace", "--ExecutePreprocessor.record_timing",
    "--universal", "--python-version", "--no-annotate", "--custom-compile-command",
    "--security-opt", "--no-deps", "--IdentityProvider.token", "--ip", "--port",
    "--no-browser", "--help", "--reuid", "--regid", "--init-groups",
}
OPTION = re.compile(r"(?<![\w-])(--[A-Za-z][\w.-]*)")


def help_of(tool):
    """The --help text of a course tool (run in this process) or a script (in a subprocess)."""
    if tool.startswith("course."):
        from course.notebooks import run

        out = io.StringIO()
        with redirect_stdout(out), pytest.raises(SystemExit):
            run(importlib.import_module(tool).main, ["--help"])
        return out.getvalue()
    return subprocess.run([sys.executable, str(ROOT / tool), "--help"], capture_output=True,
                          text=True, cwd=ROOT, check=True).stdout


@pytest.fixture(scope="module")
def options():
    """{tool: the options its --help lists}, and "pytest": pytest's own and its plugins'."""
    found = {tool: set(OPTION.findall(help_of(tool))) for tool in (*TOOLS, *SCRIPTS)}
    pytest_help = subprocess.run([sys.executable, "-m", "pytest", "--help", "-p", "no:xdist"],
                                 capture_output=True, text=True, cwd=ROOT).stdout
    found["pytest"] = set(OPTION.findall(pytest_help)) | {"--numprocesses", "--dist"}
    return found


def test_every_option_is_one_its_tool_takes(options):
    """An option on a line that runs a tool is that tool's; one named in prose is some tool's."""
    anywhere = set().union(*options.values()) | OTHERS
    wrong = []
    for page, snippet in snippets():
        tool = next((t for t in (*TOOLS, *SCRIPTS) if t in snippet), None)
        if tool is None and "pytest" in snippet:
            tool = "pytest"
        for option in OPTION.findall(snippet):
            known = options[tool] | OTHERS if tool else anywhere
            if option not in known:
                wrong.append((page, tool, option))
    assert wrong == []


# --- keyboard keys -----------------------------------------------------------------------

SCHEMAS = Path(sys.prefix) / "share" / "jupyter"
KEYS = {
    "Ctrl+Shift+C": ("schema", "apputils:activate-command-palette", "Accel Shift C"),
    "⌘+Shift+C": ("schema", "apputils:activate-command-palette", "Accel Shift C"),
    "Alt+R": ("schema", "RISE:preview", "Alt R"),
    "⌥+R": ("schema", "RISE:preview", "Alt R"),
    "s": ("browser test", "check_the_speaker_view", 'rise.keyboard.press("s")'),
}
"""Every key the docs give, and where the code says it: a shortcut of JupyterLab's or RISE's
settings schemas (Accel is Ctrl, or ⌘ on a Mac), or the key the browser test presses."""

COMBO = re.compile(r"(?<![\w+])((?:Ctrl|Alt|Shift|⌘|⌥)(?:\+[A-Z⌘⌥a-z]+)+)")
BOLD_KEY = re.compile(r"(?:(?:[Pp]ress|with|key) \*\*(\S)\*\*|[`*](\S)[`*]{1,2} opens)")


def shortcuts():
    """{command: [keys, ...]} from every installed settings schema."""
    found = {}
    for schema in SCHEMAS.rglob("*.json"):
        if "schemas" not in schema.parts:
            continue
        try:
            entries = json.loads(schema.read_text(encoding="utf-8")).get("jupyter.lab.shortcuts", [])
        except (ValueError, AttributeError, UnicodeDecodeError):
            continue
        for entry in entries:
            found.setdefault(entry.get("command"), []).extend(entry.get("keys", []))
    return found


def test_every_key_is_what_the_code_says():
    named = {key for text in TEXTS.values()
             for key in COMBO.findall(text) + [a or b for a, b in BOLD_KEY.findall(text)]}
    assert named <= set(KEYS), named - set(KEYS)
    bindings = shortcuts()
    browser = (ROOT / "tests" / "test_browser.py").read_text(encoding="utf-8")
    for key in named:
        where, what, expected = KEYS[key]
        if where == "schema":
            assert expected in bindings.get(what, []), (key, what, bindings.get(what))
        else:
            assert expected in browser, (key, what)
