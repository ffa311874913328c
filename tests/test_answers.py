"""Every form of an answer that an exercise declares (`Exercise.right`, `Exercise.wrong`) gets
its verdict, in the homework release's own notebooks: run here top to bottom with the honest
route in every other answer cell, the declared cell put in, then the notebook's self-check
cell; and as grading gives it, from the answer values as they leave a kernel (encoded and
decoded) and, for a function, replayed from what it did on grading's inputs."""

import contextlib
import io
import os

import nbformat
import numpy as np
import pytest

from conftest import answer_cell, honest_sources
from course import values
from course.edition import RELEASES
from course.exercises import EXERCISES, exercises_of, judge
from course.hidden import Replay
from course.sandbox import Variable

HOMEWORK = RELEASES["homework"].notebooks

DECLARED = [pytest.param(e, source, start, status, id=f"{e.id} {status} {n}")
            for e in EXERCISES if e.notebook in HOMEWORK
            for status, pairs in (("correct", e.right), ("wrong", e.wrong))
            for n, (source, start) in enumerate(pairs)]


def run(source, namespace):
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(source, "<cell>", "exec"), namespace)


@pytest.fixture(scope="module")
def before(releases, tmp_path_factory):
    """{exercise id: its notebook's namespace just before its answer cell}: the homework
    release's notebooks run here in order, in one folder (02 saves my_24.json for 03), each
    answer cell given the honest route."""
    honest = honest_sources()
    found = {}
    here = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("work"))
    try:
        for name in HOMEWORK:
            nb = nbformat.read(releases["homework"] / "notebooks" / name, as_version=4)
            answers = {answer_cell(nb, e).id: e for e in exercises_of(name)}
            namespace = {"__name__": "__main__"}
            for cell in nb.cells:
                if cell.cell_type != "code":
                    continue
                e = answers.get(cell.id)
                if e is not None:
                    found[e.id] = dict(namespace)
                run(honest[e.id] if e else cell.source, namespace)
    finally:
        os.chdir(here)
    return found


def sent(value):
    """A value as grading reads it: encoded in the kernel, decoded in the grader."""
    return values.decode(values.encode(value))


def graded(e, namespace):
    """(status, message) as grading gives them, from the namespace's answer values."""
    answers = [sent(namespace[a]) for a in e.answers]
    outcomes = None
    if e.hidden is not None:
        function = namespace[e.hidden.function]
        outcomes = []
        for x in e.hidden.inputs():
            try:
                x = namespace[x.name] if isinstance(x, Variable) else x
                outcomes.append({"value": sent(function(np.array(x)))})
            except Exception as error:
                outcomes.append({"raised": f"{type(error).__name__}: {error}"})
        variables = {v: sent(namespace[v]) for v in e.hidden.variables}
        answers[e.answers.index(e.hidden.function)] = Replay(
            e.hidden.function, e.hidden.inputs(), outcomes, variables)
    given = [sent(namespace[name]) for name, _ in e.given]
    return judge(e, answers, given, outcomes)[:2]


@pytest.mark.parametrize("e, source, start, status", DECLARED)
def test_a_declared_answer_gets_its_verdict_in_the_notebook_and_when_graded(
        before, e, source, start, status):
    namespace = dict(before[e.id])
    run(source, namespace)
    verdict = eval(e.call, namespace)                   # the notebook's self-check cell
    assert (verdict.status, verdict.message[:len(start)]) == (status, start)
    assert graded(e, namespace) == (verdict.status, " ".join(verdict.message.split()))


def test_every_exercise_of_the_homework_declares_a_wrong_answer_and_most_a_right_form():
    for e in EXERCISES:
        assert e.wrong, e.id
    assert sum(bool(e.right) for e in EXERCISES if e.notebook in HOMEWORK) >= 9
