"""Grading handed-in notebooks (course.grade), end to end, by the documented command.

The submissions are built from the homework release (conftest.py's `graded`): a blank one, a
perfect one (the honest route), a wrong 2.1 carried forward, an e23 that always divides by
q_s >= 0, a wrong answer to every exercise of 01 and 03, tampered checks, an endless loop, a cell
that raises, a corrupt notebook, and a folder with no notebooks. One grading run judges them.
"""

import csv

import pytest

from conftest import GRADED_WRONG, ROOT
from course import grade
from course import notebooks as nbtools
from course.exercises import EXERCISES, exercise
from course.hidden import Replay


def row(graded, student):
    out = graded["endless_out"] if student == "loop" else graded["out"]
    with open(out, encoding="utf-8", newline="") as f:
        return {r["student"]: r for r in csv.DictReader(f)}[student]


def feedback(graded, student):
    return (graded["feedback"] / f"{student}.txt").read_text(encoding="utf-8")


def test_the_gradebook_has_a_row_per_student_and_a_column_per_exercise(graded):
    with open(graded["out"], encoding="utf-8", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["student", "folder", *graded["ids"], "correct", "of", "points",
                       "max_points", "partial_credit", "note", "sandbox"]
    assert [r[1] for r in rows[1:]] == [r[0] for r in rows[1:]]      # the folders are safe names
    assert [r[0] for r in rows[1:]] == sorted(graded["students"])
    assert {r[-1] for r in rows[1:]} == {"bwrap"}
    assert graded["run"].returncode == 0, graded["run"].stderr


def test_the_honest_route_is_all_correct(graded):
    """Each answer cell given the instructor's first solution cell, which uses only what the
    homework release ships."""
    r = row(graded, "perfect")
    assert [r[i] for i in graded["ids"]] == ["correct"] * len(graded["ids"])


def test_a_blank_release_runs_and_is_not_attempted(graded):
    """Every notebook ran top to bottom without an error: an error would make it "error"."""
    r = row(graded, "blank")
    assert [r[i] for i in graded["ids"]] == ["not attempted"] * len(graded["ids"])


def test_a_wrong_2_1_costs_2_1_only(graded):
    """23 of the 24 and one twice: 2.1 is wrong, 2.2 and every 3.x, judged on those 24, right."""
    r = row(graded, "carried")
    assert r["2.1"] == "wrong" and "appears again" in feedback(graded, "carried")
    assert [r[i] for i in graded["ids"] if i != "2.1"] == ["correct"] * (len(graded["ids"]) - 1)


def test_an_e23_that_knows_only_the_public_checks_inputs_loses_3_4_on_its_hidden_cases(graded):
    """It read the self-check's source and tabled its draws: the public check passes, the
    hidden cases find it, and the feedback says what held and which kind of case failed, in
    words, never an expected value, and never "correct"."""
    r = row(graded, "tables")
    assert r["3.4"] == "wrong"
    [line] = [line for line in feedback(graded, "tables").splitlines()
              if "hidden cases:" in line]
    assert line.startswith("  the two worked examples, the check's own rotations and your 24: "
                           "right; hidden cases: ")
    assert "; the first, a random rotation: " in line
    assert [r[i] for i in graded["ids"] if i != "3.4"] == ["correct"] * (len(graded["ids"]) - 1)
    share = float(r["partial_credit"].removeprefix("3.4="))          # course.exercises.credit
    assert 0.5 <= share < 1 and r["partial_credit"].startswith("3.4=")
    assert float(r["points"]) == pytest.approx(len(graded["ids"]) - 1 + share, abs=1e-4)
    assert (f"Exercise 3.4 (03_extracting_quaternions.ipynb): wrong, "
            f"{r['partial_credit'][4:]} points of 1") in feedback(graded, "tables")


@pytest.mark.parametrize("package", ["scipy", "transforms3d"])
def test_an_e23_through_a_package_the_release_lacks_is_an_error_that_names_it(graded, package):
    """Grading runs the release's packages only: the import fails in the sandbox."""
    r = row(graded, package)
    assert r["3.4"] == "error"
    text = feedback(graded, package)
    assert (f"{package} is not part of the homework release's environment: grading runs only "
            "the packages it installs") in text
    assert f"No module named '{package}'" in text
    assert r["3.1"] == r["3.5"] == "correct"


def test_a_raising_cell_costs_only_its_own_exercise(graded):
    """3.4's cell raises: 3.4 is an error, named by its heading and the cell's first line;
    3.1, 3.2 and 3.3 before it and 3.5, 3.6 after it are judged on their own."""
    r = row(graded, "raises34")
    assert r["3.4"] == "error"
    assert ("raised ZeroDivisionError: division by zero" in feedback(graded, "raises34"))
    [line] = [line for line in feedback(graded, "raises34").splitlines()
              if line.startswith("  the cell `def e23(M):`")]
    assert "under “Exercise 3.4: your E.2.3, on all 24 (homework step 3)”" in line
    for id in ("2.1", "2.2", "2.3", "2.4", "3.1", "3.2", "3.3", "3.5", "3.6"):
        assert r[id] == "correct", id
    assert r["1.1"] == "missing"


def test_no_verdict_that_is_not_correct_reads_correct(graded):
    for student in graded["students"]:
        lines = feedback(graded, student).splitlines()
        for status, message in zip(lines, lines[1:]):
            if status.startswith("Exercise ") and ": correct, " not in status:
                assert not message.strip().startswith("correct"), (student, status, message)


def test_wrong_answers_of_every_kind_are_wrong_with_their_message(graded):
    r = row(graded, "wrong")
    text = feedback(graded, "wrong")
    for e in EXERCISES:
        if e.id not in graded["ids"]:
            continue
        if e.id == "2.1":                                 # handed in right (see GRADED_WRONG)
            assert r[e.id] == "correct"
        elif e.notebook in GRADED_WRONG:
            assert r[e.id] == "wrong", e.id
            assert e.wrong[0][1] in text, e.id
        else:
            assert r[e.id] == "missing"


def test_printed_or_redefined_checks_count_for_nothing(graded):
    """A check cell replaced by print("correct: ..."), or the checks redefined in the notebook:
    the grader judges the answer values itself, with its own checks."""
    r = row(graded, "tampered")
    assert r["3.5"] == "wrong"                 # fails = [0], with the checks redefined to say correct
    assert r["3.1"] == "correct"               # the honest answer, whatever its check cell prints


def test_a_notebook_that_hangs_raises_or_is_corrupt_is_an_error_and_grading_goes_on(graded):
    for student in ("loop", "corrupt"):
        assert row(graded, student)["1.1"] == "error"
        assert row(graded, student)["2.1"] == "missing"
    assert ("did not run: the notebook's time ran out before it, in the cell `while True:`"
            in feedback(graded, "loop"))
    assert graded["endless"].returncode == 0
    # a cell that raises outside every exercise costs none, and the feedback says where it was
    assert row(graded, "raises")["1.1"] == "correct"
    assert ("01_relations.ipynb: the cell `1 / 0` under “E-39: the rotation matrix of a quaternion” "
            "raised ZeroDivisionError: division by zero") in feedback(graded, "raises")
    assert "not a valid notebook" in feedback(graded, "corrupt")
    assert str(graded["submissions"]) not in feedback(graded, "corrupt")


def test_a_folder_with_no_notebooks_is_missing_everything(graded):
    r = row(graded, "empty")
    assert [r[i] for i in graded["ids"]] == ["missing"] * len(graded["ids"])
    assert "not handed in: 01_relations.ipynb" in feedback(graded, "empty")
    loud = "NO NOTEBOOK OF THE RELEASE FOUND: expected 01_relations.ipynb"
    assert r["note"].startswith(loud) and r["note"].endswith("handed in: notes.txt")
    assert r["points"] == "0" and loud in feedback(graded, "empty")
    assert f"empty: {loud}" in graded["run"].stderr


def test_feedback_gives_every_verdict_with_its_message_in_plain_text(graded):
    text = feedback(graded, "perfect")
    n = len(graded["ids"])
    assert text.startswith(f"HW1 feedback: perfect\n\n{n} points of {n}; {n} of {n} exercises "
                           "correct.")
    assert text.count(", 1 point of 1\n  correct: ") == n
    assert text.count("\n  correct: ") == n and "Cells that raised" not in text
    assert "<" not in text and "#" not in text


@pytest.mark.parametrize("args, message", [
    (["nowhere"], "nowhere: expected a folder of student folders"),
    (["EMPTY"], "no hand-ins in it"),
    (["SUBS", "--timeout", "0"], "expected a number > 0"),
    (["SUBS", "--out", "notebooks/gradebook.csv"], "refusing to write the gradebook"),
    (["SUBS", "--feedback", "notebooks"], "refusing to write --feedback files"),
    (["SUBS", "--jobs", "zero"], "argument --jobs: expected a number > 0"),
    (["SUBS", "--release", "final"], "argument --release: invalid choice"),
], ids=["missing", "empty", "timeout", "out", "feedback", "jobs", "release"])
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
    assert exit.value.code == 0 and "--no-sandbox" in capsys.readouterr().out


def test_the_replay_gives_what_the_students_function_gave():
    """The public check of 3.4 tries e23 on the homework's examples; in the grader it gets
    what e23 gave in the sandbox, or what it raised."""
    import numpy as np

    hidden = exercise("3.4").hidden
    inputs = hidden.inputs()
    outcomes = [{"value": np.full(np.shape(x)[:-2] + (4,), 0.5)} for x in inputs]
    outcomes[0] = {"raised": "TypeError: nope"}
    outcomes[2] = {"raised": "LinAlgError: singular matrix"}
    outcomes[3] = {"timeout": True}
    replay = Replay("e23", inputs, outcomes)
    assert (replay(inputs[1]) == 0.5).all()
    with pytest.raises(TypeError, match="^nope$"):          # as the student's code raised it
        replay(inputs[0])
    with pytest.raises(RuntimeError, match="^LinAlgError: singular matrix$"):
        replay(inputs[2])
    with pytest.raises(TimeoutError, match="did not finish in time"):
        replay(inputs[3])
    with pytest.raises(LookupError, match="not run when the notebook was graded"):
        replay(np.eye(3) * 2)
