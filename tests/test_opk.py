"""The photogrammetric angles ω, φ, κ: the convention, E-4, round trips, gimbal lock, at_lock,
bad input, the plot helpers, and exercises 6.1 and 6.2."""

import matplotlib as mpl
import matplotlib.pyplot as plt
import mpmath
import numpy as np
import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from course import checks, pictures, plots
from course.checks import after_due
from conftest import CUBE, EPS, assert_equal_up_to_sign, raises
from quatlib import opk, symbolic

DEG = np.pi / 180
E4_PRINTED = np.array([[0.8660254, 0.35355339, 0.35355339],
                       [-0.5, 0.61237244, 0.61237244],
                       [0.0, -0.70710678, 0.70710678]])
E4_ANGLES = np.radians([45, 0, 30])
E4_Q = ["0.892399", "-0.369644", "0.0990458", "-0.239118"]
LOCKED = [int(n) for n in np.flatnonzero(np.abs(CUBE[:, 2, 0]) == 1)]
"""The cube rotations with m31 = ±1 (cos φ = 0)."""

rng = np.random.default_rng(1980)
ANGLES = np.stack([rng.uniform(-np.pi, np.pi, 50), rng.uniform(-1.5, 1.5, 50),
                   rng.uniform(-np.pi, np.pi, 50)], axis=-1)


def axis_quaternion(axis, angle):
    return ql.from_axis_angle(np.eye(3)[axis], angle)


def multiply(p, q):
    """The quaternion product p q, scalar first, on stacks."""
    ps, pv, qs, qv = p[..., :1], p[..., 1:], q[..., :1], q[..., 1:]
    return np.concatenate([ps * qs - np.sum(pv * qv, axis=-1, keepdims=True),
                           ps * qv + qs * pv + np.cross(pv, qv)], axis=-1)


def wrapped(a):
    """a moved into (-π, π] by a multiple of 2π."""
    return opk._wrap(np.asarray(a, dtype=float))


# --- the convention --------------------------------------------------------------------

def test_sympy_product_of_the_three_rotations_is_from_opk_definition():
    """M_κ M_φ M_ω (the Manual's elementary rotations) is opk_entries, exactly."""
    M_omega, M_phi, M_kappa = opk.elementary_rotations()
    assert (M_kappa * M_phi * M_omega - opk.opk_matrix()).expand() == sp.zeros(3, 3)


def test_from_opk_is_the_sympy_matrix_numerically():
    """The numbers are the sympy formula, at random angles, to 2 eps."""
    f = sp.lambdify(opk.opk_symbols(), opk.opk_matrix(), "numpy")
    for a in ANGLES[:5]:
        assert_allclose(ql.from_opk(*a), np.array(f(*a), dtype=float), rtol=0, atol=2 * EPS)


def test_from_opk_is_exact_to_rounding_against_40_digits():
    """Each entry within 2 eps of the formula evaluated in 40-digit arithmetic."""
    with mpmath.workdps(40):
        for a in ANGLES[:5]:
            s = [mpmath.sin(mpmath.mpf(x)) for x in a]
            c = [mpmath.cos(mpmath.mpf(x)) for x in a]
            exact = opk.opk_entries(s[0], c[0], s[1], c[1], s[2], c[2])
            assert_allclose(ql.from_opk(*a), np.array(exact, dtype=float), rtol=0, atol=2 * EPS)


def test_elementary_rotations_are_transposed_active_turns():
    """M_ω = R_x(ω)ᵀ, M_φ = R_y(φ)ᵀ, M_κ = R_z(κ)ᵀ: each a passive turn of the axes."""
    for axis, args in enumerate([(0.7, 0, 0), (0, 0.7, 0), (0, 0, 0.7)]):
        R = ql.to_matrix(axis_quaternion(axis, 0.7))
        assert_allclose(ql.from_opk(*args), R.T, rtol=0, atol=2 * EPS)


def test_M_is_the_rotation_of_the_conjugate_attitude_quaternion():
    """M = (R_x(ω) R_y(φ) R_z(κ))ᵀ = R((q_x q_y q_z)*): from_matrix(M) = ±(q_x q_y q_z)*."""
    omega, phi, kappa = ANGLES.T
    attitude = multiply(multiply(axis_quaternion(0, omega), axis_quaternion(1, phi)),
                        axis_quaternion(2, kappa))
    conjugate = attitude * [1, -1, -1, -1]
    M = ql.from_opk(omega, phi, kappa)
    assert_allclose(M, ql.to_matrix(conjugate), rtol=0, atol=4 * EPS)
    assert_equal_up_to_sign(ql.from_matrix(M), conjugate, atol=4 * EPS)


def test_M_maps_object_to_image_coordinates_its_rows_are_the_image_axes():
    """After ω = 90° about X, the image y axis is object +Z: x = M X gives (0, 1, 0) for +Z."""
    M = ql.from_opk(np.pi / 2, 0, 0)
    assert_allclose(M @ [0, 0, 1], [0, 1, 0], rtol=0, atol=EPS)
    assert_allclose(M[1], [0, 0, 1], rtol=0, atol=EPS)


# --- Example E-4 ------------------------------------------------------------------------

def test_example_e4_is_exactly_45_0_30():
    """E-4's printed matrix is M(45°, 0°, 30°) rounded to its 8 digits; exactly so in sympy."""
    assert_array_equal(ql.from_opk(*E4_ANGLES).round(8), E4_PRINTED)
    omega, phi, kappa = opk.opk_symbols()
    E4 = opk.opk_matrix().subs({omega: sp.pi / 4, phi: 0, kappa: sp.pi / 6})
    s2, s3, s6 = sp.sqrt(2), sp.sqrt(3), sp.sqrt(6)
    assert E4 == sp.Matrix([[s3 / 2, s2 / 4, s2 / 4], [-sp.Rational(1, 2), s6 / 4, s6 / 4],
                            [0, -s2 / 2, s2 / 2]])


def test_example_e4_quaternion_from_the_angles():
    """from_matrix(from_opk(45°, 0°, 30°)) is the seed's q, to the 6 digits printed."""
    q = ql.from_matrix(ql.from_opk(*E4_ANGLES))
    assert [f"{x:.6g}" for x in q] == E4_Q


def test_example_e4_angles_from_the_printed_matrix():
    """to_opk of the printed E-4 is (45°, 0°, 30°) to the printing's 1e-8."""
    assert_allclose(ql.to_opk(E4_PRINTED), E4_ANGLES, rtol=0, atol=2e-8)


# --- shapes ---------------------------------------------------------------------------

def test_from_opk_broadcasts_and_to_opk_keeps_the_leading_shape():
    """Angles (2, 1), (4,) and a number give (2, 4, 3, 3); to_opk gives (2, 4, 3) back."""
    omega = np.array([[0.1], [0.2]])
    phi = np.linspace(-1, 1, 4)
    M = ql.from_opk(omega, phi, 0.3)
    assert M.shape == (2, 4, 3, 3)
    assert ql.to_opk(M).shape == (2, 4, 3)
    assert ql.from_opk(0.1, 0.2, 0.3).shape == (3, 3)
    assert ql.to_opk(np.eye(3)).shape == (3,)


def test_to_opk_stack_equals_item_by_item():
    """A stack gives bit for bit the results of its items (at_lock too)."""
    stack = np.concatenate([ql.from_opk(*ANGLES[:6].T), CUBE.astype(float)])
    angles = ql.to_opk(stack, at_lock=0.25)
    for n, M in enumerate(stack):
        assert_array_equal(angles[n], ql.to_opk(M, at_lock=0.25), strict=True)


def test_empty_stacks():
    assert ql.from_opk(np.zeros(0), 0, 0).shape == (0, 3, 3)
    assert ql.to_opk(np.zeros((0, 3, 3))).shape == (0, 3)


def test_integer_input():
    """Integer matrices (the cube) and integer angles are fine."""
    assert_array_equal(ql.to_opk(CUBE, at_lock=0), ql.to_opk(CUBE.astype(float), at_lock=0))
    assert_array_equal(ql.from_opk(1, 0, 0), ql.from_opk(1.0, 0.0, 0.0))


# --- round trips ------------------------------------------------------------------------

angles = st.floats(-np.pi, np.pi)
signs = st.sampled_from([1.0, -1.0])


@given(angles, st.floats(-1.5, 1.5), angles)
def test_round_trip_away_from_the_lock(omega, phi, kappa):
    """|φ| <= 1.5 (cos φ >= 0.07): the angles back within 8 eps / cos φ, ω and κ up to 2π."""
    found = ql.to_opk(ql.from_opk(omega, phi, kappa))
    scale = 8 * EPS / np.cos(phi)
    assert abs(found[1] - phi) <= 4 * EPS
    assert abs(wrapped(found[0] - omega)) <= scale
    assert abs(wrapped(found[2] - kappa)) <= scale


@given(angles, signs, st.floats(0, 1e-9), angles)
def test_round_trip_within_1e_9_of_the_lock(omega, sign, delta, kappa):
    """φ = ±(90° - δ), δ <= 1e-9: with tol=1e-14, from_opk rebuilds M within 8 eps, φ and
    ω ± κ (the sign of φ) come back within 8 eps, ω and κ within 8 eps / cos φ; where
    cos φ <= tol, a SingularityError instead."""
    phi = sign * (np.pi / 2 - delta)
    M = ql.from_opk(omega, phi, kappa)
    if opk.cos_phi(M) <= 1e-14:
        with pytest.raises(ql.SingularityError):
            ql.to_opk(M, tol=1e-14)
        return
    found = ql.to_opk(M, tol=1e-14)
    assert_allclose(ql.from_opk(*found), M, rtol=0, atol=8 * EPS)
    assert abs(found[1] - phi) <= 8 * EPS
    assert abs(wrapped(found[0] + sign * found[2] - omega - sign * kappa)) <= 8 * EPS
    scale = 8 * EPS / opk.cos_phi(M)
    assert abs(wrapped(found[0] - omega)) <= scale
    assert abs(wrapped(found[2] - kappa)) <= scale


@given(st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
    lambda v: np.linalg.norm(v) > 1e-3))
def test_from_opk_of_to_opk_rebuilds_any_rotation(v):
    """For any rotation, also one whose entries carry absolute rounding errors (built by E-39
    from a float q), the angles rebuild M within 8 eps, unless it is locked."""
    q = np.array(v) / np.linalg.norm(v)
    M = ql.to_matrix(q)
    if opk.cos_phi(M) <= 1e-14:
        return
    found = ql.to_opk(M, tol=1e-14)
    assert_allclose(ql.from_opk(*found), M, rtol=0, atol=8 * EPS)


@pytest.mark.parametrize("delta", [1e-6, 1e-9, 1e-12])
@pytest.mark.parametrize("sign", [1, -1])
def test_rebuilt_M_stays_at_rounding_where_separate_atan2s_drift(delta, sign):
    """The design: near the lock M barely holds ω ∓ κ, so separate atan2s for ω and κ drift by
    eps / cos φ, and so does the M they rebuild; to_opk's ω ± κ from the entries of size
    1 + |sin φ| keeps the rebuilt M at a few eps (M from a quaternion: absolute errors)."""
    q = multiply(multiply(axis_quaternion(0, rng.uniform(-3, 3, 200)),
                          axis_quaternion(1, sign * (np.pi / 2 - delta))),
                 axis_quaternion(2, rng.uniform(-3, 3, 200))) * [1, -1, -1, -1]
    M = ql.to_matrix(q)
    found = ql.to_opk(M, tol=1e-14)
    assert np.abs(ql.from_opk(*found.T) - M).max() <= 8 * EPS
    separate = np.stack([np.arctan2(-M[:, 2, 1], M[:, 2, 2]), found[:, 1],
                         np.arctan2(-M[:, 1, 0], M[:, 0, 0])], axis=-1)
    assert np.abs(ql.from_opk(*separate.T) - M).max() > 100 * EPS


def test_phi_by_atan2_not_asin():
    """φ = π/2 - 1e-8 from a quaternion's M: asin(m31) is off by ~1e-8 (m31 rounds to 1),
    to_opk by a few eps."""
    phi = np.pi / 2 - 1e-8
    M = ql.to_matrix(axis_quaternion(1, phi) * [1, -1, -1, -1])
    assert abs(np.arcsin(M[2, 0]) - phi) > 1e6 * EPS
    assert abs(ql.to_opk(M, tol=1e-14)[1] - phi) <= 4 * EPS


# --- ranges -----------------------------------------------------------------------------

def test_ranges_phi_closed_omega_kappa_half_open():
    """φ in [-π/2, π/2]; ω and κ in (-π, π]: a half-turn gives +π, never -π."""
    found = ql.to_opk(CUBE, at_lock=-np.pi)
    assert (np.abs(found[:, 1]) <= np.pi / 2).all()
    assert (found[:, [0, 2]] > -np.pi).all() and (found[:, [0, 2]] <= np.pi).all()
    assert_array_equal(ql.to_opk(ql.from_opk(np.pi, 0, np.pi)), [np.pi, 0, np.pi])
    assert_array_equal(ql.to_opk(ql.from_opk(-np.pi, 0, -np.pi)), [np.pi, 0, np.pi])


@given(angles, st.floats(-np.pi / 2, np.pi / 2), angles)
def test_ranges_hold_everywhere(omega, phi, kappa):
    found = ql.to_opk(ql.from_opk(omega, phi, kappa), at_lock=kappa)
    assert -np.pi / 2 <= found[1] <= np.pi / 2
    assert -np.pi < found[0] <= np.pi and -np.pi < found[2] <= np.pi


# --- gimbal lock -------------------------------------------------------------------------

def test_the_locked_cube_rotations_are_named_in_items():
    """Every cube rotation with m31 = ±1, and only those, is in SingularityError.items."""
    with pytest.raises(ql.SingularityError) as info:
        ql.to_opk(CUBE)
    assert info.value.items == LOCKED
    assert isinstance(info.value, ZeroDivisionError)
    assert "(8 of 24)" in str(info.value) and "at_lock" in str(info.value)


@pytest.mark.parametrize("sign, combination", [(1, "ω + κ"), (-1, "ω - κ")])
def test_locked_single_matrix_says_which_combination(sign, combination):
    with raises("gimbal lock in the input", f"only {combination} is", "at_lock",
                error=ql.SingularityError) as info:
        ql.to_opk(ql.from_opk(0.5, sign * np.pi / 2, 0.2))
    assert info.value.items == [()]


def test_locked_items_of_a_2d_stack_are_index_tuples():
    stack = np.stack([np.stack([np.eye(3), CUBE[3]]), np.stack([CUBE[4], np.eye(3)])])
    with pytest.raises(ql.SingularityError) as info:
        ql.to_opk(stack)
    assert info.value.items == [(0, 1), (1, 0)]


@pytest.mark.parametrize("factor, locked", [(0.5, True), (1.5, False)])
def test_locked_where_cos_phi_at_most_tol(factor, locked):
    """The criterion is cos φ <= tol (cos_phi of M), for the default tol and a smaller one."""
    for tol in (ql.TOL, 1e-12):
        M = ql.from_opk(0.3, np.arccos(factor * tol), -0.4)
        if locked:
            with pytest.raises(ql.SingularityError):
                ql.to_opk(M, tol=tol)
        else:
            ql.to_opk(M, tol=tol)


def test_float_half_pi_is_locked_by_default_though_cos_is_6e_17():
    """np.cos(np.pi / 2) = 6e-17, not 0: tol decides, and 6e-17 is below any useful tol."""
    M = ql.from_opk(0.5, np.pi / 2, 0.2)
    assert 0 < opk.cos_phi(M) < 1e-16
    with pytest.raises(ql.SingularityError):
        ql.to_opk(M, tol=1e-15)


@pytest.mark.parametrize("offset, locked", [(1e-2, False), (1e-4, False), (1e-5, True),
                                            (1e-8, True)])
def test_printed_8_digit_matrix_near_the_lock(offset, locked):
    """E-4's ω, κ with φ = 90° - offset (degrees), printed to 8 digits. The four entries that
    carry ω and κ apart are cos φ ≈ 1.7e-2 · offset times a sine or cosine, rounded by 5e-9:
    ω and κ come back within ~2 · 5e-9 / cos φ while cos φ > tol; below it, locked; and below
    5e-9 the printing itself makes those four entries 0, an exactly locked matrix."""
    M = ql.from_opk(E4_ANGLES[0], (90 - offset) * DEG, E4_ANGLES[2]).round(8)
    c = np.cos((90 - offset) * DEG)
    if not locked:
        found = ql.to_opk(M)
        assert abs(found[0] - E4_ANGLES[0]) <= 2 * 5e-9 / c
        assert abs(found[2] - E4_ANGLES[2]) <= 2 * 5e-9 / c
        assert abs(found[0] + found[2] - E4_ANGLES[0] - E4_ANGLES[2]) <= 1e-8
        return
    with pytest.raises(ql.SingularityError):
        ql.to_opk(M)
    if c < 5e-9:
        assert_array_equal(M[[0, 1, 2, 2], [0, 0, 1, 2]], 0)
        assert opk.cos_phi(M) == 0
    found = ql.to_opk(M, at_lock=0)
    assert abs(found[0] - E4_ANGLES[0] - E4_ANGLES[2]) <= 1e-8       # ω + κ, with κ = 0


# --- at_lock ---------------------------------------------------------------------------

@pytest.mark.parametrize("k", [0.0, 0.3, -2.5, np.pi])
def test_at_lock_sets_kappa_and_from_opk_rebuilds_M(k):
    """On the locked cube rotations κ = at_lock and from_opk rebuilds M within 4 eps; the
    others are as without at_lock."""
    found = ql.to_opk(CUBE, at_lock=k)
    assert_array_equal(found[LOCKED, 2], k)
    assert_allclose(ql.from_opk(*found.T), CUBE, rtol=0, atol=4 * EPS)
    free = [n for n in range(24) if n not in LOCKED]
    assert_array_equal(found[free], ql.to_opk(CUBE[free]))


def test_at_lock_is_wrapped_into_the_range():
    found = ql.to_opk(CUBE[3], at_lock=2 * np.pi + 0.5)
    assert_allclose(found[2], 0.5, rtol=0, atol=4 * EPS)


def test_at_lock_broadcasts_against_the_stack():
    """One κ per item; a shape that does not broadcast is an error naming both shapes."""
    k = np.linspace(-1, 1, 24)
    found = ql.to_opk(CUBE, at_lock=k)
    assert_array_equal(found[LOCKED, 2], k[LOCKED])
    with raises("at_lock", "(24,)", "(5,)"):
        ql.to_opk(CUBE, at_lock=np.zeros(5))


@pytest.mark.parametrize("bad", [np.nan, np.inf, "zero", None])
def test_bad_at_lock_is_a_value_error_even_with_nothing_locked(bad):
    if bad is None:
        ql.to_opk(np.eye(3), at_lock=bad)
        return
    with pytest.raises(ValueError, match="at_lock"):
        ql.to_opk(np.eye(3), at_lock=bad)


# --- bad input -------------------------------------------------------------------------

def test_to_opk_validates_like_from_matrix():
    """Wrong shape, NaN in item 2, not orthogonal, a reflection: the same ValueErrors."""
    with raises("(..., 3, 3)", "got shape (3, 4)"):
        ql.to_opk(np.zeros((3, 4)))
    spoilt = np.stack([np.eye(3)] * 4)
    spoilt[2, 1, 1] = np.nan
    with raises("finite entries", "item 2"):
        ql.to_opk(spoilt)
    with raises("tol=1e-06", "|M Mᵀ - I| = 3", "the input"):
        ql.to_opk(2 * np.eye(3))
    with raises("a reflection", "item 1"):
        ql.to_opk([np.eye(3), np.diag([1, 1, -1])])
    with raises("tol"):
        ql.to_opk(np.eye(3), tol=-1)


def test_from_opk_bad_angles():
    with raises("omega (ω), an angle in radians", "finite", "item 1"):
        ql.from_opk([0, np.nan], 0, 0)
    with raises("phi", "real numbers"):
        ql.from_opk(0, "a", 0)
    with raises("broadcast", "omega (2,)", "phi (3,)"):
        ql.from_opk(np.zeros(2), np.zeros(3), 0)
    with raises("kappa"):
        ql.from_opk(0, 0, 1j)


def test_inputs_are_not_modified():
    M = CUBE.astype(float)
    before = M.copy()
    ql.to_opk(M, at_lock=0)
    assert_array_equal(M, before)


# --- cos φ --------------------------------------------------------------------------------

def test_cos_phi_is_cos_phi():
    phi = np.linspace(-np.pi / 2, np.pi / 2, 11)
    assert_allclose(opk.cos_phi(ql.from_opk(0.4, phi, -1.1)), np.cos(phi), rtol=0, atol=2 * EPS)


# --- plot helpers --------------------------------------------------------------------

@pytest.fixture
def figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("step", [0, 1, 2, 3])
def test_plot_opk_step_returns_its_ax_and_changes_no_global_state(figures, step):
    ax = plt.subplots(subplot_kw={"projection": "3d"})[1]
    rc, figs = dict(mpl.rcParams), plt.get_fignums()
    assert pictures.plot_opk_step(ax, 0.5, 0.6, 0.7, step, title="t") is ax
    assert dict(mpl.rcParams) == rc and plt.get_fignums() == figs
    ax.figure.canvas.draw()


def test_plot_opk_step_bad_input(figures):
    with raises("3D axes"):
        pictures.plot_opk_step(plt.subplots()[1], 0, 0, 0)
    ax = plt.subplots(subplot_kw={"projection": "3d"})[1]
    with raises("step 0, 1, 2 or 3"):
        pictures.plot_opk_step(ax, 0, 0, 0, 4)
    with raises("one rotation"):
        pictures.plot_opk_step(ax, [0, 1], 0, 0)


def test_plot_opk_errors_returns_its_ax_and_checks_shapes(figures):
    ax = plt.subplots()[1]
    offsets = np.array([1.0, 0.1, 0.01])
    rc = dict(mpl.rcParams)
    out = plots.plot_opk_errors(ax, offsets, {"ω": [1e-8, 1e-7, np.nan]},
                             locked=[False, False, True])
    assert out is ax and dict(mpl.rcParams) == rc
    ax.figure.canvas.draw()
    with raises("shape (3,)", "'ω'", "(2,)"):
        plots.plot_opk_errors(ax, offsets, {"ω": [1, 2]})
    with raises("locked", "(3,)"):
        plots.plot_opk_errors(ax, offsets, {}, locked=[True])
    with raises("all > 0"):
        plots.plot_opk_errors(ax, [1, 0], {})


# --- exercises 6.1 and 6.2 ------------------------------------------------------------------

def test_exercise_6_1_accepts_the_forms_of_an_index_set():
    mask = np.abs(CUBE[:, 2, 0]) == 1
    for answer in (LOCKED, set(LOCKED), tuple(LOCKED), np.flatnonzero(mask), np.where(mask),
                   np.argwhere(mask), [sp.Integer(n) for n in LOCKED]):
        assert checks.check("6.1", answer).status == "correct", answer


def test_exercise_6_1_wrong_answers_name_no_answer():
    verdict = checks.check("6.1", [0])
    assert verdict.status == "wrong" and verdict.message.startswith("matrix 0 is not locked")
    missing = checks.check("6.1", LOCKED[:3])
    assert missing.status == "wrong" and "some are missing" in missing.message
    for n in LOCKED[3:]:
        assert str(n) not in missing.message
    assert "ones" not in checks.check("6.1", np.abs(CUBE[:, 2, 0]) == 1).message
    assert checks.check("6.1", None).status == "not attempted"
    assert after_due.check_gimbal_locked("3, 4").status == "wrong"


def test_exercise_6_2_correct_for_any_two_kappas():
    omega, _, kappa = np.degrees(ql.to_opk(after_due.LOCKED_MATRIX, at_lock=0))
    difference = omega - kappa
    for k1, k2 in [(0, 30), (-100, 170.5), (12.25, 12.5)]:
        verdict = checks.check("6.2", [(k1 + difference, -90, k1), (k2 + difference, -90, k2)])
        assert verdict.status == "correct", verdict


def test_exercise_6_2_wrong_answers():
    omega, _, kappa = np.degrees(ql.to_opk(after_due.LOCKED_MATRIX, at_lock=0))
    right = (omega - kappa, -90, 0)
    cases = {
        "same κ": ([right, right], "same κ"),
        "κ + 360°": ([right, (right[0] + 360, -90, 360)], "same κ"),
        "radians": ([np.radians(right), (omega - kappa + 10, -90, 10)], "radians"),
        "φ": ([(omega - kappa, 90, 0), right], "m31 = sin φ"),
        "sum": ([right, (omega - kappa - 10, -90, 10)], "another matrix"),
        "NaN": ([right, (np.nan, -90, 0)], "NaN"),
        "shape": ([right], "shape (2, 3)"),
    }
    for name, (answer, part) in cases.items():
        verdict = after_due.check_locked_angles(answer)
        assert verdict.status == "wrong" and part in verdict.message, (name, verdict)
        assert "\n" not in verdict.message
    assert checks.check("6.2", None).status == "not attempted"


def test_exercise_6_2_matrix_is_a_read_only_locked_rotation():
    M = after_due.LOCKED_MATRIX
    with pytest.raises(ValueError):
        M[0, 0] = 1
    assert M[2, 0] == -1
    with pytest.raises(ql.SingularityError):
        ql.to_opk(M)
    assert not any((M == cube).all() for cube in CUBE)     # it gives away no item of 6.1
