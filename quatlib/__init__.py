"""quatlib: unit quaternions and rotation matrices, and algorithm E.2.3 (Horn 1987).

The math of HW1, after the Manual of Photogrammetry, Appendix E.2.3 ("Derivation of the Unit
Quaternion Corresponding to a Rotation Matrix"); equation numbers (E-35 ... E-43) are the
homework's.

Conventions, stated once
------------------------
- A quaternion is ``q = (q_s, q_i, q_j, q_k)``, **scalar first**, last axis of an array.
- A rotation matrix acts on column vectors, **active**: ``v' = M @ v``, the same as the
  quaternion product ``q v q*``. Its columns are the images of X, Y, Z.
- So ``m32 = 2(q_j q_k + q_s q_i)`` and ``m32 - m23 = 4 q_s q_i`` (E-43);
  entries are named ``m11 ... m33`` from 1, and indexed ``M[0, 0] ... M[2, 2]`` from 0.
- Angles are in radians; a positive angle turns counterclockwise looking down the axis.
- Every function takes one item or a stack, ``(..., 3, 3)`` or ``(..., 4)``, keeps the
  leading shape, and accepts integers. Bad input raises ``ValueError`` naming the item
  (the contract is in `quatlib.validation`).
- ``q`` and ``-q`` are the same rotation (E-39 is quadratic in q).

Layout
------
One concept per module, each standing on `quatlib.relations` (E-39, E-42, E-43, written
once) and nothing importing upward. Every name in a module's ``__all__`` is also a name of
the package (``quatlib.to_matrix`` is ``quatlib.quaternion.to_matrix``), imported when first
used, so ``import quatlib`` is instant and loads numpy, sympy or matplotlib only where a
function needs them. `quatlib.symbolic` (sympy) is used by its own name. A release of the
course may hold only some of the modules: the package has the names of those it holds.

Examples
--------
>>> import quatlib as ql
>>> ql.to_matrix([0.5, -0.5, -0.5, -0.5])          # Example ① of the homework
array([[0., 1., 0.],
       [0., 0., 1.],
       [1., 0., 0.]])
"""

import importlib
import pkgutil

NAMESPACES = ("symbolic",)
"""Modules whose names stay in the module: ``quatlib.symbolic.rotation_matrix``."""


def _modules():
    return [m.name for m in pkgutil.iter_modules(__path__)]


def __getattr__(name):
    """A module of quatlib, or a name from a module's ``__all__``, imported on first use."""
    if name in _modules():
        return importlib.import_module(f"{__name__}.{name}")
    for module in _modules():
        if module not in NAMESPACES:
            found = importlib.import_module(f"{__name__}.{module}")
            if name in getattr(found, "__all__", ()):
                globals()[name] = value = getattr(found, name)
                return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    names = set(globals()) | set(_modules())
    for module in _modules():
        if module not in NAMESPACES:
            names |= set(getattr(importlib.import_module(f"{__name__}.{module}"), "__all__", ()))
    return sorted(names)
