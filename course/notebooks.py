"""What the course scripts share: reading notebooks with a clear error, writing files
atomically, and command lines that end with one line, never a traceback.

A file is written to a temporary file in the same folder, then renamed over the target
(``os.replace``): a failure half-way leaves the old file as it was, never a 0-byte one.
"""

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

# nbformat checks notebooks with jsonschema, which imports the optional URI-syntax module
# rfc3987_syntax when it is installed (JupyterLab brings it) and builds its grammar: 1.2 s of
# every tool's start, for a format no notebook uses. The tools do without it; the sandbox's
# runner does the same. Every tool imports nbformat from here.
sys.modules.setdefault("rfc3987_syntax", None)
import nbformat  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
"""The pack's folder, found from this package (installed in place with ``pip install -e .``), so
that the tools run from any folder."""

NOTEBOOKS = ROOT / "notebooks"
"""The instructor's notebooks."""


def packages():
    """The folders of the packages quatlib and course, as installed (the pack's own)."""
    import course
    import quatlib
    return [Path(quatlib.__path__[0]), Path(course.__path__[0])]

NOTES = "notes"
"""The tag of a speaker-notes cell (what to say, what to click, what the class should notice):
slides.py gives it RISE's slide type "notes", the student edition drops it, the instructor's
HTML handouts show it."""


def is_notes(cell):
    """Whether ``cell`` is a speaker-notes cell: a markdown cell tagged `NOTES`."""
    return cell.cell_type == "markdown" and NOTES in cell.metadata.get("tags", [])


class UsageError(Exception):
    """Bad arguments or a bad input file: the command says so in one line and exits 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (a UsageError), not usage and error, and
    whose --help shows the description as written (the script's docstring)."""

    def __init__(self, **options):
        super().__init__(formatter_class=argparse.RawDescriptionHelpFormatter, **options)

    def error(self, message):
        raise UsageError(f"{message} (see --help)")


def read_notebook(path):
    """The notebook at ``path``, read and validated (nbformat v4), or UsageError saying why not."""
    path = Path(path)
    try:
        with open(path, encoding="utf-8") as f:
            nb = nbformat.read(f, as_version=4)
        nbformat.validate(nb)
        nbformat.writes(nb).encode("utf-8")              # a lone surrogate cannot be written
    except FileNotFoundError:
        raise UsageError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise UsageError(f"{path}: a folder, not a notebook") from None
    except (OSError, UnicodeError, json.JSONDecodeError, nbformat.ValidationError,
            nbformat.reader.NotJSONError, AttributeError, KeyError, TypeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise UsageError(f"{path}: not a valid notebook ({first})") from None
    return nb


def refuse_overlap(outdir, what, default=None):
    """UsageError if ``outdir`` is, contains or lies inside a folder of the instructor's
    (notebooks/, quatlib/, course/), or exists and is not a folder. ``what`` is what would be written
    there ("the student edition"), ``default`` the folder to suggest instead (None: the command
    has no default)."""
    out = Path(outdir).resolve()
    suggestion = f" (the default is {default})" if default else ""
    for folder in (NOTEBOOKS, *packages()):
        mine = folder.resolve()
        if out == mine or mine in out.parents or out in mine.parents:
            raise UsageError(f"refusing to write {what} to {outdir}: it is, contains "
                             f"or lies inside {folder}, which holds the instructor's files; "
                             f"choose another folder{suggestion}")
    if out.exists() and not out.is_dir():
        raise UsageError(f"{outdir} exists and is not a folder")


def write_atomic(path, text):
    """Write ``text`` (str, as UTF-8, or bytes) to ``path`` through a temporary file and a
    rename."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        if isinstance(text, bytes):
            f = os.fdopen(fd, "wb")
        else:
            f = os.fdopen(fd, "w", encoding="utf-8", newline="\n")
        with f:
            f.write(text)
        os.chmod(tmp, _mode(path))
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _mode(path):
    """The permissions of a file written to ``path``: those it had, or the umask's for a new
    file (a temporary file is created 0600, for its owner only)."""
    try:
        return os.stat(path).st_mode & 0o777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_notebook(path, nb):
    """Validate ``nb`` and write it to ``path`` atomically, as JupyterLab saves it."""
    nbformat.validate(nb)
    text = nbformat.writes(nb)
    write_atomic(path, text if text.endswith("\n") else text + "\n")


def run(main, argv=None):
    """Call ``main(argv)``; on UsageError print ``error: ...`` on one line and exit 2."""
    try:
        return main(argv)
    except UsageError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
