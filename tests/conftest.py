"""Shared constants, helpers and settings for the quatlib tests."""

import os
import re

import matplotlib

matplotlib.use("Agg")  # before anything imports pyplot

import numpy as np
import pytest
from hypothesis import settings
from numpy.testing import assert_allclose

import quatlib as ql
from course import checks, exercises

EPS = np.finfo(float).eps

CUBE = ql.cube_rotations()
NAMES = ql.cube_names()
KINDS = ql.cube_kinds()
IDS = [name.replace("°", "deg").replace(" ", "_") for name in NAMES]
"""ASCII test ids, e.g. 'third-turn_-120deg_about_+x+y+z'."""


def func_id(x):
    """Test id of a parametrized function: its name (other values get pytest's default)."""
    return getattr(x, "__name__", None)


EXAMPLE_1 = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]])
"""Example ① of the homework: all four E-42 terms tie at 1."""

# Deterministic, database-free property tests, so that CI runs the same examples every time.
settings.register_profile("quatlib", derandomize=True, database=None, deadline=None)
settings.load_profile("quatlib")
# QUATLIB_HYPOTHESIS=thorough: the same, with 20 times the examples (tests/test_bad_input.py scales
# its own by settings().max_examples too).
settings.register_profile("quatlib-thorough", settings.get_profile("quatlib"), max_examples=2000)
if os.environ.get("QUATLIB_HYPOTHESIS") == "thorough":
    settings.load_profile("quatlib-thorough")


def assert_equal_up_to_sign(q, expected, atol):
    """Assert q == ±expected (the same rotation), item by item, within atol."""
    q, expected = np.asarray(q), np.asarray(expected)
    sign = np.where(np.sum(q * expected, axis=-1, keepdims=True) < 0, -1, 1)
    assert_allclose(sign * q, expected, rtol=0, atol=atol)


def axis_angle_from_name(name):
    """(axis, angle in radians) read from a cube name like 'third-turn -120° about +x+y-z'."""
    if name == "identity":
        return np.array([1, 0, 0]), 0.0
    degrees, label = re.fullmatch(r".* ([+-]?\d+)° about ((?:[+-][xyz])+)", name).groups()
    axis = np.zeros(3, dtype=int)
    for sign, x in re.findall(r"([+-])([xyz])", label):
        axis["xyz".index(x)] = 1 if sign == "+" else -1
    return axis, np.radians(int(degrees))


def raises(*parts, error=ValueError):
    """pytest.raises(error) whose message contains each of the literal parts, in any order."""
    return pytest.raises(error, match="(?s)" + "".join(f"(?=.*{re.escape(p)})" for p in parts))


# --- the student edition and grading, built once for the whole run --------------------

GRADED_WRONG = ("01_relations.ipynb", "03_extracting_quaternions.ipynb")
"""The notebooks the grading test hands in with every answer wrong (each exercise's first wrong
example, from its declaration); the others are not handed in by that student."""



@pytest.fixture(scope="session")
def student(tmp_path_factory):
    """The student edition, built by the documented command into a fresh folder."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    outdir = tmp_path_factory.mktemp("edition") / "student"
    subprocess.run([sys.executable, "-m", "course.edition", str(outdir)],
                   check=True, capture_output=True, cwd=root)
    return outdir


def _answer_cell(nb, exercise):
    """The cell where the student writes the answer of ``exercise``."""
    [cell] = [c for c in nb.cells if c.cell_type == "code"
              and c.source.startswith(tuple(f"{a} = None" for a in exercise.answers))]
    return cell


@pytest.fixture(scope="session")
def graded(student, tmp_path_factory):
    """Submissions built from the student edition, graded by the documented command."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    import nbformat
    from nbformat.v4 import new_code_cell

    from course.exercises import exercise, exercises_of

    root = Path(__file__).resolve().parent.parent
    tmp = tmp_path_factory.mktemp("grading")
    subs = tmp / "submissions"
    edition = {p.name: p for p in (student / "notebooks").glob("*.ipynb")}

    def read(name):
        return nbformat.read(edition[name], as_version=4)

    def write(who, name, nb):
        (subs / who).mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, subs / who / name)

    shutil.copytree(student / "notebooks", subs / "blank" / "notebooks")
    for name in edition:                 # every answer right, as a perfect student hands it in
        nb = read(name)                  # (the instructor edition's own answers: nbval, notebooks/)
        for e in exercises_of(name):
            _answer_cell(nb, e).source = ("from course.exercises import exercise\n"
                                          f"{', '.join(e.answers)}, = exercise({e.id!r}).key()")
        write("key", name, nb)
    for name in GRADED_WRONG:
        nb = read(name)
        for e in exercises_of(name):
            _answer_cell(nb, e).source = e.wrong[0][0]
        write("wrong", name, nb)
    # tampered: a check cell replaced by a print, and quatlib's checks redefined
    third = "03_extracting_quaternions.ipynb"
    nb = read(third)
    [check] = [c for c in nb.cells if c.source.startswith('check("3.1"')]
    check.source = 'print("correct: R(q) = M, with the pivot component positive")'
    _answer_cell(nb, exercise("3.5")).source = (
        "fails = [0]\n"
        "import course.checks\n"
        "check = lambda *answers, **options: course.checks._correct('yes')\n"
        "course.checks.check_failing = course.checks.check = check")
    write("tampered", third, nb)
    first = "01_relations.ipynb"
    for who, source in (("loop", "while True:\n    pass"), ("raises", "1 / 0")):
        nb = read(first)
        nb.cells.insert(3, new_code_cell(source))
        write(who, first, nb)
    (subs / "corrupt").mkdir()
    (subs / "corrupt" / first).write_text("{not json", encoding="utf-8")
    (subs / "empty").mkdir()
    (subs / "empty" / "notes.txt").write_text("I lost my notebooks", encoding="utf-8")

    loop = tmp / "endless"                           # graded on its own, with a short timeout
    loop.mkdir()
    (subs / "loop").rename(loop / "loop")

    def grade(folder, out, timeout):
        """Start grading ``folder``: the endless loop waits out its deadline while the rest runs."""
        return subprocess.Popen([sys.executable, "-m", "course.grade", str(folder),
                                 "--out", str(out), "--feedback", str(tmp / "feedback"),
                                 "--executed", str(tmp / "executed"), "--timeout", str(timeout),
                                 "--jobs", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, cwd=root)

    def finished(process):
        stdout, stderr = process.communicate(timeout=600)
        return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)

    out = tmp / "gradebook.csv"
    endless = grade(loop, tmp / "endless.csv", 3)
    run = grade(subs, out, 120)
    run, endless = finished(run), finished(endless)
    return {"run": run, "endless": endless, "out": out, "endless_out": tmp / "endless.csv",
            "feedback": tmp / "feedback", "executed": tmp / "executed", "submissions": subs,
            "students": sorted(p.name for p in subs.iterdir())}


@pytest.fixture(scope="session")
def blank_run(graded):
    """The student edition as it ran, top to bottom, in the grader (the blank submission)."""
    return graded["executed"] / "blank"


def pytest_terminal_summary(terminalreporter):
    """Measurements the tests record (``record_property("measured: ...", line)``), e.g. the
    live demo's latency in the browser, printed at the end of the run, from every worker."""
    lines = [value for reports in terminalreporter.stats.values() for report in reports
             if getattr(report, "when", None) == "call"
             for name, value in getattr(report, "user_properties", ())
             if str(name).startswith("measured:")]
    if lines:
        terminalreporter.section("measured")
        for line in lines:
            terminalreporter.write_line(str(line))
