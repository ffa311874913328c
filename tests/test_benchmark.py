"""The benchmark, small: it runs, prints its one table, and its accuracy figures hold.

Nothing here is timed against a limit; the speed and memory goals are judged by running
`tests/benchmark.py` itself (see the README).
"""

import io

import benchmark


def test_quick_benchmark_prints_every_method_and_goal():
    out = io.StringIO()
    rows = benchmark.run(sizes=[100, 3000], reps=1, accuracy_n=300, out=out)
    table = out.getvalue()
    assert len(rows) == 2 * len(benchmark.METHODS)
    for name in benchmark.METHODS:
        assert table.count(name) >= 2
    assert "ns/matrix" in table and "ours/scipy" in table and "peak extra memory" in table
    assert table.count("goal") == len(benchmark.GOALS) + 3
    for r in rows:
        assert r["ns"] > 0 and r["memory"] > 0
        assert (r["ratio"] is None) == (r["peer"] is None)
        if r["method"].startswith("quatlib"):
            assert max(r["error_random"], r["error_half_turn"]) <= benchmark.MAX_ERROR
    assert f"max error of {' and '.join(benchmark.GOALS)} at most 1.5 eps: " in table
    assert "full redraw" in table and "in place (LiveFigure)" in table
    assert "full redraw / in place: " in table
