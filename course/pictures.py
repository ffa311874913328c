"""Pictures of rotations, computed from their matrices or angles: where M sends the axes, its
E-42 terms, the three turns of ω, φ, κ. Each draws on the matplotlib ``ax`` it is given and
returns it, like `course.plots`, whose colours it uses.
"""

import numpy as np

from quatlib.extraction import from_matrix, pivot_terms
from quatlib.opk import from_opk
from quatlib.quaternion import to_axis_angle

from .plots import AXIS_COLORS, plot_terms, small_title


def plot_triad(ax, M, *, title=None):
    """Draw where rotation M sends the axes: arrows X', Y', Z' over the dashed x, y, z.

    The rotation axis is the thin black line. ``ax`` must be 3D:
    ``plt.subplots(subplot_kw={"projection": "3d"})``.
    """
    if getattr(ax, "name", None) != "3d":
        raise ValueError("plot_triad needs 3D axes, e.g. "
                         f"plt.subplots(subplot_kw={{'projection': '3d'}}); got {type(ax).__name__}")
    axis, angle = to_axis_angle(from_matrix(M))            # checks that M is a rotation
    if np.ndim(angle) != 0:
        raise ValueError(f"plot_triad draws one matrix, shape (3, 3); got shape {np.shape(M)}")
    M = np.asarray(M, dtype=float)
    if angle > 0:
        ax.plot(*np.stack([-1.2 * axis, 1.2 * axis]).T, color="black", linewidth=0.8)
    for j, (color, name) in enumerate(zip(AXIS_COLORS, "XYZ")):
        e = np.eye(3)[j]
        ax.plot(*np.stack([0 * e, e]).T, color="0.6", linestyle="--", linewidth=0.8)
        ax.quiver(0, 0, 0, *M[:, j], color=color, linewidth=2, arrow_length_ratio=0.25)
        ax.text(*(1.3 * M[:, j]), f"{name}'", color=color, ha="center", va="center",
                fontsize="small")
    ax.set(xlim=(-1, 1), ylim=(-1, 1), zlim=(-1, 1), xticks=[], yticks=[], zticks=[])
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=30)
    small_title(ax, title)
    return ax


def plot_pivot_terms(ax, M, *, title=None):
    """Bar chart of the four E-42 terms of one rotation M, the pivot highlighted.

    The pivot's bar is solid with a black edge; bars that tie with it but lose
    the tie (ties go to the first) are hatched; the rest are pale.
    """
    terms = pivot_terms(M)
    if terms.ndim != 1:
        raise ValueError(f"plot_pivot_terms draws one matrix, shape (3, 3); got a stack "
                         f"of shape {terms.shape[:-1]}")
    return plot_terms(ax, terms, title=title)


# --- the photogrammetric angles ω, φ, κ (quatlib.opk) ----------------------------------

OPK_NAMES = (r"\omega", r"\varphi", r"\kappa")
"""The angles in mathtext, in the order of the three rotations."""


def _opk_frames(omega, phi, kappa, t=1.0):
    """The image axes (rows) after 0, 1, 2, 3 of the rotations, the current one done to t."""
    return [from_opk(0, 0, 0), from_opk(t * omega, 0, 0), from_opk(omega, t * phi, 0),
            from_opk(omega, phi, t * kappa)]


def plot_opk_step(ax, omega, phi, kappa, step=3, *, title=None):
    """Draw the image axes after ``step`` of the three rotations ω, φ, κ (radians) of
    ``M = M_κ M_φ M_ω``, over the dashed object axes X, Y, Z.

    Step 1 turns about X by ω, step 2 about the new y by φ, step 3 about the newest z by κ
    (Manual of Photogrammetry; Wolf). The axes the rotations so far turned about are drawn
    in black, labelled with their angle; dotted arcs show the path of the axes during this
    step, faint lines where they were before it. The image axes are the rows of M (it maps
    object to image coordinates). ``ax`` must be 3D:
    ``plt.subplots(subplot_kw={"projection": "3d"})``.
    """
    if getattr(ax, "name", None) != "3d":
        raise ValueError("plot_opk_step needs 3D axes, e.g. plt.subplots(subplot_kw="
                         f"{{'projection': '3d'}}); got {type(ax).__name__}")
    if isinstance(step, bool) or step not in (0, 1, 2, 3):
        raise ValueError(f"expected step 0, 1, 2 or 3 (how many of ω, φ, κ are done); "
                         f"got {step!r}")
    shape = from_opk(omega, phi, kappa).shape[:-2]           # checks the angles
    if shape:
        raise ValueError(f"plot_opk_step draws one rotation: expected three angles (numbers); "
                         f"got angles of shape {shape}")
    omega, phi, kappa = float(omega), float(phi), float(kappa)
    frames = _opk_frames(omega, phi, kappa)
    for j, name in enumerate("XYZ"):
        e = np.eye(3)[j]
        ax.plot(*np.stack([0 * e, e]).T, color="0.6", linestyle="--", linewidth=0.8)
        ax.text(*(1.12 * e), name, color="0.45", ha="center", va="center", fontsize="small")
    for k in range(1, step + 1):                              # the axis of rotation k
        a = frames[k - 1][(k - 1)]                            # X, then y₁, then z₂
        ax.plot(*np.stack([-1.2 * a, 1.2 * a]).T, color="black", linewidth=1)
        ax.text(*(-(1.3 + 0.2 * (k - 1)) * a), f"${OPK_NAMES[k - 1]}$", color="black",
                ha="center", va="center")
    if step:
        before = frames[step - 1]
        path = np.array([_opk_frames(omega, phi, kappa, t)[step]
                         for t in np.linspace(0, 1, 25)])    # (25, 3 axes, 3)
        for j, color in enumerate(AXIS_COLORS):
            ax.plot(*np.stack([0 * before[j], before[j]]).T, color=color, alpha=0.3, linewidth=1)
            ax.plot(*path[:, j].T, color=color, linestyle=":", linewidth=1.2)
    sub = ("", "_1", "_2", "")[step] if step else ""
    for j, (color, name) in enumerate(zip(AXIS_COLORS, "xyz")):
        a = frames[step][j]
        ax.quiver(0, 0, 0, *a, color=color, linewidth=2, arrow_length_ratio=0.2)
        ax.text(*(1.3 * a), f"${name}{sub}$", color=color, ha="center", va="center")
    ax.set(xlim=(-1, 1), ylim=(-1, 1), zlim=(-1, 1), xticks=[], yticks=[], zticks=[])
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    small_title(ax, title)
    return ax
