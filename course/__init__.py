"""The HW1 course around quatlib: exercises and their checks, the live demo, the library audit,
handouts, editions, slides and grading.

quatlib is the math of the homework; this package is what only the course needs. What a
student may see (the self-checks, the plots) ships with a release; the answer keys and hidden
tests (`course.keys`) never do. The tools are modules::

    python -m course.edition    the releases handed to students
    python -m course.grade      grading handed-in notebooks
    python -m course.handouts   pages and PDFs
    python -m course.slides     the notebooks' slide types

A notebook checks an answer with ``check("3.5", fails)`` (`course.checks.check`).
"""


def __getattr__(name):
    """``course.check``, imported on first use (the checks load sympy)."""
    if name == "check":
        from .checks import check
        return check
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
