"""The vectorised reader, text answers and phase order: what a coordinator's file can hold."""

import csv

import numpy as np
import pytest

import assessment.table as table_module
from assessment.analysis import analyze
from assessment.answers import SCALES
from assessment.cli import main
from assessment.columns import factorize, factorize_rows
from assessment.phases import order_phases
from assessment.survey import load_survey
from assessment.table import decode, read_table

ITEMS = "item,goal\nQ1,A\nQ2,A\nQ3,B\n"


def write(tmp_path, survey, items=ITEMS, name="survey.csv"):
    s, i = tmp_path / name, tmp_path / "items.csv"
    s.write_text(survey, encoding="utf-8", newline="")
    i.write_text(items, encoding="utf-8")
    return s, i


def test_unquoted_and_quoted_files_read_the_same(tmp_path, monkeypatch):
    rng = np.random.default_rng(3)
    lines = ["student_id,term,phase,Q1,Q2,Q3"]
    for s in range(300):
        for phase in ("pre", "post"):
            cells = [str(v) if v else "" for v in rng.integers(0, 6, 3)]
            lines.append(f" s{s} ,T{s % 3},{phase}," + ",".join(cells))
    text = "\r\n".join(lines[:50]) + "\r\n\r\n,,,,,\r\n" + "\r\n".join(lines[50:])
    plain = tmp_path / "plain.csv"
    plain.write_text(text, newline="")
    quoted = tmp_path / "quoted.csv"
    with open(quoted, "w", newline="") as f:
        writer = csv.writer(f, quoting=csv.QUOTE_ALL, lineterminator="\r\n")
        for line in text.split("\r\n"):
            writer.writerow(line.split(",") if line else [])
    monkeypatch.setattr(table_module, "_BLOCK", 997)      # many blocks, cut mid-file
    a, b = read_table(plain), read_table(quoted)
    assert a.header == b.header
    assert a.lines.tolist() == b.lines.tolist()
    assert a.lines[48:50].tolist() == [50, 53]             # blank and comma-only lines skipped
    for x, y in zip(a.columns, b.columns):
        assert x.tolist() == y.tolist()
    assert a.columns[0][0] == b"s0"                        # cells stripped


def test_a_pipe_reads_as_the_file_does(tmp_path):
    # a pipe cannot be mapped (assessment report <(unzip -p export.zip) reads one)
    import os
    import threading
    survey = "student_id,term,phase,Q1,Q2,Q3\n" + "".join(
        f"s{k},T1,{phase},{k % 5 + 1},{(k + 2) % 5 + 1},\n" for k in range(40) for phase in ("pre", "post"))
    path, _ = write(tmp_path, survey)
    pipe = tmp_path / "pipe"
    os.mkfifo(pipe)
    writer = threading.Thread(target=lambda: pipe.write_text(survey, newline=""))
    writer.start()
    try:
        a = read_table(pipe)
    finally:
        writer.join(timeout=10)
    b = read_table(path)
    assert a.header == b.header and a.lines.tolist() == b.lines.tolist()
    for x, y in zip(a.columns, b.columns):
        assert x.tolist() == y.tolist()


def test_row_with_wrong_cell_count_is_named(tmp_path):
    s, _ = write(tmp_path, "student_id,term,phase,Q1\na,T,pre,1\na,T,post\n")
    with pytest.raises(ValueError, match=r"survey.csv, row 3: 3 cells but the header has 4"):
        read_table(s)


def test_cells_moved_between_rows_are_still_a_wrong_count(tmp_path):
    # as many delimiters in all as a regular file has, one row long and the next short: the
    # per-line check of regular files must not let it through
    s, _ = write(tmp_path, "student_id,term,phase,Q1\na,T,pre,1,1\na,T,post\n")
    with pytest.raises(ValueError, match=r"survey.csv, row 2: 5 cells but the header has 4"):
        read_table(s)


def test_unpadded_file_reads_as_the_csv_module_does(tmp_path):
    rng = np.random.default_rng(5)
    rows = [[f"s{i}", f"T{i % 4}", ("pre", "post")[i % 2]]
            + [str(v) if v else "" for v in rng.integers(0, 6, 3)] for i in range(400)]
    rows[7][4] = "4.5"                                     # a wider answer column
    text = "student_id,term,phase,Q1,Q2,Q3\n" + "\n".join(",".join(r) for r in rows)
    s, _ = write(tmp_path, text)                            # no final newline
    t = read_table(s)
    expected = list(csv.reader(text.splitlines()))
    assert t.header == expected[0]
    assert [[c[i].decode() for c in t.columns] for i in range(t.n_rows)] == expected[1:]
    assert t.lines.tolist() == list(range(2, 402))


@pytest.mark.parametrize("distinct", [1, 2, 10, 31, 32, 33, 200])
@pytest.mark.parametrize("width", [3, 12])
@pytest.mark.parametrize("ordered", [False, True])      # sorted: few values in the first rows
def test_factorize_agrees_with_numpy_unique(distinct, width, ordered):
    rng = np.random.default_rng(distinct + width)
    names = np.array([f"{'x' * (width - 3)}{v:03d}".encode() for v in range(distinct)])
    column = names[rng.integers(0, distinct, 9000)]
    column = np.sort(column) if ordered else column
    codes, cells = factorize(column)
    uniq, first, inverse = np.unique(column, return_index=True, return_inverse=True)
    assert cells.tolist() == uniq.tolist()
    assert codes.tolist() == inverse.ravel().tolist()
    assert factorize_rows(column)[1].tolist() == first.tolist()      # each value's first row


def test_factorize_of_one_word_cells_orders_them_as_bytes():
    # up to 8 bytes a cell (one word, one sort): the codes follow the bytes' order (prefixes
    # first, UTF-8 bytes above ASCII, an empty cell lowest, 8 full bytes); ids two rows each
    # (pre, post) are runs too short to code by runs
    rng = np.random.default_rng(8)
    names = [b"", b"s1", b"s10", b"s2", b"s9", b"z", "é1".encode(), b"\x7fa", b"abcdefgh",
             b"abcdefg", *(f"s{v}".encode() for v in rng.integers(0, 10**6, 300))]
    column = np.repeat(np.array(names)[rng.integers(0, len(names), 4000)], 2)
    codes, cells = factorize(column)
    uniq, inverse = np.unique(column, return_inverse=True)
    assert cells.dtype == column.dtype and cells.tolist() == uniq.tolist()
    assert codes.tolist() == inverse.ravel().tolist()


@pytest.mark.parametrize("width", [1, 2, 4])
@pytest.mark.parametrize("ordered", [False, True])
def test_factorize_of_narrow_cells_agrees_with_numpy_unique(width, ordered):
    # cells of 1, 2 or 4 bytes are one word that wide: shorter and empty cells, bytes above
    # 127, few values or many, in runs or not, code as np.unique orders the bytes
    rng = np.random.default_rng(width)
    for distinct in (2, 40, 300):
        names = np.unique(np.array([bytes(rng.integers(0, 256, rng.integers(0, width + 1))
                                          .astype(np.uint8)) for _ in range(distinct)],
                                   dtype=f"S{width}"))
        column = names[rng.integers(0, names.size, 6000)]
        column = np.sort(column) if ordered else column
        codes, first = factorize_rows(column)
        uniq, index, inverse = np.unique(column, return_index=True, return_inverse=True)
        assert codes.tolist() == inverse.ravel().tolist()
        assert first.tolist() == index.tolist()


@pytest.mark.parametrize("order", [[b"pre", b"post"], [b"post", b"pre", b"mid"]])
@pytest.mark.parametrize("last", [None, b"pre", b"mid"])
def test_factorize_of_repeating_phases_agrees_with_numpy_unique(order, last):
    # each student's phases in one order, over and over: the first rows' codes repeated; a
    # last row out of the pattern (or a value not among the first rows) is looked up instead
    column = np.array(order * 3000 + ([last] if last else []))
    codes, first = factorize_rows(column)
    uniq, index, inverse = np.unique(column, return_index=True, return_inverse=True)
    assert codes.tolist() == inverse.ravel().tolist()
    assert first.tolist() == index.tolist()


def test_decode_of_ascii_cells_is_each_cells_text():
    # widened byte by byte: an empty cell, a NUL inside a cell, cells as wide as the dtype,
    # a strided view, and a non-ASCII column (the decoder's path) all read as Python decodes
    rng = np.random.default_rng(11)
    words = [b"", b"a\x00b", b"Fall 2008", b"x" * 9, *(bytes(rng.integers(1, 128, rng.integers(
        0, 10)).astype(np.uint8)) for _ in range(300))]
    for cells in (np.array(words), np.array(words)[::3], np.array(words + ["é".encode()])):
        text = decode(cells)
        assert text.tolist() == [c.decode() for c in cells.tolist()]
    assert decode(np.array(words)).dtype == np.array(words).astype(str).dtype     # U9


@pytest.mark.parametrize("prefix", [b"", b"student-0000"])     # one word a cell, or two
def test_factorize_of_short_runs_codes_every_row_as_numpy_unique(prefix):
    # a student's rows one after the other, runs of 1 to 3 rows, a value in several runs
    # (the same id in another term): each run is sorted once, its code repeated over it
    rng = np.random.default_rng(5)
    names = np.array([prefix + f"s{v}".encode() for v in rng.integers(0, 500, 3000)])
    column = np.repeat(names, rng.integers(1, 4, names.size))
    codes, cells = factorize(column)
    uniq, first, inverse = np.unique(column, return_index=True, return_inverse=True)
    assert cells.tolist() == uniq.tolist()
    assert codes.tolist() == inverse.ravel().tolist()
    assert factorize_rows(column)[1].tolist() == first.tolist()      # each value's first row


@pytest.mark.parametrize("prefix", [b"", b"student-0000"])     # one word a cell, or two
def test_factorize_finds_a_value_absent_from_the_first_rows(prefix):
    # neither in long runs nor only values of the first rows: the look-up among those
    # values misses "mid" (first on row 6000), and the column is sorted as np.unique would
    rng = np.random.default_rng(3)
    column = np.array([prefix + b"pre", prefix + b"post"])[rng.integers(0, 2, 9000)]
    column[6000::7] = prefix + b"mid"
    codes, cells = factorize(column)
    uniq, inverse = np.unique(column, return_inverse=True)
    assert cells.tolist() == uniq.tolist() and len(cells) == 3
    assert codes.tolist() == inverse.ravel().tolist()


def test_text_answers_na_marks_and_decimal_numbers(tmp_path):
    text = ("student_id,term,phase,Q1,Q2,Q3\n"
            "a,T,pre,Strongly Disagree,N/A,3\na,T,post,AGREE,-,4.0\n"
            "b,T,pre,neutral,n/a,\nb,T,post,strongly  agree,NA,5\n")
    survey = load_survey(*write(tmp_path, text))
    assert survey.scores.tolist()[0][0] == 1 and survey.scores.tolist()[3][0] == 5
    assert np.isnan(survey.scores[:, 1]).all() and np.isnan(survey.scores[2, 2])
    assert any("agreement scale" in note for note in survey.notes)


def test_labels_of_two_scales_are_refused(tmp_path):
    text = ("student_id,term,phase,Q1,Q2,Q3\n"
            "a,T,pre,Disagree,Agree,3\na,T,post,Somewhat disagree,Agree,4\n")
    with pytest.raises(ValueError, match=r"row 3, column Q1: answer 'Somewhat disagree' and "
                                         r"'(Disagree|Agree)' \(row 2, column Q[12]\) belong to "
                                         r"different scales; give --labels FILE"):
        load_survey(*write(tmp_path, text))


def test_unknown_label_asks_for_a_labels_file_which_then_works(tmp_path):
    text = ("student_id,term,phase,Q1,Q2,Q3\n"
            "a,T,pre,Not at all,A little,1\na,T,post,A lot,Prefer not to say,2\n"
            "b,T,pre,A little,A little,1\nb,T,post,A lot,A lot,3\n")
    s, i = write(tmp_path, text)
    with pytest.raises(ValueError, match=r"row 2, column Q1: answer 'Not at all' is not a "
                                         r"number nor a label .* give --labels FILE"):
        load_survey(s, i)
    labels = tmp_path / "labels.csv"
    labels.write_text("label,value\nnot at all,1\na little,2\nA LOT,3\nPrefer not to say,\n")
    survey = load_survey(s, i, labels=labels, scale=(1, 3))
    assert survey.scores[:, 0].tolist() == [1, 3, 2, 3]
    assert np.isnan(survey.scores[1, 1])


def test_builtin_scales_are_five_points_each():
    for labels in SCALES.values():
        assert sorted(set(labels.values())) == [1, 2, 3, 4, 5]


@pytest.mark.parametrize("names,order", [
    (["Post-test", "Pre-test"], ["Pre-test", "Post-test"]),
    (["post", "pre", "delayed"], ["pre", "post", "delayed"]),
    (["AFTER", "Before"], ["Before", "AFTER"]),
    (["Follow-up", "Baseline"], ["Baseline", "Follow-up"]),
    (["T3", "t1", "T2"], ["t1", "T2", "T3"]),
    (["Week 10", "week_2", "WEEK 5"], ["week_2", "WEEK 5", "Week 10"]),
    (["post survey", "mid-semester", "pre_survey"], ["pre_survey", "mid-semester", "post survey"]),
])
def test_phases_ordered_by_meaning(names, order):
    assert order_phases(names) == order


@pytest.mark.parametrize("names,message", [
    (["Survey A", "Survey B"], r"order in time of phases 'Survey A', 'Survey B' is not known"),
    (["pre", "week 2"], r"mix kinds of names"),
    (["pre", "Before", "post"], r"phases 'pre' and 'Before' have the same place in time"),
])
def test_phases_of_unknown_order_are_refused(names, message):
    with pytest.raises(ValueError, match=message):
        order_phases(names)


def test_post_rows_first_still_give_the_gain_its_sign(tmp_path):
    # the silent wrong result of the issue: post rows first, names unknown to the old rule
    text = ("student_id,term,phase,Q1,Q2,Q3\n"
            "a,T,Post-test,5,5,5\nb,T,Post-test,4,5,4\nc,T,Post-test,5,4,4\n"
            "a,T,Pre-test,2,3,2\nb,T,Pre-test,3,3,3\nc,T,Pre-test,2,2,3\n")
    row = analyze(load_survey(*write(tmp_path, text))).row("T", "A")
    assert row["mean_diff"] == pytest.approx(np.mean([5, 4.5, 4.5]) - np.mean([2.5, 3, 2]))
    assert row["mean_diff"] > 0


def test_cli_names_unknown_phases_and_the_option(tmp_path, capsys):
    text = "student_id,term,phase,Q1\na,T,second,5\na,T,first,2\n"
    s, i = write(tmp_path, text, items="item,goal\nQ1,A\n")
    code = main(["report", str(s), "--items", str(i), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err
    assert "phases 'second', 'first' is not known" in err and '--phases "second,first"' in err


def test_term_given_for_a_file_without_term_column(tmp_path):
    text = "student_id,phase,Q1,Q2,Q3\na,pre,1,2,3\na,post,3,3,3\nb,pre,2,2,2\nb,post,4,4,4\n"
    survey = load_survey(*write(tmp_path, text), term="Fall 2024")
    assert survey.terms == ["Fall 2024"]
    with pytest.raises(ValueError, match=r"missing column 'term' \(give --term VALUE"):
        load_survey(*write(tmp_path, text))


def test_term_named_pooled_does_not_collide_with_the_pooled_block(tmp_path):
    lines = ["student_id,term,phase,Q1,Q2,Q3"]
    rng = np.random.default_rng(1)
    for term in ("pooled", "Fall"):
        for s in range(6):
            lines += [f"s{s},{term},pre," + ",".join(map(str, rng.integers(1, 4, 3))),
                      f"s{s},{term},post," + ",".join(map(str, rng.integers(3, 6, 3)))]
    a = analyze(load_survey(*write(tmp_path, "\n".join(lines) + "\n")))
    term_row, pooled_row = a.row("pooled", "A"), a.row("pooled", "A", pooled=True)
    assert (term_row["n"], pooled_row["n"]) == (6, 12)
    assert a.terms == ["pooled", "Fall"]


def test_goal_without_items_is_a_note(tmp_path):
    text = "student_id,term,phase,Q1,Q2\na,T,pre,1,2\na,T,post,3,3\nb,T,pre,2,2\nb,T,post,4,4\n"
    a = analyze(load_survey(*write(tmp_path, text)))
    assert a.goals == ["A"]
    assert any("goal 'B': none of its items (Q3)" in note for note in a.notes)


@pytest.mark.parametrize("missing", [0.1, 0.0])
def test_item_table_against_pandas_groupby(tmp_path, missing):
    import pandas as pd

    from assessment.items import item_table

    rng = np.random.default_rng(21)
    lines = ["student_id,term,phase,Q1,Q2,Q3"]
    for s in range(40):
        for term in ("F1", "F2"):
            for phase in ("post", "pre"):
                cells = [str(v) if rng.random() >= missing else ""
                         for v in rng.integers(1, 6, 3)]
                lines.append(f"s{s},{term},{phase}," + ",".join(cells))
    s, i = write(tmp_path, "\n".join(lines) + "\n")
    header, rows = item_table(load_survey(s, i))
    frame = pd.read_csv(s)
    for term, goal, item, pre, post, n_pre, n_post in rows:
        for phase, cell, n in (("pre", pre, n_pre), ("post", post, n_post)):
            x = frame[(frame.term == term) & (frame.phase == phase)][item].dropna()
            assert cell == f"{x.mean():.2f} ({x.std(ddof=1):.2f})" and int(n) == len(x)
    assert header[3:5] == ["pre M (SD)", "post M (SD)"]
