"""Plot helpers draw on the ax they are given, return it, and touch no global state."""

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from course import pictures, plots
from conftest import CUBE, EXAMPLE_1, raises

ANGLES = np.linspace(0, 2 * np.pi, 73)
TERMS = ql.pivot_terms(ql.to_matrix(ql.from_axis_angle([1, 1, 1], ANGLES)))

HELPERS = {   # name: (projection, draw on ax)
    "plot_pivot_terms": (None, lambda ax: pictures.plot_pivot_terms(ax, EXAMPLE_1, title="Example 1")),
    "plot_triad": ("3d", lambda ax: pictures.plot_triad(ax, EXAMPLE_1, title="Example 1")),
    "plot_terms_vs_angle": (None, lambda ax: plots.plot_terms_vs_angle(ax, ANGLES, TERMS)),
}


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def axes(projection=None):
    return plt.subplots(subplot_kw={"projection": projection})[1]


@pytest.mark.parametrize("name", HELPERS)
def test_helper_returns_its_ax_and_changes_no_global_state(name):
    """Same ax back; rcParams and pyplot's figures as they were; and the figure renders."""
    projection, draw = HELPERS[name]
    ax = axes(projection)
    rc, figures = dict(mpl.rcParams), plt.get_fignums()
    assert draw(ax) is ax
    assert dict(mpl.rcParams) == rc
    assert plt.get_fignums() == figures
    ax.figure.canvas.draw()


def test_pivot_terms_example_1_pivot_solid_and_tied_losers_hatched():
    """Example ①: four bars of height 1; bar 0 (the pivot) edged, bars 1-3 hatched."""
    bars = pictures.plot_pivot_terms(axes(), EXAMPLE_1).patches
    assert_array_equal([bar.get_height() for bar in bars], [1, 1, 1, 1])
    assert bars[0].get_linewidth() > 0 and not bars[0].get_hatch()
    assert all(bar.get_hatch() for bar in bars[1:])


def test_pivot_terms_without_tie_hatches_nothing():
    """A quarter-turn about +z has terms (2, 0, 0, 2): q_s is the pivot, q_k hatched, no others."""
    bars = pictures.plot_pivot_terms(axes(), [[0, -1, 0], [1, 0, 0], [0, 0, 1]]).patches
    assert_array_equal([bar.get_height() for bar in bars], [2, 0, 0, 2])
    assert bars[0].get_linewidth() > 0
    assert [bool(bar.get_hatch()) for bar in bars] == [False, False, False, True]
    assert [bar.get_linewidth() for bar in bars[1:]] == [0, 0, 0]


def test_triad_draws_three_arrows_and_three_dashed_axes():
    """Three quivers X', Y', Z' over three dashed reference axes."""
    ax = pictures.plot_triad(axes("3d"), EXAMPLE_1)
    assert len(ax.collections) == 3
    assert sum(line.get_linestyle() == "--" for line in ax.lines) == 3
    assert sorted(text.get_text() for text in ax.texts) == ["X'", "Y'", "Z'"]


def test_terms_vs_angle_draws_the_four_terms():
    """One line per E-42 term, with exactly the terms as data, and a legend of four."""
    ax = plots.plot_terms_vs_angle(axes(), ANGLES, TERMS)
    for r, label in enumerate(["$4q_s^2$", "$4q_i^2$", "$4q_j^2$", "$4q_k^2$"]):
        (line,) = [line for line in ax.lines if line.get_label() == label]
        assert_array_equal(line.get_ydata(), TERMS[:, r])
        assert_array_equal(line.get_xdata(), np.degrees(ANGLES))
    assert len(ax.get_legend().get_texts()) == 4


def test_triad_rejects_2d_axes():
    """plot_triad on ordinary axes says it needs 3D axes, and how to make them."""
    with raises("3D axes", "projection"):
        pictures.plot_triad(axes(), EXAMPLE_1)


@pytest.mark.parametrize("name", ["plot_pivot_terms", "plot_triad"])
def test_one_matrix_helpers_reject_a_stack(name):
    """plot_pivot_terms and plot_triad draw one matrix, not a stack."""
    projection = HELPERS[name][0]
    with raises("one matrix", "(2,"):
        getattr(pictures, name)(axes(projection), [EXAMPLE_1, EXAMPLE_1])


def test_terms_vs_angle_rejects_mismatched_shapes():
    """73 angles need 73 rows of four terms."""
    with raises("(n,)", "(n, 4)", "(73,)", "(72, 4)"):
        plots.plot_terms_vs_angle(axes(), ANGLES, TERMS[1:])


def test_show_stores_the_alt_text_and_closes_the_figure(monkeypatch):
    import matplotlib.pyplot as plt
    import IPython.display

    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda fig, metadata: shown.append(metadata))
    fig, ax = plt.subplots()
    plots.show(fig, "An empty plot. ")
    assert shown == [{"image/png": {"alt": "An empty plot."}}]
    assert not plt.fignum_exists(fig.number)


@pytest.mark.parametrize("fig, alt, message", [
    ("fig", "A plot.", "expected fig to be a matplotlib Figure; got str"),
    ("figure", "", "one sentence"),
    ("figure", "A plot", "ending with a full stop"),
    ("figure", "A plot.\nAnd more.", "on one line"),
    ("figure", ["A plot."], "got ['A plot.']"),
])
def test_show_refuses_what_is_not_a_figure_and_a_sentence(fig, alt, message):
    import matplotlib.pyplot as plt

    if fig == "figure":
        fig = plt.figure()
    with raises(message):
        plots.show(fig, alt)
    plt.close("all")


def test_show_of_nothing_shows_nothing(monkeypatch):
    """`your_terms` and `your_sweep` give None when there is nothing to draw yet."""
    import IPython.display

    shown = []
    monkeypatch.setattr(IPython.display, "display", lambda *a, **k: shown.append(a))
    plots.show(None, "A plot.")
    assert shown == []


def test_your_terms_draws_the_students_numbers_and_pivots_as_they_are():
    """Each bar chart is the student's own row, and the solid bar the pivot they chose, even a
    wrong one."""
    terms = ql.pivot_terms(CUBE)
    pivots = list(np.argmax(terms, axis=1))
    pivots[7] = "q_s"                                   # a wrong pivot, drawn as chosen
    fig = plots.your_terms(terms, pivots)
    axes = fig.axes
    assert len(axes) == 24
    heights = [[bar.get_height() for bar in ax.patches] for ax in axes]
    assert_allclose(heights, terms)
    solid = [[bar.get_linewidth() > 0 for bar in ax.patches].index(True) for ax in axes]
    assert solid[7] == 0 and solid[8] == 2


@pytest.mark.parametrize("terms, pivots", [(None, None), (np.ones((24, 3)), [0] * 24),
                                           (np.ones((24, 4)), [0] * 23), (np.ones((24, 4)), "q_s"),
                                           (np.full((24, 4), np.nan), [0] * 24)])
def test_your_terms_says_when_there_is_nothing_to_draw(terms, pivots, capsys):
    assert plots.your_terms(terms, pivots) is None
    assert capsys.readouterr().out.startswith("nothing to draw yet: your terms")


def test_your_sweep_draws_4q_squared_of_what_e23_gives(capsys):
    fig = plots.your_sweep(ql.from_matrix, (1, 2, 3), step=30)
    [ax] = fig.axes
    lines = ax.get_lines()[:4]
    assert len(lines[0].get_xdata()) == 13
    q = ql.from_matrix(ql.to_matrix(ql.from_axis_angle((1, 2, 3), np.radians(np.arange(0, 361, 30)))))
    assert_allclose(np.array([line.get_ydata() for line in lines]).T, 4 * q ** 2, atol=1e-12)
    for e23, said in ((None, "your function e23 comes first"),
                      (lambda M: 1 / 0, "raised ZeroDivisionError: division by zero"),
                      (lambda M: M[0], "gave shape (3, 3), not (13, 4)")):
        assert plots.your_sweep(e23, (1, 2, 3), step=30) is None
        assert said in capsys.readouterr().out
