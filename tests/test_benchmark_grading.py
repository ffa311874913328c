"""The grading benchmark, small (``--quick``, 1 student): it runs and prints its lines.

Nothing is timed against a limit; run `tests/benchmark_grading.py` itself for the numbers.
"""

import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def test_quick_grading_benchmark_prints_both_runs_and_the_ratio():
    """In the sandbox (bwrap) and without it (none): time and CPU per student, the ratio."""
    run = subprocess.run([sys.executable, str(HERE / "benchmark_grading.py"), "--quick"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    lines = run.stdout.splitlines()
    assert lines[0].startswith("class: 1 student (1 blank, 0 honest, 0 wrong); --jobs ")
    number = r"\d+(\.\d+)?"
    assert lines[1].startswith("CPU time: ")
    for label in ("bwrap:", "none:"):
        [line] = [x for x in lines if x.startswith(label)]
        assert re.match(rf"{label} +{number} s per student \({number} s in all\), +{number} CPU "
                        rf"s per student; grader peak RSS {number} MiB; load {number} after$",
                        line), line
    assert re.fullmatch(rf"bwrap cost: {number}x the time without isolation", lines[-1]), \
        lines[-1]
