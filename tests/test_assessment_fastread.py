"""The fast path of the survey reader (assessment.digits) against the careful reader.

The careful reader (``read_table(path, fast=False)``: numpy blocks or Python's csv module) is
the reference: on every shipped CSV and on random files, some in the fast path's layout and
some just outside it, both must give the same table (header, cells, dtypes, lines, notes) and
the same scores, or the same one-line error.
"""

from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest

from assessment.answers import convert_columns, integer_answers
from assessment.errors import InputError
from assessment.survey import load_survey
from assessment.table import read_table
from test_assessment_counted import assert_close

DATA = Path(str(files("assessment") / "data"))
EXPORTS = Path(__file__).parent / "assessment_exports"
FIXTURES = sorted(DATA.glob("*.csv")) + sorted(EXPORTS.rglob("*.csv"))
ITEMS = "item,goal\nQ1,A\nQ2,A\nQ3,B\nQ4,B\n"


def outcome(path, fast):
    """The table read from ``path`` (or the message it raised), and its scores."""
    try:
        t = read_table(path, fast=fast)
    except InputError as exc:
        return str(exc), None, None
    try:
        scores = convert_columns(t, list(range(3, len(t.header))))[0] \
            if len(t.header) > 3 else None
    except InputError as exc:
        scores = str(exc)
    return t, scores, t.digits is not None


def assert_same(path):
    """Both readers give the same table, dtypes, scores or error; returns whether the fast
    path read the file."""
    a, sa, quick = outcome(path, True)
    b, sb, careful = outcome(path, False)
    assert not careful                                   # the reference never takes it
    if isinstance(a, str) or isinstance(b, str):
        assert a == b
        return False
    assert (a.path, a.header, a.notes, a.header_line) == (b.path, b.header, b.notes,
                                                          b.header_line)
    assert a.lines.dtype == b.lines.dtype and a.lines.tolist() == b.lines.tolist()
    assert len(a.columns) == len(b.columns)
    for x, y in zip(a.columns, b.columns):
        assert x.dtype == y.dtype and x.tolist() == y.tolist()
    if isinstance(sa, str) or isinstance(sb, str):
        assert sa == sb
    elif sa is not None:
        np.testing.assert_array_equal(sa, sb)           # nan where both are missing
    return quick


def test_fixtures_read_the_same_by_both_paths():
    assert len(FIXTURES) >= 10
    quick = {p.name: assert_same(p) for p in FIXTURES}
    # the shipped sample survey is in the usual layout: read by the fast path
    assert quick["sample_survey.csv"]
    # quoted exports and map files are not: the careful reader read them
    assert not quick["google_forms.csv"] and not quick["sample_items.csv"]


def _random_file(rng, path):
    """A small survey CSV, in the fast layout or with one of the things that leave it."""
    n_items = int(rng.integers(1, 5))
    rows = int(rng.integers(1, 40))
    ids = [("s" * int(rng.integers(1, 4)) + str(int(rng.integers(0, 10 ** rng.integers(1, 6)))))
           for _ in range(rows)]
    body = [[ids[i], f"T{i % 3}", ("pre", "post")[i % 2]]
            + [str(v) for v in rng.integers(0, 10, n_items)] for i in range(rows)]
    header = ["student_id", "term", "phase"] + [f"Q{j + 1}" for j in range(n_items)]
    change = rng.integers(0, 13)
    r, c = int(rng.integers(0, rows)), int(rng.integers(0, n_items + 3))
    if change == 1:
        body[r][c] = ""                                  # an empty cell
    elif change == 2:
        body[r][c] = " " + body[r][c]                     # padding to strip
    elif change == 3:
        body[r][c] = "Agree"                             # a text answer
    elif change == 4:
        body[r][c] = "12"                                # two digits
    elif change == 5:
        body[r].append("3")                              # a row too long
    elif change == 6:
        body[r][0] = "é" + body[r][0]                    # UTF-8 in a key
    elif change == 11:
        body[r][1] = "Fall 20" + body[r][1]             # an inner space: the cell's own
    delimiter = ";" if change == 7 else ","
    newline = "\r\n" if change == 8 else "\n"
    lines = [delimiter.join(header)] + [delimiter.join(row) for row in body]
    if change == 9:
        lines.insert(1 + r, "")                          # a blank line
    text = newline.join(lines) + ("" if change == 10 else newline * int(rng.integers(1, 3)))
    path.write_bytes(text.encode("utf-8"))


def test_random_files_read_the_same_by_both_paths(tmp_path):
    rng = np.random.default_rng(2026)
    quick = 0
    for k in range(300):
        path = tmp_path / f"s{k}.csv"
        _random_file(rng, path)
        quick += assert_same(path)
    assert 60 < quick < 300                  # both paths were exercised


@pytest.mark.parametrize("chunk", [40, 97, 256])
def test_chunks_of_any_size_read_the_same(tmp_path, monkeypatch, chunk):
    # the fast reader takes whole lines a chunk at a time: chunks of a line or less and
    # of a few lines, ending anywhere, read what one chunk of the whole file reads
    import assessment.digits as digits_module

    rng = np.random.default_rng(chunk)
    paths = [tmp_path / f"s{k}.csv" for k in range(60)]
    for path in paths:
        _random_file(rng, path)
    whole = [outcome(path, True) for path in paths]
    monkeypatch.setattr(digits_module, "_CHUNK", chunk)
    quick = 0
    for path, (a, sa, q) in zip(paths, whole):
        quick += assert_same(path)
        b, sb, r = outcome(path, True)
        assert q == r
        if isinstance(a, str):
            assert a == b
            continue
        assert [x.tolist() for x in a.columns] == [y.tolist() for y in b.columns]
        np.testing.assert_array_equal(sa, sb)
    assert quick > 10


@pytest.mark.parametrize("pair", [b";3", b",/", b",:", b".3", b"3,"])
def test_every_kind_of_bad_answer_pair_leaves_the_fast_path(tmp_path, pair):
    # a tail is delimiter-digit pairs, checked at once as 16-bit words less ",0": another
    # mark, a byte just below "0" or just above "9", or the two swapped each come out above 9
    survey, _ = _survey(tmp_path)
    lines = survey.read_bytes().split(b"\n")
    lines[30] = lines[30][:-4] + pair + lines[30][-2:]
    survey.write_bytes(b"\n".join(lines))
    # the careful reader reads it (or names the row of the wrong length), as the fast one
    assert assert_same(survey) is False


def _survey(tmp_path, bad=None):
    """A 200-row survey in the fast layout, with ``bad`` = (row index, column, cell)."""
    rng = np.random.default_rng(4)
    lines = ["student_id,term,phase,Q1,Q2,Q3,Q4"]
    for s in range(100):
        for phase in ("pre", "post"):
            lines.append(f"s{s},F08,{phase}," + ",".join(map(str, rng.integers(1, 6, 4))))
    if bad is not None:
        row, column, cell = bad
        cells = lines[row].split(",")
        cells[column] = cell
        lines[row] = ",".join(cells)
    survey, items = tmp_path / "survey.csv", tmp_path / "items.csv"
    survey.write_text("\n".join(lines) + "\n")
    items.write_text(ITEMS)
    return survey, items


def test_fast_path_reads_what_the_careful_path_reads(tmp_path):
    survey, items = _survey(tmp_path)
    assert read_table(survey).digits is not None
    quick = load_survey(survey, items)
    expected = np.array([[float(v) for v in line.split(",")[3:]]
                         for line in survey.read_text().splitlines()[1:]])
    np.testing.assert_array_equal(quick.scores, expected)     # parsed with float() here


@pytest.mark.parametrize("cell, message", [
    ("x", r"survey\.csv, row 58, column Q2: answer 'x' is not a number"),
    ("7", r"survey\.csv, row 58, column Q2: score '7' is outside the scale \[1, 5\]"),
    ("", None),
])
def test_bad_cell_is_named_by_row_and_column(tmp_path, cell, message):
    # line 58 of the file is the 57th data row; column 4 is Q2
    survey, items = _survey(tmp_path, bad=(57, 4, cell))
    # '7' is one digit: the fast path reads the file and the conversion names the cell;
    # 'x' and '' leave the fast layout, and the careful reader names it
    assert (read_table(survey).digits is not None) == (cell == "7")
    if message is None:                                   # an empty cell is a missing answer
        assert np.isnan(load_survey(survey, items).scores[56, 1])
        return
    with pytest.raises(InputError, match=message):
        load_survey(survey, items)


def test_whole_analysis_is_the_same_by_both_paths(tmp_path, monkeypatch):
    import assessment.table as table_module
    from assessment.analysis import analyze, to_json_dict

    rng = np.random.default_rng(8)
    lines = ["student_id,term,phase,Q1,Q2,Q3,Q4"]
    for term in ("Fall 2008", "Spring 2009"):
        for s in rng.permutation(150):
            for phase in ("post", "pre"):
                lines.append(f"s{s},{term},{phase}," + ",".join(map(str, rng.integers(1, 6, 4))))
    survey, items = tmp_path / "survey.csv", tmp_path / "items.csv"
    survey.write_text("\n".join(lines) + "\n")
    items.write_text(ITEMS)
    assert read_table(survey).digits is not None
    quick = to_json_dict(analyze(load_survey(survey, items)))
    monkeypatch.setattr(table_module, "scan_digits", lambda *args: None)   # careful only
    assert read_table(survey).digits is None
    # the fast reader's integer answers take the pairs' counts (assessment.counted), the
    # careful reader's float scores every student's: the same statistics to rounding
    assert_close(to_json_dict(analyze(load_survey(survey, items))), quick)



def _big_survey(tmp_path, rows, bad):
    """A survey of ``rows`` data rows in the fast layout, written with numpy (more than the
    careful reader's 16 MB block when ``rows`` is 800,000), with cell ``bad[2]`` in column
    ``bad[1]`` of data row ``bad[0]``."""
    rng = np.random.default_rng(5)
    body = np.full((rows, 9), ord(","), np.uint8)          # ",d,d,d,d\n"
    body[:, 1::2] = rng.integers(1, 6, (rows, 4)) + ord("0")
    body[:, -1] = ord("\n")
    keys = np.char.add(np.char.add("s", (np.arange(rows) // 2).astype(str)),
                       np.where(np.arange(rows) % 2, ",F08,post", ",F08,pre"))
    lines = [k.encode() + b.tobytes() for k, b in zip(keys.tolist(), body)]
    row, column, cell = bad
    cells = lines[row].split(b",")
    cells[column] = cell.encode() + (b"\n" if column == len(cells) - 1 else b"")
    lines[row] = b",".join(cells)
    survey, items = tmp_path / "big.csv", tmp_path / "items.csv"
    survey.write_bytes(b"student_id,term,phase,Q1,Q2,Q3,Q4\n" + b"".join(lines))
    items.write_text(ITEMS)
    return survey, items


@pytest.mark.parametrize("cell, message", [
    ("7", r"big\.csv, row 790002, column Q3: score '7' is outside the scale \[1, 5\]"),
    ("x", r"big\.csv, row 790002, column Q3: answer 'x' is not a number"),
    ("0", r"big\.csv, row 790002, column Q3: score '0' is outside the scale \[1, 5\]"),
])
def test_bad_cell_deep_in_a_big_file_is_named(tmp_path, cell, message):
    # data row 790,000 is file line 790,002, past the first 16 MB; column 6 is Q3. '7' and
    # '0' are digits: the fast reader takes the file, the conversion names the cell; 'x'
    # leaves the fast layout (the answers' min/max check), and the careful reader names it
    survey, items = _big_survey(tmp_path, 800_000, (790_000, 5, cell))
    assert survey.stat().st_size > 1 << 24
    assert (read_table(survey).digits is not None) == (cell != "x")
    with pytest.raises(InputError, match=message):
        load_survey(survey, items)


def test_rows_trading_a_key_delimiter_leave_the_fast_path(tmp_path):
    # one row with a key cell too many and the next with one too few: the file has as many
    # delimiters as the fast layout's n (p - 1), but not p - 1 in each row
    survey, items = _survey(tmp_path)
    lines = survey.read_text().splitlines()
    lines[40] = lines[40].replace(",F08,", ",F,08,", 1)
    lines[41] = lines[41].replace(",F08,", "F08,", 1)
    survey.write_text("\n".join(lines) + "\n")
    assert assert_same(survey) is False
    with pytest.raises(InputError, match=r"survey\.csv, row 41: 8 cells but the header has 7"):
        read_table(survey)


def test_fast_columns_make_answer_cells_only_when_asked(tmp_path):
    # the report reads the answers' values: their text cells are made on first access, and
    # are then the careful reader's, by position, from the end and by slice
    path = tmp_path / "s.csv"
    path.write_text("student_id,term,phase,Q1,Q2,Q3\na,T,pre,3,4,5\na,T,post,1,2,9\n"
                    "b,T,pre,0,5,5\n")
    fast, careful = read_table(path), read_table(path, fast=False)
    assert integer_answers(fast, [3, 4], scale=(0, 9)).tolist() == [[3, 4], [1, 2], [0, 5]]
    assert fast.digits is not None and not fast.columns._cells      # values, not cells
    assert fast.columns[-1].tolist() == careful.columns[-1].tolist() == [b"5", b"9", b"5"]
    assert [c.tolist() for c in fast.columns[2:5]] == [c.tolist() for c in careful.columns[2:5]]
    assert fast.columns[3].dtype == careful.columns[3].dtype
    with pytest.raises(IndexError):
        fast.columns[6]


def test_blanking_masks_are_made_once_per_width_and_cannot_be_written():
    # the table of masks is shared by every chunk: a write through it would blank the cells
    # of every later chunk wrongly, so it is read-only
    from assessment.digits import _blank_past, _masks

    assert _masks(5) is _masks(5)
    with pytest.raises(ValueError):
        _masks(5)[0] = _masks(5)[1]
    rows = np.full((3, 5), ord("x"), dtype=np.uint8)
    _blank_past(rows, np.array([0, 2, 5]))
    assert rows.tolist() == [[0] * 5, [120, 120, 0, 0, 0], [120] * 5]
