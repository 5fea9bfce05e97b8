"""Strict wire format between the trusted parent and the sandboxed student process.

Values travel as tagged JSON objects; nothing is ever unpickled. The parent encodes
case inputs with :func:`encode_value` and decodes the sandbox's answers with
:func:`decode_value`, which accepts only the shapes listed below and rejects
anything else with :class:`~grader.errors.ProtocolError`.

========== =========================================================
tag ``t``  payload
========== =========================================================
``none``   nothing
``bool``   ``v``: JSON true/false
``int``    ``v``: decimal string (at most 4000 digits)
``float``  ``v``: :meth:`float.hex` string (``nan``, ``inf`` allowed)
``str``    ``v``: string
``array``  ``dtype`` (``<f8``, ``<i8``, ``|b1``), ``shape``, ``data`` (base64)
``list``   ``v``: list of tagged values
``dict``   ``v``: list of ``[key, tagged value]`` pairs, keys strings
``unsup``  ``type``: name of a Python type the sandbox refused to encode
========== =========================================================

Examples
--------
>>> import numpy as np
>>> decode_value(encode_value(np.array([1.5, 2.0])))
array([1.5, 2. ])
>>> decode_value(encode_value(float("nan")))
nan
>>> decode_message('{"op": "ready"}')
{'op': 'ready'}
"""

import base64
import binascii
import json
import math
import re
from dataclasses import dataclass

import numpy as np

from .errors import ProtocolError

__all__ = [
    "Unsupported",
    "encode_value",
    "decode_value",
    "encode_message",
    "decode_message",
    "MAX_ELEMENTS",
    "MAX_DEPTH",
    "MAX_STRING",
    "ARRAY_DTYPES",
    "MAX_VALUE_ELEMENTS",
    "short_text",
    "clean_text",
]

MAX_ELEMENTS = 2_000_000
"""Largest number of array elements (or list items) accepted in one value."""
MAX_DEPTH = 8
"""Deepest nesting of lists and dicts accepted."""
MAX_STRING = 100_000
"""Longest string accepted [characters]."""
MAX_VALUE_ELEMENTS = 2_000_000
"""The most array elements and list items one decoded value may hold, all its parts
together, so that a list of many large arrays is refused before any of them is held."""
MAX_INT_DIGITS = 4000
MAX_TOKENS = 600_000
"""Most separators and containers (``,`` ``[`` ``{``) in one message: parsing a message
costs the parent memory and time in proportion to its number of JSON values, so this
bounds both (about 150 MiB and 1 s at worst). Arrays travel as base64 and are not
affected; a plain list answer can hold about 200 000 numbers per question."""
ARRAY_DTYPES = {"<f8": np.float64, "<i8": np.int64, "|b1": np.bool_}


@dataclass(frozen=True)
class Unsupported:
    """A value of a type the sandbox would not encode (for example a generator).

    Parameters
    ----------
    type_name : str
        Name of the offending type, as reported by the sandbox.
    """

    type_name: str


def encode_value(value):
    """Encode a trusted Python value (case input or expected output) as tagged JSON data.

    Parameters
    ----------
    value : None, bool, int, float, str, numpy array or scalar, list, tuple or dict
        The value.

    Returns
    -------
    dict
        Tagged, JSON-serialisable representation.

    Raises
    ------
    ProtocolError
        For an unsupported type.
    """
    if value is None:
        return {"t": "none"}
    if isinstance(value, (bool, np.bool_)):
        return {"t": "bool", "v": bool(value)}
    if isinstance(value, (int, np.integer)):
        return {"t": "int", "v": str(int(value))}
    if isinstance(value, (float, np.floating)):
        return {"t": "float", "v": float(value).hex()}
    if isinstance(value, str):
        return {"t": "str", "v": value}
    if isinstance(value, Unsupported):
        return {"t": "unsup", "type": value.type_name}
    if isinstance(value, np.ndarray):
        return _encode_array(value)
    if isinstance(value, (list, tuple)):
        return {"t": "list", "v": [encode_value(v) for v in value]}
    if isinstance(value, dict):
        return {"t": "dict", "v": [[str(k), encode_value(v)] for k, v in value.items()]}
    raise ProtocolError(f"cannot encode a value of type {type(value).__name__}")


def _encode_array(value):
    if value.dtype.kind == "b":
        arr, tag = value.astype(np.bool_), "|b1"
    elif value.dtype.kind in "iu":
        arr, tag = value.astype("<i8"), "<i8"
    elif value.dtype.kind == "f":
        arr, tag = value.astype("<f8"), "<f8"
    else:
        raise ProtocolError(f"cannot encode an array of dtype {value.dtype}")
    data = base64.b64encode(np.ascontiguousarray(arr).tobytes()).decode("ascii")
    return {"t": "array", "dtype": tag, "shape": list(arr.shape), "data": data}


def _keys(obj, required, where):
    if not isinstance(obj, dict) or set(obj) != set(required):
        raise ProtocolError(f"{where}: expected an object with keys {sorted(required)}")


def decode_value(obj, *, _depth=0, _budget=None):
    """Decode tagged JSON data received from the sandbox, strictly.

    Parameters
    ----------
    obj : object
        Output of :func:`json.loads` for one value.

    Returns
    -------
    None, bool, int, float, str, numpy.ndarray, list, dict or Unsupported

    Raises
    ------
    ProtocolError
        For any shape not in the table of the module docstring, or over a size limit
        (:data:`MAX_VALUE_ELEMENTS` for the whole value).
    """
    budget = [MAX_VALUE_ELEMENTS] if _budget is None else _budget
    if _depth > MAX_DEPTH:
        raise ProtocolError(f"value nested deeper than {MAX_DEPTH} levels")
    if not isinstance(obj, dict) or not isinstance(obj.get("t"), str):
        raise ProtocolError("value must be an object with a string tag 't'")
    tag = obj["t"]
    if tag == "none":
        _keys(obj, {"t"}, "none")
        return None
    if tag in ("bool", "int", "float", "str"):
        _keys(obj, {"t", "v"}, tag)
        return _decode_scalar(tag, obj["v"])
    if tag == "unsup":
        _keys(obj, {"t", "type"}, tag)
        if not isinstance(obj["type"], str) or len(obj["type"]) > 200:
            raise ProtocolError("unsup: 'type' must be a short string")
        return Unsupported(obj["type"])
    if tag == "array":
        _keys(obj, {"t", "dtype", "shape", "data"}, tag)
        return _decode_array(obj, budget)
    if tag == "list":
        _keys(obj, {"t", "v"}, tag)
        items = obj["v"]
        if not isinstance(items, list) or len(items) > MAX_ELEMENTS:
            raise ProtocolError("list: 'v' must be a list of at most MAX_ELEMENTS items")
        _spend(budget, len(items))
        return [decode_value(v, _depth=_depth + 1, _budget=budget) for v in items]
    if tag == "dict":
        _keys(obj, {"t", "v"}, tag)
        return _decode_dict(obj["v"], _depth, budget)
    raise ProtocolError(f"unknown value tag {tag!r}")


def _spend(budget, n):
    budget[0] -= n
    if budget[0] < 0:
        raise ProtocolError(f"value holds more than {MAX_VALUE_ELEMENTS} elements in all")


def _decode_scalar(tag, v):
    if tag == "bool":
        if not isinstance(v, bool):
            raise ProtocolError("bool: 'v' must be true or false")
        return v
    if not isinstance(v, str):
        raise ProtocolError(f"{tag}: 'v' must be a string")
    if tag == "str":
        if len(v) > MAX_STRING:
            raise ProtocolError(f"str: longer than {MAX_STRING} characters")
        return v
    if tag == "int":
        body = v[1:] if v.startswith("-") else v
        if not (0 < len(body) <= MAX_INT_DIGITS and body.isascii() and body.isdigit()):
            raise ProtocolError("int: 'v' must be a decimal integer string")
        return int(v)
    if len(v) > 40:
        raise ProtocolError("float: 'v' too long")
    try:
        return float.fromhex(v)
    except (ValueError, OverflowError):
        raise ProtocolError(f"float: {v!r} is not a hexadecimal float") from None


def _decode_array(obj, budget):
    dtype, shape, data = obj["dtype"], obj["shape"], obj["data"]
    if dtype not in ARRAY_DTYPES:
        raise ProtocolError(f"array: dtype must be one of {sorted(ARRAY_DTYPES)}; got {dtype!r}")
    if (not isinstance(shape, list) or len(shape) > MAX_DEPTH
            or not all(type(n) is int and 0 <= n <= MAX_ELEMENTS for n in shape)):
        raise ProtocolError("array: 'shape' must be a short list of non-negative integers")
    size = math.prod(shape)
    if size > MAX_ELEMENTS:
        raise ProtocolError(f"array: {size} elements exceed the limit of {MAX_ELEMENTS}")
    _spend(budget, size)
    if not isinstance(data, str):
        raise ProtocolError("array: 'data' must be a base64 string")
    try:
        raw = base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise ProtocolError("array: 'data' is not valid base64") from None
    np_dtype = np.dtype(ARRAY_DTYPES[dtype])
    if len(raw) != size * np_dtype.itemsize:
        raise ProtocolError("array: data length does not match shape and dtype")
    return np.frombuffer(raw, dtype=np_dtype).reshape(shape).copy()


def _decode_dict(pairs, depth, budget):
    if not isinstance(pairs, list) or len(pairs) > MAX_ELEMENTS:
        raise ProtocolError("dict: 'v' must be a list of pairs")
    _spend(budget, len(pairs))
    out = {}
    for pair in pairs:
        if not (isinstance(pair, list) and len(pair) == 2 and isinstance(pair[0], str)):
            raise ProtocolError("dict: each item must be a [string key, value] pair")
        if pair[0] in out:
            raise ProtocolError(f"dict: duplicate key {pair[0]!r}")
        out[pair[0]] = decode_value(pair[1], _depth=depth + 1, _budget=budget)
    return out


def encode_message(message):
    """Serialise one protocol message (a dict) as a single line of JSON, newline included.

    Parameters
    ----------
    message : dict
        The message.

    Returns
    -------
    bytes
    """
    return (json.dumps(message, allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")


def _reject_constant(name):
    raise ProtocolError(f"JSON constant {name} is not allowed")


def _no_duplicates(pairs):
    out = {}
    for key, value in pairs:
        if key in out:  # the key is not echoed: it is the sandbox's text
            raise ProtocolError("duplicate key in message")
        out[key] = value
    return out


def decode_message(line):
    """Parse one line received from the sandbox, strictly.

    Parameters
    ----------
    line : str or bytes
        One line of JSON.

    Returns
    -------
    dict
        The message; it always has a string ``op``.

    Raises
    ------
    ProtocolError
        For invalid UTF-8 or JSON, NaN/Infinity tokens, duplicate keys, no ``op``, or more
        than ``MAX_TOKENS`` values.
    """
    raw = line if isinstance(line, bytes) else line.encode("utf-8", "surrogatepass")
    if raw.count(b",") + raw.count(b"[") + raw.count(b"{") > MAX_TOKENS:
        raise ProtocolError(f"message holds more than {MAX_TOKENS} JSON values")
    if isinstance(line, bytes):
        try:
            line = line.decode("utf-8")
        except UnicodeDecodeError:
            raise ProtocolError("message is not valid UTF-8") from None
    try:
        obj = json.loads(line, parse_constant=_reject_constant, object_pairs_hook=_no_duplicates)
    except json.JSONDecodeError as exc:
        raise ProtocolError(f"message is not valid JSON: {exc.msg}") from None
    except RecursionError:
        raise ProtocolError("message nested too deeply") from None
    except ProtocolError:
        raise
    except ValueError:  # an integer beyond the interpreter's digit limit
        raise ProtocolError("message holds a number too long to read") from None
    if not isinstance(obj, dict) or not isinstance(obj.get("op"), str):
        raise ProtocolError("message must be an object with a string 'op'")
    if SURROGATE_RE.search(raw):
        try:
            obj = _escape_surrogates(obj)
        except RecursionError:
            raise ProtocolError("message nested too deeply") from None
    return obj


SURROGATE_RE = re.compile(rb"\\u[dD][89a-fA-F][0-9a-fA-F]{2}")
"""A JSON escape of a UTF-16 surrogate: a lone one would make the text unwritable as UTF-8."""


def clean_text(text):
    """Return ``text`` with lone surrogates written out as ``\\udXXX`` (always encodable).

    Parameters
    ----------
    text : str
        Text decoded from JSON, which may hold ``\\ud800`` escapes.

    Returns
    -------
    str
        The same text, encodable as UTF-8.

    Examples
    --------
    >>> clean_text("ok \\ud800")
    'ok \\\\ud800'
    """
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def short_text(value, limit):
    """Return a string a student sent, bounded and encodable; a non-string gives ``""``.

    Parameters
    ----------
    value : object
        Decoded JSON data from the sandbox.
    limit : int
        Characters kept at most.

    Returns
    -------
    str
    """
    return clean_text(value[:limit]) if isinstance(value, str) else ""


def _escape_surrogates(obj):
    if isinstance(obj, str):
        return clean_text(obj)
    if isinstance(obj, list):
        return [_escape_surrogates(v) for v in obj]
    if isinstance(obj, dict):
        return {clean_text(k): _escape_surrogates(v) for k, v in obj.items()}
    return obj
