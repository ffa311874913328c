"""What one student's run may use (:class:`Limits`), and the time a run gets beyond it."""

from dataclasses import dataclass


STARTUP_TIMEOUT = 60.0
"""Seconds a kernel may take to start (not counted in :attr:`Limits.timeout`)."""


MARGIN = 20.0
"""Seconds the whole run may take beyond its notebooks' time, before it is killed."""


@dataclass(frozen=True)
class Limits:
    """What one student's run may use.

    Attributes
    ----------
    timeout : float
        Seconds of wall clock per notebook (the whole run gets the sum plus a margin).
    memory : int
        Bytes of address space per process (RLIMIT_AS).
    cpu : int
        CPU seconds per process (RLIMIT_CPU).
    processes : int
        Processes (and threads) in the sandbox at once (RLIMIT_NPROC, counted in the
        sandbox's own user namespace or for its own uid: the user's other processes do not
        count).
    file_size : int
        Largest file a process may write (RLIMIT_FSIZE).
    output : int
        Bytes of cell output kept per notebook; past it the notebook stops with an error.
    scratch : int
        Size of the private scratch tmpfs (working folder, HOME and /tmp together).
    """

    timeout: float = 120.0
    memory: int = 2 * 2**30
    cpu: int = 300
    processes: int = 64
    file_size: int = 64 * 2**20
    output: int = 16 * 2**20
    scratch: int = 256 * 2**20
