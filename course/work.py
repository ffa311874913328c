"""Your own work, carried from one notebook to the next: notebook 02 saves your 24 matrices
(exercise 2.1), notebook 03 loads them, so that everything after works on yours.

They are kept as plain JSON next to the notebooks, ``my_24.json``: numbers only, easy to read,
and never run as code; written atomically, and not at all when it already holds them. Saving an answer that is still None saves nothing; loading before
notebook 02 has saved gives None and says so.
"""

import json
import os
import tempfile
from pathlib import Path

import numpy as np

FILE = "my_24.json"
"""Where notebook 02 keeps your 24, in the folder it runs in (the notebooks' folder)."""


def save_24(my_24, folder="."):
    """Save your matrices of exercise 2.1 for notebook 03, and say what was saved."""
    if my_24 is None or my_24 is Ellipsis:
        print(f"nothing saved yet: my_24 is still None (exercise 2.1); {FILE} is unchanged")
        return
    try:
        M = np.asarray(my_24, dtype=float)
    except (TypeError, ValueError):
        M = None
    if M is None or M.ndim != 3 or M.shape[1:] != (3, 3) or not np.isfinite(M).all():
        print(f"not saved: expected my_24 to be a list of 3×3 matrices of numbers; "
              f"{FILE} is unchanged")
        return
    values = [[[int(x) if float(x).is_integer() else float(x) for x in row] for row in m]
              for m in M]
    path = Path(folder) / FILE
    text = json.dumps({"my_24": values})
    if not path.is_file() or path.read_text(encoding="utf-8") != text:    # else: kept as it is
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{FILE}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    print(f"saved your {len(values)} matrices to {FILE}, for notebook 03")


def load_24(folder="."):
    """Your matrices of exercise 2.1, as saved by notebook 02: an int array (n, 3, 3) (float if
    they are not whole numbers), or None, saying why, if there are none yet."""
    path = Path(folder) / FILE
    try:
        with open(path, encoding="utf-8") as f:
            values = json.load(f)["my_24"]
        M = np.array(values, dtype=float)
        if M.ndim != 3 or M.shape[1:] != (3, 3):
            raise ValueError
    except FileNotFoundError:
        print(f"no {FILE} yet: do exercise 2.1 in notebook 02 and run it to the end, which "
              "saves your 24; then run this notebook again")
        return None
    except (OSError, ValueError, KeyError, TypeError):
        print(f"{FILE} is not as notebook 02 saves it: run notebook 02 to the end again")
        return None
    print(f"loaded your {len(M)} matrices from {FILE}")
    return M.astype(int) if (M == np.rint(M)).all() else M
