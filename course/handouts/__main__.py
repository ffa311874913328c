"""``python -m course.handouts``: see the package's docstring."""

from ..notebooks import run
from .command import main

run(main)
