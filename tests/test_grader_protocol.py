"""The strict wire format: round trips, and rejection of everything else."""

import base64

import numpy as np
import pytest

from grader.errors import ProtocolError
from grader.protocol import Unsupported, decode_message, decode_value, encode_message, encode_value


@pytest.mark.parametrize("value", [None, True, 3, -2**70, 1.5, float("inf"), "s", [1.0, "a"], {"k": 2}])
def test_plain_values_round_trip(value):
    assert decode_value(encode_value(value)) == value


def test_arrays_round_trip_bit_for_bit():
    arr = np.array([[0.1, np.nan], [-np.inf, 1e-300]])
    back = decode_value(encode_value(arr))
    assert back.shape == (2, 2) and np.array_equal(back, arr, equal_nan=True)


def test_unsupported_round_trips():
    assert decode_value({"t": "unsup", "type": "generator"}) == Unsupported("generator")


@pytest.mark.parametrize("obj, match", [
    ({"t": "float", "v": 1.5}, "must be a string"),
    ({"t": "float", "v": "1.5e3x"}, "hexadecimal"),
    ({"t": "int", "v": "12a"}, "decimal"),
    ({"t": "bool", "v": 1}, "true or false"),
    ({"t": "pickle", "v": "gASV"}, "unknown value tag"),
    ({"t": "none", "extra": 1}, "keys"),
    ({"t": "array", "dtype": "|O", "shape": [1], "data": ""}, "dtype"),
    ({"t": "array", "dtype": "<f8", "shape": [3], "data": base64.b64encode(b"\0" * 8).decode()}, "length"),
    ({"t": "array", "dtype": "<f8", "shape": [2000, 2000], "data": ""}, "exceed"),
    ({"t": "array", "dtype": "<f8", "shape": [-1], "data": ""}, "non-negative"),
    ({"t": "array", "dtype": "<f8", "shape": [1], "data": "!!"}, "base64"),
    ({"t": "dict", "v": [["a", {"t": "none"}], ["a", {"t": "none"}]]}, "duplicate"),
    ("not an object", "tag"),
])
def test_malformed_values_are_rejected(obj, match):
    with pytest.raises(ProtocolError, match=match):
        decode_value(obj)


def test_deep_nesting_is_rejected():
    obj = {"t": "none"}
    for _ in range(20):
        obj = {"t": "list", "v": [obj]}
    with pytest.raises(ProtocolError, match="deeper"):
        decode_value(obj)


@pytest.mark.parametrize("line, match", [
    (b'{"op": "x", "op": "y"}', "duplicate"),
    (b'{"op": "x", "v": NaN}', "constant"),
    (b'\xff\xfe', "UTF-8"),
    (b'{"op": 3}', "string 'op'"),
    (b'[1, 2]', "string 'op'"),
    (b'{"op": "x"', "JSON"),
])
def test_malformed_messages_are_rejected(line, match):
    with pytest.raises(ProtocolError, match=match):
        decode_message(line)


def test_messages_are_single_lines():
    data = encode_message({"op": "x", "s": "a\nb"})
    assert data.count(b"\n") == 1 and decode_message(data) == {"op": "x", "s": "a\nb"}


# --- the sandbox's encoder: a whole value's size is bounded over every level ---------------

def test_a_billion_leaf_answer_is_refused_as_a_whole_within_its_budget():
    from grader.worker import _MAX_OBJECTS, encode_answer
    row = [0.0] * 1000
    billion = [[row] * 1000] * 1000            # 10**9 leaves, 3 MB of memory: shared rows
    assert encode_answer(billion) == {"t": "unsup", "type": "sequence too long"}
    fits = encode_answer([0.5] * (_MAX_OBJECTS - 1))       # the list and its items: all counted
    assert fits["t"] == "list" and decode_value(fits)[-1] == 0.5
    assert encode_answer([0.5] * (_MAX_OBJECTS + 1))["t"] == "unsup"


def test_arrays_share_one_element_budget_per_value_as_the_parent_counts_it():
    from grader.worker import _MAX_ITEMS, encode_answer
    first = np.zeros(_MAX_ITEMS * 3 // 4)
    ok = encode_answer([first, np.ones(_MAX_ITEMS // 4 - 2)])      # the list's 2 items count
    assert [v["t"] for v in ok["v"]] == ["array", "array"]
    assert decode_value(ok)[1].sum() == _MAX_ITEMS // 4 - 2
    over = encode_answer([first, np.ones(_MAX_ITEMS // 4 - 1)])
    assert over["v"][1] == {"t": "unsup", "type": "array too large"}
