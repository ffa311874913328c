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
the package (``quatlib.to_matrix`` is ``quatlib.quaternion.to_matrix``), by the table
`NAMES`, and imported when first used (as scientific Python's SPEC 1 does), so ``import
quatlib`` is instant and loads numpy, sympy or matplotlib only where a function needs them.
`quatlib.symbolic` (sympy) is used by its own name. A release of the course may hold only
some of the modules: the package has the names of those it holds.

Examples
--------
>>> import quatlib as ql
>>> ql.to_matrix([0.5, -0.5, -0.5, -0.5])          # Example ① of the homework
array([[0., 1., 0.],
       [0., 0., 1.],
       [1., 0., 0.]])
"""

import importlib
import importlib.util

MODULES = ("relations", "validation", "quaternion", "extraction", "inspection", "cube", "opk",
           "explanation", "symbolic")
"""quatlib's modules, from the ground up."""

NAMES = {
    "COMPONENTS": "relations", "FORMULAS": "relations",
    "TOL": "validation", "SingularityError": "validation",
    "to_matrix": "quaternion", "from_axis_angle": "quaternion", "to_axis_angle": "quaternion",
    "relation_matrix": "extraction", "pivot_terms": "extraction", "choose_pivot": "extraction",
    "from_matrix": "extraction",
    "det_exact": "inspection", "from_axis_images": "inspection",
    "KINDS": "cube", "signed_permutations": "cube", "cube_rotations": "cube",
    "cube_names": "cube", "cube_kinds": "cube",
    "from_opk": "opk", "to_opk": "opk", "cos_phi": "opk", "opk_symbols": "opk",
    "opk_matrix": "opk", "elementary_rotations": "opk",
    "DIGITS": "explanation", "Explanation": "explanation", "explain": "explanation",
    "formula": "explanation",
}
"""Every name of the package and the module it comes from: each module's ``__all__`` (a test
checks). `quatlib.symbolic` keeps its names: ``quatlib.symbolic.rotation_matrix``."""


def _present(module):
    return importlib.util.find_spec(f"{__name__}.{module}") is not None


def __getattr__(name):
    """A module of quatlib, or a name of `NAMES`, imported on first use."""
    if name in MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    module = NAMES.get(name)
    if module is None or not _present(module):
        held = "" if module is None else f" (it is quatlib.{module}'s, which this copy lacks)"
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}{held}")
    globals()[name] = value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    return value


def __dir__():
    present = [m for m in MODULES if _present(m)]
    return sorted(set(globals()) | set(present) | {n for n, m in NAMES.items() if m in present})
