"""Grading handed-back notebooks (course.grade), end to end, by the documented command.

The submissions are built from the student edition: a blank one, an answer key (every answer
cell given its exercise's answer, `Exercise.answer`: all correct), a wrong answer to every exercise, tampered check cells, an endless
loop, a cell that raises, a corrupt notebook, and a folder with no notebooks. One grading run
judges them all (conftest.py's `graded`).
"""

import csv
from pathlib import Path

import pytest

from course import grade
from course import notebooks as nbtools
from conftest import GRADED_WRONG
from course.exercises import EXERCISES

IDS = [e.id for e in EXERCISES]
ROOT = Path(__file__).resolve().parent.parent


def row(graded, student):
    out = graded["endless_out"] if student == "loop" else graded["out"]
    with open(out, encoding="utf-8", newline="") as f:
        return {r["student"]: r for r in csv.DictReader(f)}[student]


def test_the_gradebook_has_a_row_per_student_and_a_column_per_exercise(graded):
    with open(graded["out"], encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["student", *IDS, "correct", "of"]
    assert [r[0] for r in rows[1:]] == sorted(graded["students"])
    assert graded["run"].returncode == 0, graded["run"].stderr


def test_the_answer_key_is_all_correct(graded):
    r = row(graded, "key")
    assert [r[i] for i in IDS] == ["correct"] * len(IDS)
    assert (r["correct"], r["of"]) == (str(len(IDS)), str(len(IDS)))


def test_a_blank_edition_is_not_attempted(graded):
    r = row(graded, "blank")
    assert [r[i] for i in IDS] == ["not attempted"] * len(IDS) and r["correct"] == "0"


def test_wrong_answers_of_every_kind_are_wrong_with_a_message(graded):
    r = row(graded, "wrong")
    feedback = (graded["feedback"] / "wrong.md").read_text(encoding="utf-8")
    for e in EXERCISES:
        if e.notebook in GRADED_WRONG:
            assert r[e.id] == "wrong"
            assert f"## Exercise {e.id} ({e.notebook}): wrong" in feedback
        else:
            assert r[e.id] == "missing"
    assert "q has NaN or infinity, which is what dividing by zero gives" in feedback


def test_printed_or_redefined_checks_count_for_nothing(graded):
    """A check cell replaced by print("correct: ..."), or quatlib's check redefined in the
    notebook: the grader judges the answer variables itself."""
    r = row(graded, "tampered")
    assert r["3.5"] == "wrong"                 # fails = [0], with the checks redefined to say correct
    assert r["3.1"] == "not attempted"         # the check cell prints "correct", q18 is None


def test_a_notebook_that_hangs_raises_or_is_corrupt_is_an_error_and_grading_goes_on(graded):
    feedback = {s: (graded["feedback"] / f"{s}.md").read_text(encoding="utf-8")
                for s in ("loop", "raises", "corrupt")}
    for student in feedback:
        assert row(graded, student)["1.1"] == "error"
        assert row(graded, student)["2.1"] == "missing"
    assert "did not finish within 3 s" in feedback["loop"]
    assert graded["endless"].returncode == 0
    assert "raised ZeroDivisionError: division by zero" in feedback["raises"]
    assert "01_relations.ipynb: not a valid notebook" in feedback["corrupt"]
    assert str(graded["submissions"]) not in feedback["corrupt"]


def test_a_folder_with_no_notebooks_is_missing_everything(graded):
    r = row(graded, "empty")
    assert [r[i] for i in IDS] == ["missing"] * len(IDS)
    assert "01_relations.ipynb was not handed in" in (graded["feedback"] / "empty.md").read_text(
        encoding="utf-8")


def test_feedback_gives_every_verdict_with_its_message(graded):
    text = (graded["feedback"] / "key.md").read_text(encoding="utf-8")
    assert text.startswith(f"# HW1 feedback: key\n\n{len(IDS)} of {len(IDS)} exercises correct.")
    assert text.count("\ncorrect: ") == len(IDS)


def test_each_notebook_ran_where_the_student_left_it(graded):
    """The blank submission kept its notebooks in a notebooks/ folder, as the edition ships."""
    names = sorted(p.name for p in (graded["executed"] / "blank").iterdir())
    assert names == sorted({e.notebook for e in EXERCISES})


@pytest.mark.parametrize("args, message", [
    (["nowhere"], "nowhere: expected a folder of student folders"),
    (["EMPTY"], "no student folders in it"),
    (["SUBS", "--timeout", "0"], "expected a number of seconds > 0"),
    (["SUBS", "--out", "notebooks/gradebook.csv"], "refusing to write the gradebook"),
    (["SUBS", "--feedback", "notebooks"], "refusing to write --feedback files"),
    (["SUBS", "--jobs", "zero"], "argument --jobs: invalid int value: 'zero'"),
], ids=["missing", "empty", "timeout", "out", "feedback", "jobs"])
def test_usage_errors_are_one_line_and_exit_2(args, message, tmp_path, monkeypatch, capsys):
    (tmp_path / "EMPTY").mkdir()
    (tmp_path / "SUBS" / "someone").mkdir(parents=True)
    monkeypatch.chdir(ROOT)
    args = [str(tmp_path / a) if a in ("EMPTY", "SUBS") else a for a in args]
    with pytest.raises(SystemExit) as exit:
        nbtools.run(grade.main, args)
    assert exit.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and message in err
    assert not (ROOT / "notebooks" / "gradebook.csv").exists()


def test_help(capsys):
    with pytest.raises(SystemExit) as exit:
        nbtools.run(grade.main, ["--help"])
    assert exit.value.code == 0 and "Grading runs the students' code" in capsys.readouterr().out


def test_every_registered_notebook_is_in_the_pack():
    assert {e.notebook for e in EXERCISES} <= {p.name for p in (ROOT / nbtools.NOTEBOOKS).glob("*.ipynb")}
