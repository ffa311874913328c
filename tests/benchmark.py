"""quatlib.from_matrix against scipy's Rotation.from_matrix, side by side in one run.

    .venv/bin/python tests/benchmark.py           # N = 1,000 and 1,000,000; about 2 minutes
    .venv/bin/python tests/benchmark.py --quick   # a few seconds; tests/test_benchmark.py runs it

Prints one table, then the Python side of one update of notebook 05's live demo: the full
redraw it used to do (a new figure, rendered as the inline backend does) against
quatlib.LiveFigure, drawn once and updated in place, in the same run. Times are the median of ``--reps`` repetitions, every method once per
repetition in turn, and each ratio is the median of the per-repetition ratios ours/scipy, so
both sides of a ratio always ran under the same conditions. Peak extra memory is what
tracemalloc sees numpy allocate during one call, beyond the input. Errors are against
40-digit references (course.audit.errors), up to sign, in units of eps, on random rotations and
on rotations within 1e-6 of a half-turn.
"""

import argparse
import inspect
import io
from importlib.metadata import version
import platform
import sys
import time
import tracemalloc

import numpy as np
import scipy
from scipy.spatial.transform import Rotation

import quatlib as ql
from course import audit, demo, pictures

SEED = 2026

METHODS = {   # name: (function of a stack of matrices, its scipy peer)
    "quatlib from_matrix": (ql.from_matrix, "scipy from_matrix"),
    "quatlib check=False": (lambda M: ql.from_matrix(M, check=False), "scipy assume_valid=True"),
    "quatlib orthogonalize=True": (lambda M: ql.from_matrix(M, orthogonalize=True),
                                   "scipy from_matrix"),
    "scipy from_matrix": (Rotation.from_matrix, None),
    "scipy assume_valid=True": (lambda M: Rotation.from_matrix(M, assume_valid=True), None),
}
if "assume_valid" not in inspect.signature(Rotation.from_matrix).parameters:   # scipy < 1.16
    del METHODS["scipy assume_valid=True"], METHODS["quatlib check=False"]
GOALS = {name: ratio for name, ratio in [("quatlib from_matrix", 1 / 3), ("quatlib check=False", 2)]
         if name in METHODS}                                       # largest ratio to the peer
MAX_ERROR = 1.5                                                    # eps
MAX_EXTRA_MEMORY = 2                                               # × the input
GOAL_N = 1_000_000                                                 # where the goals apply


SCALAR_FIRST = {"scipy from_matrix": audit.scipy_from_matrix,
                "scipy assume_valid=True": lambda M: audit.scipy_from_matrix(M, assume_valid=True)}
"""The scipy rows' quaternions for the errors, through the audit's adapter (scipy's are scalar
last); their times and memory are of ``Rotation.from_matrix`` itself."""


def random_rotations(rng, n):
    """(M, exact q): n rotations uniform over all rotations (normal 4-vectors, normalized)."""
    q = audit.exact_quaternions(rng.standard_normal((n, 4)))
    return audit.rounded_matrices(q), q


def near_half_turns(rng, n, within=1e-6):
    """(M, exact q): n rotations by π - δ, δ uniform in [0, within), about random axes."""
    q = audit.exact_near_half_turns(rng.standard_normal((n, 3)), rng.uniform(0, within, n))
    return audit.rounded_matrices(q), q


def timings(M, reps):
    """{name: seconds per call, median} and {name: median ratio to its scipy peer}."""
    seconds = {name: [] for name in METHODS}
    for _ in range(reps):
        for name, (f, _) in METHODS.items():
            start = time.perf_counter()
            f(M)
            seconds[name].append(time.perf_counter() - start)
    ratios = {name: float(np.median(np.divide(seconds[name], seconds[peer])))
              for name, (_, peer) in METHODS.items() if peer}
    return {name: float(np.median(s)) for name, s in seconds.items()}, ratios


def peak_extra_memory(f, M):
    """Bytes numpy allocates at the peak of one call of f(M), the result included."""
    tracemalloc.start()
    try:
        f(M)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def max_errors(cases):
    """{name: (max error in eps) per case} for every method (infinity if it gave no answer)."""
    return {name: [float(audit.errors(SCALAR_FIRST.get(name, f), M, q, stacks=True).max())
                   for M, q in cases]
            for name, (f, _) in METHODS.items()}


DEMO_AXIS = (165.0, -32.0)
"""Notebook 05's sliders: azimuth and elevation of the rotation axis, in degrees."""


def full_redraw(state):
    """One update of the live demo as it was before `quatlib.LiveFigure`: a new 12 × 7
    constrained-layout figure (E-42 terms, rotated axes in 3D, both lists of steps), rendered
    to PNG as matplotlib's inline backend renders a figure (``bbox_inches="tight"``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pivot = ql.COMPONENTS[state["pivot"]]
    fig = plt.figure(figsize=(12, 7), layout="constrained")
    top, bottom = fig.subfigures(2, 1, height_ratios=(1.3, 1))
    bars = pictures.plot_pivot_terms(top.add_subplot(1, 2, 1), state["M"])
    bars.set_title(f"E-42 terms: the largest, {pivot}, is the pivot")
    bars.tick_params(labelsize="medium")
    pictures.plot_triad(top.add_subplot(1, 2, 2, projection="3d"), state["M"], title=state["title"])
    left, right = bottom.subplots(1, 2)
    demo.plot_steps(left, state["steps"], title=f"E.2.3, pivot {pivot}")
    demo.plot_steps(right, [*state["q_s_steps"], state["verdict"]], title="always q_s")
    out = io.BytesIO()
    fig.savefig(out, format="png", bbox_inches="tight")
    plt.close(fig)
    return out.getvalue()


def demo_timings(reps):
    """{path: seconds per update, median} and the median per-repetition ratio full/in place,
    for one slider step of the demo (live_state included on both paths)."""
    live = demo.LiveFigure()
    live.update(demo.live_state(demo.SLIDERS, *DEMO_AXIS, 53.65))     # drawn once
    paths = {"full redraw": full_redraw,
             "in place (LiveFigure)": lambda state: (live.update(state), live.img())}
    seconds = {name: [] for name in paths}
    for k in range(reps):
        for name, update in paths.items():
            start = time.perf_counter()
            update(demo.live_state(demo.SLIDERS, *DEMO_AXIS, 53.66 + 0.01 * k))
            seconds[name].append(time.perf_counter() - start)
    ratio = float(np.median(np.divide(seconds["full redraw"], seconds["in place (LiveFigure)"])))
    return {name: float(np.median(s)) for name, s in seconds.items()}, ratio


def run(sizes, reps, accuracy_n, out=sys.stdout):
    """Measure and print the table; return the rows as dicts (for the test)."""
    rng = np.random.default_rng(SEED)
    cases = [random_rotations(rng, accuracy_n), near_half_turns(rng, accuracy_n)]
    errors = max_errors(cases)
    rows = []
    for n in sizes:
        q = rng.standard_normal((n, 4))
        M = ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True))
        seconds, ratios = timings(M, reps)
        for name, (f, peer) in METHODS.items():
            rows.append(dict(
                n=n, method=name, ns=seconds[name] / n * 1e9, peer=peer,
                ratio=ratios.get(name), memory=peak_extra_memory(f, M) / M.nbytes,
                error_random=errors[name][0], error_half_turn=errors[name][1]))
    print_table(rows, reps, accuracy_n, out)
    demo, ratio = demo_timings(reps)
    say = lambda *a: print(*a, file=out)  # noqa: E731
    say()
    say(f"notebook 05, one slider step, Python side (live_state, figure, PNG), median of {reps}:")
    for name, t in demo.items():
        say(f"  {name:<22} {t * 1e3:8.1f} ms")
    say(f"  full redraw / in place: {ratio:.1f}")
    return rows


def print_table(rows, reps, accuracy_n, out):
    say = lambda *a: print(*a, file=out)  # noqa: E731
    say(f"quatlib {version('quatlib')}, numpy {np.__version__}, "
        f"scipy {scipy.__version__}, Python {platform.python_version()}, "
        f"{platform.machine()}; median of {reps}; errors on {accuracy_n:,} random rotations "
        f"and {accuracy_n:,} within 1e-6 of a half-turn")
    if "quatlib check=False" not in METHODS:
        say(f"scipy {scipy.__version__} has no assume_valid (new in 1.16): check=False is not "
            "compared.")
    say()
    head = (f"{'N':>9}  {'method':<27} {'ns/matrix':>9}  {'ours/scipy':>10}  "
            f"{'peak extra memory':>17}  {'error, random':>13}  {'near half-turn':>14}")
    say(head)
    say("-" * len(head))
    for r in rows:
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else ""
        say(f"{r['n']:>9,}  {r['method']:<27} {r['ns']:>9.1f}  {ratio:>10}  "
            f"{r['memory']:>15.2f} ×  {r['error_random']:>13.2f}  {r['error_half_turn']:>14.2f}")
    say()
    say("ours/scipy: quatlib over its scipy peer (check=False over assume_valid=True, the "
        "others over scipy's default).")
    say("peak extra memory: numpy's allocations during one call, in units of the input's size.")
    say("error: the largest over the accuracy cases, in eps, against 40-digit references.")
    say()
    big = max(r["n"] for r in rows)
    judged = {r["method"]: r for r in rows if r["n"] == big and r["method"] in GOALS}
    if big < GOAL_N:
        say(f"(The speed and memory goals are for N = {GOAL_N:,}; this run's largest N is "
            f"{big:,}.)")
    for name, goal in GOALS.items():
        r = judged[name]
        say(f"goal at N = {big:,}: {name} at most {goal:.2f} × {r['peer']}: "
            f"{r['ratio']:.2f}, {verdict(r['ratio'] <= goal)}")
    memory = max(r["memory"] for r in judged.values())
    say(f"goal at N = {big:,}: peak extra memory at most {MAX_EXTRA_MEMORY} × the input: "
        f"{memory:.2f}, {verdict(memory <= MAX_EXTRA_MEMORY)}")
    error = max(max(r["error_random"], r["error_half_turn"]) for r in judged.values())
    say(f"goal: max error of {' and '.join(GOALS)} at most {MAX_ERROR} eps: {error:.2f}, "
        f"{verdict(error <= MAX_ERROR)}")


def verdict(met):
    return "met" if met else "NOT met"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[1_000, 1_000_000],
                        help="stack sizes to time (default: 1000 1000000)")
    parser.add_argument("--reps", type=int, default=7, help="repetitions (default: 7)")
    parser.add_argument("--accuracy-n", type=int, default=100_000,
                        help="rotations per accuracy case (default: 100000)")
    parser.add_argument("--quick", action="store_true",
                        help="N = 1000 and 20000, 3 repetitions, 2000 rotations per accuracy case")
    args = parser.parse_args(argv)
    if args.quick:
        args.n, args.reps, args.accuracy_n = [1_000, 20_000], 3, 2_000
    run(args.n, args.reps, args.accuracy_n)


if __name__ == "__main__":
    main()
