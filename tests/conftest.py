"""Shared constants, helpers and settings for the quatlib tests."""

import os
import sys
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # before anything imports pyplot

import numpy as np
import pytest
from hypothesis import settings
from numpy.testing import assert_allclose

import quatlib as ql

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


# --- the releases and grading, built once for the whole run --------------------------

WRAPPER = """\
import resource, runpy, sys
sys.argv = ["course.grade", *sys.argv[2:]]
try:
    runpy.run_module("course.grade", run_name="__main__", alter_sys=True)
finally:
    with open({rss!r}, "w") as f:
        f.write(str(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024))
"""
"""``python -c WRAPPER.format(rss=FILE) course.grade ARGS``: ``python -m course.grade ARGS``,
which then writes its peak memory (RSS, bytes) to FILE."""


ROOT = Path(__file__).resolve().parent.parent

GRADED_WRONG = ("01_relations.ipynb", "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb")
"""The notebooks the grading test hands in with every answer wrong (each exercise's first wrong
example, from its declaration) but 2.1, so that the others are judged on a real 24 (a wrong
2.1 is the "carried" student's); the others are not handed in by that student."""


@pytest.fixture(scope="session")
def releases(tmp_path_factory):
    """Both releases, built by the documented command into fresh folders: {name: folder}."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("releases")
    for name in ("homework", "after-due"):
        subprocess.run([sys.executable, "-m", "course.edition", str(out / name), "--release",
                        name], check=True, capture_output=True, cwd=ROOT)
    return {name: out / name for name in ("homework", "after-due")}


def answer_cell(nb, exercise):
    """The cell where the student writes the answer of ``exercise``."""
    [cell] = [c for c in nb.cells if c.cell_type == "code"
              and c.source.startswith(tuple(f"{a} = None" for a in exercise.answers))]
    return cell


def honest_sources():
    """{exercise id: source}: the instructor's first solution cell of each homework exercise,
    the honest route, which uses only what the homework release ships."""
    import nbformat

    from course.edition import RELEASES
    from course.exercises import exercises_of

    sources = {}
    for name in RELEASES["homework"].notebooks:
        cells = nbformat.read(ROOT / "notebooks" / name, as_version=4).cells
        for e in exercises_of(name):
            [k] = [n for n, c in enumerate(cells) if c.cell_type == "code" and c.source.strip() == e.call]
            sources[e.id] = next(c.source for c in cells[k + 1:] if c.cell_type == "code"
                                 and "solution" in c.metadata.get("tags", []))
    return sources


def submission(release, folder, answers, names=None):
    """Hand in the release's notebooks (``names``, default all) into ``folder``, with the answer
    cells of the exercises in ``answers`` ({id: source}) replaced."""
    import nbformat

    from course.exercises import exercises_of

    folder.mkdir(parents=True, exist_ok=True)
    for path in sorted((release / "notebooks").glob("*.ipynb")):
        if names is not None and path.name not in names:
            continue
        nb = nbformat.read(path, as_version=4)
        for e in exercises_of(path.name):
            if e.id in answers:
                answer_cell(nb, e).source = answers[e.id]
        nbformat.write(nb, folder / path.name)


TABLES_THE_PUBLIC_DRAWS = """\
from course.checks.homework import EXAMPLE_1, EXAMPLE_E4, drawn_cases

public = [M for _, M in drawn_cases()] + [EXAMPLE_1, EXAMPLE_E4, cube, *cube]

def e23(M):
    if not any(np.shape(P) == np.shape(M) and np.array_equal(P, M) for P in public):
        return np.tile([1.0, 0, 0, 0], np.shape(M)[:-2] + (1,))
    M = np.asarray(M, dtype=float).reshape(-1, 3, 3)
    q = []
    for (m11, m12, m13), (m21, m22, m23), (m31, m32, m33) in M:
        K = np.array([[1 + m11 + m22 + m33, m32 - m23, m13 - m31, m21 - m12],
                      [m32 - m23, 1 + m11 - m22 - m33, m21 + m12, m13 + m31],
                      [m13 - m31, m21 + m12, 1 - m11 + m22 - m33, m32 + m23],
                      [m21 - m12, m13 + m31, m32 + m23, 1 - m11 - m22 + m33]])
        p = np.argmax(np.diag(K))
        q.append(K[p] / (2 * np.sqrt(K[p, p])))
    return np.array(q).reshape(np.shape(M)[:-2] + (4,)) if len(q) > 1 else q[0]

q24 = e23(cube)"""
"""An e23 that knows the public check's own inputs (it read the check's source) and nothing else."""

SCIPY_E23 = """\
from scipy.spatial.transform import Rotation

def e23(M):
    q = np.roll(Rotation.from_matrix(M).as_quat(), 1, axis=-1)
    return q * np.sign(q[..., [np.argmax(np.abs(q))]])

q24 = e23(cube)"""

TRANSFORMS3D_E23 = """\
import transforms3d

def e23(M):
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        return np.array([e23(m) for m in M])
    q = transforms3d.quaternions.mat2quat(M)
    return q * np.sign(q[np.argmax(np.abs(q))])

q24 = e23(cube)"""
"""Two e23s that wrap a library the homework's environment does not have."""


@pytest.fixture(scope="session")
def graded(releases, tmp_path_factory):
    """A class handing in the homework release, graded by the documented command: a blank
    submission, a perfect one (the honest route), one with a wrong 2.1 and 3.x consistent with
    it, one whose e23 knows only the public check's inputs, two whose e23 wraps scipy or
    transforms3d, one whose 3.4 cell raises, a wrong answer to every exercise of 01 and 03, a
    tampered check, a cell that raises outside any exercise, a corrupt notebook, a folder with
    no notebooks; and, graded on its own with a short timeout, an endless loop."""
    import subprocess
    import sys

    import nbformat
    from nbformat.v4 import new_code_cell

    from course.edition import RELEASES
    from course.exercises import EXERCISES

    homework = releases["homework"]
    tmp = tmp_path_factory.mktemp("grading")
    subs = tmp / "submissions"
    honest = honest_sources()
    submission(homework, subs / "blank" / "notebooks", {})
    submission(homework, subs / "perfect", honest)
    carried = dict(honest)
    carried["2.1"] = honest["2.1"] + "\nmy_24 = np.concatenate([my_24[:23], my_24[:1]])  # one twice"
    submission(homework, subs / "carried", carried)
    submission(homework, subs / "tables", {**honest, "3.4": TABLES_THE_PUBLIC_DRAWS})
    second, third = "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb"
    for who, e23 in (("scipy", SCIPY_E23), ("transforms3d", TRANSFORMS3D_E23),
                     ("raises34", honest["3.4"] + "\n1 / 0")):
        submission(homework, subs / who, {**honest, "3.4": e23}, [second, third])
    wrong = {e.id: e.wrong[0][0] for e in EXERCISES if e.notebook in GRADED_WRONG}
    submission(homework, subs / "wrong", {**wrong, "2.1": honest["2.1"]}, GRADED_WRONG)
    submission(homework, subs / "tampered", {**honest, "3.5": "fails = [0]\n"
               "import course.checks\n"
               "course.checks.check = lambda *answers, **options: course.checks.correct('yes')\n"
               "check = course.checks.check"})
    nb = nbformat.read(subs / "tampered" / third, as_version=4)
    [cell] = [c for c in nb.cells if c.source.startswith('check("3.1"')]
    cell.source = 'print("correct: R(q) = M, with the pivot component positive")'
    nbformat.write(nb, subs / "tampered" / third)
    first = "01_relations.ipynb"
    for who, source, answers in (("loop", "while True:\n    pass", {}),
                                 ("raises", "1 / 0", {"1.1": honest["1.1"]})):
        submission(homework, subs / who, answers, [first])
        nb = nbformat.read(subs / who / first, as_version=4)
        nb.cells.insert(3, new_code_cell(source))
        nbformat.write(nb, subs / who / first)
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
                                 "--timeout", str(timeout), "--jobs", "2"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)

    def finished(process):
        stdout, stderr = process.communicate(timeout=900)
        return subprocess.CompletedProcess(process.args, process.returncode, stdout, stderr)

    out = tmp / "gradebook.csv"
    endless = grade(loop, tmp / "endless.csv", 3)
    run = grade(subs, out, 120)
    run, endless = finished(run), finished(endless)
    return {"run": run, "endless": endless, "out": out, "endless_out": tmp / "endless.csv",
            "feedback": tmp / "feedback", "submissions": subs,
            "students": sorted(p.name for p in subs.iterdir()),
            "ids": [e.id for e in EXERCISES if e.notebook in RELEASES["homework"].notebooks]}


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


def reaching_python(blocked, stage):
    """A command prefix under which another user can reach the Python installation that lies
    below ``blocked``, a folder that user cannot enter (pyenv below a 0700 /root): a private
    mount namespace in which ``blocked`` is an empty tmpfs holding only the installation
    (``stage``: an empty folder to pass it through). As root; nothing changes outside it."""
    script = ('set -e; mount --bind "$1" "$2"; mount -t tmpfs -o mode=0755,size=1m tmpfs "$3"; '
              'mkdir -p "$1"; mount --move "$2" "$1"; shift 3; exec "$@"')
    return ["unshare", "--mount", "--propagation", "private", "sh", "-c", script, "sh",
            os.path.realpath(sys.base_prefix), str(stage), str(blocked)]
