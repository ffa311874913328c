"""The tools run from any folder: they find the pack's notebooks and pins from the package
itself, not from the folder they are started in."""

import subprocess
import sys


def run(tool, *args, cwd):
    return subprocess.run([sys.executable, "-m", tool, *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_a_release_is_built_from_another_folder(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    done = run("course.edition", "release", "--release", "homework", cwd=elsewhere)
    assert done.returncode == 0, done.stderr
    assert (elsewhere / "release" / "notebooks" / "01_relations.ipynb").is_file()
    assert (elsewhere / "release" / "environment.txt").read_text(encoding="utf-8").count("==") > 50


def test_a_class_is_graded_from_another_folder(tmp_path):
    (tmp_path / "submissions" / "someone").mkdir(parents=True)
    done = run("course.grade", tmp_path / "submissions", "--out", "gradebook.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    rows = (tmp_path / "gradebook.csv").read_text(encoding="utf-8").splitlines()
    assert rows[1].startswith("someone,someone,missing,")
