"""Algorithm E.2.3 and its inverse: the seed's examples, batches, and round trips."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, EXAMPLE_1, func_id

# --- the seed's worked examples -------------------------------------------------------

s2, s3, s6 = np.sqrt([2, 3, 6])
E4_EXACT = np.array([[s3 / 2, s2 / 4, s2 / 4], [-0.5, s6 / 4, s6 / 4], [0, -s2 / 2, s2 / 2]])
E4_PRINTED = np.array([[0.8660254, 0.35355339, 0.35355339],
                       [-0.5, 0.61237244, 0.61237244],
                       [0.0, -0.70710678, 0.70710678]])
E4_Q = ["0.892399", "-0.369644", "0.0990458", "-0.239118"]
E4_AXIS = ["-0.81916073", "0.21949345", "-0.52990408"]


def test_example_1_four_way_tie_picks_q_s():
    """Example ①: all four E-42 terms are 1, the tie goes to q_s, q = (0.5, -0.5, -0.5, -0.5)."""
    terms = ql.pivot_terms(EXAMPLE_1)
    assert_array_equal(terms, [1, 1, 1, 1])
    assert ql.choose_pivot(terms) == 0
    assert_array_equal(ql.from_matrix(EXAMPLE_1), [0.5, -0.5, -0.5, -0.5])


def test_example_e4_printed_matrix_is_accepted_by_default_tol_only():
    """The 8-digit matrix of E-4 is off by ~1e-8: accepted by TOL, rejected by tol=1e-10."""
    ql.from_matrix(E4_PRINTED)
    with pytest.raises(ValueError, match="tol=1e-10"):
        ql.from_matrix(E4_PRINTED, tol=1e-10)


@pytest.mark.parametrize("M", [E4_PRINTED, E4_EXACT], ids=["printed", "exact"])
def test_example_e4_quaternion_as_printed(M):
    """E-4's q and sin(θ/2) to the 6 digits the textbook prints."""
    q = ql.from_matrix(M)
    assert [f"{x:.6g}" for x in q] == E4_Q
    _, angle = ql.to_axis_angle(q)
    assert f"{np.sin(angle / 2):.6g}" == "0.451247"


def test_example_e4_axis_from_printed_matrix():
    """The axis from the 8-digit matrix agrees with the printed one to its precision."""
    axis, _ = ql.to_axis_angle(ql.from_matrix(E4_PRINTED))
    assert_allclose(axis, np.array(E4_AXIS, dtype=float), rtol=0, atol=1.5e-8)


def test_example_e4_axis_from_exact_matrix_to_8_digits():
    """With the exact entries (√3/2, √2/4, √6/4, √2/2) the axis prints as in the textbook."""
    axis, _ = ql.to_axis_angle(ql.from_matrix(E4_EXACT))
    assert [f"{x:.8g}" for x in axis] == E4_AXIS


# --- K = 4 q qᵀ --------------------------------------------------------------------------

def test_relation_matrix_is_symmetric_with_trace_4():
    """K is exactly symmetric; its diagonal, the E-42 terms, sums to 4 (exactly for the cube)."""
    K = ql.relation_matrix(CUBE)
    assert_array_equal(K, np.swapaxes(K, -1, -2))
    assert_array_equal(ql.pivot_terms(CUBE).sum(axis=-1), 4)
    assert_allclose(ql.pivot_terms(E4_EXACT).sum(), 4, rtol=0, atol=4 * EPS)


# --- batches ---------------------------------------------------------------------------

rng = np.random.default_rng(2013)
QUATERNIONS = rng.normal(size=(2, 3, 4))
QUATERNIONS /= np.linalg.norm(QUATERNIONS, axis=-1, keepdims=True)
MATRICES = ql.to_matrix(QUATERNIONS)
AXES, ANGLES = rng.normal(size=(2, 3, 3)), rng.uniform(0, 2 * np.pi, size=(2, 3))

BATCHED = {
    "from_matrix": (ql.from_matrix, [MATRICES]),
    "to_matrix": (ql.to_matrix, [QUATERNIONS]),
    "pivot_terms": (ql.pivot_terms, [MATRICES]),
    "relation_matrix": (ql.relation_matrix, [MATRICES]),
    "from_axis_angle": (ql.from_axis_angle, [AXES, ANGLES]),
    "to_axis_angle": (ql.to_axis_angle, [QUATERNIONS]),
}


def as_tuple(result):
    return result if isinstance(result, tuple) else (result,)


@pytest.mark.parametrize("name", BATCHED)
def test_stack_equals_item_by_item(name):
    """A (2, 3) stack gives exactly the results of its items, and keeps the leading shape."""
    f, args = BATCHED[name]
    stacked = as_tuple(f(*args))
    for out in stacked:
        assert out.shape[:2] == (2, 3)
    for index in np.ndindex(2, 3):
        for out, single in zip(stacked, as_tuple(f(*(a[index] for a in args)))):
            assert_array_equal(out[index], single, strict=True)


@pytest.mark.parametrize("f, item, shape", [
    (ql.from_matrix, np.eye(3), (4,)),
    (ql.pivot_terms, np.eye(3), (4,)),
    (ql.relation_matrix, np.eye(3), (4, 4)),
    (ql.to_matrix, [1, 0, 0, 0], (3, 3)),
    (ql.choose_pivot, [1, 1, 1, 1], ()),
], ids=func_id)
def test_single_item_gives_single_result(f, item, shape):
    """One item in, one result out: no stack axis is added."""
    assert np.shape(f(item)) == shape


def test_from_axis_angle_broadcasts_axes_against_angles():
    """One axis and 5 angles give 5 quaternions; 5 axes and one angle too."""
    angles = np.linspace(0, np.pi, 5)
    assert_array_equal(ql.from_axis_angle([0, 0, 1], angles),
                       ql.from_axis_angle(np.tile([0, 0, 1], (5, 1)), angles))
    assert ql.from_axis_angle(AXES[0], 1.0).shape == (3, 4)


@pytest.mark.parametrize("f, ints", [
    (ql.from_matrix, CUBE),
    (ql.relation_matrix, CUBE),
    (ql.to_matrix, [[1, 0, 0, 0], [0, 0, 0, -1]]),
    (ql.from_axis_angle, [[0, 0, 2], [1, 1, 1]]),
], ids=func_id)
def test_integer_input_is_accepted(f, ints):
    """Integers give the same result as the same numbers as floats."""
    args = (ints, 1) if f is ql.from_axis_angle else (ints,)
    floats = (np.asarray(ints, dtype=float),) + args[1:]
    assert_array_equal(f(*args), f(*floats))


@pytest.mark.parametrize("f, empty, shape", [
    (ql.from_matrix, np.zeros((0, 3, 3)), (0, 4)),
    (ql.pivot_terms, np.zeros((0, 3, 3)), (0, 4)),
    (ql.relation_matrix, np.zeros((0, 3, 3)), (0, 4, 4)),
    (ql.to_matrix, np.zeros((0, 4)), (0, 3, 3)),
], ids=func_id)
def test_empty_stack_gives_empty_result(f, empty, shape):
    """A stack of no items gives no results, of the right shape."""
    assert f(empty).shape == shape


def test_empty_stack_axis_angle():
    """to_axis_angle and from_axis_angle of no items give no items."""
    axis, angle = ql.to_axis_angle(np.zeros((0, 4)))
    assert axis.shape == (0, 3) and angle.shape == (0,)
    assert ql.from_axis_angle(np.zeros((0, 3)), np.zeros(0)).shape == (0, 4)


@pytest.mark.parametrize("scale", [1e-170, 1e-10, 1, 1e10, 1e200])
def test_from_axis_angle_ignores_axis_length(scale):
    """Any nonzero axis length gives the same unit quaternion, even near under/overflow."""
    axis = np.array([3.0, 0, -4])
    assert_allclose(ql.from_axis_angle(scale * axis, 1.0), ql.from_axis_angle(axis / 5, 1.0),
                    rtol=0, atol=2 * EPS)


@pytest.mark.parametrize("angle", [1e-155, 1e-160])
def test_to_axis_angle_of_tiny_angle_keeps_the_axis(angle):
    """q = (1, sin(θ/2) n) with a tiny θ > 0 still has axis n, a unit vector."""
    n = np.array([0.6, 0, -0.8])
    axis, _ = ql.to_axis_angle(ql.from_axis_angle(n, angle))
    assert_allclose(axis, n, rtol=0, atol=2 * EPS)


def test_to_axis_angle_without_rotation_gives_x_axis():
    """q = ±(1, 0, 0, 0) has no axis; it is returned as +x, with angle 0 or 2π."""
    axis, angle = ql.to_axis_angle([[1, 0, 0, 0], [-1, 0, 0, 0]])
    assert_array_equal(axis, [[1, 0, 0], [1, 0, 0]])
    assert_array_equal(angle, [0, 2 * np.pi])


# --- round trips, property-based ----------------------------------------------------------

def flush(x):
    """x, or 0 if |x| < 1e-100: tinier squares underflow (see the tiny-angle tests above)."""
    return x if abs(x) > 1e-100 else 0.0


def unit_vectors(n):
    """Random unit n-vectors: a normalized n-vector of entries in [-1, 1], tiny norms rejected."""
    vectors = arrays(np.float64, n, elements=st.floats(-1, 1).map(flush))
    return vectors.filter(lambda v: np.linalg.norm(v) > 1e-3).map(
        lambda v: v / np.linalg.norm(v))


def near(centre, delta=1e-9):
    """Angles within delta of centre."""
    return st.floats(-delta, delta).map(lambda d: centre + flush(d))


# Within 1e-9 of 0, π and 2π the E-42 terms tie or vanish: where a pivot choice matters.
edge_angles = st.one_of(near(0.0), near(np.pi), near(2 * np.pi))
quaternions = st.one_of(unit_vectors(4),
                        st.builds(ql.from_axis_angle, unit_vectors(3), edge_angles))
angles = st.one_of(st.floats(0, 2 * np.pi).map(flush),
                   edge_angles.map(lambda a: np.clip(a, 0, 2 * np.pi)))


@settings(max_examples=300)
@given(quaternions)
def test_from_matrix_inverts_to_matrix(q):
    """from_matrix(to_matrix(q)) is ±q within 2 eps: exactly the one with positive pivot."""
    M = ql.to_matrix(q)
    pivot = ql.choose_pivot(ql.pivot_terms(M))
    assert_allclose(ql.from_matrix(M), np.sign(q[pivot]) * q, rtol=0, atol=2 * EPS)


@settings(max_examples=200)
@given(quaternions)
def test_to_matrix_is_a_rotation_and_even_in_q(q):
    """R(q) is orthogonal with det +1 within 4 eps, and R(-q) == R(q) exactly."""
    M = ql.to_matrix(q)
    assert_allclose(M @ M.T, np.eye(3), rtol=0, atol=4 * EPS)
    assert_allclose(np.linalg.det(M), 1, rtol=0, atol=4 * EPS)
    assert_array_equal(ql.to_matrix(-q), M)


@settings(max_examples=300)
@given(quaternions)
def test_axis_angle_round_trip_gives_q_back(q):
    """from_axis_angle(*to_axis_angle(q)) == q within 4 eps; the angle lies in [0, 2π]."""
    axis, angle = ql.to_axis_angle(q)
    assert 0 <= angle <= 2 * np.pi
    assert_allclose(np.linalg.norm(axis), 1, rtol=0, atol=2 * EPS)
    assert_allclose(ql.from_axis_angle(axis, angle), q, rtol=0, atol=4 * EPS)


@settings(max_examples=300)
@given(unit_vectors(3), angles)
def test_to_axis_angle_inverts_from_axis_angle(axis, angle):
    """An angle in [0, 2π] comes back within 8 eps (2 ulp of 2π), and so does its axis."""
    axis_back, angle_back = ql.to_axis_angle(ql.from_axis_angle(axis, angle))
    assert_allclose(angle_back, angle, rtol=0, atol=8 * EPS)
    if angle > 0:
        assert_allclose(axis_back, axis, rtol=0, atol=2 * EPS)
