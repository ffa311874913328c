"""Run one student's notebooks in a sandbox and bring back what they computed, as data.

:func:`run_notebooks` starts one sandbox per call (one student): a ``bwrap`` with every
namespace unshared (no network, its own pid namespace, its own mounts), which sees only the
Python installation, the virtualenv, the system's ``/usr``, the course's ``library`` (all
read-only), a copy of the runner (:mod:`course.sandbox.runner`) and of
:mod:`course.values`, the job, and one size-capped private tmpfs holding the working folder,
HOME and /tmp. Inside it the runner executes the notebooks in fresh kernels and writes one
line of JSON per notebook to a pipe, which this module reads with a hard cap on bytes and
parses strictly into :class:`NotebookResult` objects. Values stay encoded: the grader decodes
them with :func:`course.values.decode`.

What the notebooks can import: with ``packages`` (a :class:`Packages` view, made once per
grading run from the release's environment file: ``Packages.from_pins(path)``), only the
distributions the release pins, at the versions pinned, and the release's library: every
site-packages folder in the sandbox is an empty tmpfs into which the runner binds back each
pinned distribution's files, so scipy or pytest, installed for the instructor, are neither
importable nor readable there. Without ``packages``, the whole of the Python installation
and the virtualenv, as the grader's own Python sees them. Without the sandbox
(``sandbox=False``), nothing is restricted: the notebooks import whatever is installed.

The contract
------------
* Whatever a notebook does, :func:`run_notebooks` returns a result for every notebook; a
  failure of any kind (the notebook's, the kernel's, the sandbox's, malformed output) is
  ``ran=False`` with a one-line ``why``. It raises only for bad arguments (``ValueError``)
  and :class:`SandboxUnavailable`; :meth:`Packages.from_pins` raises
  :class:`EnvironmentMismatch` when the release's pins are not what is installed.
* Limits (:class:`Limits`): ``memory``, ``cpu`` and ``file_size`` are rlimits (RLIMIT_AS,
  RLIMIT_CPU, RLIMIT_FSIZE) set before the sandbox starts and inherited by every process in
  it; ``processes`` is RLIMIT_NPROC, set by the runner inside the sandbox, where it counts
  only the sandbox's own processes (see :func:`course.sandbox.runner.limit_processes`);
  ``timeout`` is enforced by the runner per notebook (cells, exports and calls) and, as a
  backstop, by this module for the whole run (the sum of the timeouts plus a margin for
  kernel starts), by killing the sandbox; ``output`` is counted by the runner (cell output,
  including what the export cells print) and bounds what this module reads; ``scratch`` is
  the size of the tmpfs.
* Run as root, the sandbox's processes run as a user of their own (a high uid, a different
  one for each concurrent run), so that RLIMIT_NPROC applies (it never does to root) and two
  runs do not add up; ``bwrap`` itself then runs as root (it can mount the Python
  installation wherever it lives) and the runner drops to that user before it reads anything
  of the student's. Run as another user, ``bwrap`` runs unprivileged in a user namespace and
  the processes keep that user's uid; RLIMIT_NPROC, set inside that namespace, still counts
  only the sandbox's processes (Linux 5.14 and later; before, all of that user's).
* The interpreter, the virtualenv and the library are resolved to real absolute paths
  before the sandbox is built (``cd pack && ../venv/bin/python -m course.grade`` works);
  the interpreter's file keeps its name (a virtualenv's ``python`` link stays a link).
* The command line (options passed through ``--args FD``, so that the sandbox's
  /proc/1/cmdline shows no host path)::

      bwrap --unshare-pid --unshare-net --unshare-ipc --unshare-uts --unshare-cgroup-try
            --cap-drop ALL --cap-add CAP_SETUID --cap-add CAP_SETGID
                                                              # as root; else --unshare-all
            --cap-add CAP_SYS_ADMIN                           # with packages: the runner mounts
            --die-with-parent --new-session --clearenv --hostname sandbox
            --ro-bind /usr /usr --symlink usr/bin /bin ...    # /bin /sbin /lib /lib64 as on the host
            --perms 0755 --dir <each folder above> --ro-bind <python install> <same>
            --ro-bind <virtualenv> <same>                     # when not under /usr
            --proc /proc --dev /dev
            --perms 1777 --size <scratch> --tmpfs /scratch --symlink /scratch/tmp /tmp
            --perms 0444 --ro-bind-data FD /opt/course/runner/runner.py
            --perms 0444 --ro-bind-data FD /opt/course/runner/values.py
            --perms 0400 --ro-bind-data FD /opt/course/job.json
            --ro-bind <library> /opt/course/library --chdir /scratch
            --setenv PATH /usr/bin:/bin --setenv LANG C.UTF-8
            -- <python> -I /opt/course/runner/runner.py /opt/course/job.json

  where ``<python>`` is ``sys.executable`` in its real folder. With ``packages`` the job
  holds the view, and the runner, first thing, makes it in a mount namespace of its own
  (each site-packages folder a tmpfs, each pinned entry bound back read-only, the tmpfs
  remounted read-only) and drops CAP_SYS_ADMIN; bwrap's own ``--tmpfs``, ``--ro-bind`` and
  ``--remount-ro`` would do the same, but bwrap reads the whole mount table again after each
  bind, which cost 170 ms more per sandbox for the homework's 223 entries, against 6 ms.

  No /etc, no /home, nothing of /root but the Python installation if it lives there, no
  repository, no other student. The runner, values.py and the job are copies (memfds), not
  binds of the course's files.
* Where no sandbox can start, :func:`check_sandbox` says why and what to do, for each known
  case: not Linux; bwrap missing; user namespaces disabled; Ubuntu's AppArmor refusing them
  to a bwrap without a profile (it prints one); a container that refuses them. Only where
  this machine cannot sandbox at all (not Linux) does it suggest --no-sandbox, with its risk.
* ``sandbox=False`` runs the same runner as a plain subprocess in a fresh temporary folder,
  with the same rlimits (RLIMIT_NPROC does not bind root; for another user it is then the
  user's current count plus ``processes``), but with the machine's files and network in
  reach and every installed package importable: every result says ``sandboxed=False`` so
  that the grader can say so.

The package, one concern a module: :mod:`~course.sandbox.available` (where a sandbox can
start, and what to do where it cannot), :mod:`~course.sandbox.view` (what the sandbox's
Python can import), :mod:`~course.sandbox.bwrap` (the command line), :mod:`~course.sandbox.run`
(running and supervising), :mod:`~course.sandbox.protocol` (the job, and what comes back),
:mod:`~course.sandbox.limits`, and :mod:`~course.sandbox.runner`, the program that runs
inside.
"""

from .available import SandboxUnavailable, apparmor_profile, bwrap_path, check_sandbox
from .limits import Limits
from .protocol import NotebookResult, Variable
from .run import ISOLATIONS, check_uid_isolation, run_notebooks
from .view import EnvironmentMismatch, Packages

__all__ = ["EnvironmentMismatch", "ISOLATIONS", "Limits", "NotebookResult", "Packages", "SandboxUnavailable",
           "Variable", "apparmor_profile", "bwrap_path", "check_sandbox", "check_uid_isolation",
           "run_notebooks"]
