"""What isolating the students' code costs when grading a class: the same class graded with
each isolation asked for, back to back.

    python tests/benchmark_grading.py [--students 200] [--isolation bwrap none] [--quick]

Builds the homework release (`python -m course.edition`), hands in a class of N students
(in turn: the blank release, the honest route, every exercise's first wrong answer), and
grades it once per isolation by the documented command (``--isolation``), with ``--jobs`` the
number of cores. Prints, for each, the seconds and the CPU seconds per student (the grader
and every process under it, kernels included: `CPU`), and the grader's own peak memory; then
each isolation's cost as a ratio to the time without one. ``--quick`` grades 1 student who
hands in notebook 01 only, so that tests/test_benchmark_grading.py can check in seconds that
the script runs. No timing is judged: it depends on the machine and on what else runs on it
(the load is printed).
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(HERE), str(ROOT)]  # tests/conftest.py, not the root one

from conftest import WRAPPER, honest_sources, submission  # noqa: E402
from course.exercises import EXERCISES  # noqa: E402


KINDS = ("blank", "honest", "wrong")


def make_class(release, folder, n, names=None):
    """``n`` students, the kinds of `KINDS` in turn, handing in the release's notebooks
    ``names`` (default all): ``{kind: count}``."""
    honest = honest_sources()
    wrong = {e.id: e.wrong[0][0] for e in EXERCISES if e.wrong}
    counts = dict.fromkeys(KINDS, 0)
    for i in range(n):
        kind = KINDS[i % len(KINDS)]
        counts[kind] += 1
        submission(release, folder / f"{kind}-{i:03d}", {"blank": {}, "honest": honest,
                                                         "wrong": wrong}[kind], names)
    return counts


class CPU:
    """The CPU time of a command and of every process under it, however they end: a cgroup of
    its own (cgroup v2's cpu.stat, or v1's cpuacct), as root; else what the command's waited-
    for processes report (RUSAGE_CHILDREN: a sandbox killed before it reaped its kernels
    hides theirs, so then it is a lower bound, and ``exact`` is False)."""

    def __init__(self):
        self.group, self.exact = None, False
        v2, v1 = Path("/sys/fs/cgroup"), Path("/sys/fs/cgroup/cpuacct")
        for base, usage in [(v2, "cpu.stat")] * (v2 / "cgroup.controllers").exists() + \
                [(v1, "cpuacct.usage")] * (v1 / "cpuacct.usage").exists():
                try:
                    group = base / f"benchmark-grading-{os.getpid()}"
                    group.mkdir(exist_ok=True)
                except OSError:
                    continue
                if (group / usage).exists():
                    self.group, self.usage, self.exact = group, group / usage, True
                    break
                group.rmdir()

    def seconds(self):
        if self.group is None:
            used = resource.getrusage(resource.RUSAGE_CHILDREN)
            return used.ru_utime + used.ru_stime
        text = self.usage.read_text()
        if self.usage.name == "cpu.stat":
            return int(dict(line.split() for line in text.splitlines())["usage_usec"]) / 1e6
        return int(text) / 1e9

    def enter(self):
        """For preexec_fn: put the child in the cgroup before it runs anything."""
        if self.group is not None:
            (self.group / "cgroup.procs").write_text(str(os.getpid()))

    def close(self):
        if self.group is not None:
            try:
                self.group.rmdir()
            except OSError:
                pass


def grade(submissions, out, jobs, isolation, cpu):
    """Grade once, ``--isolation`` as given; (seconds, CPU seconds of the grader and every
    process under it, the kernels included, peak RSS of the grader in bytes)."""
    rss = out.with_suffix(".rss")
    argv = [sys.executable, "-c", WRAPPER.format(rss=str(rss)), "course.grade",
            str(submissions), "--out", str(out), "--jobs", str(jobs), "--isolation", isolation]
    before = cpu.seconds()
    start = time.monotonic()
    subprocess.run(argv, check=True, cwd=ROOT, stdout=subprocess.DEVNULL,
                   stderr=subprocess.PIPE, preexec_fn=cpu.enter)
    seconds = time.monotonic() - start
    return seconds, cpu.seconds() - before, int(rss.read_text())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--students", type=int, default=200, help="class size (default 200)")
    parser.add_argument("--quick", action="store_true", help="1 student: the script runs")
    parser.add_argument("--isolation", nargs="+", default=["bwrap", "none"],
                        choices=["bwrap", "uid", "none"],
                        help="the grader's isolations to compare (default: bwrap none)")
    args = parser.parse_args(argv)
    n = 1 if args.quick else args.students
    jobs = os.cpu_count() or 1
    with tempfile.TemporaryDirectory(prefix="benchmark-grading-") as tmp:
        tmp = Path(tmp)
        os.chmod(tmp, 0o755)
        release = tmp / "release"
        subprocess.run([sys.executable, "-m", "course.edition", str(release), "--release",
                        "homework"], check=True, capture_output=True, cwd=ROOT)
        counts = make_class(release, tmp / "class", n,
                            ["01_relations.ipynb"] if args.quick else None)
        load = os.getloadavg()[0]
        print(f"class: {n} student{'s' * (n != 1)} ({', '.join(f'{v} {k}' for k, v in counts.items())}); "
              f"--jobs {jobs} on {os.cpu_count()} cores; load {load:.1f} before", flush=True)
        times, meter = {}, CPU()
        print("CPU time: " + ("all of the grader's processes (a cgroup of their own)"
                              if meter.exact else "a lower bound (no cgroup here)"), flush=True)
        for isolation in args.isolation:
            seconds, cpu, rss = grade(tmp / "class", tmp / f"{isolation}.csv", jobs, isolation,
                                      meter)
            times[isolation] = seconds
            print(f"{isolation + ':':7s}{seconds / n:6.2f} s per student ({seconds:.0f} s in all), "
                  f"{cpu / n:5.2f} CPU s per student; grader peak RSS {rss / 2**20:.0f} MiB; "
                  f"load {os.getloadavg()[0]:.1f} after", flush=True)
        meter.close()
        for isolation in args.isolation:
            if isolation != "none" and "none" in times:
                print(f"{isolation} cost: {times[isolation] / times['none']:.2f}x the time "
                      "without isolation")


if __name__ == "__main__":
    main()
