"""Real survey exports as they come: Google Forms, Qualtrics, Canvas (fixtures in
``tests/assessment_exports/``, described in ``docs/assessment.md``).

Expected values are computed here from the raw files with the ``csv`` module and a hand-written
label table, then scipy's paired t test: independent of the package's reader.
"""

import csv
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as st

from assessment.cli import main

EXPORTS = Path(__file__).parent / "assessment_exports"
SCORE = {"strongly disagree": 1, "disagree": 2, "somewhat disagree": 2, "neutral": 3,
         "neither agree nor disagree": 3, "agree": 4, "somewhat agree": 4, "strongly agree": 5}


def expected(rows, id_col, phase_of, item_cols, goal_items):
    """Per goal: the complete students' (pre, post) goal means, computed the plain way."""
    data = {}
    for row in rows:
        answers = [row[c].strip().lower() for c in item_cols]
        data[(row[id_col], phase_of(row))] = {
            c: (SCORE[a] if a in SCORE else np.nan) for c, a in zip(item_cols, answers)}
    ids = sorted({sid for sid, _ in data})
    out = {}
    for goal, cols in goal_items.items():
        pairs = []
        for sid in ids:
            if (sid, "pre") in data and (sid, "post") in data:
                pre = [data[sid, "pre"][c] for c in cols]
                post = [data[sid, "post"][c] for c in cols]
                if not np.isnan(pre + post).any():
                    pairs.append((np.mean(pre), np.mean(post)))
        out[goal] = np.array(pairs)
    return out


def run(tmp_path, *args):
    out = tmp_path / "out"
    assert main(["-q", "report", *map(str, args), "--out", str(out)]) == 0
    return json.loads((out / "report.json").read_text()), out


def check(report, want):
    goals = {g["goal"]: g for g in report["terms"][0]["goals"]}
    assert set(goals) == set(want)
    for goal, pairs in want.items():
        g = goals[goal]
        assert g["n"] == len(pairs)
        assert g["pre_mean"] == pytest.approx(pairs[:, 0].mean(), rel=1e-12)
        assert g["post_mean"] == pytest.approx(pairs[:, 1].mean(), rel=1e-12)
        t = st.ttest_rel(pairs[:, 1], pairs[:, 0])
        assert g["F"] == pytest.approx(t.statistic**2, rel=1e-9)
        assert g["p"] == pytest.approx(t.pvalue, rel=1e-9)


def goal_columns(items_file):
    with open(items_file, newline="") as f:
        goals = {}
        for r in csv.DictReader(f):
            goals.setdefault(r["goal"], []).append(r["item"])
    return goals


def test_google_forms_export(tmp_path):
    survey, items = EXPORTS / "google_forms.csv", EXPORTS / "google_forms_items.csv"
    report, out = run(tmp_path, survey, "--items", items, "--term", "Fall 2024",
                      "--phase-column", "Which survey is this?", "--duplicates", "last")
    with open(survey, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    last = {}
    for row in rows:                    # --duplicates last: the later submission wins
        last[row["Email Address"], row["Which survey is this?"]] = row
    goals = goal_columns(items)
    want = expected(last.values(), "Email Address",
                    lambda r: "pre" if r["Which survey is this?"].startswith("Pre") else "post",
                    [c for cols in goals.values() for c in cols], goals)
    check(report, want)
    # phases ordered by meaning although the post responses come first in the file
    text = (out / "report.md").read_text()
    assert "Phases: Pre-course survey, Post-course survey." in text
    assert "left out 2 column(s) not in the item map: Timestamp, Anything else" in text
    excluded = list(csv.reader((out / "excluded.csv").open()))
    assert ["lito@g.clemson.edu", "Fall 2024", "no answers in phase Post-course survey"] in excluded
    assert any(r[0] == "bruiz@g.clemson.edu" and "row 14" in r[2] for r in excluded)


def test_google_forms_duplicate_is_an_error_by_default(tmp_path, capsys):
    code = main(["report", str(EXPORTS / "google_forms.csv"), "--items",
                 str(EXPORTS / "google_forms_items.csv"), "--out", str(tmp_path / "o"),
                 "--term", "Fall 2024", "--phase-column", "Which survey is this?"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1
    assert "google_forms.csv, row 16, column student_id: student 'bruiz@g.clemson.edu'" in err[0]
    assert "(first on row 14; --duplicates first|last keeps one)" in err[0]


def qualtrics_rows(path):
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert rows[1]["Q1_1"].startswith('{"ImportId"')
    return rows[2:]                      # question text and ImportId rows


def test_qualtrics_exports(tmp_path):
    pre, post, items = (EXPORTS / n for n in ("qualtrics_pre.csv", "qualtrics_post.csv",
                                              "qualtrics_items.csv"))
    report, out = run(tmp_path, pre, post, "--items", items, "--term", "Fall 2024",
                      "--phase", "pre", "--phase", "post")
    rows = ([dict(r, _phase="pre") for r in qualtrics_rows(pre)]
            + [dict(r, _phase="post") for r in qualtrics_rows(post)])
    goals = goal_columns(items)
    check(report, expected(rows, "RecipientEmail", lambda r: r["_phase"],
                           [c for cols in goals.values() for c in cols], goals))
    text = (out / "report.md").read_text()
    assert "skipped its question-text row 2 and ImportId row 3" in text
    assert "golsen@clemson.edu | Fall 2024 | no answers in phase pre" in text


def test_canvas_student_analysis_exports(tmp_path):
    pre, post, items = (EXPORTS / n for n in ("canvas_pre.csv", "canvas_post.csv",
                                              "canvas_items.csv"))
    report, out = run(tmp_path, pre, post, "--items", items, "--term", "Fall 2024",
                      "--phase", "pre", "--phase", "post")
    rows = []
    for path, phase in ((pre, "pre"), (post, "post")):
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.reader(f)
            header = next(reader)
            for cells in reader:
                rows.append({**dict(zip(header, cells)), "_phase": phase})
    goals = goal_columns(items)
    question = {h.split(":")[0]: h for h in header if ":" in h}
    goals = {g: [question[q] for q in qs] for g, qs in goals.items()}
    check(report, expected(rows, "id", lambda r: r["_phase"],
                           [c for cols in goals.values() for c in cols], goals))
    text = (out / "report.md").read_text()
    assert "student_id from column 'id'" in text
    assert "0.0, 0.0" in text               # the points columns are left out, by name


def test_strict_columns_refuses_the_timestamp(tmp_path, capsys):
    code = main(["report", str(EXPORTS / "google_forms.csv"), "--items",
                 str(EXPORTS / "google_forms_items.csv"), "--out", str(tmp_path / "o"),
                 "--term", "F24", "--phase-column", "Which survey is this?", "--strict-columns"])
    err = capsys.readouterr().err
    assert code == 2 and "google_forms.csv, row 1, column Timestamp: column 'Timestamp' is " \
                         "not in the item map" in err


def test_export_without_phase_names_the_option(tmp_path, capsys):
    code = main(["report", str(EXPORTS / "canvas_pre.csv"), "--items",
                 str(EXPORTS / "canvas_items.csv"), "--out", str(tmp_path / "o"),
                 "--term", "F24"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.count("\n") == 0
    assert "canvas_pre.csv, row 1: missing column 'phase' (give --phase VALUE" in err
