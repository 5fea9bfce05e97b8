"""grader.exports.dumps: the results files' JSON, checked against the standard library's."""

import json
import math

from hypothesis import given, settings, strategies as st

from grader.exports import dumps

scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                    st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=8))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=5), st.tuples(inner, inner),
    st.dictionaries(st.text(max_size=5), inner, max_size=5)), max_leaves=40)


@settings(max_examples=300, deadline=None)
@given(values)
def test_dumps_reads_back_as_the_standard_encoder_writes(value):
    text = dumps(value)
    assert text.endswith("\n")
    assert json.loads(text) == json.loads(json.dumps(value))


@settings(max_examples=100, deadline=None)
@given(st.dictionaries(st.text(max_size=5), scalars, min_size=1, max_size=8))
def test_keys_are_sorted_one_a_line_as_json_sorts_them(mapping):
    lines = dumps(mapping).rstrip("\n").split("\n")     # not splitlines: "\x85" is a line end there
    assert lines[0] == "{" and lines[-1] == "}" and len(lines) == len(mapping) + 2
    assert [json.loads("{" + line.rstrip(",") + "}") for line in lines[1:-1]] == \
        [{k: mapping[k]} for k in sorted(mapping)]


def test_a_signal_is_one_line_and_nesting_is_indented_one_space_a_level():
    signal = [math.sin(0.01 * k) for k in range(5000)]
    text = dumps({"cases": [{"args": [signal, 2.5], "name": "long"}], "lab": "x"})
    lines = text.splitlines()
    assert len(lines) == 12
    assert lines[4] == "    " + json.dumps(signal) + ","      # depth 4: {}, cases, case, args
    assert lines[1] == ' "cases": [' and lines[-2] == ' "lab": "x"'


def test_non_string_keys_are_written_as_json_writes_them():
    value = {2: "b", 1: [None], True: 0}
    assert json.loads(dumps({"k": value})) == json.loads(json.dumps({"k": value}))
