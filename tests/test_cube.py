"""The 24 cube rotations of HW1: found by inspection, M Mᵀ = I, E.2.3, and which pivots fail."""

import collections
import re

import numpy as np
import sympy as sp
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, IDS, KINDS, NAMES, assert_equal_up_to_sign, axis_angle_from_name

HALF_TURNS = [n for n, kind in enumerate(KINDS) if kind in ("face half-turn", "edge half-turn")]


def integer_det(M):
    """det M by cofactors along the first row: exact for integer matrices."""
    (a, b, c), (d, e, f), (g, h, i) = np.moveaxis(M, (-2, -1), (0, 1))
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def axis_labels(M):
    """The images of X, Y, Z of a signed permutation matrix, as labels like '-y'."""
    return ["+-"[int(M[:, j].sum() < 0)] + "xyz"[np.flatnonzero(M[:, j])[0]] for j in range(3)]


# --- the 24, one by one -------------------------------------------------------------

@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_is_an_integer_rotation(M):
    """Each cube matrix is integer, with M Mᵀ = I and det M = +1 in exact integer arithmetic."""
    assert M.dtype.kind == "i"
    assert_array_equal(M @ M.T, np.eye(3, dtype=int))
    assert integer_det(M) == 1


@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_from_matrix_is_unit_with_positive_pivot_root(M):
    """q is unit, and its pivot (largest E-42 term, first on ties) is +sqrt(term)/2."""
    q, terms = ql.from_matrix(M), ql.pivot_terms(M)
    p = np.flatnonzero(terms == terms.max())[0]
    assert_allclose(np.linalg.norm(q), 1, rtol=0, atol=2 * EPS)
    assert q[p] > 0
    assert q[p] == np.sqrt(terms[p]) / 2


@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_round_trip_gives_the_matrix_back(M):
    """to_matrix(from_matrix(M)) == M within 4 eps."""
    assert_allclose(ql.to_matrix(ql.from_matrix(M)), M, rtol=0, atol=4 * EPS)


@pytest.mark.parametrize("M", CUBE, ids=IDS)
def test_matches_eigenvector_of_relation_matrix(M):
    """q = ± the unit eigenvector of K = 4 q qᵀ for its largest eigenvalue, 4."""
    values, vectors = np.linalg.eigh(ql.relation_matrix(M))
    assert_allclose(values, [0, 0, 0, 4], rtol=0, atol=8 * EPS)
    assert_equal_up_to_sign(ql.from_matrix(M), vectors[:, -1], atol=4 * EPS)


@pytest.mark.parametrize("M, name", list(zip(CUBE, NAMES)), ids=IDS)
def test_the_name_is_the_rotation(M, name):
    """The axis and angle the name states give M exactly, by Rodrigues' formula in sympy
    (R = cos θ I + sin θ [n]× + (1 - cos θ) n nᵀ), with no quatlib function in between."""
    axis, angle = axis_angle_from_name(name)
    n = sp.Matrix(axis.tolist()) / sp.sqrt(int(axis @ axis))
    theta = sp.pi * sp.Rational(round(np.degrees(angle)), 180)
    cross = sp.Matrix([[0, -n[2], n[1]], [n[2], 0, -n[0]], [-n[1], n[0], 0]])
    R = sp.cos(theta) * sp.eye(3) + sp.sin(theta) * cross + (1 - sp.cos(theta)) * n * n.T
    assert sp.simplify(R - sp.Matrix(M.tolist())) == sp.zeros(3, 3)


@pytest.mark.parametrize("M, name", list(zip(CUBE, NAMES)), ids=IDS)
def test_matches_axis_and_angle_of_its_name(M, name):
    """q = ± from_axis_angle(axis, angle) with the axis and angle the name states."""
    assert_equal_up_to_sign(ql.from_matrix(M), ql.from_axis_angle(*axis_angle_from_name(name)),
                            atol=2 * EPS)


# --- the 24 as a set ------------------------------------------------------------------

def test_kinds_are_counted_and_ordered():
    """1 identity, 6 quarter-, 3 face half-, 8 third- and 6 edge half-turns, in that order."""
    assert collections.Counter(KINDS) == dict(zip(ql.KINDS, (1, 6, 3, 8, 6)))
    assert list(KINDS) == sorted(KINDS, key=ql.KINDS.index)
    assert len(NAMES) == len(KINDS) == len(CUBE) == 24


def test_names_are_unique_and_matrices_distinct():
    """24 different names for 24 different matrices."""
    assert len(set(NAMES)) == 24
    assert len(np.unique(CUBE.reshape(24, 9), axis=0)) == 24


def test_cube_is_the_det_plus_one_half_of_signed_permutations():
    """The 48 signed permutations split 24/24 by det ±1; the +1 half is exactly the cube."""
    P = ql.signed_permutations()
    assert P.shape == (48, 3, 3) and P.dtype.kind == "i"
    det = integer_det(P)
    assert sorted(collections.Counter(det).items()) == [(-1, 24), (1, 24)]
    as_set = lambda stack: {tuple(m.ravel()) for m in stack}  # noqa: E731
    assert as_set(P[det == 1]) == as_set(CUBE)


def test_example_1_is_a_third_turn():
    """Example ① of the homework is the cube's third-turn -120° about +x+y+z."""
    n = NAMES.index("third-turn -120° about +x+y+z")
    assert_array_equal(CUBE[n], [[0, 1, 0], [0, 0, 1], [1, 0, 0]])


# --- from_axis_images: the matrices by inspection -------------------------------------------

def test_from_axis_images_documented_example():
    """X -> +Y, Y -> -X, Z -> +Z is the quarter-turn +90° about +z."""
    M = ql.from_axis_images(["+y", "-x", "+z"])
    assert_array_equal(M, [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    assert_array_equal(M, CUBE[NAMES.index("quarter-turn +90° about +z")])


def test_from_axis_images_rebuilds_the_cube_as_a_stack():
    """The images of X, Y, Z read off each cube matrix give it back, for the whole stack."""
    M = ql.from_axis_images([axis_labels(m) for m in CUBE])
    assert M.dtype.kind == "i"
    assert_array_equal(M, CUBE)


def test_from_axis_images_sign_optional_case_and_spaces_ignored():
    """'x', ' + Y ', '-Z' are labels too."""
    assert_array_equal(ql.from_axis_images(["x", " + Y ", "-Z"]), np.diag([1, 1, -1]))


@pytest.mark.parametrize("label", ["w", "-w", "+", "xy", "", None, 1])
def test_from_axis_images_rejects_bad_label_naming_it(label):
    """A label that is not a signed axis is named in the message, with the axis it images."""
    with pytest.raises(ValueError, match=re.escape(f"got {label!r} (image of Y)")):
        ql.from_axis_images(["+x", label, "+z"])


def test_from_axis_images_rejects_wrong_shape():
    """Two labels are not the images of X, Y, Z."""
    with pytest.raises(ValueError, match=r"got shape \(2,\)"):
        ql.from_axis_images(["+x", "+y"])


def test_from_axis_images_names_stack_item_like_the_rest_of_quatlib():
    """A bad label in a 1-D stack is 'item 1', as in every other quatlib message."""
    with pytest.raises(ValueError, match=r"got 'q' \(item 1, image of Z\)"):
        ql.from_axis_images([["+y", "-x", "z"], ["+y", "-x", "q"]])


# --- HW1 step 4: forcing a pivot ------------------------------------------------------

def test_always_q_s_fails_on_exactly_the_nine_half_turns():
    """pivot=0 raises SingularityError, a ZeroDivisionError, for the 9 half-turns (4q_s² = 0)."""
    assert len(HALF_TURNS) == 9
    with pytest.raises(ZeroDivisionError, match="4q_s² = 0") as error:
        ql.from_matrix(CUBE, pivot=0)
    assert isinstance(error.value, ql.SingularityError)
    assert error.value.items == HALF_TURNS


@pytest.mark.parametrize("k", range(4), ids=ql.COMPONENTS)
def test_forced_pivot_fails_exactly_where_its_term_is_zero(k):
    """pivot=k fails on the items with 4q_k² = 0 and gives the same rotation on the others."""
    terms = ql.pivot_terms(CUBE)[:, k]
    zero = np.flatnonzero(terms == 0)
    with pytest.raises(ql.SingularityError, match=f"4{ql.COMPONENTS[k]}² = 0") as error:
        ql.from_matrix(CUBE, pivot=k)
    assert error.value.items == zero.tolist()

    ok = terms > 0
    q = ql.from_matrix(CUBE[ok], pivot=k)
    assert np.all(q[:, k] > 0)
    assert_equal_up_to_sign(q, ql.from_matrix(CUBE[ok]), atol=2 * EPS)
    assert_allclose(ql.to_matrix(q), CUBE[ok], rtol=0, atol=4 * EPS)


def test_forced_pivot_on_a_single_matrix_reports_item_empty_tuple():
    """For one matrix, not a stack, SingularityError.items is [()]."""
    with pytest.raises(ql.SingularityError, match="the input") as error:
        ql.from_matrix(CUBE[HALF_TURNS[0]], pivot=0)
    assert error.value.items == [()]


def test_forced_pivot_in_a_2d_stack_reports_index_tuples():
    """In a (12, 2) stack the failing items are (row, column) pairs."""
    with pytest.raises(ql.SingularityError) as error:
        ql.from_matrix(CUBE.reshape(12, 2, 3, 3), pivot=0)
    assert error.value.items == [divmod(n, 2) for n in HALF_TURNS]
