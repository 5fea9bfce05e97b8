"""Canvas and Moodle import files: identifiers from the download names, headers, rows left out."""

import csv
import io
import logging
from datetime import datetime, timezone

import pytest

from grader.cli import main
from grader.exercise import Case, Lab, Question
from grader.grade import grade
from grader.lms import LmsOptions, canvas_csv, lms_identity, moodle_csv
from grader_support import CORPUS_DIR, FULL, LAB_DIR, hostile_notebook, write_notebook

LAB = Lab(name="demo", title="Lab 9: Demo", questions=[Question("q1", function="f", points=14, reference=abs,
                                                                   public=[Case(1.0)])])


def _result(student, source, score, status="graded", message=""):
    return {"student": student, "source": source, "score": score, "max_score": 14.0, "status": status,
            "message": message}


RESULTS = [
    _result("doejane_12345", "dl/doejane_12345_67890_lab1.ipynb", 7.0),
    _result("roezoe_222", "dl.zip:roezoe_LATE_222_1_lab1.ipynb", 14.0),
    _result("badcase_333", "dl/badcase_333_2_lab1.ipynb", 0.0, "error", "invalid JSON at line 1 column 2"),
    _result("Jane Doe_77", "m/Jane Doe_77_assignsubmission_file_/lab1.ipynb", 10.5),
    _result("=cmd()_78", "m/=cmd()_78_assignsubmission_file_/lab1.ipynb", 3.0),
    _result("alice", "alice.ipynb", 12.0),
]


def _rows(text):
    return list(csv.reader(io.StringIO(text)))


@pytest.mark.parametrize("student, source, expected", [
    ("doejane_12345", "a/b/doejane_12345_67890_lab1.ipynb", ("canvas", "12345", "doejane")),
    ("doejane_12345", "x.zip:doejane_LATE_12345_67890_lab1.ipynb", ("canvas", "12345", "doejane")),
    ("Jane Doe_77", "m/Jane Doe_77_assignsubmission_file_/sub/lab1.ipynb", ("moodle", "77", "Jane Doe")),
    ("alice", "given/alice/lab1.ipynb", None),
    # graded under another identity (a folder per student): the file name is not theirs
    ("ann", "given/ann/doejane_12345_67890_lab1.ipynb", None),
])
def test_identifiers_come_from_the_download_names(student, source, expected):
    assert lms_identity(student, source) == expected


def test_canvas_file_has_the_import_header_points_row_and_user_ids(caplog):
    with caplog.at_level(logging.WARNING, logger="grader.lms"):
        rows = _rows(canvas_csv(RESULTS, LAB, LmsOptions(canvas_assignment=4711)))
    assert rows[0] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section", "Lab 9: Demo (4711)"]
    assert rows[1] == ["Points Possible", "", "", "", "", "14"]
    assert rows[2:] == [["doejane", "12345", "", "", "", "7"], ["roezoe", "222", "", "", "", "14"]]
    assert "badcase_333: not graded (invalid JSON at line 1 column 2); left out of the Canvas file" in caplog.text


def test_canvas_rescales_to_the_assignment_points_and_names_the_column_without_id():
    rows = _rows(canvas_csv(RESULTS, LAB, LmsOptions(points=100)))
    assert rows[0][-1] == "Lab 9: Demo" and rows[1][-1] == "100"
    assert [r[-1] for r in rows[2:]] == ["50", "100"]  # 7/14 and 14/14 of 100 points


def test_moodle_worksheet_uses_participant_numbers_and_is_formula_safe():
    when = datetime(2026, 12, 15, 13, 5, tzinfo=timezone.utc)
    rows = _rows(moodle_csv(RESULTS, LAB, LmsOptions(), when=when))
    assert rows[0] == ["Identifier", "Full name", "Grade", "Maximum grade", "Last modified (grade)"]
    assert rows[1:] == [["Participant 77", "Jane Doe", "10.5", "14", "Tuesday, 15 December 2026, 1:05 PM"],
                        ["Participant 78", "'=cmd()", "3", "14", "Tuesday, 15 December 2026, 1:05 PM"]]


def test_no_file_without_lms_downloads():
    plain = [_result("alice", "alice.ipynb", 12.0)]
    assert canvas_csv(plain, LAB, LmsOptions()) is None and moodle_csv(plain, LAB, LmsOptions()) is None


@pytest.mark.parametrize("kwargs, message", [
    ({"canvas_assignment": 0}, "canvas assignment id must be a positive integer; got 0"),
    ({"points": float("nan")}, "LMS points must be a number > 0; got nan"),
])
def test_bad_options_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LmsOptions(**kwargs)


def test_grade_writes_both_files_beside_the_gradebook(tmp_path):
    subs = tmp_path / "download"
    honest = hostile_notebook(CORPUS_DIR / "change_cwd.cells")
    (subs / "Jane Doe_77_assignsubmission_file_").mkdir(parents=True)
    write_notebook(subs / "doejane_12345_67890_example.ipynb", honest)
    write_notebook(subs / "Jane Doe_77_assignsubmission_file_" / "example.ipynb", honest)
    out = tmp_path / "out"
    grade(str(LAB_DIR), [str(subs)], out=out, timeout=3, memory_mb=256, progress=False,
          lms=LmsOptions(canvas_assignment=99))
    total = f"{sum(FULL.values()):g}"
    canvas = _rows((out / "canvas_import.csv").read_text(encoding="utf-8"))
    assert canvas[2] == ["doejane", "12345", "", "", "", total]
    moodle = _rows((out / "moodle_grades.csv").read_text(encoding="utf-8"))
    assert moodle[1][:4] == ["Participant 77", "Jane Doe", total, total]


def test_cli_refuses_a_bad_canvas_id_with_one_line(tmp_path, capsys):
    assert main(["grade", str(LAB_DIR), str(tmp_path), "--out", str(tmp_path / "o"),
                 "--canvas-assignment-id", "-3"]) == 2
    err = capsys.readouterr().err
    assert "canvas assignment id must be a positive integer; got -3" in err and err.count("\n") == 1
