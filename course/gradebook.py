"""What grading writes: the gradebook (CSV, a row per student) and each student's feedback
(plain text), as each student is graded (:class:`Book`), and the rows of an earlier gradebook,
to resume from.

Every file is written atomically (a temporary file, then a rename), and the gradebook again
after each student: a crash or a Ctrl+C leaves the students graded so far, and ``--resume``
goes on from them.
"""

import csv
import io
import unicodedata

from .exercises import STATUSES, exercise
from .notebooks import write_atomic
from .verdicts import Graded


class Book:
    """The gradebook at ``out`` (and the feedback folder, if any), kept as students finish."""

    def __init__(self, out, ids, feedback_dir=None, resume=False):
        self.out, self.ids, self.feedback_dir = out, ids, feedback_dir
        self.grades, self.sandboxed, self.folders = previous(out, ids) if resume else ({}, {}, {})
        out.parent.mkdir(parents=True, exist_ok=True)
        if feedback_dir is not None:
            feedback_dir.mkdir(parents=True, exist_ok=True)

    def add(self, student, graded, sandboxed):
        """One `course.intake.Student` graded: their feedback written, the gradebook written
        again."""
        self.grades[student.safe] = graded
        self.sandboxed[student.safe] = sandboxed
        self.folders[student.safe] = student.name
        if self.feedback_dir is not None:
            write_atomic(self.feedback_dir / f"{student.safe}.txt",
                         feedback(student.safe, graded, sandboxed))
        self.write()

    def write(self):
        write_atomic(self.out, text(dict(sorted(self.grades.items())), self.ids, self.sandboxed,
                                    self.folders))


def text(grades, ids, sandboxed, folders=None):
    """The gradebook as CSV text: student (the safe name), folder (the hand-in's folder as it
    is named, made safe for a spreadsheet only), one column per exercise, correct, of,
    sandbox."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["student", "folder", *ids, "correct", "of", "sandbox"])
    for student, graded in grades.items():
        statuses = [graded.verdicts[i][0] for i in ids]
        writer.writerow([student, cell((folders or {}).get(student, student)), *statuses,
                         statuses.count("correct"), len(ids),
                         "yes" if sandboxed.get(student, True) else "NO"])
    return out.getvalue()


def cell(name):
    """A folder's name as a spreadsheet may show it: control characters as ``?``, and a
    leading ``= + - @`` (a formula) after a ``'``; the CSV writer quotes the rest."""
    text = "".join("?" if unicodedata.category(c) in ("Cc", "Cf", "Cs", "Zl", "Zp") else c
                   for c in name.encode("utf-8", "surrogateescape").decode("utf-8", "replace"))
    return "'" + text if text.startswith(("=", "+", "-", "@")) else text


def feedback(student, graded, use_sandbox):
    """One student's feedback, in plain text: every exercise's verdict and message, then the
    cells that raised."""
    verdicts = graded.verdicts
    correct = sum(status == "correct" for status, _ in verdicts.values())
    lines = [f"HW1 feedback: {student}", "", f"{correct} of {len(verdicts)} exercises correct.", ""]
    if not use_sandbox:
        lines += ["GRADED WITHOUT A SANDBOX (--no-sandbox).", ""]
    for id, (status, message) in verdicts.items():
        e = exercise(id)
        lines += [f"Exercise {id} ({e.notebook}): {status}", f"  {message}", ""]
    if graded.notes:
        lines += ["Cells that raised an error (the cells after each still ran):",
                  *(f"  {note}" for note in graded.notes), ""]
    return "\n".join(lines)


def previous(out, ids):
    """The rows of an earlier gradebook at ``out``, ``{student: {id: (status, "")}}`` (--resume)."""
    try:
        with open(out, encoding="utf-8", newline="") as f:
            rows = list(csv.DictReader(f))
    except FileNotFoundError:
        return {}, {}, {}
    grades, sandboxed, folders = {}, {}, {}
    for row in rows:
        if set(ids) <= set(row) and all(row[i] in STATUSES for i in ids):
            grades[row["student"]] = Graded({i: (row[i], "(graded before; --resume)")
                                             for i in ids})
            sandboxed[row["student"]] = row.get("sandbox") != "NO"
            folders[row["student"]] = row.get("folder", row["student"])
    return grades, sandboxed, folders
