"""course.intake: a class's submissions are read safely and every oddity is reported."""

import csv
import io
import os
import socket
import tempfile

import pytest

from course import intake
from course.intake import Student, collect, safe_name

NB = "hw1.ipynb"
TEXT = '{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}'


@pytest.fixture
def secret(tmp_path):
    path = tmp_path / "secret.txt"
    path.write_text("the answer key")
    return path


@pytest.fixture
def submissions(tmp_path, secret):
    root = tmp_path / "submissions"
    root.mkdir()

    def student(name, *parts, text=TEXT):
        folder = root / name
        folder.mkdir(exist_ok=True)
        target = folder.joinpath(*parts) if parts else folder / NB
        target.parent.mkdir(parents=True, exist_ok=True)
        if text is not None:
            target.write_text(text)
        return folder

    student("alice")
    student("bob", "deep", "er", NB, text="deeper")
    (root / "bob" / "shallow").mkdir()
    (root / "bob" / "shallow" / NB).write_text("shallow")
    linked = student("mallory-link", text=None)
    (linked / NB).symlink_to(secret)
    fifo = student("mallory-fifo", text=None)
    os.mkfifo(fifo / NB)
    null = student("mallory-null", text=None)
    (null / NB).symlink_to("/dev/null")
    sparse = student("mallory-sparse", text=None)
    with open(sparse / NB, "wb") as file:
        file.truncate(3 * 2**30)
    sock = student("mallory-socket", text=None)
    server = socket.socket(socket.AF_UNIX)
    short = tempfile.mkdtemp(dir="/tmp")          # a socket's path must be short: bind, then move
    server.bind(os.path.join(short, "s"))
    os.rename(os.path.join(short, "s"), sock / NB)
    os.rmdir(short)
    student("..dots")
    student(".hidden")
    student("eve\nnewline")
    student("=1+1,comma")
    student("=1+1;comma")  # sanitizes like the one above
    (root / "stray.ipynb").write_text(TEXT)
    (root / "link-to-secret").symlink_to(secret.parent)
    yield root
    server.close()


def by_name(students):
    return {s.name: s for s in students}


def test_regular_notebooks_are_read_the_shallowest_first(submissions):
    students, _ = collect(submissions, [NB, "missing.ipynb"])
    got = by_name(students)
    assert isinstance(got["alice"], Student) and got["alice"].notebooks == {NB: TEXT}
    assert got["alice"].problems == ["missing.ipynb: not found"]
    assert got["bob"].notebooks[NB] == "shallow"
    assert [s.name for s in students] == sorted(s.name for s in students)


def test_links_fifos_devices_and_sockets_are_refused_never_read(submissions):
    got = by_name(collect(submissions, [NB])[0])
    for name, kind in (("mallory-link", "a symbolic link"), ("mallory-fifo", "a FIFO"),
                       ("mallory-null", "a symbolic link"), ("mallory-socket", "a socket")):
        assert got[name].notebooks == {}, name
        assert got[name].problems == [f"'{NB}': {kind}, refused"], name
    assert "the answer key" not in repr(got)


def test_a_sparse_3_gib_notebook_is_refused_by_its_size(submissions):
    student = by_name(collect(submissions, [NB])[0])["mallory-sparse"]
    assert student.notebooks == {}
    assert student.problems == [f"'{NB}': 3072.0 MiB (more than the 20.0 MiB allowed; "
                                "a sparse file), refused"]


def test_the_folder_cap_counts_what_is_read(tmp_path):
    root = tmp_path / "s"
    (root / "ann").mkdir(parents=True)
    (root / "ann" / "a.ipynb").write_text("x" * 600)
    (root / "ann" / "b.ipynb").write_text("x" * 600)
    (ann,), _ = collect(root, ["a.ipynb", "b.ipynb"], max_folder=1000)
    assert list(ann.notebooks) == ["a.ipynb"]
    assert ann.problems == ["'b.ipynb': the folder's notebooks together exceed the folder's "
                            "size limit, refused"]


def test_top_level_oddities_are_reported(submissions):
    students, problems = collect(submissions, [NB])
    names = {s.name for s in students}
    assert "..dots" not in names and ".hidden" not in names
    assert problems == [
        "'..dots': a dot-named folder, skipped",
        "'.hidden': a dot-named folder, skipped",
        "'link-to-secret': a symbolic link, not followed",
        "'stray.ipynb': a plain file at the top level, not a student's folder",
    ]


def test_safe_names_are_neutralised_and_unique(submissions):
    got = by_name(collect(submissions, [NB])[0])
    assert got["eve\nnewline"].safe == "evenewline"
    assert got["=1+1,comma"].safe == "'=1+1_comma"
    assert got["=1+1;comma"].safe == "'=1+1_comma-2"
    safes = [s.safe for s in got.values()]
    assert len(set(safes)) == len(safes)
    for safe in safes:
        assert not any(c in safe for c in ",/\\\n\r\t\x00")
        assert not safe.startswith(("=", "+", "-", "@"))
        row = io.StringIO()
        csv.writer(row).writerow([safe, 1])
        assert row.getvalue().count(",") == 1


@pytest.mark.parametrize("name, safe", [
    ("+cmd", "'+cmd"), ("-2+3", "'-2+3"), ("@SUM(A1)", "'@SUM(A1)"), ("\t=x", "'=x"),
    ("\r=x", "'=x"), ("a/b\\c", "a_b_c"), ("", "student"), ("\n", "student"),
    ("caf\udce9", "caf\ufffd"), ("x" * 300, "x" * 100),
])
def test_safe_name(name, safe):
    assert safe_name(name) == safe


def test_an_unreadable_folder_is_reported(tmp_path, monkeypatch):
    root = tmp_path / "s"
    (root / "locked").mkdir(parents=True)
    (root / "open").mkdir()
    (root / "open" / NB).write_text(TEXT)
    (root / "locked").chmod(0)
    try:
        if os.geteuid() == 0:
            # root reads a folder of mode 000 all the same: make the listing fail as it
            # would for anyone else
            real = intake._scandir

            def scandir(path):
                if os.path.basename(path) == "locked":
                    raise PermissionError(13, "Permission denied", str(path))
                return real(path)
            monkeypatch.setattr(intake, "_scandir", scandir)
        students, problems = collect(root, [NB])
    finally:
        (root / "locked").chmod(0o755)
    assert [s.name for s in students] == ["open"]
    assert problems == ["'locked': an unreadable folder, skipped"]


def test_a_folder_whose_name_is_safe_keeps_it(tmp_path):
    """``x_y`` stays ``x_y`` beside ``x,y``, which becomes ``x_y-2``: a student is never given
    the safe name that another's folder already is."""
    for name in ("x,y", "x_y"):
        (tmp_path / name).mkdir()
    students, _ = intake.collect(tmp_path, ["01_relations.ipynb"])
    assert {s.name: s.safe for s in students} == {"x_y": "x_y", "x,y": "x_y-2"}
