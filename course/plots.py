"""Plot helpers for numbers you have: each draws on the matplotlib ``ax`` it is given and
returns it (figures computed from rotation matrices are elsewhere).

They change no global state (no pyplot, no rcParams); make the figure yourself,
e.g. ``fig, ax = plt.subplots(layout="constrained")``, and end the cell with
``show(fig, alt)``, which gives the figure its alt text.
"""

import textwrap

import numpy as np

from quatlib.relations import COMPONENTS

COMPONENT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
"""One colour per component q_s, q_i, q_j, q_k, the same in every plot."""

AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
"""Colours of the images of X, Y, Z."""

TERM_LABELS = tuple(f"$4{c}^2$" for c in COMPONENTS)

EPS = np.finfo(np.float64).eps


def small_title(ax, title):
    """A title in small print, wrapped at 20 characters (for a grid of small plots)."""
    if title is not None:
        ax.set_title(textwrap.fill(title, 20), fontsize="small")


def style_pivot_bars(bars, terms, pivot=None):
    """Style the four bars of the E-42 ``terms`` of one rotation: the pivot's solid with a
    black edge, those that tie with it but lose the tie hatched, the rest pale. The pivot is
    ``pivot`` (0-3) if given, else the largest term (ties: the first). Bars already styled are
    restyled (the live demo reuses them)."""
    terms = np.asarray(terms, dtype=float)
    p = int(np.flatnonzero(terms == terms.max())[0]) if pivot is None else int(pivot)
    for r, bar in enumerate(bars):
        pivot, tie = r == p, r != p and terms[r] == terms[p]
        bar.set_linewidth(1.5 if pivot else 0)
        bar.set_hatch("///" if tie else None)
        bar.set_alpha(None if pivot else 0.45 if tie else 0.3)
    return p


def plot_terms(ax, terms, *, pivot=None, title=None):
    """Bar chart of the four E-42 terms of one rotation, the pivot highlighted: solid with a
    black edge, those that tie with it but lose the tie hatched, the rest pale.

    Parameters
    ----------
    ax : matplotlib Axes
    terms : array_like, shape (4,)
        ``4q_s², 4q_i², 4q_j², 4q_k²`` of one rotation, as you computed them (E-42).
    pivot : int, optional
        The pivot to draw solid, 0-3 (q_s to q_k); by default the largest term (ties: the
        first).
    """
    terms = np.asarray(terms, dtype=float)
    if terms.shape != (4,) or not np.isfinite(terms).all():
        raise ValueError(f"plot_terms draws the four E-42 terms of one matrix, four finite "
                         f"numbers; got shape {terms.shape}")
    bars = ax.bar(range(4), terms, color=COMPONENT_COLORS, edgecolor="black", linewidth=0)
    style_pivot_bars(bars, terms, pivot)
    ax.bar_label(bars, fmt="%.3g", fontsize="x-small")
    ax.set(xticks=range(4), xticklabels=TERM_LABELS, ylim=(0, 4.6), yticks=range(5))
    ax.tick_params(labelsize="x-small")
    small_title(ax, title)
    return ax


def plot_terms_vs_angle(ax, angles, terms):
    """The four E-42 terms along a sweep of rotation angles, shaded by which is the pivot.

    Parameters
    ----------
    ax : matplotlib Axes
    angles : array_like, shape (n,)
        Rotation angles in radians (plotted in degrees).
    terms : array_like, shape (n, 4)
        The E-42 terms at each angle, as you computed them (E-42).
    """
    degrees = np.degrees(np.asarray(angles, dtype=float))
    terms = np.asarray(terms, dtype=float)
    if terms.shape != degrees.shape + (4,) or degrees.ndim != 1:
        raise ValueError(f"expected angles of shape (n,) and terms of shape (n, 4); got "
                         f"{degrees.shape} and {terms.shape}")
    pivots = np.argmax(terms, axis=1)                      # the largest; ties: the first
    runs = np.flatnonzero(np.diff(pivots)) + 1
    for start, stop in zip(np.r_[0, runs], np.r_[runs, len(degrees) - 1]):
        ax.axvspan(degrees[start], degrees[stop], color=COMPONENT_COLORS[pivots[start]],
                   alpha=0.12, linewidth=0)
    for r in range(4):
        ax.plot(degrees, terms[:, r], color=COMPONENT_COLORS[r], label=TERM_LABELS[r])
    ax.axhline(1, color="0.4", linestyle=":", linewidth=1)
    ax.set(xlim=(degrees[0], degrees[-1]), ylim=(0, 4.2),
           xlabel=r"rotation angle $\theta$ (degrees)", ylabel=r"E-42 term $4q^2$")
    ax.legend(loc="upper center", ncols=4, fontsize="small")
    return ax


def plot_errors(ax, deltas, errors, *, no_answer=1e17):
    """The largest error of each method near a half-turn against δ (rotation angle π − δ),
    log-log, δ decreasing to the right; up to 20 methods, some of which may give no answer.

    Parameters
    ----------
    ax : matplotlib Axes
    deltas : array_like, shape (n,)
        The values of δ, in radians.
    errors : dict
        ``{name: errors}``, each of shape (n, axes): in eps, infinity where the method gave
        no answer. The line
        shows the largest finite error at each δ; a δ where some axis got no answer gets an ✗
        in the method's colour in a band from ``no_answer`` up (a row per method).
    no_answer : float
        Where on the error axis the band of ✗ marks starts (above every finite error).
    """
    from matplotlib import colormaps                     # no pyplot: no global state

    deltas = np.asarray(deltas, dtype=float)
    colors = colormaps["tab20"].colors
    markers = "osD^vP*Xhp<>d8H"
    rows = 0
    for k, (name, e) in enumerate(errors.items()):
        e = np.asarray(e, dtype=float)
        if e.ndim != 2 or e.shape[0] != deltas.size:
            raise ValueError(f"expected errors of shape ({deltas.size}, axes) for {name!r}; "
                             f"got {e.shape}")
        color = colors[(2 * k) % 20 + (2 * k) // 20 % 2]   # the strong shades first
        finite = np.where(np.isfinite(e), e, 0).max(axis=1)
        ax.loglog(deltas, np.maximum(finite, 1e-2), marker=markers[k % len(markers)],
                  markersize=4, linewidth=1, color=color, label=name)
        none = ~np.isfinite(e).all(axis=1)
        if none.any():
            ax.plot(deltas[none], np.full(none.sum(), no_answer * 3.0 ** rows), "x", color=color)
            rows += 1
    if rows:
        ax.axhline(no_answer / 2, color="0.6", linewidth=0.6)
        ax.text(deltas.max(), no_answer / 2, " ✗ no answer (raised, NaN or complex) ",
                fontsize="x-small", color="0.4", ha="left", va="top")
    ax.set(xlabel=r"$\delta$ (rotation angle $\pi - \delta$)", ylabel="largest error (eps)",
           ylim=(1e-2, no_answer * 3.0 ** (rows + 1)) if rows else None)
    if not ax.xaxis_inverted():
        ax.invert_xaxis()
    ax.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1))
    return ax


def plot_opk_errors(ax, offsets, errors, *, locked=None):
    """Errors of angles along a sweep towards gimbal lock, in degrees, with eps on the right.

    Parameters
    ----------
    ax : matplotlib Axes
    offsets : array_like, shape (n,)
        How far φ is from ±90°, in degrees (positive); the axis runs towards the lock.
    errors : dict of str to array_like, shape (n,)
        Label -> error in radians (NaN: not drawn). Drawn in degrees, log-log.
    locked : array_like of bool, shape (n,), optional
        Where the angles are gimbal-locked: that part is shaded.
    """
    offsets = np.asarray(offsets, dtype=float)
    if offsets.ndim != 1 or not (offsets > 0).all():
        raise ValueError(f"expected offsets of shape (n,), all > 0 (degrees from ±90°); got "
                         f"shape {offsets.shape}")
    for n, (label, e) in enumerate(errors.items()):
        e = np.asarray(e, dtype=float)
        if e.shape != offsets.shape:
            raise ValueError(f"expected errors of shape {offsets.shape}, like the offsets; "
                             f"{label!r} has shape {e.shape}")
        ax.loglog(offsets, np.degrees(e), marker=".", linestyle="--" if n % 2 else "-",
                  label=label)                       # dashed every other: equal errors show
    if locked is not None and np.shape(locked) != offsets.shape:
        raise ValueError(f"expected locked of shape {offsets.shape}, like the offsets; got "
                         f"shape {np.shape(locked)}")
    if locked is not None and np.any(locked):
        locked = np.asarray(locked, dtype=bool)
        ax.axvspan(offsets[locked].max(), offsets[locked].min(), color="0.85", linewidth=0)
        middle = np.sqrt(offsets[locked].max() * offsets[locked].min())    # log scale
        ax.text(middle, 0.03, "locked", ha="center", va="bottom",
                transform=ax.get_xaxis_transform(), color="0.35", fontsize="small")
    eps_per_degree = np.radians(1) / EPS
    eps_axis = ax.secondary_yaxis("right", functions=(lambda d: d * eps_per_degree,
                                                      lambda e: e / eps_per_degree))
    eps_axis.set_ylabel("error (radians, in eps)")
    ax.set(xlim=(offsets.max(), offsets.min()), xlabel=r"$90° - |\varphi|$ (degrees)",
           ylabel="error (degrees)")
    ax.legend(fontsize="small")
    return ax


def _pivot_number(p):
    """A pivot as 0-3, from 0-3 or "q_s" ... "q_k"; None if it is neither."""
    if isinstance(p, str):
        return COMPONENTS.index(p) if p in COMPONENTS else None
    try:
        return int(p) if int(p) == p and 0 <= p < 4 else None
    except (TypeError, ValueError, OverflowError):
        return None


def your_terms(terms, pivots):
    """Bar charts of your E-42 terms of each of your matrices, with the pivot you
    chose for each drawn solid: a Figure, or None, saying why, while ``terms`` and ``pivots``
    are not yet numbers of one shape (n, 4) and n pivots. It draws what you computed, as you
    computed it: a wrong term or pivot shows as it is."""
    from matplotlib.figure import Figure

    try:
        terms = np.asarray(terms, dtype=float)
        pivots = [_pivot_number(p) for p in pivots]
    except (TypeError, ValueError):
        terms, pivots = None, []
    if terms is None or terms.ndim != 2 or terms.shape[1] != 4 or len(pivots) != len(terms) \
            or None in pivots or not np.isfinite(terms).all() or not 0 < len(terms) <= 48:
        print("nothing to draw yet: your terms, shape (n, 4), and your n pivots come first")
        return None
    rows = -(-len(terms) // 6)
    fig = Figure(figsize=(12, 2.4 * rows), layout="constrained")
    axs = fig.subplots(rows, 6, sharex=True, sharey=True, squeeze=False)
    for n, ax in enumerate(axs.flat):
        if n < len(terms):
            plot_terms(ax, terms[n], pivot=pivots[n], title=f"your matrix {n}")
        else:
            ax.set_axis_off()
    return fig


def your_sweep(e23, axis, *, step=0.5):
    """The four terms 4q_p² of what your ``e23`` gives along a full turn about ``axis``, 0° to
    360° every ``step`` degrees (one call, on a stack): a Figure, or None, saying why, when
    e23 is not there yet or does not give one q per matrix."""
    from matplotlib.figure import Figure

    from quatlib.quaternion import from_axis_angle, to_matrix

    if not callable(e23):
        print("nothing to draw yet: your function e23 comes first")
        return None
    angles = np.radians(np.arange(0, 360 + step / 2, step))
    matrices = to_matrix(from_axis_angle(axis, angles))
    try:
        q = np.asarray(e23(matrices), dtype=float)
    except Exception as error:                           # your function, any error
        print(f"nothing to draw: e23 on a stack of {len(angles)} rotations raised "
              f"{type(error).__name__}: {' '.join(str(error).split())[:80]}")
        return None
    if q.shape != (len(angles), 4):
        print(f"nothing to draw: e23 on a stack of {len(angles)} rotations gave shape {q.shape}, "
              f"not ({len(angles)}, 4)")
        return None
    fig = Figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    with np.errstate(all="ignore"):
        plot_terms_vs_angle(ax, angles, np.nan_to_num(4 * q ** 2, nan=0, posinf=5, neginf=0))
    ax.set_title("4q² of what your e23 gives, along a full turn")
    return fig


def show(fig, alt):
    """Display ``fig`` in the notebook with the alt text ``alt``, then close it; ``fig`` None
    (what `your_terms` and `your_sweep` give when there is nothing to draw yet) shows nothing.

    ``alt`` is one sentence saying what the figure shows, for readers who cannot see it
    (a screen reader, a text-only export). It is stored in the output's metadata,
    ``{"image/png": {"alt": alt}}``, which the course's HTML handouts turn into the image's
    ``alt`` attribute. Closing the figure keeps the notebook from showing it a second time
    when the cell ends.
    """
    from matplotlib.figure import Figure

    if fig is None:
        return
    if not isinstance(fig, Figure):
        raise ValueError(f"expected fig to be a matplotlib Figure; got {type(fig).__name__}")
    if not isinstance(alt, str) or not alt.strip() or "\n" in alt or not alt.rstrip().endswith("."):
        raise ValueError(f"expected alt to be one sentence on one line, ending with a full stop; "
                         f"got {alt!r}")
    import matplotlib.pyplot as plt      # only here, to close fig: it holds no other state
    from IPython.display import display

    display(fig, metadata={"image/png": {"alt": alt.strip()}})
    plt.close(fig)
