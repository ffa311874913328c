"""quatlib: unit quaternions from rotation matrices by algorithm E.2.3 (Horn 1987).

The course pack's one shared module, after the Manual of Photogrammetry,
Appendix E.2.3 ("Derivation of the Unit Quaternion Corresponding to a Rotation
Matrix"); equation numbers (E-35 ... E-43) are the homework's.

Conventions, stated once
------------------------
- A quaternion is ``q = (q_s, q_i, q_j, q_k)``, **scalar first**, last axis of an array.
- A rotation matrix acts on column vectors, **active**: ``v' = M @ v``, the same as the
  quaternion product ``q v q*``. Its columns are the images of X, Y, Z.
- So ``m32 = 2(q_j q_k + q_s q_i)`` and ``m32 - m23 = 4 q_s q_i`` (E-43);
  entries are named ``m11 ... m33`` from 1, and indexed ``M[0, 0] ... M[2, 2]`` from 0.
- Angles are in radians; a positive angle turns counterclockwise looking down the axis.
- Every function takes one item or a stack, ``(..., 3, 3)`` or ``(..., 4)``, keeps the
  leading shape, and accepts integers. Bad input raises ``ValueError`` naming the item.
- ``q`` and ``-q`` are the same rotation; `from_matrix` returns the one whose pivot
  component is positive.
- The photogrammetric angles (`from_opk`, `to_opk`) follow the Manual of Photogrammetry and
  Wolf: ``M = M_κ M_φ M_ω``, ``m31 = sin φ``. That M maps object to image coordinates
  (passive, ``x = M X``; its rows are the image axes). Read actively, as everywhere here,
  it is ``R_z(-κ) R_y(-φ) R_x(-ω) = (R_x(ω) R_y(φ) R_z(κ))ᵀ``, the inverse of the camera's
  attitude: it carries the image axes onto the object axes, and ``from_matrix(M)`` is ± the
  conjugate of ``q_x(ω) q_y(φ) q_z(κ)`` (``q_x(ω) = from_axis_angle([1, 0, 0], ω)``, ...).
  Example E-4 is ``M(45°, 0°, 30°)`` exactly. See `quatlib.opk`.

Examples
--------
>>> import quatlib as ql
>>> M = [[0, 1, 0], [0, 0, 1], [1, 0, 0]]          # Example ① of the homework
>>> ql.pivot_terms(M)
array([1., 1., 1., 1.])
>>> ql.from_matrix(M)
array([ 0.5, -0.5, -0.5, -0.5])

`explain` writes out the same steps, exactly, the way the homework does; `exercises` lists
the notebooks' exercises and `check` judges an answer with the exercise's self-check
(in `checks`).

>>> ql.explain(M).choice
'all four equal 1: the tie rule takes the first, q_s'
"""

from . import checks, exercises, symbolic
from .cube import (
    KINDS, cube_kinds, cube_names, cube_rotations, det_exact, from_axis_images, signed_permutations,
)
from .demo import LiveFigure, demo_state, live_demo, live_state, plot_steps
from .exercises import check
from .explain import Explanation, explain
from .opk import from_opk, to_opk
from .plots import (
    plot_errors, plot_opk_errors, plot_opk_step, plot_pivot_terms, plot_terms_vs_angle, plot_triad,
    show,
)
from .relations import COMPONENTS
from .rotation import (
    TOL,
    SingularityError,
    choose_pivot,
    from_axis_angle,
    from_matrix,
    pivot_terms,
    relation_matrix,
    to_axis_angle,
    to_matrix,
)

__all__ = [
    "COMPONENTS", "Explanation", "KINDS", "LiveFigure", "TOL", "SingularityError",
    "check", "checks", "choose_pivot", "cube_kinds", "cube_names", "cube_rotations", "demo_state",
    "det_exact", "exercises", "explain", "from_axis_angle", "from_axis_images", "from_matrix",
    "from_opk", "live_demo", "live_state", "pivot_terms", "plot_errors", "plot_opk_errors", "plot_opk_step",
    "plot_pivot_terms", "plot_steps", "plot_terms_vs_angle", "plot_triad", "relation_matrix",
    "show", "signed_permutations", "symbolic", "to_axis_angle", "to_matrix", "to_opk",
]
