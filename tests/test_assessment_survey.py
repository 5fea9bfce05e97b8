"""Loading and validating survey files: every bad input names file, row and column."""

import logging

import numpy as np
import pytest

from assessment.analysis import analyze
from assessment.survey import _first_rows, load_items, load_survey

ITEMS = "item,goal\nQ1,A\nQ2,A\nQ3,B\n"
GOOD = ("student_id,term,phase,Q1,Q2,Q3\n"
        "s1,F08,pre,3,4,2\ns1,F08,post,4,5,4\n"
        "s2,F08,pre,2,2,3\ns2,F08,post,3,4,3\n"
        "s3,F08,pre,4,3,3\ns3,F08,post,5,5,4\n")


@pytest.fixture
def files(tmp_path):
    def make(survey=GOOD, items=ITEMS, encoding="utf-8"):
        s, i = tmp_path / "survey.csv", tmp_path / "items.csv"
        s.write_text(survey, encoding=encoding)
        i.write_text(items, encoding="utf-8")
        return s, i
    return make


def test_wide_survey_loads(files):
    s = load_survey(*files())
    assert s.phases == ["pre", "post"] and s.terms == ["F08"]
    assert s.scores.shape == (6, 3) and s.scores[1].tolist() == [4, 5, 4]


def test_long_layout_gives_the_same_survey(files, tmp_path):
    wide = load_survey(*files())
    lines = ["student_id,term,phase,item,score"]
    for row in GOOD.splitlines()[1:]:
        sid, term, phase, *scores = row.split(",")
        lines += [f"{sid},{term},{phase},Q{j + 1},{v}" for j, v in enumerate(scores)]
    long_path = tmp_path / "long.csv"
    long_path.write_text("\n".join(reversed(lines[1:])) and "\n".join(lines) + "\n")
    long = load_survey(long_path, tmp_path / "items.csv")
    order = np.lexsort((long.phase, long.student))
    order_w = np.lexsort((wide.phase, wide.student))
    assert np.array_equal(long.scores[order], wide.scores[order_w])


@pytest.mark.parametrize("edit,message", [
    (lambda t: t.replace("s2,F08,pre,2,2,3", "s2,F08,pre,2,x,3"),
     r"survey.csv, row 4, column Q2: answer 'x' is not a number nor a label"),
    (lambda t: t.replace("s2,F08,pre,2,2,3", "s2,F08,pre,2,7,3"),
     r"survey.csv, row 4, column Q2: score '7' is outside the scale \[1, 5\]"),
    (lambda t: t.replace("s2,F08,pre,2,2,3", "s2,F08,pre,2,0,3"),
     r"row 4, column Q2: score '0' is outside"),
    (lambda t: t.replace("s2,F08,post,3,4,3", "s1,F08,pre,3,4,3"),
     r"row 5, column student_id: student 's1', term 'F08', phase 'pre' is repeated "
     r"\(first on row 2; --duplicates first\|last keeps one\)"),
    (lambda t: t.replace("s2,F08,pre,2,2,3", ",F08,pre,2,2,3"),
     r"survey.csv, row 4, column student_id: empty student_id cell"),
    (lambda t: t.replace("s3,F08,post,5,5,4", "s3,,post,5,5,4"),
     r"survey.csv, row 7, column term: empty term cell"),
    (lambda t: t.replace("student_id,", "sid,"), r"row 1: missing column 'student_id'"),
    (lambda t: t.replace("Q1,Q2,Q3", "Q7,Q8,Q9"), r"row 1: no column is an item of"),
    (lambda t: t.replace("s3,F08,pre,4,3,3", "s3,F08,pre,4,3"), r"row 6: 5 cells"),
    (lambda t: "", r"survey.csv: the file is empty"),
    (lambda t: t.splitlines()[0] + "\n", r"header but no rows"),
    (lambda t: "\n".join(x for x in t.splitlines() if "post" not in x) + "\n",
     r"column phase: need at least two phases"),
])
def test_bad_survey_raises_with_place(files, edit, message):
    with pytest.raises(ValueError, match=message):
        load_survey(*files(edit(GOOD)))


@pytest.mark.parametrize("duplicates,terms,phases", [
    ("first", ["S09", "F08"], ["pre", "post"]), ("last", ["F08", "S09"], ["pre", "post"])])
def test_terms_and_phases_in_order_of_the_kept_rows(files, duplicates, terms, phases):
    # the first row (term S09, phase post) is repeated later: kept (first) it makes S09 the
    # first term; dropped (last), F08 comes first, as the kept rows read
    text = ("student_id,term,phase,Q1,Q2,Q3\n" "s9,S09,post,3,4,2\n"
            + GOOD.split("\n", 1)[1] + "s9,S09,pre,2,2,2\ns9,S09,post,4,4,4\n")
    s = load_survey(*files(text), duplicates=duplicates)
    assert s.terms == terms and s.phases == phases
    kept = 2 if duplicates == "first" else 10               # the post row kept (file line)
    assert s.row_line[s.term == "S09"].tolist() == sorted([kept, 9])


def test_bad_item_map(files):
    s, i = files(items="item,goal\nQ1,A\nQ1,B\n")
    with pytest.raises(ValueError, match=r"items.csv, row 3, column item: item 'Q1' is already"):
        load_items(i)
    s, i = files(items="item,goal\nQ1,\n")
    with pytest.raises(ValueError, match=r"row 2, column goal: item 'Q1' has no goal"):
        load_items(i)


def test_bom_and_semicolons_are_read_with_a_warning(files, caplog):
    text = "\ufeff" + GOOD.replace(",", ";")
    with caplog.at_level(logging.WARNING):
        s = load_survey(*files(text))
    assert s.scores[0].tolist() == [3, 4, 2]
    assert any("byte-order mark" in r.message for r in caplog.records)
    assert any("';' as the delimiter" in r.message for r in caplog.records)
    assert len(s.notes) == 2


def test_decimal_comma_in_semicolon_file(files):
    text = GOOD.replace(",", ";").replace("s1;F08;pre;3;4;2", "s1;F08;pre;3,5;4;2")
    assert load_survey(*files(text)).scores[0, 0] == 3.5


def test_single_phase_students_and_missing_answers_are_excluded_and_counted(files):
    text = GOOD + "s4,F08,pre,3,3,3\n" + "s5,F08,pre,3,,3\ns5,F08,post,4,4,4\n"
    a = analyze(load_survey(*files(text)))
    goal_a, goal_b = a.row("F08", "A"), a.row("F08", "B")
    assert (goal_a["n"], goal_a["n_incomplete"], goal_a["n_missing"]) == (3, 1, 1)
    assert (goal_b["n"], goal_b["n_incomplete"], goal_b["n_missing"]) == (4, 1, 0)
    assert any("excluded 1 student(s) without every phase and 1 with a missing" in n
               for n in a.notes)


def test_phase_order_pre_mid_post_and_explicit(files):
    text = GOOD.replace("post", "mid") + GOOD.splitlines()[2].replace("post", "zz") + "\n"
    s = load_survey(*files(text), phases=["pre", "mid", "zz"])
    assert s.phases == ["pre", "mid", "zz"]
    with pytest.raises(ValueError, match=r"column phase: phase 'zz' is not one of --phases pre, mid"):
        load_survey(*files(text), phases=["pre", "mid"])
    text = GOOD.replace("s1,F08,post", "s1,F08,mid")
    assert load_survey(*files(text)).phases == ["pre", "mid", "post"]


def test_not_utf8_is_clear(files):
    s, i = files(GOOD.replace("s1", "sé"), encoding="latin-1")
    with pytest.raises(ValueError, match="not UTF-8"):
        load_survey(s, i)


@pytest.mark.parametrize("count", [1, 3, 64, 65, 400])
def test_first_rows_agree_with_numpy_unique(count):
    # up to 64 codes each is searched for (argmax of a comparison), above they are sorted
    rng = np.random.default_rng(count)
    codes = rng.permutation(np.repeat(np.arange(count), 7000 // count + 1))
    expected = [int(np.flatnonzero(codes == c)[0]) for c in range(count)]
    assert _first_rows(codes, count).tolist() == expected


def test_one_file_keeps_its_arrays_and_two_are_stacked(files, tmp_path, monkeypatch):
    # one file: the survey holds the table's own answers and lines (no copy); two files: the
    # rows of both, in file order, each with its file and line
    import assessment.survey as survey_module

    tables = []
    real = survey_module.read_table
    monkeypatch.setattr(survey_module, "read_table",
                        lambda path: tables.append(real(path)) or tables[-1])
    s, i = files()
    one = load_survey(s, i)
    assert one.row_line is tables[0].lines and one.answers.base is tables[0].digits[1].base
    other = tmp_path / "more.csv"
    other.write_text("student_id,term,phase,Q1,Q2,Q3\ns4,F08,pre,1,2,3\ns4,F08,post,2,2,3\n")
    two = load_survey([s, other], i)
    assert two.row_line.tolist() == [2, 3, 4, 5, 6, 7, 2, 3]
    assert two.row_file.tolist() == [0] * 6 + [1] * 2
    assert two.answers[-2:].tolist() == [[1, 2, 3], [2, 2, 3]]
