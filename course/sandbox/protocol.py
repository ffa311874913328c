"""What goes into a run and what comes back: the runner's job (:func:`make_job`), and the
one line of JSON per notebook it writes, parsed strictly into :class:`NotebookResult`
objects (:func:`results`). Everything that comes back was written by a process the
student's code could reach: it is checked field by field, and a malformed line is a reason,
never an exception."""

import json
import os
import secrets
from dataclasses import dataclass, field

from course import values as _values

from .limits import STARTUP_TIMEOUT, Limits


@dataclass(frozen=True)
class NotebookResult:
    """What came back from one notebook.

    Attributes
    ----------
    ran : bool
        The notebook ran to its end (a cell that raised did not stop it).
    why : str or None
        If not, one line saying why (its time was up, the kernel died, ...).
    errors : tuple
        ``(cell index, "ZeroDivisionError: ...")`` for each cell that raised, the index
        among all the notebook's cells (a cell the notebook's time ran out in, too).
    unrun_from : int or None
        The index of the first cell that did not run because the notebook's time ran out.
    values : dict
        ``{name: encoded value}`` for each exported name the notebook defines (a name it does
        not define is absent); empty if the kernel could not be asked (timeout, output cap,
        kernel died).
    calls : dict
        ``{function name: [{"value": encoded} | {"raised": "TypeError: ..."} |
        {"timeout": True}, ...]}``, one entry per input.
    executed : str or None
        The notebook as it ran (JSON text), if asked for and not longer than
        :attr:`Limits.output` (outputs are dropped first).
    sandboxed : bool
        False if the notebook ran without the sandbox (``sandbox=False``).
    """

    ran: bool
    why: str | None
    errors: tuple = ()
    values: dict = field(default_factory=dict)
    calls: dict = field(default_factory=dict)
    executed: str | None = None
    sandboxed: bool = True
    unrun_from: int | None = None


@dataclass(frozen=True)
class Variable:
    """An input of a call (see :func:`run_notebooks`) that is the value of a variable of the
    notebook, e.g. the student's ``cube``, rather than a value given here."""

    name: str


def _call_input(x):
    return {"variable": x.name} if isinstance(x, Variable) else {"value": _values.encode(x)}


def make_job(notebooks, exports, calls, limits, keep_executed):
    """The runner's job (see course.sandbox.runner), but for where things are."""
    names = [name for name, _ in notebooks]
    return {
        "notebooks": [[name, text] for name, text in notebooks],
        "exports": {name: list(exports.get(name, [])) for name in names},
        "calls": {name: [[function, [_call_input(x) for x in inputs]]
                         for function, inputs in calls.get(name, [])] for name in names},
        "timeout": float(limits.timeout), "startup_timeout": STARTUP_TIMEOUT,
        "output": int(limits.output), "keep_executed": bool(keep_executed),
        "processes": int(limits.processes), "nonce": secrets.token_hex(16),
        "caches": caches(),
    }


_CACHES = None


def caches():
    """``{path under HOME: text}`` the runner writes into each student's fresh HOME before the
    first kernel starts: matplotlib's font list, built once here (each fresh HOME would have
    each student's first figure build it again: about 0.25 s of CPU). Empty where matplotlib
    is not installed."""
    global _CACHES
    if _CACHES is None:
        _CACHES = {}
        try:
            import matplotlib
            from matplotlib import font_manager
        except ImportError:
            return _CACHES
        name = f"fontlist-v{font_manager.FontManager.__version__}.json"
        path = os.path.join(matplotlib.get_cachedir(), name)
        try:
            with open(path, encoding="utf-8") as f:
                _CACHES[f".cache/matplotlib/{name}"] = f.read()
        except OSError:
            pass
    return _CACHES


@dataclass(frozen=True)
class Run:
    """What one call of :func:`run_notebooks` asked for, and the bounds of its run: ``total``
    seconds in all, ``cap`` bytes of results read."""

    names: list
    exports: dict
    calls: dict
    limits: Limits
    keep_executed: bool
    sandbox: bool
    total: float
    cap: int


def results(run, out, err, status, ended):
    """``{name: NotebookResult}`` from what the runner wrote (``out``) and how it ended."""
    names = run.names
    found = {}
    problems = {}
    for line in out.split(b"\n"):
        if not line.strip():
            continue
        try:
            record = _parse_line(line)
            name = record.get("notebook") if isinstance(record, dict) else None
            if name not in names or name in found or name in problems:
                continue  # a line for no notebook of this run (or a second one): ignored
            found[name] = _check_record(record, name, run)
        except ValueError as error:
            guess = _guess_name(line, names)
            if guess and guess not in found:
                problems[guess] = f"the sandbox sent a malformed result ({error})"
    results = {}
    for name in names:
        if name in found:
            results[name] = found[name]
            continue
        if name in problems:
            why = problems[name]
        elif ended == "timeout":
            why = f"the run did not finish within {run.total:g} s (all its notebooks together)"
        elif ended == "overflow":
            why = f"the sandbox sent more than {_values_size(run.cap)}"
        else:
            why = f"the run ended before this notebook reported ({_ending(err, status)})"
        results[name] = NotebookResult(False, why, sandboxed=run.sandbox)
    return results


def _ending(err, status):
    """How a run that did not report ended: the signal that stopped it, else the last line of
    its standard error that is not a kernel's own log (they all log at start), else its exit
    status."""
    signal = -status if status is not None and status < 0 else (
        status - 128 if status is not None and 128 < status < 160 else None)
    if signal:
        return f"stopped by signal {signal}"
    last = [x for x in err.strip().splitlines()
            if x.strip() and not x.lstrip().startswith(("[IPKernelApp]", "[KernelApp]"))]
    return last[-1][:200] if last else f"exit status {status}"


def _values_size(n):
    return f"{n / 2**20:g} MiB"


def _reject_constant(name):
    raise ValueError(f"{name} is not JSON")


def _parse_line(line):
    try:
        return json.loads(line.decode("utf-8"), parse_constant=_reject_constant)
    except RecursionError:
        raise ValueError("the result is nested too deeply") from None
    except UnicodeDecodeError:
        raise ValueError("the result is not UTF-8") from None
    except ValueError as error:
        raise ValueError(f"not JSON: {str(error)[:100]}") from None


def _guess_name(line, names):
    for name in names:
        if json.dumps(name).encode() in line[:4096]:
            return name
    return None


def _text(text):
    """A reason the runner gave, as one line (ValueError if it is not a string)."""
    if not isinstance(text, str):
        raise ValueError("a reason is not a string")
    return _values.one_line(text)


def _check_record(record, name, run):
    """The NotebookResult of one line of the runner's, checked field by field."""
    export_names = run.exports.get(name, [])
    call_counts = [(f, len(i)) for f, i in run.calls.get(name, [])]
    expected = {"notebook", "ran", "why", "errors", "unrun_from", "values", "calls",
                "executed"}
    if set(record) != expected:
        raise ValueError(f"its fields are {sorted(record)[:10]}")
    ran, why = record["ran"], record["why"]
    if type(ran) is not bool:
        raise ValueError("ran is not true or false")
    if why is not None:
        why = _text(why)
    if ran != (why is None):
        raise ValueError("ran and why disagree")
    errors = record["errors"]
    if type(errors) is not list or not all(
            type(e) is dict and set(e) == {"cell", "error"} and type(e["cell"]) is int
            and e["cell"] >= 0 for e in errors):
        raise ValueError("errors is not a list of cells that raised")
    errors = tuple((e["cell"], _text(e["error"])) for e in errors)
    unrun_from = record["unrun_from"]
    if unrun_from is not None and (type(unrun_from) is not int or unrun_from < 0):
        raise ValueError("unrun_from is not a cell's index")
    values = record["values"]
    if type(values) is not dict or not set(values) <= set(export_names):
        raise ValueError("values is not an object of the exported names")
    results = record["calls"]
    if type(results) is not dict:
        raise ValueError("calls is not an object")
    checked = {}
    wanted = dict(call_counts)
    for function, entries in results.items():
        if function not in wanted or type(entries) is not list or len(entries) != wanted[
                function]:
            raise ValueError(f"calls of {str(function)[:40]!r} are not the ones asked for")
        checked[function] = [_check_call(entry) for entry in entries]
    executed = record["executed"]
    if executed is not None:
        if not run.keep_executed or type(executed) is not str:
            raise ValueError("executed is not a notebook text")
        if len(executed) > run.limits.output:
            executed = None
    return NotebookResult(ran, why, errors, values, checked, executed, sandboxed=run.sandbox,
                          unrun_from=unrun_from)


def _check_call(entry):
    if type(entry) is not dict or len(entry) != 1:
        raise ValueError("a call result is not an object of one field")
    ((key, value),) = entry.items()
    if key == "value":
        return {"value": value}
    if key == "raised":
        return {"raised": _text(value)}
    if key == "timeout" and value is True:
        return {"timeout": True}
    raise ValueError(f"a call result has the field {str(key)[:40]!r}")
