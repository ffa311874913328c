"""The live demo's logic (quatlib.demo): what notebook 05 shows is what E.2.3 computes."""

import base64
import html
import re
from fractions import Fraction

import numpy as np
import pytest
import sympy as sp
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from course import audit as precision
from course import demo
from conftest import CUBE, EPS, EXAMPLE_1, IDS, KINDS, NAMES, axis_angle_from_name, raises

AXIS_E4 = np.array([-0.81916073, 0.21949345, -0.52990408])
"""The rotation axis of Example E-4."""

HALF_TURNS = [n for n, kind in enumerate(KINDS) if kind.endswith("half-turn")]


def sides(line):
    """['4q_s q_i', 'm32 - m23', '0 - 1', '-1'] from a step line (its relation, before any
    '⇒'), split at its '=', with the minus sign '−' read as '-'."""
    return [side.strip() for side in line.split("⇒")[0].replace("−", "-").split("=")]


def written(line):
    """The numbers a step line ends with, e.g. '... = (0.5, −0.5, −0.5, −0.5)', exactly as
    written: [Fraction(1, 2), Fraction(-1, 2), ...]."""
    return [Fraction(x.replace("−", "-"))
            for x in re.findall(r"−?\d+(?:\.\d+)?(?:e[−+]\d+)?", line.rsplit("= ", 1)[1])]


def exact_quaternion(name):
    """The quaternion of the cube rotation called ``name``, exactly (sympy), from the name's
    axis and angle alone (E-35/E-36: ``(cos θ/2, sin θ/2 · n/|n|)``), and its pivot: the
    largest ``4q_p²``, the first of the tied. Signed so that the pivot is positive, as E.2.3
    returns q."""
    axis, angle = axis_angle_from_name(name)
    half = sp.pi * int(round(np.degrees(angle))) / 360
    q = [sp.cos(half)] + [sp.sin(half) * int(a) / sp.sqrt(int(axis @ axis)) for a in axis]
    q = [sp.radsimp(sp.simplify(x)) for x in q]
    terms = [4 * x**2 for x in q]
    pivot = next(p for p in range(4) if all(terms[p] >= t for t in terms))
    return [x if q[pivot] > 0 else -x for x in q], pivot


@pytest.mark.parametrize("n", range(24), ids=IDS)
def test_values_are_those_of_the_rotation_the_matrix_is_named_for(n):
    """An oracle apart from E.2.3: q from the name's axis and angle, exactly; its terms 4q_p²
    (0, 1, 2 or 4, exact in floats too) and pivot; q to rounding, and as the steps write it,
    to their 8 digits."""
    q, pivot = exact_quaternion(NAMES[n])
    state = demo.demo_state(CUBE[n])
    assert_array_equal(state["M"], CUBE[n])
    assert state["terms"].tolist() == [float(4 * x**2) for x in q]
    assert state["pivot"] == pivot
    assert_allclose(state["q"], [float(x) for x in q], rtol=0, atol=EPS)
    assert state["steps"][-1].startswith("q = (q_s, q_i, q_j, q_k) = (")
    assert_allclose([float(x) for x in written(state["steps"][-1])], [float(x) for x in q],
                    rtol=5e-8, atol=0)


def test_axis_and_angle_give_the_matrix_of_that_rotation():
    state = demo.demo_state(axis=AXIS_E4, angle=1.0)
    assert_allclose(state["M"], ql.to_matrix(ql.from_axis_angle(AXIS_E4, 1.0)), rtol=0, atol=0)
    assert_allclose(state["q"], ql.from_axis_angle(AXIS_E4, 1.0), rtol=0, atol=4 * EPS)


@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_steps_are_the_e42_and_e43_formulas_of_the_pivot_with_the_numbers_of_m(M):
    """Each step line: formula == the sympy relation, numbers == the formula at M, value == K.
    The four E-42 terms (lines 2-5), then the pivot's three E-43 relations (lines 9-11)."""
    state = demo.demo_state(M)
    p, K, symbolic = state["pivot"], ql.relation_matrix(M), ql.symbolic.relation_matrix()
    C = ql.COMPONENTS
    m = {str(x): x for x in ql.symbolic.M}                   # the real symbols m11 ... m33
    at_M = dict(zip(ql.symbolic.M, np.ravel(M)))
    rows = []
    for r, line in enumerate(state["steps"][2:6]):
        lhs, formula, numbers, value = sides(line)
        assert lhs == f"4{C[r]}²"
        rows.append((r, r, formula, numbers, value))
    others = [r for r in range(4) if r != p]
    relations = state["steps"][9:12]
    for r, line in zip(others, relations):
        lhs, formula, numbers, value = sides(line)
        a, b = sorted((p, r))
        assert lhs == f"4{C[a]} {C[b]}"
        rows.append((p, r, formula, numbers, value))
    for p_, r, formula, numbers, value in rows:
        assert sp.sympify(formula, locals=m) == symbolic[p_, r]
        assert float(sp.sympify(numbers)) == float(symbolic[p_, r].subs(at_M)) == K[p_, r] == float(value)
    for r, line in zip(others, relations):
        division = line.split("⇒")[1].strip()
        assert division.startswith(f"{C[r]} = ")
        q_r = float(division.split(" = ")[-1].replace("−", "-"))
        assert q_r == pytest.approx(state["q"][r], abs=1e-6)


def test_example_1_steps_are_the_homeworks():
    """The homework's own lines: 4q_s² = 1 + 0 + 0 + 0 = 1, q_s = 0.5, q_i = −1 / (4·0.5), and
    q = (1/2, −1/2, −1/2, −1/2), exactly."""
    steps = demo.demo_state(EXAMPLE_1)["steps"]
    assert steps[2] == "  4q_s² = 1 + m11 + m22 + m33 = 1 + 0 + 0 + 0 = 1"
    assert steps[6] == "all four equal 1: the tie rule takes the first, q_s"
    assert steps[7].startswith("q_s = √1 / 2 = 0.5 ")
    assert steps[9] == "  4q_s q_i = m32 − m23 = 0 − 1 = −1  ⇒  q_i = −1 / (4·0.5) = −0.5"
    assert written(steps[-1]) == [Fraction(1, 2), Fraction(-1, 2), Fraction(-1, 2), Fraction(-1, 2)]


def test_the_identity_writes_the_same_steps_with_always_q_s():
    """Its pivot is q_s anyway: the two explanations differ only in why q_s is the pivot."""
    state = demo.demo_state(np.eye(3))
    steps, q_s_steps = state["steps"], state["q_s_steps"]
    assert steps[6] == "the largest is 4q_s² = 4: pivot q_s"
    assert q_s_steps[6] == "pivot=0 forces q_s (also the largest)"
    assert q_s_steps[:6] + q_s_steps[7:] == steps[:6] + steps[7:]
    assert written(steps[-1]) == [1, 0, 0, 0] and state["q_s_error"] == 0


@pytest.mark.parametrize("gap, q_s_off", [(1, False), (0.001, True)], ids=["1deg", "0.001deg"])
def test_near_a_half_turn_the_steps_write_the_40_digit_quaternion(gap, q_s_off):
    """Short of 180° about the axis of Example E-4 by ``gap`` degrees, M rounded once from a
    40-digit reference: E.2.3's steps write the reference q to their 8 digits; those of
    "always q_s" too at 1°, but not at 0.001°, where q_s is 1e-5 and its error 1e-7."""
    reference = precision.exact_near_half_turns(AXIS_E4, np.radians(gap))
    state = demo.demo_state(precision.rounded_matrices(reference))
    true_q = np.array(reference, dtype=float)
    true_q *= np.sign(true_q[state["pivot"]])
    assert_allclose([float(x) for x in written(state["steps"][-1])], true_q, rtol=5e-8, atol=0)
    always = np.array([float(x) for x in written(state["q_s_steps"][-1])])
    off = min(np.abs(always - true_q).max(), np.abs(always + true_q).max())     # q_s > 0 there
    assert (off > 1e-7) if q_s_off else (off <= 5e-8)


def test_pivot_is_the_largest_term_and_ties_go_to_the_first():
    third_turn = demo.demo_state(CUBE[NAMES.index("third-turn +120° about +x+y+z")])
    assert_array_equal(third_turn["terms"], [1, 1, 1, 1])
    assert third_turn["pivot"] == 0
    half_turn = demo.demo_state(CUBE[NAMES.index("face half-turn 180° about +y")])
    assert half_turn["pivot"] == 2
    assert half_turn["steps"][6] == "the largest is 4q_j² = 4: pivot q_j"


@pytest.mark.parametrize("n", range(24), ids=IDS)
def test_always_q_s_fails_exactly_on_the_half_turns(n):
    state = demo.demo_state(CUBE[n])
    if n in HALF_TURNS:
        assert state["q_s"] is None and state["q_s_error"] is None
        assert "4q_s² = 0" in state["q_s_failure"] and "cannot divide by q_s" in state["q_s_failure"]
        assert state["q_s_steps"][-1] == "4q_s² = 0: cannot divide by q_s"
        # the E-42 terms, and no division
        assert len(state["q_s_steps"]) == 8 and "⇒" not in str(state["q_s_explanation"])
    else:
        assert state["q_s_failure"] is None
        assert_array_equal(state["q_s"], ql.from_matrix(CUBE[n], pivot=0))
        assert state["q_s_error"] <= EPS


@pytest.mark.parametrize("digits", [None, 8])
def test_always_q_s_error_grows_as_the_angle_nears_180_degrees(digits):
    """Closer to 180°, the error grows, about a hundredfold for each tenfold (as 1/q_s²);
    E.2.3 stays within the rounding of M of the true quaternion."""
    gaps = np.array([10, 1, 0.1, 0.01])
    states = [demo.demo_state(axis=AXIS_E4, angle=np.radians(180 - g), digits=digits) for g in gaps]
    errors = np.array([s["q_s_error"] for s in states])
    assert np.all(np.diff(errors) > 0)
    assert errors[-1] / errors[0] > 1e5          # 3 decades closer: about 6 decades worse
    rounding = 4 * EPS if digits is None else 1e-8
    for gap, state in zip(gaps, states):
        true_q = ql.from_axis_angle(AXIS_E4, np.radians(180 - gap))
        assert_allclose(np.abs(state["q"] @ true_q), 1, rtol=0, atol=rounding)


def test_digits_round_m_like_a_printed_matrix():
    state = demo.demo_state(axis=AXIS_E4, angle=1.0, digits=8)
    assert_array_equal(state["M"], ql.to_matrix(ql.from_axis_angle(AXIS_E4, 1.0)).round(8))
    assert_array_equal(state["q"], ql.from_matrix(state["M"]))


@pytest.mark.parametrize("kwargs, parts", [
    ({}, ["either M, or both axis and angle", "got none of them"]),
    ({"M": EXAMPLE_1, "axis": [1, 0, 0], "angle": 1}, ["got M and axis and angle"]),
    ({"axis": [1, 0, 0]}, ["both axis and angle", "got axis"]),
    ({"angle": 1.0}, ["both axis and angle", "got angle"]),
    ({"M": CUBE}, ["one rotation matrix, shape (3, 3)", "got shape (24, 3, 3)"]),
    ({"M": 2 * EXAMPLE_1}, ["expected a rotation matrix"]),
    ({"axis": [[1, 0, 0]] * 2, "angle": 1.0}, ["one axis, shape (3,)", "got shapes (2, 3) and ()"]),
    ({"axis": [0, 0, 0], "angle": 1.0}, ["nonzero axis"]),
    ({"M": EXAMPLE_1, "digits": 2.5}, ["digits=None or a whole number", "got 2.5"]),
    ({"M": EXAMPLE_1, "digits": True}, ["got True"]),
    ({"M": EXAMPLE_1, "digits": -1}, ["from 0 to 16", "got -1"]),
], ids=["nothing", "everything", "axis only", "angle only", "a stack", "not a rotation",
        "two axes", "zero axis", "fractional digits", "digits=True", "negative digits"])
def test_bad_input_says_what_was_expected_and_what_came(kwargs, parts):
    with raises(*parts):
        demo.demo_state(**kwargs)


def slider_state(degrees, printed=False):
    return demo.live_state(azimuth=165, elevation=-32, degrees=degrees, printed=printed)


def test_live_state_prints_both_quaternions_of_demo_state():
    state = slider_state(179.99, printed=True)
    a, e = np.radians(165), np.radians(-32)
    axis = [np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)]
    expected = demo.demo_state(axis=axis, angle=np.radians(179.99), digits=8)
    assert_array_equal(state["q"], expected["q"])
    assert state["title"] == "179.99° about (-0.819, 0.219, -0.530)"
    text = "\n".join(state["summary"])
    assert "q by E.2.3 (pivot q_i): (" + ", ".join(f"{x:+.6f}" for x in expected["q"]) + ")" in text
    assert f"off from E.2.3 by {expected['q_s_error']:.1e}" in text


def test_live_state_of_a_half_turn_shows_the_failure():
    state = demo.live_state(name="edge half-turn 180° about +x+y")
    assert_array_equal(state["M"], CUBE[NAMES.index("edge half-turn 180° about +x+y")])
    assert state["summary"][-2] == "q by always q_s:       fails"
    assert state["verdict"].startswith("pivot=0 forces q_s") and state["q_s"] is None


def test_live_state_rejects_an_unknown_name():
    with raises("one of the 24 cube_names()", "got 'half-turn'"):
        demo.live_state(name="half-turn")


def bar_styles(live):
    return [(bar.get_height(), bar.get_linewidth(), bar.get_hatch(), bar.get_alpha())
            for bar in live.bars]


def test_live_figure_updates_in_place_as_a_fresh_one_draws():
    """The same artists (no new axes, no new bars) move to each state; the picture is the one
    a fresh figure draws for that state, pixel for pixel."""
    live, states = demo.LiveFigure(), [slider_state(d) for d in (53.65, 100, 180)]
    live.update(states[0])
    axes, bars, arrows = list(live.figure.axes), list(live.bars), list(live.arrows)
    for state in states[1:] + [demo.live_state("third-turn +120° about +x+y+z")]:
        live.update(state)
        fresh = demo.LiveFigure()
        fresh.update(state)
        assert live.png() == fresh.png()
        assert bar_styles(live) == bar_styles(fresh)
    assert live.figure.axes == axes and list(live.bars) == bars and list(live.arrows) == arrows


def test_live_figure_highlights_the_pivot_and_draws_the_rotated_axes():
    live, state = demo.LiveFigure(), slider_state(179.99)
    live.update(state)
    assert_allclose([bar.get_height() for bar in live.bars], state["terms"])
    widths = [bar.get_linewidth() for bar in live.bars]
    assert widths[state["pivot"]] > 0 and sum(w > 0 for w in widths) == 1
    for j, arrow in enumerate(live.arrows):                # from 0 to the image of each axis
        x, y, z = arrow.get_data_3d()
        assert_allclose([x[1], y[1], z[1]], state["M"][:, j], rtol=0, atol=EPS)
        assert_allclose([x[0], y[0], z[0]], 0, atol=0)
    assert live.alt == ("Bar chart of the four E-42 terms, the pivot q_i highlighted, beside "
                        "where the rotation (179.99° about (-0.819, 0.219, -0.530)) sends the "
                        "axes X, Y, Z.")


def test_live_figure_ties_are_hatched_and_the_identity_has_no_axis_line():
    live = demo.LiveFigure()
    live.update(demo.live_state("third-turn +120° about +x+y+z"))        # all four tie at 1
    assert [bar.get_hatch() for bar in live.bars] == [None, "///", "///", "///"]
    assert live._axis_line.get_visible()
    live.update(demo.live_state("identity"))
    assert not live._axis_line.get_visible()
    assert [bar.get_hatch() for bar in live.bars] == [None] * 4


def test_live_figure_png_and_img():
    live = demo.LiveFigure()
    with raises("update(state) to have drawn the figure first"):
        live.png()
    live.update(slider_state(53.65))
    png = live.png()
    assert png.startswith(b"\x89PNG") and 5_000 < len(png) < 100_000
    img = live.img()
    assert img.startswith('<img class="quatlib-live-figure" width="540" height="330" alt="Bar chart')
    assert base64.b64encode(png).decode() in img



@pytest.mark.parametrize("state, parts", [
    ({"M": CUBE, "terms": np.ones((24, 4))}, ["the state of one rotation", "got shapes (24, 3, 3)"]),
    ({"M": 2 * EXAMPLE_1, "terms": np.ones(4)}, ["expected a rotation matrix"]),
    ({"M": EXAMPLE_1}, ["a dict with M and terms", "got {'M': array"]),
    (EXAMPLE_1, ["a state from live_state or demo_state", "got array("]),
], ids=["a stack", "not a rotation", "no terms", "a bare matrix"])
def test_live_figure_refuses_what_is_not_the_state_of_one_rotation(state, parts):
    with raises(*parts):
        demo.LiveFigure().update(state)


def test_live_demo_follows_its_controls():
    """The widgets, without a browser: moving the angle control redraws the figure in place
    and rewrites the text, from live_state."""
    widgets = pytest.importorskip("ipywidgets")
    controls = dict(name=widgets.Dropdown(options=[demo.SLIDERS, *NAMES]),
                    azimuth=widgets.FloatSlider(165, min=-180, max=180),
                    elevation=widgets.FloatSlider(-32, min=-90, max=90),
                    degrees=widgets.FloatSlider(53.65, min=0, max=360, step=0.01),
                    printed=widgets.ToggleButtons(options=[("computed", False), ("printed", True)]))
    box = demo.live_demo(**controls)
    live = box.live
    image, summary, which, steps = (w for w in box.children[0].children[-1:]
                                    + box.children[1].children[:3])
    first = image.value
    controls["degrees"].value = 179.99
    state = slider_state(179.99)
    assert image.value != first and image.value == live.img()
    assert (summary.value, steps.value) == demo.live_html(state)
    assert html.escape(state["summary"][-3]) in summary.value
    controls["name"].value = "edge half-turn 180° about +x+y"
    assert "fails" in summary.value and "cannot divide by q_s" not in steps.value
    which.value = "q_s_explanation"                    # the steps of "always q_s"
    state = demo.live_state("edge half-turn 180° about +x+y")
    assert steps.value == demo.live_html(state, "q_s_explanation")[1]
    assert "cannot divide by q_s" in steps.value
    with raises("expected printed to be an ipywidgets control", "got True"):
        demo.live_demo(**{**controls, "printed": True})
    with raises("expected steps to be one of ['explanation', 'q_s_explanation']", "got 'q'"):
        demo.live_html(state, "q")
