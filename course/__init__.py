"""The HW1 course around quatlib: what only the course needs, beside the math.

A notebook checks an answer with ``check("3.5", fails, cube)`` (`course.checks`); each module
says in its docstring what it holds. A release handed to students holds some of the modules,
as its README lists.
"""


def __getattr__(name):
    """``course.check``, imported on first use (the checks load sympy)."""
    if name == "check":
        from .checks import check
        return check
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
