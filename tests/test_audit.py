"""course.audit: every adapter in quatlib's convention, where each library fails on the 24 (as
notebook 07 explains), the 40-digit references and the errors against them (notebooks 04 and 07,
the benchmark's figures), and exercise 7.1's self-check. (What would give 7.1's answer away is
in its declaration's giveaways, with every other exercise's.)"""

import re
import subprocess
import sys
from pathlib import Path

import mpmath
import nbformat
import numpy as np
import pytest
from numpy.testing import assert_array_equal

import quatlib as ql
from conftest import CUBE, EPS, IDS
from course import audit as peers
from course import checks, exercises
from course.checks import after_due

ROOT = Path(__file__).resolve().parent.parent
CONVERSIONS = peers.conversions()
NAMES = list(CONVERSIONS)

HALF_TURNS = [7, 8, 9, 18, 19, 20, 21, 22, 23]
MIXED_EDGES = [19, 21, 23]
"""The half-turns about +x-y, +x-z, +y-z: the two nonzero components of q have opposite signs."""

EXPECTED = {name: [] for name in NAMES} | {
    "quatlib from_matrix pivot=0": HALF_TURNS,           # 4q_s² = 0: SingularityError
    "sympy Quaternion.from_rotation_matrix": HALF_TURNS,  # sign(0) = 0: the zero quaternion
    "ahrs DCM.to_quaternion chiaverini": HALF_TURNS,      # np.sign(0) = 0, then q_w := 1
    "ahrs DCM.to_quaternion hughes": MIXED_EDGES,         # η = 0: unsigned roots of the diagonal
    "ahrs DCM.to_quaternion sarabandi": MIXED_EDGES,      # signs assigned only if q_w > 0
}
"""Where each conversion fails on the 24, as notebook 07 explains (ahrs 0.4.0, sympy 1.14)."""

HOW = {
    "quatlib from_matrix pivot=0": "raises SingularityError",
    "sympy Quaternion.from_rotation_matrix": "zero quaternion",
    "ahrs DCM.to_quaternion chiaverini": "wrong rotation",
    "ahrs DCM.to_quaternion hughes": "wrong rotation",
    "ahrs DCM.to_quaternion sarabandi": "wrong rotation",
}

PEER_MODULES = ["scipy", "transforms3d", "pytransform3d", "quaternion", "pyquaternion",
                "spatialmath", "ahrs"]
"""The peers' import names; sympy is not among them: quatlib itself uses it (quatlib.symbolic)."""


@pytest.fixture(scope="module")
def random_rotations():
    """Rotations by 0.3 to 2.8 rad about random axes: far from the identity and the half-turn,
    where every method is well conditioned."""
    rng = np.random.default_rng(11)
    return ql.to_matrix(ql.from_axis_angle(rng.standard_normal((60, 3)), rng.uniform(0.3, 2.8, 60)))


@pytest.fixture(scope="module")
def cube_outcomes():
    return peers.outcomes(CUBE)


# --- conventions ---------------------------------------------------------------------------

@pytest.mark.parametrize("name", NAMES)
def test_convention_confirmed_on_random_rotations(name, random_rotations):
    """R(q) = M to rounding: a wrong order, sense or product would miss by about 1. (sympy and
    chiaverini lose digits through the roots of small E-42 terms: a few hundred eps.)"""
    assert peers.round_trip(CONVERSIONS[name], random_rotations) * EPS < 1e-12


@pytest.mark.parametrize("name", NAMES)
def test_every_adapter_returns_four_real_numbers_scalar_first(name):
    """The identity is (±1, 0, 0, 0) in every library, once the adapter has reordered.
    (ahrs's itzhack version 3 returns complex numbers with zero imaginary parts on some numpy
    versions: np.linalg.eig's eigenvectors; that counts as real.)"""
    q = np.asarray(CONVERSIONS[name](np.eye(3)))
    assert q.shape == (4,) and q.dtype.kind in "fc" and not np.iscomplex(q).any()
    q = q.real
    assert abs(abs(q[0]) - 1) <= 4 * EPS and np.abs(q[1:]).max() <= 4 * EPS


@pytest.mark.parametrize("wrong", [lambda M: peers.quatlib_e23(M.T),
                                   lambda M: np.roll(peers.quatlib_e23(M), -1)],
                         ids=["passive", "scalar last"])
def test_a_wrong_convention_is_caught(wrong, random_rotations):
    assert peers.round_trip(wrong, random_rotations) * EPS > 0.1


def test_every_adapter_states_its_convention():
    conventions = peers.conventions()
    assert list(conventions) == NAMES
    for name, convention in conventions.items():
        assert "active" in convention and "Hamilton" in convention, name
        assert re.search(r"scalar (first|last)|\(w, x, y, z\)", convention), name


def test_every_ahrs_method_is_audited():
    """The names ahrs.DCM.to_quaternion accepts, as its own error message lists them."""
    from ahrs import DCM
    with pytest.raises(ValueError) as info:
        DCM(np.eye(3)).to_quaternion(method="no such method")
    offered = set(re.findall(r"'(\w+)'", str(info.value)))
    assert offered == {method.split()[0] for method in peers.AHRS_METHODS}


# --- the 24 --------------------------------------------------------------------------------

def test_failures_on_the_24_are_the_documented_sets():
    assert peers.failures(CUBE) == EXPECTED


@pytest.mark.parametrize("name", NAMES)
def test_how_each_fails(name, cube_outcomes):
    results = cube_outcomes[name]
    assert {results[n] for n in EXPECTED[name]} <= {HOW.get(name)}
    assert all(results[n] == "ok" for n in range(24) if n not in EXPECTED[name])


def test_chiaverini_returns_the_identity_on_half_turns():
    f = CONVERSIONS["ahrs DCM.to_quaternion chiaverini"]
    for n in HALF_TURNS:
        np.testing.assert_array_equal(f(CUBE[n]), [1, 0, 0, 0])


def test_hughes_and_sarabandi_return_the_mirrored_half_turn():
    """On the half-turn about +x-y they return the q of the half-turn about +x+y (matrix 18)."""
    for name in ["ahrs DCM.to_quaternion hughes", "ahrs DCM.to_quaternion sarabandi"]:
        q = CONVERSIONS[name](CUBE[19])
        np.testing.assert_allclose(ql.to_matrix(q), CUBE[18], atol=4 * EPS)


@pytest.mark.parametrize("n", range(24), ids=IDS)
def test_a_sign_is_never_a_failure(n):
    """-q is q's rotation: flipping every adapter's answer changes no outcome."""
    for name, f in CONVERSIONS.items():
        flipped = peers.outcome(lambda M: -np.asarray(f(M)), CUBE[n])
        assert flipped == peers.outcome(f, CUBE[n]), name


def test_the_audit_emits_no_warning(recwarn):
    """0/0 and roots of negatives happen inside the libraries; outcomes and errors silence them."""
    peers.outcomes(CUBE)
    q_exact = peers.exact_near_half_turns([[1, 2, 3], [1, -1, 0]], 1e-11)
    for f in CONVERSIONS.values():
        peers.errors(f, peers.rounded_matrices(q_exact), q_exact)
    assert not [w for w in recwarn if issubclass(w.category, (RuntimeWarning, UserWarning))]


# --- outcomes of misbehaving conversions -----------------------------------------------------

M_HALF = np.diag([1.0, -1.0, -1.0])                     # a half-turn about x: q = (0, ±1, 0, 0)


def raises_value_error(M):
    raise ValueError("not in SO(3)")


@pytest.mark.parametrize("f, expected", [
    (lambda M: [0, 1, 0, 0], "ok"),
    (lambda M: [0, -1, 0, 0], "ok"),
    (lambda M: 1 / 0, "raises ZeroDivisionError"),
    (raises_value_error, "raises ValueError"),
    (lambda M: [np.nan, 1, 0, 0], "NaN"),
    (lambda M: [np.inf, 1, 0, 0], "infinite"),
    (lambda M: [0, 0, 0, 0], "zero quaternion"),
    (lambda M: [0, 0.5, 0, 0], "not unit (|q| = 0.5)"),
    (lambda M: [0, 0, 1, 0], "wrong rotation"),
    (lambda M: [1j, 1, 0, 0], "complex"),
    (lambda M: [0, 1 + 0j, 0, 0], "ok"),
    (lambda M: [0, 1, 0], "returns shape (3,), not 4 numbers"),
    (lambda M: "q", "returns shape (), not 4 numbers"),
], ids=["q", "-q", "ZeroDivisionError", "ValueError", "NaN", "inf", "zero", "not unit", "wrong",
        "complex", "real complex", "three numbers", "a string"])
def test_outcome_says_how_it_fails(f, expected):
    assert peers.outcome(f, M_HALF) == expected


def test_a_raising_library_does_not_stop_the_audit():
    convs = {"raises": raises_value_error, "right": peers.quatlib_e23}
    assert peers.failures(CUBE, convs) == {"raises": list(range(24)), "right": []}
    errors = peers.errors(raises_value_error, CUBE[:2], peers.exact_quaternions(
        ql.from_matrix(CUBE[:2])))
    assert np.isinf(errors).all()
    assert np.isfinite(peers.time_per_call(raises_value_error, CUBE[:2], number=1, repeat=1))


def test_ahrs_adapter_copies_views():
    """ahrs.DCM raises ValueError on an array that is not contiguous (a slice, or a matrix of a
    stack from np.moveaxis, as ql.to_matrix returns); the adapter hands it a fresh copy."""
    from ahrs import DCM
    wide = np.zeros((3, 6))
    wide[:, ::2] = CUBE[5]
    view = wide[:, ::2]
    with pytest.raises(ValueError, match="contiguous"):
        DCM(view)
    assert peers.outcome(CONVERSIONS["ahrs DCM.to_quaternion shepperd"], view) == "ok"


def test_outcome_wants_one_rotation():
    with pytest.raises(ValueError, match="one 3×3 rotation matrix"):
        peers.outcome(peers.quatlib_e23, CUBE[:2])
    with pytest.raises(ValueError, match="reflection"):
        peers.outcome(peers.quatlib_e23, np.diag([1, 1, -1]))


# --- near the half-turn and the identity -------------------------------------------------------

def test_errors_near_the_half_turn():
    """Pivoting stays near one eps; always q_s gives no answer once 4q_s² rounds to 0; Hughes
    drops the signs once np.isclose calls η zero (an error of order 1)."""
    rng = np.random.default_rng(3)
    q_exact = peers.exact_near_half_turns(rng.standard_normal((6, 3)), 1e-10)
    M = peers.rounded_matrices(q_exact)
    assert peers.errors(peers.quatlib_e23, M, q_exact).max() <= 1.5
    assert np.isinf(peers.errors(peers.quatlib_always_q_s, M, q_exact)).any()
    assert peers.errors(CONVERSIONS["ahrs DCM.to_quaternion hughes"], M, q_exact).max() > 1e14


def test_hughes_returns_the_identity_for_small_rotations():
    """np.isclose(trace, 3) holds up to about 0.31°: every smaller rotation becomes (1, 0, 0, 0)."""
    hughes = CONVERSIONS["ahrs DCM.to_quaternion hughes"]
    for degrees, identity in [(0.3, True), (0.32, False)]:
        M = ql.to_matrix(ql.from_axis_angle([1, 2, 3], np.radians(degrees)))
        assert np.array_equal(hughes(M), [1, 0, 0, 0]) == identity


# --- the 40-digit references, and from_matrix against them (the benchmark's figures) -------------

N = 5000


@pytest.fixture(scope="module")
def cases():
    rng = np.random.default_rng(7)
    random = peers.exact_quaternions(rng.standard_normal((N, 4)))
    near = peers.exact_near_half_turns(rng.standard_normal((N, 3)), rng.uniform(0, 1e-6, N))
    return {name: (peers.rounded_matrices(q), q)
            for name, q in [("random", random), ("near half-turns", near)]}


@pytest.mark.parametrize("name", ["random", "near half-turns"])
@pytest.mark.parametrize("options", [{}, {"check": False}, {"orthogonalize": True}], ids=str)
def test_from_matrix_is_within_1_5_eps_of_the_exact_quaternion(cases, name, options):
    M, q = cases[name]
    f = lambda M: ql.from_matrix(M, **options)  # noqa: E731
    assert peers.errors(f, M, q, stacks=True).max() <= 1.5


def test_always_q_s_loses_digits_near_the_half_turn(cases):
    """Forcing q_s = sin(δ/2) < 5e-7: errors of thousands of eps, and where δ² < eps,
    4q_s² = 1 + m11 + m22 + m33 rounds to 0 and E-43 cannot divide at all."""
    M, q = cases["near half-turns"]
    zero = ql.pivot_terms(M)[:, 0] <= 0
    assert 0 < zero.sum() < 100
    with pytest.raises(ql.SingularityError) as info:
        ql.from_matrix(M, pivot=0)
    assert info.value.items == np.flatnonzero(zero).tolist()
    assert peers.errors(peers.quatlib_always_q_s, M[~zero], q[~zero], stacks=True).max() > 1000


def test_references_are_unit_to_40_digits(cases):
    for _, q in cases.values():
        with mpmath.workdps(peers.DIGITS):
            norm2 = np.sum(q[:100] * q[:100], axis=-1)
            assert max(abs(x - 1) for x in norm2) < mpmath.mpf(10) ** -38


def test_near_half_turn_keeps_the_digits_of_a_tiny_delta():
    """q_s = sin(δ/2) to full precision even for δ = 1e-12, where π - δ in float64 would not."""
    q = peers.exact_near_half_turns([0, 0, 2], 1e-12)
    with mpmath.workdps(peers.DIGITS):
        assert abs(q[0] - mpmath.sin(mpmath.mpf(1e-12) / 2)) < mpmath.mpf(10) ** -50
        assert q[1] == q[2] == 0 and abs(q[3] - mpmath.cos(mpmath.mpf(1e-12) / 2)) < 1e-39


def test_matrices_are_rounded_once():
    """The entries of R(q) are the correctly rounded exact ones: (1/3)-type values included."""
    q = peers.exact_quaternions([1, 1, 1, 0])                   # q / √3
    M = peers.rounded_matrices(q)
    assert M[0, 0] == 1 / 3 and M[0, 1] == 2 / 3 and M[2, 2] == -1 / 3


def test_errors_are_up_to_sign_and_in_eps():
    q = peers.exact_quaternions([1, 0, 0, 0])
    answers = np.array([[1 + 2 * EPS, 0, 0, 0], [-1, 0, 0, EPS]])
    assert_array_equal(peers.errors(lambda M: answers, np.stack([np.eye(3)] * 2), q, stacks=True),
                       [2, 1])
    one_at_a_time = iter(answers)
    assert_array_equal(peers.errors(lambda M: next(one_at_a_time), np.stack([np.eye(3)] * 2), q),
                       [2, 1])


@pytest.mark.parametrize("answer", [[np.nan, 1, 0, 0], [np.inf, 0, 0, 0], [1j, 1, 0, 0],
                                    [1, 0, 0], "q"], ids=["NaN", "inf", "complex", "three", "str"])
def test_no_answer_is_an_infinite_error(answer):
    q = peers.exact_quaternions([0, 1, 0, 0])
    assert peers.errors(lambda M: answer, np.diag([1.0, -1.0, -1.0]), q) == np.inf


def test_bad_input_says_what_was_expected():
    with pytest.raises(ValueError, match=r"expected a quaternion .* got shape \(3,\)"):
        peers.exact_quaternions([1, 0, 0])
    with pytest.raises(ValueError, match="expected an axis"):
        peers.exact_near_half_turns([1, 0], 0.1)


def test_peers_in_quatlib_order():
    """scipy's and sympy's answers, scalar first; sympy's zero quaternion for a half-turn."""
    M = np.array([[0, 1, 0], [0, 0, 1], [1, 0, 0]])                 # Example ①
    assert_array_equal(peers.scipy_from_matrix(M), [-0.5, 0.5, 0.5, 0.5])
    assert_array_equal(peers.scipy_from_matrix(M, canonical=True), [0.5, -0.5, -0.5, -0.5])
    assert_array_equal([peers.sympy_from_rotation_matrix(m) for m in [M, np.diag([1, -1, -1])]],
                       [[0.5, -0.5, -0.5, -0.5], [0, 0, 0, 0]])


def test_scipy_adapter_takes_a_stack():
    """On a stack, the same answers as one matrix at a time (checks.py and keys.py use it so)."""
    for canonical in (False, True):
        one_by_one = [peers.scipy_from_matrix(M, canonical=canonical) for M in CUBE]
        assert_array_equal(peers.scipy_from_matrix(CUBE, canonical=canonical), one_by_one)
        stacked = peers.scipy_from_matrix(CUBE.reshape(4, 6, 3, 3), canonical=canonical)
        assert_array_equal(stacked.reshape(24, 4), one_by_one)


def test_a_complex_or_missing_answer_counts_as_no_answer():
    """Near a half-turn 1 + m11 + m22 + m33 can round below 0: sympy's root is imaginary."""
    rng = np.random.default_rng(8)
    q = peers.exact_near_half_turns(rng.standard_normal((40, 3)), 1e-10)
    M = peers.rounded_matrices(q)
    answers = [peers.sympy_from_rotation_matrix(m) for m in M]
    assert any(np.iscomplexobj(answer) for answer in answers)
    imaginary = np.array([np.iscomplexobj(a) and (a.imag != 0).any() for a in answers])
    assert 0 < imaginary.sum() < 40
    errors = peers.errors(peers.sympy_from_rotation_matrix, M, q)
    assert (np.isinf(errors) == imaginary).all()


def test_errors_keep_the_leading_shape():
    q = peers.exact_near_half_turns(np.ones((2, 3, 3)), 1e-3)
    assert peers.errors(peers.quatlib_e23, peers.rounded_matrices(q), q).shape == (2, 3)


# --- imports and versions -------------------------------------------------------------------------

def test_import_quatlib_imports_no_peer_library():
    code = ("import sys, quatlib, course.audit; "
            f"print([m for m in {PEER_MODULES!r} if m in sys.modules])")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, cwd=ROOT)
    assert result.stdout.strip() == "[]"


def test_versions_are_the_pinned_ones():
    """Notebook 07 prints these; environment.txt pins each to one version for every Python."""
    pins = {}
    for line in (ROOT / "environment.txt").read_text().splitlines():
        match = re.fullmatch(r"([\w.-]+)==([\w.]+)(?: ;.*)?", line.strip())
        if match:
            pins.setdefault(match[1].lower(), []).append(match[2])
    for name, version in peers.versions().items():
        assert pins[name.lower()] == [version], name


# --- exercise 7.1 ------------------------------------------------------------------------------------

@pytest.mark.parametrize("answer, status, start", [
    (None, "not attempted", "not attempted yet: "),
    (MIXED_EDGES, "correct", "correct: the Hughes method gets exactly these 3 wrong"),
    (np.array(MIXED_EDGES[::-1]), "correct", "correct: "),
    (np.where(np.isin(np.arange(24), MIXED_EDGES)), "correct", "correct: "),
    (HALF_TURNS, "wrong", "matrix 7 is right: η = 0 there, and the nonzero components"),
    ([0], "wrong", "matrix 0 is right: 4q_s² = 1 + m11 + m22 + m33 = 4 there"),
    (MIXED_EDGES[:2], "wrong", "every matrix you listed is one that the Hughes method gets "
                               "wrong, but some are missing"),
    (np.isin(np.arange(24), MIXED_EDGES), "wrong", "expected the matrix numbers n"),
    ([19, 19, 21, 23], "wrong", "matrix 19 is listed 2 times"),
])
def test_check_hughes_failures(answer, status, start):
    verdict = after_due.check_hughes_failures(answer)
    assert verdict.status == status and verdict.message.startswith(start)
    assert "\n" not in verdict.message


def test_exercise_7_1_is_registered_for_notebook_07():
    e = exercises.exercise("7.1")
    assert (e.notebook, e.answers, e.check) == (
        "07_library_audit.ipynb", ("hughes_fails",), after_due.check_hughes_failures)
    cells = nbformat.read(ROOT / "notebooks" / e.notebook, as_version=4).cells
    assert any(c.source.startswith("### Exercise 7.1:") for c in cells)
    assert any(c.source.startswith("hughes_fails = None") for c in cells)


def test_wrong_answers_never_name_or_count_the_missing():
    for answer in ([], [19], [21, 23], [0, 1]):
        message = after_due.check_hughes_failures(answer).message
        assert not re.search(r"\b(19|21|23)\b", message.replace(f"matrix {answer[0]}" if answer
                                                                 else "", ""))
        assert not re.search(r"\b(one|two|three|1|2|3) (more|missing)", message)


def test_import_quatlib_is_instant_and_loads_sympy_only_where_used():
    """``import quatlib`` imports no numpy, sympy or matplotlib; E.2.3 needs numpy only;
    sympy comes with quatlib.symbolic, or an exact explain."""
    code = ("import sys, time; t = time.perf_counter(); import quatlib as ql; "
            "t = time.perf_counter() - t; loaded = lambda: sorted(m for m in ('numpy', 'sympy', "
            "'matplotlib') if m in sys.modules); print(t, loaded()); ql.from_matrix([[1, 0, 0], "
            "[0, 1, 0], [0, 0, 1]]); ql.explain([[1.0, 0, 0], [0, 1, 0], [0, 0, 1]]); "
            "print(loaded()); ql.symbolic; print(loaded())")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, cwd=ROOT)
    first, after_numeric, after_symbolic = result.stdout.splitlines()
    seconds, loaded = first.split(" ", 1)
    assert loaded == "[]" and float(seconds) < 0.15
    assert after_numeric == "['numpy']"
    assert after_symbolic == "['numpy', 'sympy']"


def test_the_packages_names_are_its_modules_all():
    """quatlib's table of names (SPEC 1's lazy loading) is exactly its modules' ``__all__``."""
    import importlib

    import quatlib

    table = {}
    for module in quatlib.MODULES:
        for name in getattr(importlib.import_module(f"quatlib.{module}"), "__all__", ()):
            table[name] = module
    assert quatlib.NAMES == {n: m for n, m in table.items() if m != "symbolic"}
    assert set(dir(quatlib)) >= set(quatlib.NAMES) | set(quatlib.MODULES)


def test_a_first_name_imports_its_own_module_only():
    code = ("import sys; import quatlib as ql; ql.to_matrix([1, 0, 0, 0]); "
            "print(sorted(m for m in sys.modules if m.startswith('quatlib.')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True, cwd=ROOT)
    assert result.stdout.split() == ["['quatlib.quaternion',", "'quatlib.relations',",
                                     "'quatlib.validation']"]
