"""from_matrix in blocks: bit for bit algorithm E.2.3 as the one E-42/E-43 definition writes it."""

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import quatlib as ql
from conftest import CUBE, raises

N = 2 * ql.extraction.BLOCK + 17                    # three blocks, the last one short


def e23_reference(M, pivot=None):
    """Algorithm E.2.3 read straight off K = relation_matrix(M): row p of K over 4 q_p."""
    K = ql.relation_matrix(M)
    terms = np.diagonal(K, axis1=-2, axis2=-1)
    p = np.argmax(terms, axis=-1) if pivot is None else np.full(terms.shape[:-1], pivot)
    root = np.sqrt(np.take_along_axis(terms, p[..., None], axis=-1)) / 2
    q = np.take_along_axis(K, p[..., None, None], axis=-2)[..., 0, :] / (4 * root)
    np.put_along_axis(q, p[..., None], root, axis=-1)
    return q


@pytest.fixture(scope="module")
def stacks():
    rng = np.random.default_rng(3)
    q = rng.standard_normal((N, 4))
    # Bit-for-bit against the reference needs float rotations near half-turns, not exact ones
    # (tests/test_audit.py measures the accuracy against 40-digit references).
    near = ql.from_axis_angle(rng.standard_normal((N, 3)), np.pi - rng.uniform(0, 1e-6, N))
    return {"random": ql.to_matrix(q / np.linalg.norm(q, axis=-1, keepdims=True)),
            "near half-turns": ql.to_matrix(near),
            "the 24": CUBE.astype(float)}


@pytest.mark.parametrize("name", ["random", "near half-turns", "the 24"])
def test_blocks_equal_the_reference_bit_for_bit(stacks, name):
    M = stacks[name]
    assert_array_equal(ql.from_matrix(M), e23_reference(M))
    assert_array_equal(ql.from_matrix(M, check=False), e23_reference(M))


@pytest.mark.parametrize("pivot", [0, 1, 2, 3])
def test_forced_pivot_equals_the_reference_bit_for_bit(stacks, pivot):
    M = stacks["random"]
    assert_array_equal(ql.from_matrix(M, pivot=pivot), e23_reference(M, pivot))


def test_leading_shape_and_layout_do_not_matter(stacks):
    M = stacks["random"][:6000]
    expected = e23_reference(M).reshape(20, 300, 4)
    assert_array_equal(ql.from_matrix(M.reshape(20, 300, 3, 3)), expected)
    fortran = np.asfortranarray(M.reshape(20, 300, 3, 3))
    assert_array_equal(ql.from_matrix(fortran), expected)
    transposed = np.swapaxes(np.swapaxes(M, -1, -2).copy(), -1, -2)   # a strided view
    assert_array_equal(ql.from_matrix(transposed), expected.reshape(-1, 4))


def test_float32_input_is_worked_in_float64():
    M = CUBE.astype(np.float32)
    assert ql.from_matrix(M).dtype == np.float64
    assert_array_equal(ql.from_matrix(M), ql.from_matrix(CUBE))


def test_bad_item_in_a_later_block_is_named_by_its_index_in_the_stack(stacks):
    M = stacks["random"].copy()
    M[ql.extraction.BLOCK + 5] *= 1.01
    with raises(f"item {ql.extraction.BLOCK + 5}", "|M Mᵀ - I| = 0.0201"):
        ql.from_matrix(M)
    M[N - 1] *= 2
    with raises(f"items {ql.extraction.BLOCK + 5}, {N - 1} (2 of {N})"):
        ql.from_matrix(M)


def test_reflection_and_nan_in_a_later_block_are_named(stacks):
    M = stacks["random"].copy()
    M[N - 2] = np.diag([1, 1, -1])
    with raises("det M = -1", "reflection", f"item {N - 2}"):
        ql.from_matrix(M)
    M[N - 2, 1, 1] = np.nan
    with raises("NaN or infinity", f"item {N - 2}"):
        ql.from_matrix(M)


def test_forced_pivot_failure_in_a_later_block_lists_every_failing_item(stacks):
    M = stacks["random"].copy()
    M[[7, ql.extraction.BLOCK + 1]] = np.diag([1, -1, -1])                  # half-turns
    with pytest.raises(ql.SingularityError, match="pivot=0 forces q_s") as info:
        ql.from_matrix(M, pivot=0)
    assert info.value.items == [7, ql.extraction.BLOCK + 1]


def test_zero_matrix_is_rejected_even_with_a_huge_tol():
    """tol=10 lets M Mᵀ - I = -I pass; det M = 0 still does not (no silent q = (0.5, 0, 0, 0))."""
    with raises("det M = 0", "the input"):
        ql.from_matrix(np.zeros((3, 3)), tol=10)


def test_check_false_skips_the_checks_only():
    """check=False does not look at orthogonality (garbage in, garbage out), but still at shape."""
    assert ql.from_matrix(2 * np.eye(3), check=False).shape == (4,)
    with raises("expected a 3×3 rotation matrix", "shape (3, 4)"):
        ql.from_matrix(np.zeros((3, 4)), check=False)
