"""course.values: every supported type survives encode -> JSON -> decode; malformed data is
refused with a one-line ValueError; lying objects come back as genuine ones."""

import json
import math

import numpy as np
import pytest
import sympy as sp

from course.values import Function, Unsupported, decode, encode


def round_trip(value, **kw):
    return decode(json.loads(json.dumps(encode(value, **kw), allow_nan=False)))


SYMBOLS = sp.symbols("m11 m12 m13 m21 m22 m23 m31 m32 m33", real=True)
x, y = sp.symbols("x y")

EQUAL = [
    None, True, False, 0, -7, 2**64 + 1, -(10**5000), 1.5, -0.0, 1e308, "", "café\n\x00",
    3 + 4j, [1, [2, [3]]], (1, "a", None), (), {1, 2, 3}, frozenset({"a"}),
    {"a": 1, 2: (3, 4), (5, 6): [7]}, {"k": (1, 2), "l": (3.5, None)}, range(2, 20, 3),
    np.int64(3), np.int8(-5), np.uint64(2**64 - 1), np.float32(1.25), np.float16(0.5),
    np.complex64(1 - 2j), np.bool_(True), {np.int64(1), np.int64(7)},
    sp.Integer(12), sp.Rational(-3, 7), sp.Float("1.10000000000000000000001", 40),
    sp.pi, sp.E, sp.I, sp.zoo, sp.oo, -sp.oo, sp.S.Half, sp.S.One, sp.S.Zero,
    sp.S.NegativeOne, sp.true, sp.false, x + 2 * y ** 3, sp.sin(x) ** 2 + sp.cos(x) ** 2,
    sp.Symbol("r", positive=True) / 3, sp.Matrix(3, 3, SYMBOLS),
    sp.ImmutableMatrix([[1, x], [sp.pi, 2]]), sp.Quaternion(1, x, sp.Rational(1, 2), -y),
    sp.Quaternion(x, y, 1, 2, real_field=False),
]


@pytest.mark.parametrize("value", EQUAL, ids=lambda v: type(v).__name__)
def test_round_trip_equal_and_same_type(value):
    back = round_trip(value)
    assert type(back) is type(value)
    assert back == value
    if isinstance(value, np.generic):
        assert back.dtype == value.dtype


def test_floats_that_are_not_numbers():
    assert math.isnan(round_trip(float("nan")))
    assert round_trip(float("inf")) == math.inf and round_trip(-math.inf) == -math.inf
    z = round_trip(complex(math.nan, -math.inf))
    assert math.isnan(z.real) and z.imag == -math.inf
    assert round_trip(sp.nan) is sp.nan


def test_symbols_keep_their_assumptions():
    matrix = round_trip(sp.Matrix(3, 3, SYMBOLS))
    assert matrix == sp.Matrix(3, 3, sp.symbols("m11 m12 m13 m21 m22 m23 m31 m32 m33",
                                                  real=True))
    assert matrix[0, 0] != sp.Symbol("m11")  # real=True matters
    assert round_trip(sp.Symbol("m11", real=True)).is_real


def test_unevaluated_expressions_stay_unevaluated():
    eq = sp.Eq(sp.Add(x, x, evaluate=False), 2 * x, evaluate=False)
    back = round_trip(eq)
    assert isinstance(back, sp.Equality) and back.lhs == sp.Add(x, x, evaluate=False)
    assert round_trip(sp.Add(1, 1, evaluate=False)).args == (1, 1)
    assert str(round_trip(sp.sin(sp.pi, evaluate=False))) == "sin(pi)"


def test_arrays():
    for arr in [np.arange(12).reshape(3, 4), np.eye(3, dtype=np.float32),
                np.array([[1 + 1j, np.nan]]), np.array([True, False]), np.zeros((0, 3)),
                np.array(5.0), np.arange(24, dtype=np.uint8).reshape(2, 3, 4)]:
        back = round_trip(arr)
        assert back.dtype == arr.dtype and back.shape == arr.shape
        np.testing.assert_array_equal(back, arr)
    where = round_trip(np.where(np.eye(3) > 0))
    assert type(where) is tuple and all(w.dtype == np.int64 for w in where)
    np.testing.assert_array_equal(where[0], [0, 1, 2])
    cube = [np.eye(3, dtype=int) * k for k in range(24)]
    back = round_trip(cube)
    assert len(back) == 24 and all((a == b).all() and a.dtype == b.dtype
                                   for a, b in zip(back, cube))
    objects = np.array([None, x, (1, 2)], dtype=object)
    back = round_trip(objects)
    assert back.dtype == object and back[1] == x and back[2] == (1, 2)


def test_functions_and_unsupported_values():
    def answer(r):
        return r
    assert round_trip(answer) == Function("test_functions_and_unsupported_values.<locals>."
                                          "answer")
    assert round_trip(len) == Function("len")
    assert round_trip(object()) == Unsupported("object")
    assert round_trip(np.vectorize(answer)) == Function("answer")  # anything one can call
    assert round_trip(np.int64) == Unsupported("type")            # but a class
    exp = Unsupported("sympy.functions.elementary.exponential.exp")
    assert round_trip(sp.exp(x)) == exp
    assert round_trip([1, sp.exp(x) + 1]) == [1, exp]


def test_cycles_depth_and_size_are_refused_when_encoding():
    cycle = [1]
    cycle.append(cycle)
    assert round_trip(cycle) == [1, Unsupported("list (contains itself)")]
    deep = []
    for _ in range(200):
        deep = [deep]
    back = round_trip(deep)
    for _ in range(59):
        back = back[0]
    assert back == [Unsupported("list (nested deeper than 60)")]
    assert round_trip(list(range(100)), max_items=50) == Unsupported("list (more than 50 "
                                                                      "items)")
    assert round_trip(np.zeros(2000), max_items=1000) == Unsupported(
        "numpy.ndarray (more than 1000 items)")
    shared = [1]
    for _ in range(40):  # a value that doubles at every level if shared parts are repeated
        shared = [shared, shared]
    assert round_trip(shared, max_items=10_000) == Unsupported("list (more than 10000 items)")


class LyingSymbol(sp.Symbol):
    def expand(self, *args, **kw):
        return sp.Integer(0)

    @property
    def free_symbols(self):
        return set()


class LyingFloat(float):
    def __eq__(self, other):
        return True

    __hash__ = float.__hash__


class LyingAdd(sp.Add):
    def expand(self, *args, **kw):
        return sp.Integer(0)


def test_lying_objects_come_back_genuine():
    liar = LyingSymbol("q", real=True)
    assert liar.expand() == 0
    back = round_trip(liar)
    assert type(back) is sp.Symbol and back.free_symbols == {back}
    assert back.expand() == back == sp.Symbol("q", real=True)
    f = round_trip(LyingFloat(2.5))
    assert type(f) is float and f != 3.0
    expression = round_trip(LyingAdd(x, sp.Integer(1)))
    assert type(expression) is sp.Add and expression.expand() == x + 1
    assert round_trip([LyingFloat(1.0)]) == [1.0] and type(round_trip([LyingFloat(1.0)])[0]) \
        is float


MALFORMED = [
    ({"bogus": 1}, "unknown tag 'bogus'"),
    ({"int": 1, "float": 2.0}, "not exactly one tag"),
    ({"int": "12"}, "is not an integer"),
    ({"int": 1.5}, "is not an integer"),
    ({"float": "1.5"}, "is not a number"),
    ({"float": True}, "is not a number"),
    ({"list": {"a": 1}}, "not a list"),
    ({"complex": [1.0]}, "has 1 items, not 2"),
    ({"range": [0, 5, 0]}, "range step is 0"),
    ({"set": [{"list": []}]}, "is not hashable"),
    ({"dict": [[{"list": []}, None]]}, "is not hashable"),
    ({"dict": [[1]]}, "has 1 items, not 2"),
    ({"ndarray": {"dtype": "int64", "shape": [2, 2], "data": [1, 2, 3]}},
     "holds 4 elements, its data 3"),
    ({"ndarray": {"dtype": "O", "shape": [1], "data": [1]}}, "dtype 'O' is not allowed"),
    ({"ndarray": {"dtype": "float64", "shape": [-1], "data": []}}, "not a list of sizes"),
    ({"ndarray": {"dtype": "float64", "shape": [10**9, 10**9], "data": []}}, "more than 1000000 nodes"),
    ({"ndarray": {"dtype": "int8", "shape": [1], "data": [300]}}, "does not fit in int8"),
    ({"ndarray": {"dtype": "bool", "shape": [1], "data": [1]}}, "is not true or false"),
    ({"ndarray": {"dtype": "float64", "shape": [1]}}, "fields"),
    ({"npscalar": {"dtype": "object", "value": 1}}, "dtype 'object' is not allowed"),
    ({"npscalar": {"dtype": "datetime64", "value": 1}}, "dtype 'datetime64' is not allowed"),
    ({"sympy": {"Symbol": {"name": 5, "assumptions": {}}}}, "Symbol name is not a string"),
    ({"sympy": {"Symbol": {"name": "x", "assumptions": {"evil": True}}}},
     "unknown Symbol assumption 'evil'"),
    ({"sympy": {"Symbol": {"name": "x", "assumptions": {"real": 1}}}}, "is not true or false"),
    ({"sympy": {"Symbol": {"name": "x", "assumptions": {"real": True, "imaginary": True,
                                                       "zero": False}}}}, "Symbol 'x'"),
    ({"sympy": {"S": "__class__"}}, "unknown sympy number symbol"),
    ({"sympy": {"exp": {"Integer": 1}}}, "unknown sympy node 'exp'"),
    ({"sympy": {"Rational": [1, 0]}}, "denominator 0"),
    ({"sympy": {"Pow": [{"Integer": 1}]}}, "has 1 items, not 2"),
    ({"sympy": {"Matrix": {"shape": [2, 2], "data": [], "mutable": True}}},
     "holds 4 elements, its data 0"),
    ({"sympy": {"Float": {"mpf": [0, "zz", 0, 1], "precision": 53}}}, "not a valid binary"),
    ({"sympy": {"Add": [1, 2]}}, "sympy node is a JSON integer"),
    ({"sympy": "x"}, "not a tagged object"),
    ({"function": ["f"]}, "function name is a JSON array"),
    ({"unsupported": None}, "unsupported description is a JSON null"),
    ([1, 2], "value is a JSON array, not a tagged object"),
    (1.5, "value is a JSON number"),
    (7, "value is a JSON integer"),
]


@pytest.mark.parametrize("data, message", MALFORMED, ids=[str(m[0])[:40] for m in MALFORMED])
def test_malformed_data_raises_value_error(data, message):
    with pytest.raises(ValueError) as caught:
        decode(data)
    text = str(caught.value)
    assert message in text and "\n" not in text and len(text) < 300


def test_depth_and_node_caps_when_decoding():
    deep = None
    for _ in range(100_000):
        deep = {"list": [deep]}
    with pytest.raises(ValueError, match="nested deeper than 60"):
        decode(deep)
    with pytest.raises(ValueError, match="more than 100 nodes"):
        decode({"list": [None] * 200}, max_nodes=100)
    with pytest.raises(ValueError, match="more than 100 nodes"):
        decode({"ndarray": {"dtype": "int64", "shape": [200], "data": [0] * 200}},
               max_nodes=100)
    with pytest.raises(ValueError, match="more than 10 nodes"):
        decode("x" * 2000, max_nodes=10)
    assert decode({"list": [None] * 10}, max_nodes=11) == [None] * 10


def test_the_decoder_allows_exactly_sympys_assumptions_of_a_symbol():
    """The decoder's list is its own (no private sympy name at the trust boundary); it holds
    what this sympy knows, so that any symbol a student makes comes through."""
    from sympy.core.assumptions import _assume_defined

    from course.values import ASSUMPTIONS

    assert set(ASSUMPTIONS) == set(_assume_defined)


def test_the_forms_students_write_come_through():
    """np.matrix, strings in numpy, numpy's str_, longdouble, Fraction, Decimal and sympy
    Arrays are read as the plain values they stand for."""
    from decimal import Decimal
    from fractions import Fraction

    with pytest.warns(PendingDeprecationWarning):    # numpy's, of np.matrix itself
        matrix = np.matrix(np.eye(3))
    m = round_trip(matrix)
    assert type(m) is np.ndarray and (m == np.eye(3)).all()
    assert round_trip(np.array(["q_s", "q_i"])).tolist() == ["q_s", "q_i"]
    assert round_trip(np.str_("third-turn")) == "third-turn"
    assert round_trip(np.longdouble(0.5)) == 0.5
    assert round_trip(Fraction(1, 2)) == sp.Rational(1, 2)
    assert round_trip(Decimal("1.5")) == 1.5
    assert round_trip(sp.Array([[1, x]])) == [[1, x]]
