"""Bad input raises ValueError saying what was expected, what came, and which item."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import quatlib as ql
from conftest import CUBE, func_id, raises

I = np.eye(3)


def stack_with(item, value, shape, index):
    """Copies of item in a stack of leading shape `shape`, entry `index` set to value."""
    a = np.broadcast_to(item, shape + np.shape(item)).copy()
    a[index] = value
    return a


@pytest.mark.parametrize("f, x, expected", [
    (ql.from_matrix, np.zeros((3, 4)), "(..., 3, 3)"),
    (ql.from_matrix, np.zeros(4), "(..., 3, 3)"),
    (ql.from_matrix, np.zeros((5, 2, 2)), "(..., 3, 3)"),
    (ql.relation_matrix, np.zeros((4, 3)), "(..., 3, 3)"),
    (ql.to_matrix, np.zeros(3), "(..., 4)"),
    (ql.to_matrix, np.ones((2, 5)), "(..., 4)"),
    (ql.to_axis_angle, np.zeros((2, 3)), "(..., 4)"),
    (ql.choose_pivot, np.ones(3), "(..., 4)"),
    (ql.from_axis_angle, np.ones(4), "(..., 3)"),
], ids=func_id)
def test_wrong_shape_says_expected_and_got(f, x, expected):
    """A wrong shape is rejected naming the expected shape and the one that came."""
    with raises(f"shape {expected}", f"got shape {x.shape}"):
        f(*(x, 1.0) if f is ql.from_axis_angle else (x,))


def test_axes_and_angles_that_do_not_broadcast():
    """Two axes and three angles is an error naming both shapes."""
    with raises("axis shape (2, 3)", "angle shape (3,)"):
        ql.from_axis_angle(np.ones((2, 3)), np.ones(3))


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("f, item", [
    (ql.from_matrix, I), (ql.to_matrix, [1.0, 0, 0, 0]), (ql.to_axis_angle, [1.0, 0, 0, 0])],
    ids=func_id)
def test_non_finite_entry_names_the_item(f, item, value):
    """nan or inf is reported with the item it is in: the input, item 2, item (1, 0)."""
    spoilt = (1,) * np.ndim(item)
    with raises("finite entries", "the input"):
        f(stack_with(item, value, (), spoilt))
    with raises("finite entries", "item 2"):
        f(stack_with(item, value, (5,), (2, *spoilt)))
    with raises("finite entries", "item (1, 0)"):
        f(stack_with(item, value, (2, 3), (1, 0, *spoilt)))


def test_non_finite_angle_names_the_item():
    """A nan angle in a stack of three is item 1."""
    with raises("an angle in radians with finite entries", "item 1"):
        ql.from_axis_angle([0, 0, 1], [0, np.nan, 1])


@pytest.mark.parametrize("M, amount", [
    (2 * I, "3"),
    ([[1, 0.1, 0], [0, 1, 0], [0, 0, 1]], "0.1"),
    (np.zeros((3, 3)), "1"),
], ids=["2I", "shear", "zero"])
def test_not_orthogonal_is_rejected_showing_the_amount(M, amount):
    """M with M Mᵀ ≠ I beyond the default tol is rejected, showing |M Mᵀ - I|."""
    with raises("tol=1e-06", f"|M Mᵀ - I| = {amount}", "the input"):
        ql.from_matrix(M)


def test_not_orthogonal_in_a_stack_names_the_item():
    """In [I, I, 2I, I] it is item 2 that is not a rotation."""
    with raises("|M Mᵀ - I| = 3", "item 2"):
        ql.pivot_terms([I, I, 2 * I, I])


def test_reflection_is_rejected():
    """diag(1, 1, -1) is orthogonal but a mirror: det -1."""
    with raises("det M = -1", "reflection", "the input"):
        ql.from_matrix(np.diag([1, 1, -1]))


def test_the_24_reflections_among_signed_permutations_are_rejected():
    """The det -1 half of the 48 signed permutations: all 24 named as reflections."""
    P = ql.signed_permutations()
    reflections = P[~(P[:, None] == CUBE[None]).all(axis=(-2, -1)).any(axis=1)]
    assert len(reflections) == 24
    with raises("reflection", "items 0, 1, 2, 3, 4, 5, ... (24 of 24)"):
        ql.from_matrix(reflections)


@pytest.mark.parametrize("f", [ql.to_matrix, ql.to_axis_angle], ids=func_id)
@pytest.mark.parametrize("q, norm", [([1, 1, 0, 0], "1.41421"), ([0, 0, 0, 0], "0"),
                                     ([1 + 1e-5, 0, 0, 0], "1.00001")])
def test_non_unit_quaternion_is_rejected_showing_its_norm(f, q, norm):
    """A quaternion with | |q| - 1 | > tol is rejected, showing |q|."""
    with raises("unit quaternion", f"|q| = {norm}", "the input"):
        f(q)


def test_non_unit_quaternion_in_a_stack_names_the_item():
    """In a stack it is the offending item, and its norm, that is shown."""
    with raises("|q| = 2", "item 1", "[2. 0. 0. 0.]"):
        ql.to_matrix([[1, 0, 0, 0], [2, 0, 0, 0]])


def test_nearly_unit_quaternion_is_accepted_and_normalized():
    """|q| = 1 + 1e-7 is within the default tol, and R(q) is normalized to I."""
    assert_array_equal(ql.to_matrix([1 + 1e-7, 0, 0, 0]), I)


def test_zero_axis_is_rejected():
    """from_axis_angle needs a nonzero axis; the message says which item."""
    with raises("nonzero axis", "(0, 0, 0)", "the input"):
        ql.from_axis_angle([0, 0, 0], 1.0)
    with raises("nonzero axis", "(0, 0, 0)", "item 1"):
        ql.from_axis_angle([[0, 0, 1], [0, 0, 0]], 1.0)


@pytest.mark.parametrize("x, what", [
    ("abc", "'abc'"),
    ([["1", "0", "0"], ["0", "1", "0"], ["0", "0", "1"]], "dtype <U1"),
    (np.eye(3, dtype=bool), "dtype bool"),
    (np.eye(3, dtype=complex), "dtype complex128"),
    ([[1, 0, 0], [0, 1], [0, 0, 1]], "not a rectangular array of numbers"),
    (None, "None"),
    ([[1, 0, 0], [0, None, 0], [0, 0, 1]], "None"),
], ids=["str", "strings", "bool", "complex", "ragged", "None", "None-entry"])
def test_non_numeric_input_is_rejected_saying_what_came(x, what):
    """Strings, bools, complex numbers, ragged lists and None are not matrices of real numbers."""
    with raises("3×3 rotation matrix", what):
        ql.from_matrix(x)


@pytest.mark.parametrize("pivot", [5, -1, True, 1.5, "0", np.float64(2)])
def test_bad_pivot_is_rejected(pivot):
    """pivot must be None or an int 0..3; bools, floats and strings are not pivots."""
    with raises("expected pivot=None or 0, 1, 2, 3", f"got {pivot!r}"):
        ql.from_matrix(I, pivot=pivot)


def test_numpy_integer_pivot_is_accepted():
    """np.int64(0) is as good a pivot as 0."""
    assert_array_equal(ql.from_matrix(I, pivot=np.int64(0)), [1, 0, 0, 0])


@pytest.mark.parametrize("f, x", [(ql.from_matrix, I), (ql.relation_matrix, I),
                                  (ql.to_matrix, [1, 0, 0, 0]), (ql.to_axis_angle, [1, 0, 0, 0])],
                         ids=func_id)
@pytest.mark.parametrize("tol", [-1, -1e-9, np.nan, np.inf, "1e-6", None, [1e-6]])
def test_bad_tol_is_rejected(f, x, tol):
    """tol must be a finite number >= 0."""
    with raises("expected tol to be a number >= 0", f"got {tol!r}"):
        f(x, tol=tol)


def test_bool_tol_is_rejected_like_a_bool_pivot():
    """tol=True is a mistake, not tol=1: a bool is refused, as it is for pivot."""
    with raises("expected tol to be a number >= 0", "got True"):
        ql.from_matrix(I, tol=True)
