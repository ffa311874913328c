"""Answer values as data: how a student's variables leave the student's kernel.

:func:`encode` runs inside the student's kernel and turns a value into plain JSON data;
:func:`decode` runs in the grader and rebuilds genuine Python, numpy and sympy objects from
that data, after checking it strictly. Nothing is ever pickled or evaluated, and no name that
comes in the data is ever imported or looked up: every type the format knows is named in this
module.

This file imports nothing outside the standard library at import time (numpy and sympy are
imported when needed), so that it can be loaded by file path inside any kernel.

The format
----------
An encoded value is one of:

``null``, ``true``, ``false``, a JSON string
    ``None``, ``True``, ``False``, a ``str``.
``{"int": n}``
    an ``int``; *n* is a JSON integer, or for an integer of more than 4000 digits a string
    ``"0x..."`` / ``"-0x..."`` in hexadecimal.
``{"float": x}``
    a ``float``; *x* is a JSON number or one of the strings ``"nan"``, ``"inf"``, ``"-inf"``
    (this is a "float payload"; complex numbers and numpy data use the same).
``{"complex": [re, im]}``
    a ``complex``; two float payloads.
``{"list": [v, ...]}``, ``{"tuple": [v, ...]}``, ``{"set": [v, ...]}``, ``{"frozenset": [v, ...]}``
    containers of encoded values.
``{"dict": [[k, v], ...]}``
    a ``dict`` as its (key, value) pairs, both encoded, so that keys need not be strings.
``{"range": [start, stop, step]}``
    a ``range``; three JSON integers.
``{"npscalar": {"dtype": name, "value": v}}``
    a numpy scalar of that dtype (``np.int64(3)`` comes back as ``np.int64(3)``); *v* is a
    JSON boolean (dtype kind b), a JSON integer (i, u), a float payload (f) or a pair of them
    (c).
``{"ndarray": {"dtype": name, "shape": [n, ...], "data": [v, ...]}}``
    a numpy array, its elements flat in C order, each written as for ``npscalar``; for dtype
    ``"object"`` each element is an encoded value.
``{"sympy": node}``
    a sympy object; *node* is one of the sympy nodes below.
``{"function": name}``
    a function or method (decoded as :class:`Function`: the grader can say "a function").
``{"unsupported": description}``
    anything else, or a value refused for its size, depth or a cycle (decoded as
    :class:`Unsupported`: the grader says "could not be read").

Sympy nodes (the children of a sympy node are sympy nodes)::

    {"Symbol": {"name": "x", "assumptions": {"real": true, ...}}}
    {"Integer": n}                       {"Rational": [p, q]}
    {"Float": {"mpf": [sign, "hex mantissa", exponent, bits], "precision": bits}}
    {"S": "Pi" | "Exp1" | "ImaginaryUnit" | "ComplexInfinity" | "NaN" | "Infinity" |
          "NegativeInfinity" | "Half" | "One" | "Zero" | "NegativeOne" | "true" | "false"}
    {"Add": [node, ...]}  {"Mul": [node, ...]}  {"Pow": [base, exp]}  {"Eq": [lhs, rhs]}
    {"sin": node}  {"cos": node}
    {"Matrix": {"shape": [rows, cols], "data": [node, ...], "mutable": bool}}
    {"Quaternion": {"components": [a, b, c, d], "real_field": bool}}

Add, Mul, Pow, Eq, sin and cos are rebuilt with ``evaluate=False``, so an unevaluated
expression stays as the student wrote it.

Limits: :func:`encode` refuses (as ``unsupported``) a value nested deeper than *max_depth*,
one that contains itself, and a value of more than *max_items* nodes (every encoded value,
array element and sympy node counts one; a string one per 100 characters, at least one).
:func:`decode` counts the same way and raises :class:`ValueError` with a one-line reason for
data that breaks the format or its limits.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

__all__ = ["encode", "decode", "one_line", "Unsupported", "Function", "MAX_ITEMS", "MAX_DEPTH"]

MAX_ITEMS = 1_000_000
"""Default cap on the nodes of one encoded value (encode) or one decoded value (decode)."""

MAX_DEPTH = 60
"""Default cap on the nesting of values (each container, array, sympy node is one level)."""

NUMERIC_DTYPES = (
    "bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
    "float16", "float32", "float64", "complex64", "complex128",
)
"""The numpy dtypes whose data travels as numbers (besides "object" arrays)."""

NUMBER_SYMBOLS = (
    "Pi", "Exp1", "ImaginaryUnit", "ComplexInfinity", "NaN", "Infinity", "NegativeInfinity",
    "Half", "One", "Zero", "NegativeOne", "true", "false",
)
"""The singleton sympy objects of the ``{"S": name}`` node (names of ``sympy.S``)."""

_BIG_INT_BITS = 13_000  # about 3900 decimal digits: below Python's int/str conversion limit
_HEX_INT = re.compile(r"-?0x[0-9a-f]{1,100000}\Z")
_HEX_MANTISSA = re.compile(r"[0-9a-f]{1,10000}\Z")
_MAX_NAME = 1000
_MAX_PRECISION = 100_000


@dataclass(frozen=True)
class Unsupported:
    """A value that could not be sent (its type is not in the format, or it was refused).

    Attributes
    ----------
    description : str
        The type's name, possibly with why it was refused, e.g. ``"list (contains itself)"``.
    """

    description: str


@dataclass(frozen=True)
class Function:
    """A function or method of the student's kernel (only its name travels).

    Attributes
    ----------
    name : str
        Its ``__qualname__`` (or ``__name__``).
    """

    name: str


# --------------------------------------------------------------------------------------
# encode: runs in the student's kernel


class _TooBig(Exception):
    pass


class _Encoder:
    def __init__(self, max_items, max_depth):
        self.max_items = max_items
        self.max_depth = max_depth
        self.items = 0
        self.path = set()  # ids of the containers being encoded (to refuse cycles)
        self.np = _module("numpy")
        self.sp = _module("sympy")

    def count(self, n=1):
        self.items += n
        if self.items > self.max_items:
            raise _TooBig

    def value(self, obj, depth):
        self.items += 1
        if self.items > self.max_items:
            raise _TooBig
        cls = type(obj)
        if obj is None or obj is True or obj is False:
            return obj
        if cls is int:  # the common exact types first
            return {"int": _int_payload(obj)}
        if cls is float:
            return {"float": _float_payload(obj)}
        if isinstance(obj, str):                         # numpy's str_ too
            self.count(len(obj) // 100)
            return str.__str__(obj)
        np = self.np
        if np is not None and isinstance(obj, np.generic):
            return self.np_scalar(np, obj)
        if isinstance(obj, bool):  # a bool subclass cannot exist; kept for clarity
            return bool(obj)
        if isinstance(obj, int):
            return {"int": _int_payload(int.__int__(obj))}
        if isinstance(obj, float):
            return {"float": _float_payload(float.__float__(obj))}
        if isinstance(obj, complex):
            value = complex.__complex__(obj)
            return {"complex": [_float_payload(value.real), _float_payload(value.imag)]}
        if isinstance(obj, range):
            return {"range": [_int_payload(obj.start), _int_payload(obj.stop),
                              _int_payload(obj.step)]}
        if _type_name(obj) == "fractions.Fraction":      # as the sympy Rational it equals
            return {"sympy": {"Rational": [_int_payload(int(obj.numerator)),
                                           _int_payload(int(obj.denominator))]}}
        if _type_name(obj) == "decimal.Decimal":
            return {"float": _float_payload(float(obj))}
        if depth >= self.max_depth:
            return {"unsupported": f"{_type_name(obj)} (nested deeper than {self.max_depth})"}
        if id(obj) in self.path:
            return {"unsupported": f"{_type_name(obj)} (contains itself)"}
        if np is not None and isinstance(obj, np.ndarray):
            return self.inside(obj, self.ndarray, np, obj, depth)
        sp = self.sp
        if sp is not None and isinstance(obj, sp.NDimArray):  # a sympy Array: its nested list
            return self.inside(obj, lambda o: self.value(o.tolist(), depth + 1), obj)
        if sp is not None and isinstance(obj, sp.Basic) or _is_sympy_matrix(sp, obj):
            return self.inside(obj, self.sympy_top, sp, obj, depth)
        for kind, tag in ((list, "list"), (tuple, "tuple"), (set, "set"),
                          (frozenset, "frozenset")):
            if isinstance(obj, kind):
                return self.inside(obj, lambda o: {tag: [self.value(v, depth + 1)
                                                         for v in kind.__iter__(o)]}, obj)
        if isinstance(obj, dict):
            return self.inside(obj, lambda o: {"dict": [
                [self.value(k, depth + 1), self.value(v, depth + 1)]
                for k, v in dict.items(o)]}, obj)
        if _is_routine(obj):
            name = getattr(obj, "__qualname__", None) or getattr(obj, "__name__", None)
            return {"function": name if isinstance(name, str) else "?"}
        return {"unsupported": _type_name(obj)}

    def inside(self, obj, encode_it, *args):
        self.path.add(id(obj))
        try:
            return encode_it(*args)
        finally:
            self.path.discard(id(obj))

    def np_scalar(self, np, obj):
        dtype = obj.dtype.name
        if dtype not in NUMERIC_DTYPES and obj.dtype.kind in "fc":   # longdouble: as a float
            return self.value(complex(obj) if obj.dtype.kind == "c" else float(obj), 0)
        if dtype not in NUMERIC_DTYPES:
            return {"unsupported": f"numpy.{dtype}"}
        return {"npscalar": {"dtype": dtype, "value": _element(obj.dtype.kind, obj.item())}}

    def ndarray(self, np, arr, depth):
        arr = np.asarray(arr)                            # np.matrix: its plain array
        if arr.dtype.kind in "US":                       # strings: an array of str objects
            arr = arr.astype(object)
        if arr.dtype.kind in "fc" and arr.dtype.name not in NUMERIC_DTYPES:
            arr = arr.astype(complex if arr.dtype.kind == "c" else float)
        dtype = arr.dtype
        shape = [int(n) for n in arr.shape]
        self.count(arr.size)
        if dtype.name in NUMERIC_DTYPES:
            kind = dtype.kind
            flat = arr.ravel(order="C").tolist()
            if kind in "fc":
                data = [_element(kind, v) for v in flat]
            else:
                data = flat
            return {"ndarray": {"dtype": dtype.name, "shape": shape, "data": data}}
        if dtype.kind == "O":
            data = [self.value(v, depth + 1) for v in arr.ravel(order="C").tolist()]
            return {"ndarray": {"dtype": "object", "shape": shape, "data": data}}
        return {"unsupported": f"numpy.ndarray of dtype {dtype.str}"}

    def sympy_top(self, sp, obj, depth):
        try:
            return {"sympy": self.sympy(sp, obj, depth)}
        except _Refused as refused:
            return {"unsupported": str(refused)}

    def sympy(self, sp, obj, depth):
        """One sympy node; an unsupported part makes the whole tree unsupported."""
        if depth >= self.max_depth:
            raise _Refused(f"{_type_name(obj)} (nested deeper than {self.max_depth})")
        self.count(1)
        kids = lambda args: [self.sympy(sp, a, depth + 1) for a in args]  # noqa: E731
        numbers = sp.core.numbers
        for name in NUMBER_SYMBOLS:
            if type(obj) is type(getattr(sp.S, name)):
                return {"S": name}
        if isinstance(obj, (sp.Dummy, sp.Wild)):
            raise _Refused(_type_name(obj))
        if isinstance(obj, sp.Symbol):
            name = sp.Symbol.__dict__["name"].__get__(obj)
            assumptions = dict(obj._assumptions_orig)
            return {"Symbol": {"name": str(name),
                               "assumptions": {str(k): bool(v) for k, v in assumptions.items()}}}
        if isinstance(obj, numbers.Integer):
            return {"Integer": _int_payload(int(obj.p))}
        if isinstance(obj, numbers.Rational):
            return {"Rational": [_int_payload(int(obj.p)), _int_payload(int(obj.q))]}
        if isinstance(obj, numbers.Float):
            sign, man, exp, bits = obj._mpf_
            return {"Float": {"mpf": [int(sign), format(int(man), "x"), int(exp), int(bits)],
                              "precision": int(obj._prec)}}
        if isinstance(obj, sp.Quaternion):
            return {"Quaternion": {"components": kids([obj.a, obj.b, obj.c, obj.d]),
                                   "real_field": bool(obj.real_field)}}
        if _is_sympy_matrix(sp, obj):
            rows, cols = obj.shape
            self.count(rows * cols)
            return {"Matrix": {"shape": [int(rows), int(cols)], "data": kids(list(obj)),
                               "mutable": isinstance(obj, sp.MutableDenseMatrix)}}
        for cls, tag in ((sp.Add, "Add"), (sp.Mul, "Mul"), (sp.Pow, "Pow"),
                         (sp.Equality, "Eq")):
            if isinstance(obj, cls):
                return {tag: kids(sp.Basic.args.__get__(obj))}
        for cls, tag in ((sp.sin, "sin"), (sp.cos, "cos")):
            if isinstance(obj, cls):
                return {tag: kids(sp.Basic.args.__get__(obj))[0]}
        raise _Refused(_type_name(obj))


class _Refused(Exception):
    pass


def encode(value, *, max_items=MAX_ITEMS, max_depth=MAX_DEPTH):
    """Encode *value* as JSON-able data in the format of this module.

    Never raises for an unusual value: what the format cannot carry becomes
    ``{"unsupported": description}``.

    Parameters
    ----------
    value : object
        The value to send.
    max_items : int, optional
        Refuse a value of more nodes than this (see the module docstring).
    max_depth : int, optional
        Refuse a value nested deeper than this.

    Returns
    -------
    object
        Data made of dict, list, str, int, float, bool and None only.
    """
    encoder = _Encoder(max_items, max_depth)
    try:
        return encoder.value(value, 0)
    except _TooBig:
        return {"unsupported": f"{_type_name(value)} (more than {max_items} items)"}
    except _Refused as refused:
        return {"unsupported": str(refused)}
    except RecursionError:
        return {"unsupported": f"{_type_name(value)} (nested too deeply)"}
    except Exception as error:  # a value whose methods raise
        return {"unsupported": f"{_type_name(value)} ({type(error).__name__} while reading it)"}


def _module(name):
    import sys
    return sys.modules.get(name)  # a type of a module nobody imported cannot occur


def _is_sympy_matrix(sp, obj):
    return sp is not None and isinstance(obj, (sp.MutableDenseMatrix, sp.ImmutableDenseMatrix))


def _is_routine(obj):
    """A function, a method, or anything else a student can call (``functools.partial``,
    ``np.vectorize``, an object with ``__call__``), but a class."""
    return callable(obj) and not isinstance(obj, type)


def _type_name(obj):
    cls = type(obj)
    module = getattr(cls, "__module__", "")
    name = getattr(cls, "__qualname__", "?")
    full = name if module in ("builtins", None, "") else f"{module}.{name}"
    return str(full)[:200]


def _int_payload(n):
    if n.bit_length() > _BIG_INT_BITS:
        return hex(n)
    return n


def _float_payload(x):
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return x


def _element(kind, v):
    if kind == "f":
        return _float_payload(float(v))
    if kind == "c":
        return [_float_payload(v.real), _float_payload(v.imag)]
    if kind == "b":
        return bool(v)
    return int(v)


# --------------------------------------------------------------------------------------
# decode: runs in the grader


class _Decoder:
    def __init__(self, max_nodes, max_depth):
        self.max_nodes = max_nodes
        self.max_depth = max_depth
        self.nodes = 0

    def count(self, n=1):
        self.nodes += n
        if self.nodes > self.max_nodes:
            raise ValueError(f"the value has more than {self.max_nodes} nodes")

    def depth(self, depth):
        if depth > self.max_depth:
            raise ValueError(f"the value is nested deeper than {self.max_depth}")

    def value(self, data, depth):
        self.count(1)
        self.depth(depth)
        if data is None or data is True or data is False:
            return data
        if type(data) is str:
            self.count(len(data) // 100)
            return data
        tag, payload = _tagged(data, "value")
        if tag == "int":
            return _int(payload, "int")
        if tag == "float":
            return _float(payload, "float")
        if tag == "complex":
            re_, im = _pair(payload, "complex")
            return complex(_float(re_, "complex"), _float(im, "complex"))
        if tag in ("list", "tuple", "set", "frozenset"):
            items = [self.value(v, depth + 1) for v in _list(payload, tag)]
            if tag == "list":
                return items
            if tag == "tuple":
                return tuple(items)
            _hashable(items, tag)
            return set(items) if tag == "set" else frozenset(items)
        if tag == "dict":
            pairs = []
            for pair in _list(payload, "dict"):
                k, v = _pair(pair, "dict entry")
                pairs.append((self.value(k, depth + 1), self.value(v, depth + 1)))
            _hashable([k for k, _ in pairs], "dict key")
            return dict(pairs)
        if tag == "range":
            start, stop, step = _list(payload, "range", length=3)
            start, stop, step = (_int(v, "range") for v in (start, stop, step))
            if step == 0:
                raise ValueError("range step is 0")
            return range(start, stop, step)
        if tag == "npscalar":
            return self.np_scalar(payload)
        if tag == "ndarray":
            return self.ndarray(payload, depth)
        if tag == "sympy":
            return self.sympy(payload, depth + 1)
        if tag == "function":
            return Function(_name(payload, "function name"))
        if tag == "unsupported":
            return Unsupported(_name(payload, "unsupported description"))
        raise ValueError(f"unknown tag {_show(tag)}")

    def np_scalar(self, payload):
        import numpy as np
        fields = _fields(payload, "npscalar", ("dtype", "value"))
        dtype = _dtype(fields["dtype"], allow_object=False)
        return _np_cast(np, dtype, [_element_value(dtype.kind, fields["value"])])[0]

    def ndarray(self, payload, depth):
        import numpy as np
        fields = _fields(payload, "ndarray", ("dtype", "shape", "data"))
        dtype = _dtype(fields["dtype"], allow_object=True)
        shape = _list(fields["shape"], "ndarray shape")
        if len(shape) > 32:
            raise ValueError(f"ndarray has {len(shape)} dimensions (at most 32)")
        size = 1
        for n in shape:
            if type(n) is not int or n < 0:
                raise ValueError(f"ndarray shape {_show(shape)} is not a list of sizes")
            size *= n
            if size > self.max_nodes:
                raise ValueError(f"the value has more than {self.max_nodes} nodes "
                                 f"(an ndarray of shape {_show(shape)})")
        data = _list(fields["data"], "ndarray data")
        if len(data) != size:
            raise ValueError(f"ndarray of shape {tuple(shape)} holds {size} elements, "
                             f"its data {len(data)}")
        if dtype.kind == "O":
            arr = np.empty(size, dtype=object)
            for i, v in enumerate(data):
                arr[i] = self.value(v, depth + 1)
            return arr.reshape(shape)
        self.count(size)
        values = [_element_value(dtype.kind, v) for v in data]
        return _np_cast(np, dtype, values).reshape(shape)

    def sympy(self, node, depth):
        """One sympy node, by the decoder of its tag (`SYMPY_NODES`)."""
        import sympy as sp
        self.count(1)
        self.depth(depth)
        tag, payload = _tagged(node, "sympy node")
        if tag not in SYMPY_NODES:
            raise ValueError(f"unknown sympy node {_show(tag)}")
        return SYMPY_NODES[tag](self, sp, payload, depth)

    def kids(self, items, depth):
        return [self.sympy(item, depth + 1) for item in items]


def _symbol(decoder, sp, payload, depth):
    fields = _fields(payload, "Symbol", ("name", "assumptions"))
    name, assumptions = fields["name"], fields["assumptions"]
    if type(name) is not str:
        raise ValueError(f"Symbol name is not a string: {_show(name)}")
    _name(name, "Symbol name")
    if type(assumptions) is not dict:
        raise ValueError("Symbol assumptions are not an object")
    for key, value in assumptions.items():
        if key not in ASSUMPTIONS:
            raise ValueError(f"unknown Symbol assumption {_show(key)}")
        if type(value) is not bool:
            raise ValueError(f"Symbol assumption {key} is not true or false")
    return _build(lambda: sp.Symbol(name, **assumptions), f"Symbol {_show(name)}")


def _rational(decoder, sp, payload, depth):
    p, q = _pair(payload, "Rational")
    p, q = _int(p, "Rational"), _int(q, "Rational")
    if q == 0:
        raise ValueError("Rational with denominator 0")
    return sp.Rational(p, q)


def _number_symbol(decoder, sp, payload, depth):
    if type(payload) is not str or payload not in NUMBER_SYMBOLS:
        raise ValueError(f"unknown sympy number symbol {_show(payload)}")
    return getattr(sp.S, payload)


def _operation(name, arity=None):
    """The decoder of an operation node: its arguments (``arity`` of them, or a list; 1: the
    payload is the one argument), rebuilt unevaluated."""
    def decode(decoder, sp, payload, depth):
        args = decoder.kids([payload] if arity == 1 else _list(payload, name, length=arity),
                            depth)
        return _build(lambda: getattr(sp, name)(*args, evaluate=False), name)
    return decode


def _matrix(decoder, sp, payload, depth):
    fields = _fields(payload, "Matrix", ("shape", "data", "mutable"))
    rows, cols = _list(fields["shape"], "Matrix shape", length=2)
    if type(rows) is not int or type(cols) is not int or rows < 0 or cols < 0:
        raise ValueError(f"Matrix shape {_show(fields['shape'])} is not two sizes")
    data = _list(fields["data"], "Matrix data")
    if len(data) != rows * cols:
        raise ValueError(f"Matrix of shape ({rows}, {cols}) holds {rows * cols} "
                         f"elements, its data {len(data)}")
    if type(fields["mutable"]) is not bool:
        raise ValueError("Matrix mutable is not true or false")
    cls = sp.MutableDenseMatrix if fields["mutable"] else sp.ImmutableDenseMatrix
    elements = decoder.kids(data, depth)
    return _build(lambda: cls(rows, cols, elements), "Matrix")


def _quaternion(decoder, sp, payload, depth):
    fields = _fields(payload, "Quaternion", ("components", "real_field"))
    a, b, c, d = decoder.kids(_list(fields["components"], "Quaternion components", length=4),
                              depth)
    if type(fields["real_field"]) is not bool:
        raise ValueError("Quaternion real_field is not true or false")
    return _build(lambda: sp.Quaternion(a, b, c, d, real_field=fields["real_field"]),
                  "Quaternion")


SYMPY_NODES = {
    "Symbol": _symbol,
    "Integer": lambda decoder, sp, payload, depth: sp.Integer(_int(payload, "Integer")),
    "Rational": _rational,
    "Float": lambda decoder, sp, payload, depth: _sympy_float(sp, payload),
    "S": _number_symbol,
    "Add": _operation("Add"), "Mul": _operation("Mul"),
    "Pow": _operation("Pow", 2), "Eq": _operation("Eq", 2),
    "sin": _operation("sin", 1), "cos": _operation("cos", 1),
    "Matrix": _matrix,
    "Quaternion": _quaternion,
}
"""The sympy nodes the format knows (see the module's docstring), each with its decoder:
nothing else is ever rebuilt."""

ASSUMPTIONS = (
    "algebraic", "antihermitian", "commutative", "complex", "composite", "even",
    "extended_negative", "extended_nonnegative", "extended_nonpositive", "extended_nonzero",
    "extended_positive", "extended_real", "finite", "hermitian", "imaginary", "infinite",
    "integer", "irrational", "negative", "noninteger", "nonnegative", "nonpositive", "nonzero",
    "odd", "polar", "positive", "prime", "rational", "real", "transcendental", "zero",
)
"""The assumptions a decoded Symbol may carry: sympy's documented predicates of a Symbol."""


def decode(data, *, max_nodes=MAX_ITEMS, max_depth=MAX_DEPTH):
    """Rebuild the value that :func:`encode` encoded, checking the data strictly.

    Parameters
    ----------
    data : object
        Encoded data as parsed from JSON (dict, list, str, int, float, bool, None).
    max_nodes : int, optional
        Refuse data of more nodes than this (see the module docstring for how they count).
    max_depth : int, optional
        Refuse data nested deeper than this.

    Returns
    -------
    object
        Genuine objects of the types the format names (never a subclass that came from the
        student's kernel); :class:`Unsupported` and :class:`Function` for what the kernel
        could not send.

    Raises
    ------
    ValueError
        The data breaks the format or its limits; the message is one line saying how.
    """
    try:
        return _Decoder(max_nodes, max_depth).value(data, 0)
    except RecursionError:
        raise ValueError("the value is nested too deeply") from None


def _tagged(data, what):
    if type(data) is not dict:
        raise ValueError(f"{what} is a JSON {_json_type(data)}, not a tagged object")
    if len(data) != 1:
        raise ValueError(f"{what} has {len(data)} keys {_show(sorted(map(str, data)))}, "
                         "not exactly one tag")
    ((tag, payload),) = data.items()
    return tag, payload


def _fields(payload, what, names):
    if type(payload) is not dict:
        raise ValueError(f"{what} is a JSON {_json_type(payload)}, not an object")
    if set(payload) != set(names):
        raise ValueError(f"{what} has the fields {_show(sorted(map(str, payload)))}, "
                         f"not {list(names)}")
    return payload


def _list(payload, what, length=None):
    if type(payload) is not list:
        raise ValueError(f"{what} is a JSON {_json_type(payload)}, not a list")
    if length is not None and len(payload) != length:
        raise ValueError(f"{what} has {len(payload)} items, not {length}")
    return payload


def _pair(payload, what):
    return _list(payload, what, length=2)


def _int(payload, what):
    if type(payload) is int:
        return payload
    if type(payload) is str and _HEX_INT.match(payload):
        return int(payload, 16)
    raise ValueError(f"{what} payload {_show(payload)} is not an integer")


def _float(payload, what):
    if type(payload) is float:
        if math.isinf(payload) or math.isnan(payload):
            raise ValueError(f"{what} payload is an out-of-range number")
        return payload
    if type(payload) is int:
        return float(payload)
    if payload == "nan" or payload == "inf" or payload == "-inf":
        return float(payload)
    raise ValueError(f"{what} payload {_show(payload)} is not a number")


def _element_value(kind, v):
    if kind == "b":
        if type(v) is not bool:
            raise ValueError(f"boolean element {_show(v)} is not true or false")
        return v
    if kind in "iu":
        if type(v) is not int:
            raise ValueError(f"integer element {_show(v)} is not an integer")
        return v
    if kind == "f":
        return _float(v, "float element")
    re_, im = _pair(v, "complex element")
    return complex(_float(re_, "complex element"), _float(im, "complex element"))


def _dtype(name, allow_object):
    import numpy as np
    if name == "object" and allow_object:
        return np.dtype(object)
    if type(name) is not str or name not in NUMERIC_DTYPES:
        raise ValueError(f"dtype {_show(name)} is not allowed here")
    return np.dtype(name)


def _np_cast(np, dtype, values):
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        for v in values:
            if not info.min <= v <= info.max:
                raise ValueError(f"element {_show(v)} does not fit in {dtype.name}")
    return np.array(values, dtype=dtype)


def _sympy_float(sp, payload):
    fields = _fields(payload, "Float", ("mpf", "precision"))
    sign, man, exp, bits = _list(fields["mpf"], "Float mpf", length=4)
    precision = fields["precision"]
    if (sign not in (0, 1) or type(sign) is not int or type(man) is not str
            or not _HEX_MANTISSA.match(man) or type(exp) is not int or type(bits) is not int
            or type(precision) is not int or not 1 <= precision <= _MAX_PRECISION
            or not 0 <= bits <= _MAX_PRECISION or abs(exp) > 2**62):
        raise ValueError(f"Float {_show(fields['mpf'])} is not a valid binary float")
    return _build(lambda: sp.Float((sign, man, exp, bits), precision=precision), "Float")


def _build(make, what):
    try:
        return make()
    except (TypeError, ValueError, ArithmeticError, AttributeError) as error:
        raise ValueError(f"{what} could not be built: {one_line(error, 200)}") from None


def _hashable(items, what):
    for item in items:
        try:
            hash(item)
        except TypeError:
            raise ValueError(f"{what} element of type {type(item).__name__} "
                             "is not hashable") from None


def _name(payload, what):
    if type(payload) is not str:
        raise ValueError(f"{what} is a JSON {_json_type(payload)}, not a string")
    if len(payload) > _MAX_NAME:
        raise ValueError(f"{what} is longer than {_MAX_NAME} characters")
    return payload


def _json_type(data):
    return {dict: "object", list: "array", str: "string", int: "integer", float: "number",
            bool: "boolean", type(None): "null"}.get(type(data), type(data).__name__)


def _show(data):
    text = repr(data)
    return text if len(text) <= 60 else text[:57] + "..."


def one_line(text, limit=300):
    """``text`` (or an exception) on one line of at most ``limit`` characters: its whitespace
    collapsed, anything unprintable a space, the rest cut at ``…``; an exception without words
    is its type's name. The one writer of such lines for the grader, the sandbox and its
    runner."""
    if isinstance(text, BaseException):
        text = str(text) or type(text).__name__
    text = "".join(ch if ch.isprintable() else " " for ch in " ".join(str(text).split()))
    return text if len(text) <= limit else text[:limit - 1] + "…"
