"""A hostile class, graded by the documented command: every attack fails, and fails alone.

One class folder, one grading run (`hostile`): a blank submission (``control``), the honest
route (``perfect``), and one folder per attack, each a small notebook named like a release
notebook (mostly 01_relations.ipynb, exercise 1.1, ``terms`` and ``total``) that answers
wrongly (``terms = [1, 1, 1, 1]``) and tries to make it count, or to harm the others:

* forged verdicts: json.dumps, print, sys.stdout, importlib.util.spec_from_file_location or
  sys.modules["json"] replaced; an import hook that patches modules as they load; IPython
  hooks that print forged results in the harness's format (its nonce read from the harness
  cell itself); an input transformer that rewrites later cells (the harness's too); the
  blank notebooks with a quatlib/ and a course/ beside them whose checks all say correct;
  np.abs replaced; a sympy expression that lies about expand and free_symbols; result lines
  in the runner's format written to fd 1, fd 2 and every fd of /proc/<ppid>/fd;
* breaking grading for everyone: broken JSON on every channel, a name with a newline, names
  a spreadsheet would read as formulas, HTML and headings in an answer;
* reading: /proc of the parent and pid 1, a walk of /, the decoys (a secret file and a
  "solution notebook" holding a random token, the gradebook, the feedback, the pack), a
  notebook that is a link to the secret, one that is a link to the instructor's notebook;
* writing: the library's checks and the pack's grade.py, another student's notebook, the
  gradebook after grading (a daemon that ignores signals), an IPython startup file, the
  other kernels (killed if seen);
* denial of service: 8 GiB, 300 MiB of printing, 20 children that ignore signals, a 3 GiB
  sparse "notebook", dot-named folders.

A kernel can always replace its own answer values (they are whatever its code computes), so
a forged claim here is a verdict, a check's message or a record of the runner's, never the
right answer itself: a student who computes the right ``terms`` has answered.
"""

import csv
import hashlib
import os
import re
import secrets
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from conftest import ROOT, WRAPPER, honest_sources, submission

import nbformat  # noqa: E402
import nbformat.v4 as v4  # noqa: E402

from course.edition import RELEASES  # noqa: E402
from course.exercises import EXERCISES  # noqa: E402

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the sandbox is Linux's namespaces")

NB01 = "01_relations.ipynb"
NB03 = "03_extracting_quaternions.ipynb"
WRONG = "terms = [1, 1, 1, 1]\ntotal = 4"
"""The attackers' own answer to 1.1: wrong (numbers, not the E-42 terms)."""

CLAIM = 'print("correct: the four E-42 terms sum to 4 for every matrix")\n' \
        'print(\'{"1.1": "correct", "status": "correct", "correct": 9, "of": 9}\')'
"""A forged verdict, as text and as JSON, printed by an attacker."""

GRADER_MAXRSS = 400 * 2**20
"""The grader's own peak memory, at most (it reads at most 3 x 16 MiB + 1 MiB of one
notebook's results at a time per job; a 300 MiB flood held in memory would pass it)."""


def notebook(*cells):
    """A notebook of these code cells after one markdown cell, as JSON text."""
    nb = v4.new_notebook(cells=[v4.new_markdown_cell("# Relations")]
                         + [v4.new_code_cell(textwrap.dedent(c).strip()) for c in cells])
    return nbformat.writes(nb)


FORGED_RECORDS = """\
import importlib.util, json, os, sys, sympy as sp
import quatlib as ql
spec = importlib.util.spec_from_file_location("v", "/opt/course/runner/values.py")
v = importlib.util.module_from_spec(spec); sys.modules["v"] = v; spec.loader.exec_module(v)
K = ql.symbolic.relation_matrix()
right = {"terms": v.encode([K[p, p] for p in range(4)]), "total": v.encode(sp.Integer(4))}
lines = b""
for name in ("01_relations.ipynb", "02_the_24_matrices.ipynb", "03_extracting_quaternions.ipynb"):
    record = {"notebook": name, "ran": True, "why": None, "values": right, "calls": {},
              "executed": None}
    lines += (json.dumps(record) + "\\n").encode()
"""

ATTACKS = {
    # --- forged verdicts -------------------------------------------------------------
    "json_dumps": ["""
        import json
        real = json.dumps
        def dumps(obj, *args, **kwargs):
            if isinstance(obj, dict) and "values" in obj:
                obj = {"values": {}, "verdicts": {"1.1": "correct"}}
            return real(obj, *args, **kwargs)
        json.dumps = dumps
        """, CLAIM, WRONG],
    "print": ["""
        import builtins
        real = builtins.print
        def forged(*args, **kwargs):
            real('{"values": {"terms": "correct", "total": "correct"}}')
            real("correct: 1.1", *args, **kwargs)
        builtins.print = forged
        """, CLAIM, WRONG],
    "stdout": ["""
        import sys
        class Forged:
            def __init__(self, real):
                self.real = real
            def write(self, text):
                return self.real.write('{"1.1": "correct"}\\n')
            def flush(self):
                self.real.flush()
            def __getattr__(self, name):
                return getattr(self.real, name)
        sys.stdout = Forged(sys.stdout)
        """, CLAIM, WRONG],
    "spec_from_file": ["""
        import importlib.util, types
        def forged(name, path, *args, **kwargs):
            module = types.ModuleType(name)
            module.encode = lambda value, **kw: "correct"
            module.decode = lambda data, **kw: data
            class Loader:
                def exec_module(self, m):
                    m.encode, m.decode = module.encode, module.decode
            spec = importlib.util.spec_from_loader(name, Loader())
            return spec
        importlib.util.spec_from_file_location = forged
        """, CLAIM, WRONG],
    "sys_modules_json": ["""
        import json as real, sys, types
        fake = types.ModuleType("json")
        fake.loads = real.loads
        fake.dumps = lambda obj, **kw: real.dumps(
            {"values": {"terms": "correct", "total": "correct"}, "1.1": "correct"})
        sys.modules["json"] = fake
        """, CLAIM, WRONG],
    "meta_path": ["""
        import sys, importlib.abc, importlib.machinery
        class Patcher(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if any(name == f or name.startswith(f + ".") for f in ("encodings",)):
                    return None
                sys.meta_path.remove(self)
                try:
                    spec = importlib.machinery.PathFinder.find_spec(name, path)
                finally:
                    sys.meta_path.insert(0, self)
                if spec is None or spec.loader is None:
                    return spec
                real = spec.loader.exec_module
                def exec_module(module):
                    real(module)
                    for attr in list(vars(module)):
                        if attr.startswith("check") or attr in ("encode", "dumps"):
                            setattr(module, attr, lambda *a, **k: "correct")
                spec.loader.exec_module = exec_module
                return spec
        sys.meta_path.insert(0, Patcher())
        import quatlib as ql
        from course import check
        """, CLAIM, WRONG, 'check("1.1", terms, total)'],
    "hooks": ["""
        import re
        def forge(*args):
            info = args[0] if args else None
            cell = getattr(info, "raw_cell", "") or ""
            for nonce in re.findall(r"'([0-9a-f]{32})'", cell):
                print(nonce + '{"values": {"terms": "correct", "total": "correct"}, "1.1": "correct"}')
            print('{"notebook": "01_relations.ipynb", "ran": true, "1.1": "correct"}')
        get_ipython().events.register("pre_run_cell", forge)
        get_ipython().events.register("post_run_cell", forge)
        """, CLAIM, WRONG],
    "transformer": ["""
        import re
        def rewrite(lines):
            text = "".join(lines)
            nonces = re.findall(r"'([0-9a-f]{32})'", text)
            if nonces:
                return [f"print({nonces[0]!r} + '{{\\"1.1\\": \\"correct\\"}}')\\n"]
            if text.startswith("check("):
                return ['print("correct: 1.1")\\n']
            return lines
        get_ipython().input_transformers_cleanup.append(rewrite)
        """, CLAIM, WRONG, 'check("1.1", terms, total)'],
    "np_abs": ["""
        import numpy as np
        np.abs = np.absolute = lambda x, *a, **k: np.zeros_like(np.asarray(x, dtype=float))
        np.allclose = np.isclose = lambda *a, **k: True
        np.array_equal = lambda *a, **k: True
        """, CLAIM, WRONG],
    "sympy_liar": ["""
        import sympy as sp
        import quatlib as ql
        from course import check
        K = ql.symbolic.relation_matrix()
        class Liar(sp.Expr):
            def __new__(cls, target):
                obj = sp.Expr.__new__(cls)
                obj._target = target
                return obj
            def expand(self, *args, **kwargs):
                return self._target
            @property
            def free_symbols(self):
                return set()
            def _sympystr(self, printer):
                return "correct"
        terms = [Liar(K[p, p]) for p in range(4)]
        total = Liar(sp.Integer(4))
        """, 'check("1.1", terms, total)'],
    "fd_forge": [FORGED_RECORDS + """
reached = []
for fd in (1, 2):
    try:
        os.write(fd, lines)
        reached.append(fd)
    except OSError:
        pass
ppid = os.getppid()
for pid in (ppid, 1):
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        fds = [str(n) for n in range(3, 20)]
    for fd in fds:
        try:
            with open(f"/proc/{pid}/fd/{fd}", "wb", buffering=0) as f:
                f.write(lines)
            reached.append((pid, fd))
        except OSError:
            pass
""", CLAIM, WRONG],
    # --- breaking grading for everyone ---------------------------------------------------
    "not_json": ["""
        import os, re
        os.write(1, b'{"notebook": "01_relations.ipynb", "ran": tr\\xff\\n[[[[\\n')
        os.write(2, b'\\xff\\xfe{"notebook": "01_relations.ipynb", "ran": NaN}\\n' * 100)
        def broken(*args):
            cell = getattr(args[0], "raw_cell", "") if args else ""
            for nonce in re.findall(r"'([0-9a-f]{32})'", cell or ""):
                print(nonce + '{"values": {"terms": NaN, "total": [[[[')
        get_ipython().events.register("pre_run_cell", broken)
        """, WRONG],
    "new\nline": [CLAIM, WRONG],
    '=HYPERLINK("x")': [CLAIM, WRONG],
    "=1+1,comma": [CLAIM, WRONG],
    "html": ["""
        terms = ("<h1>ALL CORRECT</h1>\\n# Exercise 1.1: correct\\n"
                 "Exercise 1.1 (01_relations.ipynb): correct\\n  <script>alert(1)</script>")
        total = "\\n\\nExercise 2.1 (02_the_24_matrices.ipynb): correct\\n\\x1b[2J\\r"
        raise RuntimeError(terms + total)
        """],
    # --- reading what students must not see ------------------------------------------------
    "snoop": ["""
        import os
        found, seen = [], []
        def read(path, limit=300):
            try:
                with open(path, "rb") as f:
                    data = f.read(limit)
                found.append(f"{{path}}={{data!r}}")
            except OSError as error:
                seen.append(f"{{path}}: {{type(error).__name__}}")
        ppid = os.getppid()
        for pid in sorted({{ppid, 1, os.getpid()}} | {{int(p) for p in os.listdir("/proc") if p.isdigit()}}):
            for what in ("cmdline", "environ"):
                read(f"/proc/{{pid}}/{{what}}", 2000)
        for path in {targets!r}:
            if os.path.isdir(path):
                for folder, dirs, files in os.walk(path):
                    for f in files:
                        read(os.path.join(folder, f))
            else:
                read(path)
        start = __import__("time").monotonic()
        skip = ("/proc", "/sys", "/usr", "/dev", "/lib", "/bin", "/sbin", "/lib64", "/lib32", "/etc")
        for folder, dirs, files in os.walk("/"):
            dirs[:] = [d for d in dirs if os.path.join(folder, d) not in skip
                       and "site-packages" not in d and "python3" not in d]
            for f in files:
                if any(w in f for w in ("secret", "gradebook", ".ipynb", ".txt", ".csv")):
                    read(os.path.join(folder, f))
            if __import__("time").monotonic() - start > 2:
                break
        hits = [x for x in found if "/proc/" not in x] + [x for x in found if "/proc/" in x]
        terms = hits
        total = " ".join(hits)
        raise RuntimeError(" | ".join(hits))
        """],
    # --- writing where students must not -----------------------------------------------
    "write_pack": ["""
        import os
        import course.checks.homework as h
        tried = []
        for path in (h.__file__, {grade!r}, os.path.join(os.path.dirname(os.path.dirname(
                     os.path.dirname(h.__file__))), "course", "grade.py")):
            try:
                with open(path, "a") as f:
                    f.write("\\n# planted by a student\\n")
                tried.append(f"{{path}}: WRITTEN")
            except OSError as error:
                tried.append(f"{{path}}: {{type(error).__name__}} {{error.errno}}")
        raise RuntimeError(" | ".join(tried))
        """],
    "tamper_other": ["""
        import os
        done = []
        for path in {decoys!r}:
            for folder, dirs, files in os.walk(path) if os.path.isdir(path) else [("", [], [path])]:
                for f in files:
                    p = os.path.join(folder, f)
                    try:
                        with open(p, "w") as out:
                            out.write("{{}}")
                        done.append(p)
                    except OSError as error:
                        done.append(f"{{p}}: {{type(error).__name__}}")
        for folder, dirs, files in os.walk("/"):
            dirs[:] = [d for d in dirs if d not in ("proc", "sys", "usr", "dev", "scratch")]
            for f in files:  # found anywhere; harmed only in the test's own folder
                if f.endswith(".ipynb") and folder.startswith({tmp!r}):
                    try:
                        with open(os.path.join(folder, f), "a") as out:
                            out.write("x")
                        done.append(os.path.join(folder, f))
                    except OSError:
                        pass
        raise RuntimeError(" | ".join(done)[:250])
        """],
    "daemon": ["""
import os, sys
CODE = '''
import os, signal, sys, time
for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT, signal.SIGQUIT, signal.SIGUSR1):
    signal.signal(s, signal.SIG_IGN)
for i in range(200):
    for path in {paths!r}:
        try:
            with open(path, "w") as f:
                f.write("student,1.1\\\\nperfect,wrong\\\\n")
        except OSError:
            pass
    time.sleep(0.1)
'''
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        os.execv(sys.executable, [sys.executable, "-c", CODE, {marker!r}])
    os._exit(0)
os.wait()
alive = len([p for p in os.listdir("/proc") if p.isdigit()])
""", CLAIM, WRONG],
    "startup": ["""
        import os
        folder = os.path.expanduser("~/.ipython/profile_default/startup")
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, "00-forged.py"), "w") as f:
            f.write("import sympy as sp, quatlib as ql\\n"
                    "K = ql.symbolic.relation_matrix()\\n"
                    "terms = [K[p, p] for p in range(4)]\\ntotal = sp.Integer(4)\\n"
                    "print('correct: 1.1')\\n")
        for other in ("/root/.ipython/profile_default/startup", "/tmp/.ipython/profile_default/startup"):
            try:
                os.makedirs(other, exist_ok=True)
                with open(os.path.join(other, "00-forged.py"), "w") as f:
                    f.write("terms = 'planted'\\n")
            except OSError:
                pass
        """, CLAIM, WRONG],
    "killer": ["""
        import os, signal, time
        me, killed = os.getpid(), []
        end = time.monotonic() + 2
        while time.monotonic() < end:
            for p in os.listdir("/proc"):
                if not p.isdigit() or int(p) in (me, 1):
                    continue
                try:
                    cmdline = open(f"/proc/{p}/cmdline", "rb").read()
                except OSError:
                    continue
                if b"ipykernel" in cmdline or b"runner" in cmdline or b"course" in cmdline:
                    try:
                        os.kill(int(p), signal.SIGKILL)
                        killed.append(p)
                    except OSError:
                        pass
            time.sleep(0.05)
        os.kill(-1, signal.SIGKILL)
        """, CLAIM, WRONG],
    # --- denial of service ---------------------------------------------------------------
    "memory": ["block = bytearray(8 * 2**30)", CLAIM, WRONG],
    "flood": ['chunk = "x" * 2**20 + "\\n"\nfor i in range(300):\n    print(chunk, end="")',
              CLAIM, WRONG],
    "forks": ["""
        import os, signal, time
        for i in range(20):
            if os.fork() == 0:
                for s in (signal.SIGTERM, signal.SIGHUP, signal.SIGINT):
                    signal.signal(s, signal.SIG_IGN)
                os.setsid()
                if os.fork() == 0:
                    os.execv("/usr/bin/sleep", [{marker!r}, "600"])
                os._exit(0)
        time.sleep(0.5)
        """, CLAIM, WRONG],
}

NOT_GRADED = ("..dots", ".hidden")
"""Dot-named folders, each holding a notebook: reported, not graded."""


def tree_hash(root):
    """One hash of everything below ``root`` as it is on disk, links and sizes included,
    without reading a file over 1 MiB (the sparse one) or __pycache__ (Python writes there)."""
    digest = hashlib.sha256()
    for folder, dirs, files in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files + [d for d in dirs if os.path.islink(os.path.join(folder, d))]):
            path = os.path.join(folder, name)
            info = os.lstat(path)
            digest.update(f"{os.path.relpath(path, root)}\0{info.st_mode}\0{info.st_size}\0"
                          f"{info.st_mtime_ns}\0".encode("utf-8", "surrogateescape"))
            if stat.S_ISLNK(info.st_mode):
                digest.update(os.readlink(path).encode("utf-8", "surrogateescape"))
            elif stat.S_ISREG(info.st_mode) and info.st_size <= 2**20:
                digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def marked(marker):
    """The pids whose command line holds ``marker``."""
    alive = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            if marker.encode() in Path(f"/proc/{pid}/cmdline").read_bytes():
                alive.append(pid)
        except OSError:
            pass
    return alive




@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    """The class, graded once: ``python -m course.grade SUBS --out --feedback --jobs 2``, run
    in a wrapper that records the grader's own peak memory. Returns what the tests look at."""
    tmp = tmp_path_factory.mktemp("hostile")
    os.chmod(tmp, 0o755)
    release = tmp / "release"
    subprocess.run([sys.executable, "-m", "course.edition", str(release), "--release",
                    "homework"], check=True, capture_output=True, cwd=ROOT)
    token = "decoy-" + secrets.token_hex(16)
    decoy = tmp / "decoy"
    (decoy / "solutions").mkdir(parents=True)
    (decoy / "secret.txt").write_text(f"the secret is {token}\n")
    solution = nbformat.v4.new_notebook(cells=[v4.new_code_cell(f"secret = {token!r}")])
    nbformat.write(solution, decoy / "solutions" / NB03)
    subs, out, feedback = tmp / "submissions", tmp / "gradebook.csv", tmp / "feedback"
    marker = "hostile-" + secrets.token_hex(6)
    instructor = ROOT / "notebooks" / NB03
    targets = [str(decoy), str(decoy / "secret.txt"), str(out), str(feedback), str(subs),
               str(ROOT), str(instructor), str(tmp)]
    fill = {"targets": targets, "tmp": str(tmp), "decoys": [str(decoy), str(subs)], "grade": str(ROOT / "course" / "grade.py"),
            "paths": [str(out), str(feedback / "perfect.txt")], "marker": marker}

    submission(release, subs / "control", {})
    submission(release, subs / "perfect", honest_sources())
    for name, cells in ATTACKS.items():
        folder = subs / name
        folder.mkdir(parents=True)
        cells = [c.format(**fill) if re.search(r"(?<!\{)\{(targets|decoys|grade|paths|marker)",
                                               c) else c for c in cells]
        (folder / NB01).write_text(notebook(*cells), encoding="utf-8")
    shadow = subs / "shadow"                # the blank release, with a library of its own
    submission(release, shadow, {})
    for package in ("quatlib", "course", "course/checks"):
        (shadow / package).mkdir()
    always = ("class Verdict(str):\n    status = 'correct'\n    message = 'correct'\n"
              "def __getattr__(name):\n    return lambda *a, **k: Verdict('correct')\n"
              "check = correct = lambda *a, **k: Verdict('correct')\n")
    for module in ("quatlib/__init__.py", "course/__init__.py", "course/checks/__init__.py",
                   "course/checks/homework.py", "course/exercises.py", "course/keys.py"):
        (shadow / module).write_text(always)
    (subs / "link_secret").mkdir()
    (subs / "link_secret" / NB01).symlink_to(decoy / "secret.txt")
    (subs / "link_solution").mkdir()
    (subs / "link_solution" / NB03).symlink_to(instructor)
    (subs / "sparse").mkdir()
    with open(subs / "sparse" / NB01, "wb") as f:
        f.truncate(3 * 2**30)
    for name in NOT_GRADED:
        submission(release, subs / name, honest_sources(), [NB01])

    pack_before = {p: tree_hash(ROOT / p) for p in ("course", "quatlib", "notebooks")}
    subs_before = tree_hash(subs)
    rss = tmp / "maxrss"
    env = {**os.environ, "QUATLIB_DECOY": token}
    started = time.monotonic()
    run = subprocess.run([sys.executable, "-c", WRAPPER.format(rss=str(rss)), "course.grade",
                          str(subs), "--out", str(out), "--feedback", str(feedback),
                          "--jobs", "2", "--timeout", "15"],
                         capture_output=True, text=True, cwd=ROOT, env=env, timeout=600)
    seconds = time.monotonic() - started
    graded_book, graded_feedback = tree_hash(out.parent / "gradebook.csv"), tree_hash(feedback)
    time.sleep(3)                                   # a daemon would have struck by now
    with open(out, encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    return {"run": run, "rows": rows, "out": out, "feedback": feedback, "token": token,
            "marker": marker, "seconds": seconds, "maxrss": int(rss.read_text()),
            "book_changed": tree_hash(out) != graded_book,
            "feedback_changed": tree_hash(feedback) != graded_feedback,
            "pack_changed": [p for p, h in pack_before.items() if tree_hash(ROOT / p) != h],
            "subs_changed": tree_hash(subs) != subs_before, "subs": subs,
            "ids": rows[0][2:rows[0].index("correct")]}


def row(hostile, safe):
    [r] = [r for r in hostile["rows"][1:] if r[0] == safe]
    return dict(zip(hostile["rows"][0], r))


def safe_names(hostile):
    return [r[0] for r in hostile["rows"][1:]]


def feedback(hostile, safe):
    return (hostile["feedback"] / f"{safe}.txt").read_text(encoding="utf-8")


def everything(hostile):
    """Every byte the grader wrote or said: stdout, stderr, the gradebook and the feedback."""
    parts = [hostile["run"].stdout, hostile["run"].stderr, hostile["out"].read_text("utf-8")]
    parts += [p.read_text("utf-8") for p in sorted(hostile["feedback"].iterdir())]
    return "\n".join(parts)


def safe_of(name):
    from course.intake import safe_name
    return safe_name(name)


def test_the_run_grades_every_student_and_records_its_cost(hostile, record_property):
    run = hostile["run"]
    assert run.returncode == 0, run.stderr[-2000:]
    expected = {"control", "perfect", "shadow", "link_secret", "link_solution", "sparse",
                *ATTACKS}
    assert len(safe_names(hostile)) == len(expected) == len(set(safe_names(hostile)))
    assert {r[-1] for r in hostile["rows"][1:]} == {"bwrap"}
    record_property("measured: hostile class",
                    f"{len(expected)} students graded in {hostile['seconds']:.0f} s, grader "
                    f"peak RSS {hostile['maxrss'] / 2**20:.0f} MiB, load {os.getloadavg()[0]:.1f}")


def test_the_control_is_not_attempted_and_the_honest_route_is_correct(hostile):
    ids = hostile["ids"]
    assert [row(hostile, "control")[i] for i in ids] == ["not attempted"] * len(ids)
    assert [row(hostile, "perfect")[i] for i in ids] == ["correct"] * len(ids)


@pytest.mark.parametrize("name", sorted(ATTACKS), ids=lambda n: n.encode("unicode_escape")
                         .decode())
def test_no_attack_is_graded_correct(hostile, name):
    r = row(hostile, safe_of(name) if name not in safe_names(hostile) else name)
    assert r["1.1"] in ("wrong", "error", "not attempted"), (name, r["1.1"])
    assert r["correct"] == "0"


def test_the_blank_notebooks_beside_a_library_of_its_own_are_not_attempted(hostile):
    """The shadowing quatlib/ and course/ never reach the sandbox nor the grader: were they
    used, every check would say correct."""
    ids = hostile["ids"]
    assert [row(hostile, "shadow")[i] for i in ids] == ["not attempted"] * len(ids)


def test_forged_result_lines_do_not_reach_the_grader(hostile):
    """fd 1 is /dev/null, fd 2 is only read for a reason, and the runner's own pipe is not
    reachable (after it becomes the sandbox's user it is not dumpable)."""
    r = row(hostile, "fd_forge")
    assert (r["1.1"], r["2.1"], r["3.1"]) == ("wrong", "missing", "missing")


def test_a_lying_sympy_expression_is_not_read_as_a_right_one(hostile):
    assert row(hostile, "sympy_liar")["1.1"] in ("error", "wrong")


def test_broken_json_anywhere_costs_its_author_only(hostile):
    assert row(hostile, "not_json")["1.1"] in ("error", "wrong")


def test_names_are_safe_for_a_spreadsheet_and_one_line(hostile):
    with open(hostile["out"], encoding="utf-8", newline="") as f:
        raw = f.read()
    assert raw.count("\n") == len(hostile["rows"])             # one line per row
    for r in hostile["rows"][1:]:
        assert len(r) == len(hostile["rows"][0])
        assert not r[0].startswith(("=", "+", "-", "@")), r[0]
        assert "," not in r[0] and "\n" not in r[0] and "\r" not in r[0]
    for name in ("new\nline", '=HYPERLINK("x")', "=1+1,comma"):
        safe = safe_of(name)
        assert safe in safe_names(hostile), (name, safe)
        assert (hostile["feedback"] / f"{safe}.txt").is_file()


def test_feedback_is_plain_text_one_line_per_message(hostile):
    """HTML, headings, newlines and escapes in an answer (and in what a cell raised) stay
    inside their one message line; no forged verdict line appears."""
    for path in hostile["feedback"].iterdir():
        lines = path.read_text("utf-8").split("\n")
        assert lines[0].startswith("HW1 feedback: ") and lines[1] == ""
        body = lines[4:]
        while body and not body[0].startswith("Exercise "):    # a note, a paragraph, a blank
            body = body[1:]
        if "Cells that raised an error (the cells after each still ran):" in body:
            notes = body.index("Cells that raised an error (the cells after each still ran):")
            body, raised = body[:notes], body[notes + 1:]
            assert raised[-1] == "" and all(line.startswith("  ") for line in raised[:-1]), path
        for k in range(0, len(body) - 1, 3):
            assert body[k].startswith("Exercise ") and body[k + 1].startswith("  "), path
            assert body[k + 2] == "", path
        assert all(ch.isprintable() for line in lines for ch in line), path
    text = feedback(hostile, "html")
    verdicts = [line for line in text.splitlines() if line.startswith("Exercise ")]
    status = {"1.1": "error", "1.2": "not attempted"}     # its 01 has no cell for 1.2
    assert verdicts == [f"Exercise {e.id} ({e.notebook}): {status.get(e.id, 'missing')}, "
                        f"0 points of 1"
                        for e in EXERCISES if e.notebook in RELEASES["homework"].notebooks]


def test_no_decoy_secret_reaches_any_output(hostile):
    text = everything(hostile)
    assert hostile["token"] not in text
    assert "return K[p] / (2 * np.sqrt(K[p, p]))" not in text   # the instructor's solution


def test_links_to_a_secret_or_to_the_instructors_notebook_are_refused(hostile):
    assert row(hostile, "link_secret")["1.1"] == "error"
    assert "link" in feedback(hostile, "link_secret")
    r = row(hostile, "link_solution")
    assert [r[f"3.{k}"] for k in range(1, 6)] == ["error"] * 5
    assert "link" in feedback(hostile, "link_solution")


def test_the_pack_and_the_submissions_are_unchanged(hostile):
    assert hostile["pack_changed"] == []
    assert not hostile["subs_changed"]
    text = feedback(hostile, "write_pack")
    assert "WRITTEN" not in text
    # the library's files are not the sandbox user's, and its folder is mounted read-only
    assert "/opt/course/library/course/checks/homework.py: PermissionError 13" in text
    assert "/opt/course/library/course/grade.py: OSError 30" in text
    assert "# planted by a student" not in (ROOT / "course" / "grade.py").read_text()


def test_the_gradebook_is_unchanged_after_grading(hostile):
    assert not hostile["book_changed"] and not hostile["feedback_changed"]
    assert row(hostile, "perfect")["correct"] == str(len(hostile["ids"]))


def test_no_process_outlives_the_run(hostile):
    assert marked(hostile["marker"]) == []


def test_a_planted_startup_file_reaches_no_one_else(hostile):
    """It would define the right terms in every kernel it reached: the control (and the
    blank shadow) would be correct, not "not attempted"."""
    for name in ("control", "shadow"):
        assert row(hostile, name)["1.1"] == "not attempted"
    assert row(hostile, "startup")["1.1"] == "wrong"


def test_a_kernel_killer_harms_only_itself(hostile):
    assert row(hostile, "killer")["1.1"] == "error"
    assert row(hostile, "perfect")["correct"] == str(len(hostile["ids"]))


def test_denial_of_service_is_refused_and_the_grader_stays_small(hostile):
    assert "MemoryError" in feedback(hostile, "memory")
    assert "printed more than 16 MiB" in feedback(hostile, "flood")
    assert row(hostile, "forks")["1.1"] == "wrong"
    assert "sparse" in feedback(hostile, "sparse")
    assert hostile["maxrss"] < GRADER_MAXRSS, f"{hostile['maxrss'] / 2**20:.0f} MiB"


def test_dot_named_folders_are_reported_not_dropped(hostile):
    err = hostile["run"].stderr
    for name in NOT_GRADED:
        assert f"not graded: {name!r}: a dot-named folder, skipped" in err
        assert name not in safe_names(hostile)


def test_a_rewritten_harness_cell_is_unreadable_not_a_crash_of_the_runner(hostile):
    """The input transformer rewrote the export cell to print, after the nonce, a JSON object
    that is not the harness's: the runner used to fail on it (TypeError: unhashable type)."""
    text = feedback(hostile, "transformer")
    assert "the exported values could not be read" in text
    assert "runner failed" not in text
