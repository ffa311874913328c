"""What the sandbox's Python can import: a view of the site-packages that holds only the
distributions a release pins (:class:`Packages`), made once per grading run from the
release's environment file."""

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from . import bwrap


class EnvironmentMismatch(RuntimeError):
    """The release's pins are not what this Python has installed; the message says what to do."""


RUNNER_NEEDS = ("nbclient", "nbformat", "ipykernel", "jupyter-client")
"""What the runner imports inside the sandbox; with their dependencies, the pins must hold them."""


@dataclass(frozen=True)
class Packages:
    """A view of the site-packages that holds only the distributions a release pins.

    In the sandbox, every site-packages or dist-packages folder a Python there could reach
    (the virtualenv's, the base installation's, the system's below /usr) is an empty tmpfs;
    into it each top-level entry of each pinned distribution (its package folders, module
    files, ``.libs`` folder, dist-info and ``.pth`` files, from its installed RECORD) is
    bound read-only, at the same path, and the tmpfs is then made read-only. Anything else
    installed there (scipy, pytest, an editable install...) is not there to import or read.
    The release's own library is mounted apart (/opt/course/library); the rest of the
    virtualenv (its ``share/jupyter/kernels``, ``bin``) stays as it is.

    The runner makes the view (:func:`course.sandbox.runner.make_view`), with mount(2) in a
    mount namespace of its own, before it drops its privileges: bwrap's own options would
    read the whole mount table again after each of some two hundred binds, a sixth of a
    second more for every sandbox; the runner takes a few milliseconds.

    Attributes
    ----------
    environment : str
        The environment file the view was made from.
    masked : tuple of str
        The real paths of the folders made empty.
    binds : tuple of (str, str, bool)
        ``(folder of masked, path relative to it, whether it is a folder)`` of each entry
        bound back.
    pins : tuple of str
        ``name==version`` of each distribution in the view.
    """

    environment: str
    masked: tuple
    binds: tuple
    pins: tuple

    @classmethod
    def from_pins(cls, path):
        """The view of the distributions that the environment file at ``path`` pins.

        Each line ``name==version [; marker]`` whose marker holds for this Python (``-e .``,
        the pack itself, is skipped) must be installed, at that version, where the
        sandbox's Python finds it, and the pins must hold what the runner needs
        (:data:`RUNNER_NEEDS` and their dependencies); else :class:`EnvironmentMismatch`.
        Reads each pinned distribution's RECORD: a tenth of a second or so (twice that with
        the first imports), once per grading run.
        """
        path = Path(path)
        pins = _read_pins(path)
        dists = _installed(pins, _import_sites(), path)
        _check_runner_needs(dists, path)
        masked = _site_folders()
        binds = set()
        for dist in dists.values():
            folder = os.path.realpath(dist.locate_file(""))
            if folder not in masked:  # not a site folder: the sandbox would not mount it
                raise EnvironmentMismatch(f"{_name_version(dist)} is installed in {folder}, "
                                          "which is not a site-packages folder: install it "
                                          f"into {sys.prefix}")
            binds.update((folder, entry, os.path.isdir(os.path.join(folder, entry)))
                         for entry in _entries(_record(dist), folder))
        return cls(str(path), masked, tuple(sorted(binds)),
                   tuple(sorted(f"{name}=={version}" for name, version in pins.items())))

    def for_runner(self):
        """The view as the runner's job holds it (see :func:`course.sandbox.runner.make_view`)."""
        return {"masked": list(self.masked),
                "binds": {folder: [[entry, is_folder] for top, entry, is_folder in self.binds
                                   if top == folder] for folder in self.masked}}


def _read_pins(path):
    """``{canonical name: version}`` of the pins of an environment file that hold here."""
    from packaging.requirements import InvalidRequirement, Requirement
    from packaging.utils import canonicalize_name

    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise EnvironmentMismatch(f"cannot read the release's environment file {path} "
                                  f"({error.strerror}): grade from the pack's folder") from None
    pins = {}
    for number, line in enumerate(text.splitlines(), 1):
        line = line.split(" #", 1)[0].strip()
        if not line or line.startswith("#") or line == "-e .":
            continue
        try:
            requirement = Requirement(line)
        except InvalidRequirement:
            requirement = None
        specifiers = list(requirement.specifier) if requirement else []
        if len(specifiers) != 1 or specifiers[0].operator != "==" or "*" in line.split(";")[0]:
            raise EnvironmentMismatch(f"{path}, line {number}: expected name==version [; marker]"
                                      f", got {line!r}: compile the release's pins again "
                                      "(README, Maintaining)")
        if requirement.marker is None or requirement.marker.evaluate({"extra": ""}):
            pins[canonicalize_name(requirement.name)] = specifiers[0].version
    return pins


def _import_sites():
    """The folders where the sandbox's Python (``-I``: no user site) looks for packages."""
    import site
    return [os.path.realpath(p) for p in site.getsitepackages() if os.path.isdir(p)]


def _installed(pins, sites, environment):
    """``{name: Distribution}`` of the pins, each at its version; else EnvironmentMismatch."""
    import importlib.metadata
    from packaging.version import Version

    dists, wrong, install = {}, [], []
    for name, version in pins.items():
        dist = next(iter(importlib.metadata.distributions(name=name, path=sites)), None)
        if dist is None or Version(dist.version) != Version(version):
            wrong.append(f"{name}=={version} ({dist.version if dist else 'not'} installed)")
            install.append(f"'{name}=={version}'")
        else:
            dists[name] = dist
    if wrong:
        raise EnvironmentMismatch(
            f"{environment} pins what the students have, and {len(wrong)} of its pins are not "
            f"installed as pinned in {sys.prefix}: {', '.join(wrong)}; grading must run those "
            f"versions: install them ({sys.executable} -m pip install {' '.join(install)})")
    return dists


def _check_runner_needs(dists, environment):
    """EnvironmentMismatch unless the pins hold the runner's needs and their dependencies."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    todo = [(name, "the grader's runner") for name in RUNNER_NEEDS]
    seen, missing = set(), []
    while todo:
        name, wanted_by = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        if name not in dists:
            missing.append(f"{name} (for {wanted_by})")
            continue
        for text in dists[name].requires or ():
            requirement = Requirement(text)
            if requirement.marker is None or requirement.marker.evaluate({"extra": ""}):
                todo.append((canonicalize_name(requirement.name), name))
    if missing:
        raise EnvironmentMismatch(
            f"{environment} lacks what the grader runs notebooks with in the sandbox: "
            f"{', '.join(sorted(missing))}: add jupyterlab (or those) to the release's "
            "requirements and compile its pins again (README, Maintaining)")


def _name_version(dist):
    return f"{dist.metadata['Name']} {dist.version}"


def _record(dist):
    """The paths (tuples of parts) that ``dist`` installed: its RECORD's first column, read
    as text (``dist.files`` makes a path object of each of some twenty thousand lines, two
    thirds of the view's cost), else ``dist.files`` (an egg-info's list)."""
    import csv
    text = dist.read_text("RECORD")
    if text is not None:
        return [tuple(row[0].split("/")) for row in csv.reader(text.splitlines()) if row]
    files = dist.files
    if files is None:
        raise EnvironmentMismatch(f"{_name_version(dist)} has no list of its files (RECORD): "
                                  f"reinstall it ({sys.executable} -m pip install "
                                  f"--force-reinstall '{dist.metadata['Name']}=={dist.version}')")
    return [f.parts for f in files]


def _entries(paths, folder, above=()):
    """What to bind of these installed paths: each top-level entry whole, but a folder that
    other distributions may share (a namespace package: no ``__init__.py``; ``__pycache__``)
    entry by entry, so that nothing of another distribution comes with it."""
    groups = {}
    for parts in paths:
        if parts and parts[0] != ".." and not os.path.isabs(parts[0]):
            groups.setdefault(parts[0], []).append(parts[1:])
    entries = []
    for name, below in groups.items():
        here = above + (name,)
        if not os.path.lexists(os.path.join(folder, *here)):
            continue  # listed but not there (a .pyc never written)
        below = [rest for rest in below if rest]
        shared = name == "__pycache__" or (name.isidentifier() and ("__init__.py",) not in below)
        if below and shared:
            entries += _entries(below, folder, here)
        else:
            entries.append("/".join(here))
    return entries


def _site_folders():
    """The real paths of every site-packages or dist-packages folder inside what the sandbox
    mounts: the virtualenv's, the base installation's, the user's, the system's."""
    import glob
    import site
    import sysconfig

    found = list(site.getsitepackages()) + [site.getusersitepackages()]
    found += [sysconfig.get_path(kind) for kind in ("purelib", "platlib")]
    prefixes = {sys.prefix, sys.base_prefix, sys.exec_prefix, sys.base_exec_prefix,
                "/usr", "/usr/local"}
    for prefix in prefixes:
        for lib in {"lib", "lib64", sys.platlibdir}:
            for kind in ("site-packages", "dist-packages"):
                found += glob.glob(os.path.join(prefix, lib, "python3*", kind))
    roots = bwrap.bound_roots()
    real = {os.path.realpath(f) for f in found if f and os.path.isdir(f)}
    return tuple(sorted(f for f in real if any(f == r or f.startswith(r + "/") for r in roots)))
