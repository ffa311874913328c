"""Adding an exercise is its notebook cells, its check and one declaration: a throwaway
exercise 9.1, in a temporary notebook, is graded, shown in the answer key, and left out of a
release, with nothing else changed."""

import shutil
from dataclasses import replace

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from conftest import ROOT
from course import checks, edition, exercises, grade, handouts, intake, sandbox
from course.checks import correct, not_attempted, wrong

NOTEBOOK = "09_throwaway.ipynb"

CHECK = '''
from course.checks import correct, exercise, not_attempted, wrong


@exercise("9.1")
def check_nine(answer):
    """Exercise 9.1: three squared."""
    verdict = not_attempted(answer, "three squared")
    if verdict:
        return verdict
    return correct("three squared") if answer == 9 else wrong(f"{answer} is not three squared")
'''
"""The exercise's check, as it would stand in a module of course/checks/."""


def check_nine(answer):
    verdict = not_attempted(answer, "three squared")
    if verdict:
        return verdict
    return correct("three squared") if answer == 9 else wrong(f"{answer} is not three squared")


@pytest.fixture()
def throwaway(monkeypatch, tmp_path):
    """Exercise 9.1 declared and its check registered, for the length of one test: the two
    registries (`course.exercises.EXERCISES`, `course.checks.CHECKS`) and nothing else; and
    its notebook."""
    monkeypatch.setitem(checks.CHECKS, "9.1", check_nine)
    check_nine.exercise = "9.1"
    declared = exercises.Exercise("9.1", NOTEBOOK, ("answer",), check_nine, lambda: (9,),
                                  lambda answer: f"<p>three squared is {answer}</p>",
                                  giveaways=(r"three squared is 9",),
                                  wrong=(("answer = 8", "8 is not three squared"),))
    monkeypatch.setattr(exercises, "EXERCISES", exercises.EXERCISES + (declared,))
    nb = new_notebook(cells=[
        new_markdown_cell("# 09 — A throwaway"),
        new_code_cell("from course import check"),
        new_markdown_cell("### Exercise 9.1: three squared\n\nWhat is 3²?"),
        new_code_cell("answer = None  # a number"),
        new_code_cell('check("9.1", answer)'),
        new_code_cell('answer = 3 ** 2\ncheck("9.1", answer)', metadata={"tags": ["solution"]}),
        new_markdown_cell("Three squared is 9.", metadata={"tags": ["solution"]}),
    ])
    return declared, nb


def test_it_is_graded(throwaway, tmp_path):
    declared, nb = throwaway
    library = tmp_path / "library"
    edition.build(library, "homework")
    (library / "course" / "checks" / "throwaway.py").write_text(CHECK, encoding="utf-8")
    release = replace(edition.RELEASES["homework"], notebooks=(NOTEBOOK,))
    verdicts = {}
    handed_out = edition.student_edition(nb)
    for who, source in (("right", "answer = 3 * 3"), ("wrong", declared.wrong[0][0]),
                        ("blank", "answer = None")):
        handed_out.cells[3].source = source
        student = intake.Student(who, who, {NOTEBOOK: nbformat.writes(handed_out)})
        verdicts[who] = grade.grade_student(student, release, library, sandbox.Limits(timeout=60),
                                            isolation="bwrap").verdicts["9.1"]
    assert verdicts == {"right": ("correct", "correct: three squared"),
                        "wrong": ("wrong", "8 is not three squared"),
                        "blank": ("not attempted",
                                  "no answer: the answer cell still holds None; it asked for three squared")}


def test_it_is_shown_in_the_answer_key(throwaway):
    declared, nb = throwaway
    instructor = {path.name: nbformat.read(path, as_version=4)
                  for path in sorted((ROOT / "notebooks").glob("*.ipynb"))}
    page = handouts.answer_key_page({**instructor, NOTEBOOK: nb}, handouts.cube_facts())
    assert "Exercise 9.1: three squared" in page and "three squared is 9" in page


def test_it_is_left_out_of_a_release(throwaway, tmp_path, monkeypatch):
    declared, nb = throwaway
    notebooks = tmp_path / "notebooks"
    shutil.copytree(ROOT / "notebooks", notebooks)
    nbformat.write(nb, notebooks / NOTEBOOK)
    monkeypatch.chdir(ROOT)
    for release in edition.RELEASES:
        out = tmp_path / release
        edition.build(out, release, notebooks=notebooks)
        assert not (out / "notebooks" / NOTEBOOK).exists()
        assert not any("9.1" in p.read_text(encoding="utf-8") for p in out.rglob("*.py"))


def test_its_giveaways_are_looked_for(throwaway, tmp_path, monkeypatch):
    """The release tests read each exercise's giveaways from its declaration: they find 9.1's
    in its instructor notebook, and in no release (which leaves the notebook out)."""
    from test_releases import giveaways_in, notebook_texts, release_texts

    declared, nb = throwaway
    assert ("9.1", "Three squared is 9") in [
        found for _, text in notebook_texts(nb) for found in giveaways_in(text)]
    notebooks = tmp_path / "notebooks"
    shutil.copytree(ROOT / "notebooks", notebooks)
    nbformat.write(nb, notebooks / NOTEBOOK)
    out = tmp_path / "homework"
    edition.build(out, "homework", notebooks=notebooks)
    assert [found for _, _, text in release_texts(out) for found in giveaways_in(text)
            if found[0] == "9.1"] == []
