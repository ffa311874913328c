"""The hidden-case harness: cases a student never saw, for a function they wrote, run in the
sandbox and judged here (:class:`Hidden`); and the function as it ran there, replayed to the
exercise's public check (:class:`Replay`). The cases themselves are the exercises' own
(`course.keys`); this module is only how they travel and come back.
"""

import builtins
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .sandbox import Variable


@dataclass(frozen=True)
class Hidden:
    """Cases a student never saw, for a function they wrote: ``function`` is its variable in
    the notebook; ``cases()`` gives ``(description, input)`` pairs, each input one call, and
    ``judge_one(returned, input)`` says in words what is wrong with what the function returned
    (None: right). The function is also called on ``public()``'s inputs and on the notebook's
    ``variables``, which the exercise's public check tries it on (`course.grade` replays them
    to the check); only the cases count here. ``checked`` says what the public check tried, for
    the verdict's words."""

    function: str
    cases: Callable
    judge_one: Callable
    public: Callable = tuple
    variables: tuple = ()
    checked: str = "its public check"

    def inputs(self):
        """Every input to call the function on, in order: the cases, the public check's
        inputs, then a `Variable` for each of ``variables``."""
        return ([x for _, x in self.cases()] + [x for _, x in self.public()]
                + [Variable(name) for name in self.variables])

    def judge(self, outcomes):
        """``(failed, total)``: ``failed`` holds ``(description, what is wrong)`` for each case
        that failed, in order. ``outcomes`` holds, per input of `inputs`, ``{"value": q}``,
        ``{"raised": "TypeError: ..."}`` or ``{"timeout": True}``; None if they could not be
        run (then every case failed)."""
        cases = self.cases()
        if outcomes is None or len(outcomes) != len(self.inputs()):
            return [(what, "it could not be run") for what, _ in cases], len(cases)
        failed = [(what, problem) for (what, x), outcome in zip(cases, outcomes)
                  for problem in [self._problem(x, outcome)] if problem]
        return failed, len(cases)

    def _problem(self, x, outcome):
        if "timeout" in outcome:
            return "it did not finish in time"
        if "raised" in outcome:
            return f"it raised {outcome['raised'][:80]}"
        return self.judge_one(outcome.get("value"), x)


class Replay:
    """The student's function as it ran in the sandbox: called on one of the inputs it ran on
    there, it gives what the student's function gave (or raises what it raised). The public
    check of the exercise can then try it on its own inputs, which are among them.

    ``inputs`` may hold a `course.sandbox.Variable`: ``variables`` gives its value, as the
    notebook exported it."""

    def __init__(self, name, inputs, outcomes, variables=None):
        self.__name__ = name
        variables = variables or {}
        self._runs = [(variables.get(x.name) if isinstance(x, Variable) else x, outcome)
                      for x, outcome in zip(inputs, outcomes)]

    def __call__(self, M):
        for given, outcome in self._runs:
            if given is not None and _same(given, M):
                if "value" in outcome:
                    return outcome["value"]
                raise _raised(outcome)
        raise LookupError("this input was not run when the notebook was graded")


def _raised(outcome):
    """The exception an outcome reports, as the student's code raised it where it can be made
    again (a built-in exception of that name, with its message), else a RuntimeError of its
    words; a call that did not finish is a TimeoutError."""
    if "raised" not in outcome:
        return TimeoutError("it did not finish in time")
    text = outcome["raised"]
    name, _, message = text.partition(": ")
    kind = getattr(builtins, name, None)
    if isinstance(kind, type) and issubclass(kind, Exception):
        try:
            return kind(message)
        except Exception:                                # one that wants other arguments
            pass
    return RuntimeError(text)


def _same(a, b):
    try:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == b.shape and np.array_equal(a, b)
