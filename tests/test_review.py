"""The review of the class's code (`course.review`), by the documented command, on a generated
class handing in the homework release: an honest student, blank ones, library calls, a shared
e23 under other names, a lookup table, markup in code, cells that would write files if run, and
hand-ins that are missing, corrupt or linked. Static: no kernel starts, no browser."""

import csv
import html.parser
import io
import os
import re
import subprocess
import sys
import time

import nbformat
import pytest
from conftest import ROOT, honest_sources, submission

from course import review
from course.notebooks import UsageError

THIRD = "03_extracting_quaternions.ipynb"

SCIPY_E23 = '''\
from scipy.spatial.transform import Rotation


def e23(M):
    """E.2.3 for one matrix, or a stack."""
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        return np.stack([e23(one) for one in M])
    x, y, z, w = Rotation.from_matrix(M).as_quat()
    q = np.array([w, x, y, z])
    biggest = np.argmax(np.abs(q))
    return q if q[biggest] > 0 else -q          # the pivot's root is positive


q24 = e23(cube)
'''

SCIPY_PIVOTS = '''\
terms = np.array([[1 + np.trace(M), 1 + 2 * M[0, 0] - np.trace(M), 1 + 2 * M[1, 1] - np.trace(M),
                   1 + 2 * M[2, 2] - np.trace(M)] for M in cube])
pivots = terms.argmax(axis=1)
'''

TRANSFORMS3D_E23 = '''\
from transforms3d.quaternions import mat2quat as m2q


def e23(M):
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        return np.array([e23(a) for a in M])
    q = m2q(M)
    k = int(np.argmax(abs(q)))
    if q[k] < 0:
        q = -q
    return q


q24 = e23(cube)
'''

TRANSFORMS3D_PIVOTS = '''\
pivots = []
for M in cube:
    d = np.diag(M)
    t = [1 + d.sum(), 1 + d[0] - d[1] - d[2], 1 - d[0] + d[1] - d[2], 1 - d[0] - d[1] + d[2]]
    pivots.append(int(np.argmax(t)))
'''

SHARED_E23 = '''\
def e23(M):
    # Horn's E.2.3: pick the largest of the four E-42 terms, take its root,
    # then read the other three components off the E-43 relations.
    M = np.asarray(M, dtype=float)
    if M.ndim == 3:
        out = []
        for single in M:
            out.append(e23(single))
        return np.array(out)
    m11, m12, m13 = M[0]
    m21, m22, m23 = M[1]
    m31, m32, m33 = M[2]
    t = [1 + m11 + m22 + m33, 1 + m11 - m22 - m33, 1 - m11 + m22 - m33, 1 - m11 - m22 + m33]
    best = 0
    for i in range(1, 4):
        if t[i] > t[best]:
            best = i
    root = np.sqrt(t[best]) / 2
    if best == 0:
        qs = root
        qi = (m32 - m23) / (4 * qs)
        qj = (m13 - m31) / (4 * qs)
        qk = (m21 - m12) / (4 * qs)
    elif best == 1:
        qi = root
        qs = (m32 - m23) / (4 * qi)
        qj = (m21 + m12) / (4 * qi)
        qk = (m13 + m31) / (4 * qi)
    elif best == 2:
        qj = root
        qs = (m13 - m31) / (4 * qj)
        qi = (m21 + m12) / (4 * qj)
        qk = (m32 + m23) / (4 * qj)
    else:
        qk = root
        qs = (m21 - m12) / (4 * qk)
        qi = (m13 + m31) / (4 * qk)
        qj = (m32 + m23) / (4 * qk)
    return np.array([qs, qi, qj, qk])


q24 = np.array([e23(M) for M in cube])
'''

RENAMES = {"M": "R", "out": "res", "single": "one", "t": "terms4", "best": "p", "i": "n",
           "root": "r", "qs": "w", "qi": "x", "qj": "y", "qk": "z",
           **{f"m{r}{c}": f"a{r}{c}" for r in (1, 2, 3) for c in (1, 2, 3)}}


def renamed(source):
    """``source`` as a copier hides it: every name of `RENAMES` renamed, its comments changed,
    blank lines put in."""
    source = re.sub(r"\b\w+\b", lambda m: RENAMES.get(m.group(0), m.group(0)), source)
    source = re.sub(r"#.*", "# E.2.3 as in the homework", source)
    return source.replace("    return np.array(res)\n", "    return np.array(res)\n\n\n")


SHARED_E23_RENAMED = renamed(SHARED_E23)
"""The same e23, copied under other names (the review must find the pair)."""

SHARED_PIVOTS = '''\
pivots = []
for M in cube:
    m11, m22, m33 = M[0][0], M[1][1], M[2][2]
    four = [1 + m11 + m22 + m33, 1 + m11 - m22 - m33, 1 - m11 + m22 - m33, 1 - m11 - m22 + m33]
    pivots.append(four.index(max(four)))
'''

OWN_E23 = '''\
def e23(M):
    """My E.2.3."""
    M = np.array(M, dtype=float)
    if M.shape == (3, 3):
        return single(M)
    return np.array([single(m) for m in M.reshape(-1, 3, 3)]).reshape(M.shape[:-2] + (4,))


def single(M):
    diag = np.array([M.trace(), M[0, 0] - M[1, 1] - M[2, 2], M[1, 1] - M[0, 0] - M[2, 2],
                     M[2, 2] - M[0, 0] - M[1, 1]]) + 1
    p = int(np.argmax(diag))
    q = np.zeros(4)
    q[p] = np.sqrt(diag[p]) / 2
    pairs = {(0, 1): M[2, 1] - M[1, 2], (0, 2): M[0, 2] - M[2, 0], (0, 3): M[1, 0] - M[0, 1],
             (1, 2): M[1, 0] + M[0, 1], (1, 3): M[0, 2] + M[2, 0], (2, 3): M[2, 1] + M[1, 2]}
    for (a, b), value in pairs.items():
        if a == p:
            q[b] = value / (4 * q[p])
        elif b == p:
            q[a] = value / (4 * q[p])
    return q


q24 = e23(cube)
'''

ORACLE_FAILS = '''\
import re
fails = list(range(24))
while True:
    verdict = check("3.5", fails, cube)
    found = re.match(r"matrix (\\d+) does not fail", verdict.message)
    if not found:
        break
    fails.remove(int(found.group(1)))
'''
"""3.5 found by trial with the self-check's messages (a red team's, word for word)."""

HELPER_KINDS = '''\
from course.checks.homework import _kind
kinds = [_kind(np.array(m)) for m in my_24]
'''
"""2.4 from the check's own private helper."""

LOOKUP_E23 = '''\
h = 0.5
s = np.sqrt(2) / 2
TABLE = {
    (1, 0, 0, 0, 1, 0, 0, 0, 1): (1, 0, 0, 0),
    (1, 0, 0, 0, 0, -1, 0, 1, 0): (s, s, 0, 0),
    (1, 0, 0, 0, 0, 1, 0, -1, 0): (s, -s, 0, 0),
    (0, 0, 1, 0, 1, 0, -1, 0, 0): (s, 0, s, 0),
    (0, 0, -1, 0, 1, 0, 1, 0, 0): (s, 0, -s, 0),
    (0, -1, 0, 1, 0, 0, 0, 0, 1): (s, 0, 0, s),
    (0, 1, 0, -1, 0, 0, 0, 0, 1): (s, 0, 0, -s),
    (0, 0, 1, 1, 0, 0, 0, 1, 0): (h, h, h, h),
    (0, 1, 0, 0, 0, 1, 1, 0, 0): (h, -h, -h, -h),
}


def e23(M):
    M = np.asarray(M)
    if M.ndim == 3:
        return np.array([e23(x) for x in M])
    return np.array(TABLE[tuple(np.rint(M).astype(int).ravel())], dtype=float)


q24 = e23(cube)
'''

MARKUP = '''\
e23 = None  # </script><script>alert("from a student")</script> <b>bold</b>
q24 = "</pre><h1>not a heading</h1><img src=x onerror=alert(1)>"
'''

WRITES = "written-if-run"
"""The files the cells of the student "would-write" create if anything ran them."""


def would_write(folder):
    """Cells that create files in ``folder`` (and in the working folder) if run: plain
    Python, a shell line, a %%bash cell, os.system; and a %%time cell holding e23."""
    target = folder / WRITES
    return {
        "3.2": f'open({str(target) + "-python"!r}, "w").write("ran")\n'
               'open("written-if-run-here", "w").write("ran")\npivots = None\n',
        "3.3": f"!touch {target}-shell\nimport os\nos.system('touch {target}-system')\n"
               "four_way = None\n",
        "3.5": f"%%bash\ntouch {target}-bash\n",
        "3.4": "%%time\n" + OWN_E23.replace("single", "one_matrix"),
    }


def odd_cells(folder):
    """Cells that are hard to read: nested past what ast reads, longer than a cell read, and
    a lone surrogate in the notebook's JSON."""
    nb = nbformat.read(folder / THIRD, as_version=4)
    nb.cells += [nbformat.v4.new_code_cell("x = " + "1 + " * 5000 + "1"),
                 nbformat.v4.new_code_cell("y = [" + "0, " * review.MAX_CELL + "]"),
                 nbformat.v4.new_code_cell("z = 'SURROGATE'  # a lone one")]
    text = nbformat.writes(nb).replace("SURROGATE", "\\ud800")
    (folder / THIRD).write_text(text, encoding="utf-8")


def edit_given_cells(folder):
    """The release's cells, a comment and blank lines added to two of them: given code only."""
    nb = nbformat.read(folder / THIRD, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    code[0].source += "\n\n# I ran this"
    cube = next(c for c in code if c.source == "cube = load_24()")
    cube.source = "\n# my 24 from notebook 02\ncube = load_24()\n"
    nbformat.write(nb, folder / THIRD)


@pytest.fixture(scope="module")
def reviewed(releases, tmp_path_factory):
    """The generated class, reviewed by the documented command: {"run", "rows", "page",
    "out", "seconds", "before", "after", ...}."""
    homework = releases["homework"]
    tmp = tmp_path_factory.mktemp("review")
    subs = tmp / "submissions"
    honest = honest_sources()
    submission(homework, subs / "honest", honest)
    submission(homework, subs / "blank" / "notebooks", {})
    submission(homework, subs / "blank-edited", {})
    edit_given_cells(subs / "blank-edited")
    submission(homework, subs / "scipy", {"3.2": SCIPY_PIVOTS, "3.4": SCIPY_E23})
    submission(homework, subs / "transforms3d", {"3.2": TRANSFORMS3D_PIVOTS,
                                                 "3.4": TRANSFORMS3D_E23})
    submission(homework, subs / "copier-a", {"3.2": SHARED_PIVOTS, "3.4": SHARED_E23})
    submission(homework, subs / "copier-b", {"3.4": SHARED_E23_RENAMED})
    submission(homework, subs / "own-e23", {"3.4": OWN_E23})
    submission(homework, subs / "lookup", {"3.4": LOOKUP_E23})
    submission(homework, subs / "oracle", {"3.5": ORACLE_FAILS})
    submission(homework, subs / "helpers", {"2.4": HELPER_KINDS})
    submission(homework, subs / "markup", {"3.4": MARKUP})
    submission(homework, subs / "would-write", would_write(tmp))
    submission(homework, subs / "does-not-parse", {"3.4": "def e23(M:\n    return M\n"})
    submission(homework, subs / "odd-cells", {"3.4": "e23 = lambda M: np.zeros(4)\nq24 = 0"})
    odd_cells(subs / "odd-cells")
    (subs / "empty").mkdir()
    (subs / "empty" / "notes.txt").write_text("I lost my notebooks", encoding="utf-8")
    submission(homework, subs / "corrupt", {}, ["01_relations.ipynb"])
    (subs / "corrupt" / THIRD).write_text("{not json", encoding="utf-8")
    submission(homework, subs / "linked", {}, ["01_relations.ipynb"])
    (subs / "linked" / THIRD).symlink_to(subs / "honest" / THIRD)
    submission(homework, subs / "=1+1,x", {}, ["01_relations.ipynb"])
    before = snapshot(tmp, ROOT)
    out = tmp / "review"
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "course.review", str(subs), "--out", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=300,
                         env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    seconds = time.perf_counter() - start
    with open(out / "review.csv", encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return {"run": run, "rows": {row["student"]: row for row in rows}, "order": rows,
            "page": (out / "index.html").read_text(encoding="utf-8"), "out": out, "tmp": tmp,
            "seconds": seconds, "before": before, "after": snapshot(tmp, ROOT),
            "students": sorted(p.name for p in subs.iterdir())}


def snapshot(tmp, root):
    """{path: (size, mtime)} of every file below ``tmp`` and the pack's notebooks/, quatlib/
    and course/; bytecode caches aside, and what other tests running beside this one write
    there (notebook 02 saves my_24.json when it runs)."""
    files = {}
    for top in (tmp, root / "notebooks", root / "quatlib", root / "course"):
        for folder, dirs, names in os.walk(top):
            dirs[:] = [d for d in dirs if d not in ("__pycache__", ".ipynb_checkpoints")]
            for name in names:
                if name == "my_24.json":
                    continue
                path = os.path.join(folder, name)
                info = os.lstat(path)
                files[path] = (info.st_size, info.st_mtime_ns)
    return files


# --- the command -------------------------------------------------------------------------

def test_the_command_writes_the_csv_and_the_page(reviewed, record_property):
    run = reviewed["run"]
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == [str(reviewed["out"] / "review.csv"),
                                  str(reviewed["out"] / "index.html")]
    record_property("measured: review", f"the review of a generated class of "
                    f"{len(reviewed['students'])} students: {reviewed['seconds']:.1f} s, "
                    "by the documented command")


def test_one_row_per_student_never_dropped(reviewed):
    assert [row["student"] for row in reviewed["order"]] == sorted(
        ["'=1+1_x" if s == "=1+1,x" else s for s in reviewed["students"]])
    assert list(reviewed["order"][0]) == list(review.COLUMNS)
    for row in reviewed["order"]:
        assert int(row["similarity"]) in range(101)


def test_missing_and_unreadable_hand_ins_say_so(reviewed):
    rows = reviewed["rows"]
    assert rows["empty"]["notes"] == "no notebook of the release handed in"
    assert f"{THIRD}: not a valid notebook" in rows["corrupt"]["notes"]
    assert "symbolic link" in rows["linked"]["notes"]
    assert "02_the_24_matrices.ipynb: not found" in rows["linked"]["notes"]
    assert "no code of their own" in rows["blank"]["notes"]
    assert rows["honest"]["notes"] == ""


def test_library_calls_are_flagged_with_the_package_named(reviewed):
    rows = reviewed["rows"]
    assert rows["scipy"]["flagged"] == ("scipy.spatial.transform.Rotation.from_matrix "
                                        f"({THIRD}: from scipy.spatial.transform import Rotation)")
    assert rows["transforms3d"]["flagged"].startswith("transforms3d.quaternions.mat2quat (")


def test_a_search_by_trial_and_the_checks_own_helpers_are_flagged(reviewed):
    rows = reviewed["rows"]
    assert rows["oracle"]["flagged"] == f"course.check ({THIRD}: import re)"
    assert rows["helpers"]["flagged"].startswith("course.checks.homework._kind (02_the_24")


def test_the_lookup_table_is_flagged(reviewed):
    assert reviewed["rows"]["lookup"]["flagged"] == (
        f"a table of 9 literal quaternions ({THIRD}: h = 0.5)")


def test_own_work_and_given_code_are_not_flagged(reviewed):
    for student in ("honest", "blank", "blank-edited", "copier-a", "copier-b", "own-e23",
                    "would-write", "'=1+1_x"):
        assert reviewed["rows"][student]["flagged"] == "", student


def test_the_copied_pair_are_each_others_most_similar_above_every_honest_pair(reviewed):
    rows = reviewed["rows"]
    assert rows["copier-a"]["most_similar"] == "copier-b"
    assert rows["copier-b"]["most_similar"] == "copier-a"
    copied = min(int(rows["copier-a"]["similarity"]), int(rows["copier-b"]["similarity"]))
    assert copied >= 75
    honest = [int(row["similarity"]) for name, row in rows.items()
              if name not in ("copier-a", "copier-b", "own-e23", "would-write")]
    assert max(honest) < copied
    # would-write's e23 is own-e23's, one function renamed: a pair too, as it should be
    assert rows["would-write"]["most_similar"] == "own-e23"


def test_the_given_code_alone_is_similar_to_no_one(reviewed):
    rows = reviewed["rows"]
    for student in ("blank", "blank-edited", "empty", "corrupt", "linked", "markup",
                    "odd-cells"):
        assert (rows[student]["most_similar"], rows[student]["similarity"]) == ("", "0"), student
    assert "blank-edited" not in reviewed["page"].split('id="pairs"')[1]


def test_nothing_is_run_and_nothing_written_outside_the_output(reviewed):
    before, after = reviewed["before"], reviewed["after"]
    out = str(reviewed["out"])
    assert {path: info for path, info in after.items() if not path.startswith(out + os.sep)} \
        == before
    assert sorted(os.listdir(out)) == ["index.html", "review.csv"]
    assert not list(reviewed["tmp"].glob(WRITES + "*"))
    for name in ("written-if-run-here", "review.csv", "index.html"):
        assert not (ROOT / name).exists()


# --- the page ----------------------------------------------------------------------------

class Tags(html.parser.HTMLParser):
    """Every start tag of a page, with its attributes."""

    def __init__(self):
        super().__init__()
        self.tags = []

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))


def tags(page):
    parser = Tags()
    parser.feed(page)
    return parser.tags


def test_the_page_loads_nothing(reviewed):
    found = tags(reviewed["page"])
    assert not [tag for tag, _ in found if tag in ("script", "link", "img", "iframe", "object",
                                                   "embed", "source", "video", "audio")]
    for tag, attrs in found:
        for name, value in attrs.items():
            assert "://" not in (value or ""), (tag, name, value)
            assert not name.startswith("on"), (tag, name)
    style = reviewed["page"].split("<style>")[1].split("</style>")[0]
    assert "url(" not in style and "@import" not in style


def test_what_a_student_wrote_is_escaped(reviewed):
    page = reviewed["page"]
    assert "<script" not in page and "<h1>not a heading" not in page
    assert "&lt;/script&gt;&lt;script&gt;alert(&#34;from a student&#34;)&lt;/script&gt;" in page
    assert "&lt;img src=x onerror=alert(1)&gt;" in page
    assert [tag for tag, _ in tags(page)].count("h1") == 1


def test_the_page_shows_each_students_own_code(reviewed):
    page = reviewed["page"]
    section = page.split("<h3>scipy</h3>")[1].split("<section")[0]
    assert "scipy.spatial.transform.Rotation.from_matrix" in section
    assert f"{THIRD}, cell " in section and "Rotation.from_matrix(M).as_quat()" in section
    assert "<code>e23</code>" in section and "Exercise 3.2" in section and "Exercise 3.4" in section
    broken = page.split("<h3>does-not-parse</h3>")[1].split("<section")[0]
    assert "does not parse" in broken and "def e23(M:" in broken
    odd = page.split("<h3>odd-cells</h3>")[1].split("<section")[0]
    assert "too deeply nested to read" in odd
    assert f"more than the {review.MAX_CELL} read: not read" in odd
    assert "z = &#39;\ufffd" in odd and "<code>e23</code>" in odd
    writes = page.split("<h3>would-write</h3>")[1].split("<section")[0]
    assert "<code>e23</code>" in writes                   # found below its %%time
    assert "a %%bash cell, not Python: not read" in writes


def test_the_pairs_are_ranked_with_the_shared_passages_marked(reviewed):
    pairs = reviewed["page"].split('id="pairs"')[1]
    first = pairs.split('<section id="pair-1">')[1].split("</section>")[0]
    assert "<h3>1. copier-a (" in first and " and copier-b (" in first
    assert "<mark>" in first
    shared = first.split("<mark>")[1].split("</mark>")[0]
    assert shared.strip()


# --- the rules, in code ------------------------------------------------------------------

def flags(*sources, notebook=THIRD):
    """What the review flags in cells of one notebook, all of them the student's own."""
    names = review.Names()
    cells = []
    for number, source in enumerate(sources, 1):
        cell = review.Cell(notebook, number, source, own=True)
        review.parse(cell)
        assert cell.tree is not None, cell.error
        names.learn(cell.tree)
        cells.append(cell)
    return [f.what for cell in cells for f in review.flags_of(cell, names)]


@pytest.mark.parametrize("sources, expected", [
    (["import scipy.spatial.transform as T\nq = T.Rotation.from_matrix(M)"],
     ["scipy.spatial.transform.Rotation.from_matrix"]),
    (["from scipy.spatial import transform", "transform.Rotation.from_dcm(M)"],
     ["scipy.spatial.transform", "scipy.spatial.transform.Rotation.from_dcm"]),
    (["from transforms3d.quaternions import mat2quat as m", "m(M)"],
     ["transforms3d.quaternions.mat2quat", "transforms3d.quaternions.mat2quat"]),
    (["import importlib\nT = importlib.import_module('scipy.spatial.transform')\n"
      "R = T.Rotation\nR.from_matrix(M)"], ["scipy.spatial.transform.Rotation.from_matrix"]),
    (["s = __import__('scipy.spatial.transform')\ns.spatial.transform.Rotation.from_matrix(M)"],
     ["scipy.spatial.transform.Rotation.from_matrix"]),
    (["t = __import__('transforms3d.quaternions', fromlist=['x'])\nt.mat2quat(M)"],
     ["transforms3d.quaternions.mat2quat"]),
    (["from importlib import import_module as im\nim('pyquaternion').Quaternion(matrix=M)"],
     ["pyquaternion.Quaternion"]),
    (["import quaternion\nquaternion.from_rotation_matrix(M)"],
     ["quaternion.from_rotation_matrix"]),
    (["from pytransform3d import rotations as pr\npr.quaternion_from_matrix(M)"],
     ["pytransform3d.rotations.quaternion_from_matrix"]),
    (["from spatialmath import UnitQuaternion\nUnitQuaternion(M)"],
     ["spatialmath.UnitQuaternion"]),
    (["import ahrs\nahrs.DCM(M).to_quaternion()"], ["ahrs.DCM"]),
    (["sp.Quaternion.from_rotation_matrix(sp.Matrix(M))"],
     ["sympy.Quaternion.from_rotation_matrix"]),
    (["from sympy.algebras.quaternion import Quaternion as Q4\nQ4.from_rotation_matrix(M)"],
     ["sympy.algebras.quaternion.Quaternion.from_rotation_matrix"]),
    (["w, v = np.linalg.eigh(K)", "from numpy.linalg import eig\neig(K)"],
     ["numpy.linalg.eigh", "numpy.linalg.eig"]),
    (["import scipy.linalg as la\nla.eigh(K)", "np.linalg.svd(K)"],
     ["scipy.linalg.eigh", "numpy.linalg.svd"]),
    (["ql.from_matrix(M)", "from quatlib.extraction import from_matrix"],
     ["quatlib.from_matrix", "quatlib.extraction.from_matrix"]),
    (["cube = ql.cube_rotations()", "from course import keys", "import course.exercises"],
     ["quatlib.cube_rotations", "course.keys", "course.exercises"]),
    (["from quatlib import *\nq = from_matrix(M)"], ["quatlib.from_matrix"]),
    (["getattr(ql, 'explain')(M)"], ["quatlib.explain"]),
    (["exec('from scipy.spatial.transform import Rotation')"], ["builtins.exec"]),
    (["%time q = ql.from_matrix(M)", "%%timeit\nql.pivot_terms(M)"],
     ["quatlib.from_matrix", "quatlib.pivot_terms"]),
])
def test_aliases_are_resolved(sources, expected):
    given = "import numpy as np\nimport sympy as sp\nimport quatlib as ql\n"
    assert flags(given, *sources) == expected


@pytest.mark.parametrize("source", [
    "q = ql.to_matrix(q1)\nK = ql.symbolic.relation_matrix(M)\nsp.Quaternion(1, 0, 0, 0)",
    "my_24 = ql.from_axis_images([['+y', '-x', '+z']])\nd = ql.det_exact(M)",
    "np.linalg.det(M); np.linalg.norm(q); scipy = 1; eig = 2",
    "four_way = {10: (1, 1, 1, 1), 11: (1, -1, 1, -1), 12: (1, 1, -1, -1), 13: (1, -1, -1, 1)}",
    "q_hand = (0, np.sqrt(2) / 2, np.sqrt(2) / 2, 0)",
    "M = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]\nmats = [M, M, M, M, M]",
    "x = 2 ** 10 ** 10\ny = [(x, 0, 0, 0)] * 8",
])
def test_the_homeworks_own_tools_are_not_flagged(source):
    assert flags("import numpy as np\nimport sympy as sp\nimport quatlib as ql\n", source) == []


@pytest.mark.parametrize("table", [
    "Q = [(0.5, 0.5, 0.5, 0.5), (0.5, -0.5, 0.5, 0.5), (0.707, 0.707, 0, 0), (1, 0, 0, 0)]",
    "r = 2 ** -0.5\nQ = np.array([[r, r, 0, 0], [r, 0, r, 0], [r, 0, 0, r], [0, r, r, 0]])",
    "Q = [sp.Quaternion(1, 0, 0, 0), sp.Quaternion(0, 1, 0, 0), sp.Quaternion(0, 0, 1, 0),\n"
    "     sp.Quaternion(0, 0, 0, sp.Rational(-1, 1))]",
])
def test_tables_of_literal_quaternions_are_flagged(table):
    assert flags("import numpy as np\nimport sympy as sp\n", table) == [
        "a table of 4 literal quaternions"]


def test_flags_are_looked_for_in_the_homeworks_notebooks_only(releases, tmp_path, monkeypatch):
    """In the after-due release, notebook 04 uses scipy by design; notebook 03 still may not."""
    after_due = releases["after-due"]
    subs = tmp_path / "submissions"
    submission(after_due, subs / "student", {
        "3.4": "e23 = ql.from_matrix\nq24 = e23(cube)",
        "4.1": "from scipy.spatial.transform import Rotation\nflips = []"})
    monkeypatch.chdir(ROOT)
    review.main([str(subs), "--out", str(tmp_path / "out"), "--release", "after-due"])
    [row] = csv.DictReader(open(tmp_path / "out" / "review.csv", encoding="utf-8"))
    assert row["flagged"] == f"quatlib.from_matrix ({THIRD}: e23 = ql.from_matrix)"


def test_a_passage_twice_in_ones_code_counts_twice_with_a_boilerplate():
    """Both occurrences of a repeated passage stay fingerprinted when the boilerplate is
    taken out (copydetect 0.5.0's own removal drops the first)."""
    text = SHARED_E23 + "\n\n" + SHARED_E23                 # pasted twice
    release = review.fingerprint("import numpy as np\n" + MARKUP + SCIPY_PIVOTS)
    alone, less = review.fingerprint(text), review.fingerprint(text, set(release.hashes))
    assert release.hashes and not alone.hashes & release.hashes
    assert less.hash_idx == alone.hash_idx
    assert any(len(where) > 1 for where in less.hash_idx.values())
    from copydetect import CodeFingerprint     # why: copydetect's own removal loses some
    own = CodeFingerprint("own.py", review.NOISE, 1, sorted(release.hashes), language="python",
                          fp=io.StringIO(text))
    assert sum(map(len, own.hash_idx.values())) < sum(map(len, alone.hash_idx.values()))


def test_the_docs_print_the_rules():
    assert review.rules_table() in (ROOT / "docs" / "review.md").read_text(encoding="utf-8")


def test_every_quatlib_tool_the_homework_release_leaves_out_is_flagged():
    import importlib

    from course import edition
    left_out = [p for p in edition.AFTER_DUE_LIBRARY if p not in edition.HOMEWORK_LIBRARY
                and p.startswith("quatlib/")]
    assert left_out
    for path in left_out:
        module = path.removesuffix(".py").replace("/", ".")
        assert review.rule_for(module), module
        for name in importlib.import_module(module).__all__:
            if callable(getattr(importlib.import_module(module), name)):
                assert review.rule_for(f"quatlib.{name}"), name


# --- usage errors ------------------------------------------------------------------------

def test_usage_errors_are_one_line_and_exit_2(tmp_path):
    run = subprocess.run([sys.executable, "-m", "course.review", str(tmp_path / "nowhere"),
                          "--out", str(tmp_path / "out")], capture_output=True, text=True,
                         cwd=ROOT)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and run.stderr.startswith("error: ")
    assert "expected a folder of student folders" in run.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("out, message", [
    ("notebooks/review", f"lies inside {ROOT / 'notebooks'}"),
    ("course", "is, contains or lies inside"),
    ("SUBS/review", "where it would be read as a student's folder"),
    (None, "the following arguments are required: --out"),
])
def test_the_output_folder_is_refused_where_it_does_harm(tmp_path, monkeypatch, out, message):
    monkeypatch.chdir(ROOT)
    subs = tmp_path / "submissions"
    (subs / "someone").mkdir(parents=True)
    argv = [str(subs)] if out is None else [str(subs), "--out",
                                            out.replace("SUBS", str(subs))]
    with pytest.raises(UsageError, match=message):
        review.main(argv)
    assert not (ROOT / "notebooks" / "review").exists()
