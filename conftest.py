"""Test-run settings that hold wherever pytest is started (the README's command, one notebook,
one test file)."""

import pytest


def pytest_collection_modifyitems(items):
    """Under pytest-xdist (``-n 2 --dist loadgroup``): the cells of one notebook run in one
    kernel, so each notebook is one group; the browser tests share one JupyterLab, so they are
    a group too. The student-edition and grading tests share one grading run, the hostile
    class (tests/test_hostile.py) has one of its own, the grading benchmark's test grades a
    small class twice, and the handouts tests share one build of the handouts: all of them are
    one group, "editions", so that the second
    long job is never queued behind the browser tests on the same worker. Everything else is
    spread test by test.

    The longest groups go first (browser, editions, then the notebooks), so that the short
    tests fill the gaps at the end instead of one long group starting last."""
    first = {"browser": 0, "editions": 1}
    for item in items:
        path = item.path
        if path.suffix == ".ipynb":
            group = path.name
        elif path.name == "test_browser.py":
            group = "browser"
        elif path.name in ("test_grade.py", "test_new_exercise.py", "test_handouts.py",
                           "test_hostile.py", "test_benchmark_grading.py"):
            group = "editions"
        else:
            continue
        item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=lambda item: first.get(_group(item), 2 if item.path.suffix == ".ipynb" else 3))


def _group(item):
    mark = item.get_closest_marker("xdist_group")
    return mark.args[0] if mark else None
