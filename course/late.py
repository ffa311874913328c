"""Late work: how late each hand-in is, and what the late policy takes off (`Policy`).

When a hand-in came in is what the LMS's download says (`course.downloads`): Moodle's file
times; Canvas marks a late file ``_LATE`` but gives no time, so such a hand-in counts as one
day late unless a CSV of submission times (`read_times`) says when it came. A CSV's time wins
over the download's.

The policy: ``per_day`` percent of the assignment's points off for each day or part of a day
after the due date, at most ``cap`` percent, and never more than the points earned; with no
``per_day`` lateness is recorded and costs nothing.
"""

import csv
import math
from dataclasses import dataclass
from datetime import datetime

__all__ = ["Policy", "read_times", "when"]


def when(text, what="a time"):
    """An ISO 8601 date and time (``2026-12-17T23:59``, ``2026-12-17 23:59:00+01:00``), or
    ValueError saying what was expected."""
    try:
        return datetime.fromisoformat(text.strip())
    except (ValueError, AttributeError):
        raise ValueError(f"expected {what} as an ISO 8601 date and time, such as "
                         f"2026-12-17T23:59; got {text!r}") from None


def _comparable(a, b):
    """``a`` and ``b`` both naive, or both aware (a naive one taken as this machine's time)."""
    if (a.tzinfo is None) != (b.tzinfo is None):
        a, b = a.astimezone(), b.astimezone()
    return a, b


@dataclass(frozen=True)
class Policy:
    """The due date (None: no lateness at all) and the penalty per day late, in percent of the
    assignment's points, up to ``cap`` percent."""

    due: datetime | None = None
    per_day: float = 0.0
    cap: float = 100.0

    def __post_init__(self):
        for name in ("per_day", "cap"):
            value = getattr(self, name)
            if not 0 <= value <= 100:
                raise ValueError(f"expected the late penalty's {name} as a percentage from 0 to "
                                 f"100; got {value!r}")

    def __str__(self):
        if self.due is None:
            return "no due date"
        due = f"due {self.due.isoformat(sep=' ', timespec='minutes')}"
        if not self.per_day:
            return f"{due}; lateness is recorded and costs nothing"
        cap = f", at most {self.cap:g}%" if self.cap < 100 else ""
        return f"{due}; {self.per_day:g}% of the points off per day late or part of one{cap}"

    def days_late(self, submitted=None, marked_late=None):
        """0 if on time, else the days late, counting a part of a day as one; with no time, a
        hand-in marked late is one day late and one marked on time is on time
        (``marked_late`` True or False); None if nothing says when it came."""
        if self.due is None:
            return 0
        if submitted is not None:
            submitted, due = _comparable(submitted, self.due)
            seconds = (submitted - due).total_seconds()
            return max(0, math.ceil(seconds / 86400))
        return None if marked_late is None else int(marked_late)

    def penalty(self, days, earned, max_points):
        """The points taken off ``earned`` (of ``max_points``) for ``days`` late."""
        if not days or not self.per_day:
            return 0.0
        return min(earned, max_points * min(self.cap, self.per_day * days) / 100)


def read_times(path):
    """``{student: submitted}`` from a CSV with a header: a ``student`` (the hand-in's folder
    name, its gradebook name, or its id in the LMS) and a ``submitted`` column (ISO 8601).
    ValueError naming the row of anything else."""
    with open(path, encoding="utf-8-sig", newline="") as f:
        reader = csv.DictReader(f)
        if not reader.fieldnames or not {"student", "submitted"} <= set(reader.fieldnames):
            raise ValueError(f"{path}: expected a CSV with the columns student and submitted; "
                             f"got the columns {reader.fieldnames}")
        times = {}
        for number, row in enumerate(reader, start=2):
            try:
                times[row["student"].strip()] = when(row["submitted"] or "", "submitted")
            except ValueError as error:
                raise ValueError(f"{path}, row {number}: {error}") from None
    return times
