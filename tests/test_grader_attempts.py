"""Self-check attempt logs: what check() writes, hostile logs, the instructor's summary."""

import csv
import hashlib
import importlib.util
import io
import json

import pytest

from grader import check
from grader.assign import assign
from grader.attemptlog import MAX_LOG_BYTES, parse_log, record_attempts
from grader.attempts import find_logs
from grader.grade import grade
from grader.submissions import collect
from grader_support import CORPUS_DIR, LAB_DIR, hostile_notebook, write_notebook

QUESTIONS = {"q1", "q2", "q3", "q4", "q5", "q6"}


def _line(q, passed, cases, t="2026-12-15T10:00:00Z", src="ab12cd34ef56"):
    return json.dumps({"t": t, "q": q, "passed": passed, "cases": cases, "src": src}) + "\n"


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    return assign(str(LAB_DIR), out=tmp_path_factory.mktemp("handout"))["checks"]


def _module(path, text):
    path.write_text(text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


WRONG = "def heat_rate(m_dot, cp, dT):\n    return m_dot + cp + dT\n"
RIGHT = "def heat_rate(m_dot, cp, dT):\n    return m_dot * cp * dT\n"


def test_each_check_appends_exactly_time_question_cases_and_source_hash(handout, tmp_path):
    log = handout.parent / "example.checklog"
    log.unlink(missing_ok=True)
    wrong, right = _module(tmp_path / "wrong.py", WRONG), _module(tmp_path / "right.py", RIGHT)
    check("q3", namespace={"heat_rate": wrong.heat_rate}, checks=str(handout))
    check("q3", namespace={"heat_rate": right.heat_rate}, checks=str(handout))
    check("q3", namespace={}, checks=str(handout))
    lines = [json.loads(x) for x in log.read_text(encoding="utf-8").splitlines()]
    assert [set(x) for x in lines] == [{"t", "q", "passed", "cases", "src"}] * 3
    cases = json.loads(handout.read_text(encoding="utf-8"))
    n = len(next(q for q in cases["questions"] if q["name"] == "q3")["cases"])
    assert [(x["q"], x["passed"], x["cases"]) for x in lines] == [("q3", 0, n), ("q3", n, n), ("q3", 0, 0)]
    # The hash is of the function's source text, computed here from the text itself.
    assert [x["src"] for x in lines] == [hashlib.sha256(WRONG.encode()).hexdigest()[:12],
                                         hashlib.sha256(RIGHT.encode()).hexdigest()[:12], ""]


def test_the_log_stops_at_its_size_limit_and_never_breaks_check(handout, tmp_path):
    full = tmp_path / "example.checklog"
    full.write_bytes(b"x" * MAX_LOG_BYTES)
    results = [{"name": "q1", "function": "f", "status": "missing", "cases": []}]
    assert record_attempts("example", results, {}, folder=tmp_path) is False
    assert full.stat().st_size == MAX_LOG_BYTES
    assert record_attempts("example", results, {}, folder=tmp_path / "no" / "such") is False


@pytest.mark.parametrize("line", [
    b"[" * 200_000,                                                      # parser bomb
    b'{"t": "2026-12-15T10:00:00Z", "q": "q1", "passed": 1, "cases": 1, "src": "ab", "x": 1}',
    b'{"t": "2026-12-15T10:00:00Z", "q": "q9", "passed": 1, "cases": 1, "src": "ab"}',
    b'{"t": "2026-12-15T10:00:00Z", "q": "q1", "passed": 5, "cases": 1, "src": "ab"}',
    b'{"t": "2026-12-15T10:00:00Z", "q": "q1", "passed": true, "cases": 1, "src": "ab"}',
    b'{"t": "2026-12-15T10:00:00Z", "q": "q1", "passed": ' + b"9" * 5000 + b', "cases": 1, "src": "ab"}',
    b'{"t": "yesterday", "q": "q1", "passed": 1, "cases": 1, "src": "ab"}',
    b'{"t": "2026-12-15T10:00:00Z", "q": "q1", "passed": 1, "cases": 1, "src": "<script>"}',
    b"\xff\xfe not utf-8",
    b"null",
])
def test_hostile_lines_are_rejected_one_by_one(line):
    good = _line("q1", 1, 1).encode()
    parsed = parse_log(good + line + b"\n" + good, QUESTIONS)
    assert len(parsed.entries) == 2 and parsed.rejected == 1 and not parsed.truncated


def test_a_huge_log_is_read_only_up_to_its_limit():
    data = _line("q1", 0, 1).encode() * (2 * MAX_LOG_BYTES // len(_line("q1", 0, 1)))
    parsed = parse_log(data, QUESTIONS)
    assert parsed.truncated and parsed.rejected == 0
    assert len(parsed.entries) == MAX_LOG_BYTES // len(_line("q1", 0, 1))


def _class(folder, logs):
    honest = hostile_notebook(CORPUS_DIR / "change_cwd.cells")
    for student, text in logs.items():
        (folder / student).mkdir(parents=True)
        write_notebook(folder / student / "example.ipynb", honest)
        if text is not None:
            (folder / student / "example.checklog").write_bytes(text)
    return folder


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("attempts")
    alice = (_line("q1", 0, 2, "2026-12-15T10:00:00Z") + _line("q1", 1, 2, "2026-12-15T10:05:00Z", "00ff")
             + _line("q1", 2, 2, "2026-12-15T10:09:00Z", "11ee") + _line("q2", 1, 1, "2026-12-15T10:12:00Z")
             + _line("q1", 2, 2, "2026-12-15T10:20:00Z", "11ee")).encode()
    bob = _line("q2", 0, 1).encode() + b"\x00garbage{" * 5_000 + b"\n" + b'{"q": "q1"}\n'
    with_logs = _class(root / "with", {"alice": alice, "bob": bob, "carol": None})
    without = _class(root / "without", {"alice": None, "bob": None, "carol": None})
    outs = []
    for folder in (with_logs, without):
        out = root / f"out-{folder.name}"
        grade(str(LAB_DIR), [str(folder)], out=out, timeout=3, memory_mb=256, progress=False)
        outs.append(out)
    return outs


def test_a_log_never_changes_a_score(graded):
    with_logs, without = graded
    assert (with_logs / "gradebook.csv").read_bytes() == (without / "gradebook.csv").read_bytes()
    def scores(out):  # every result field but the path the notebook was read from
        return [{k: v for k, v in r.items() if k != "source"}
                for r in json.loads((out / "grades.json").read_text())["results"]]
    assert scores(with_logs) == scores(without)


def test_attempts_per_student_and_question_with_tries_before_passing(graded):
    rows = list(csv.DictReader(io.StringIO((graded[0] / "attempts.csv").read_text(encoding="utf-8"))))
    got = {(r["student"], r["question"]): (r["attempts"], r["tries_before_pass"], r["passed_self_check"],
                                           r["versions"]) for r in rows}
    # alice: q1 failed twice, passed on the third check, checked once more; 3 distinct sources.
    assert got == {("alice", "q1"): ("4", "2", "yes", "3"), ("alice", "q2"): ("1", "0", "yes", "1"),
                   ("bob", "q2"): ("1", "", "no", "1")}


def test_summary_lists_the_most_tried_question_first_and_flags_edited_logs(graded):
    text = (graded[0] / "attempts.md").read_text(encoding="utf-8")
    table = [ln for ln in text.splitlines() if ln.startswith("| q") and "question" not in ln]
    assert table[0] == "| q1 | 1 | 4 | 4 | 1 | 2 |" and table[1] == "| q2 | 2 | 2 | 1 | 1 | 0 |"
    assert "2 of 3 students handed in a self-check log" in text
    assert "- bob: 2 lines rejected" in text and "No log: carol." in text


def test_logs_are_matched_by_download_name_or_by_sharing_a_folder(tmp_path):
    flat = tmp_path / "canvas"
    flat.mkdir()
    honest = hostile_notebook(CORPUS_DIR / "change_cwd.cells")
    write_notebook(flat / "doejane_12345_67890_example.ipynb", honest)
    write_notebook(flat / "roezoe_222_1_example.ipynb", honest)
    (flat / "doejane_12345_67891_example.checklog").write_text(_line("q1", 1, 1))
    (flat / "stray.checklog").write_text(_line("q1", 1, 1))
    single = tmp_path / "gradescope"
    single.mkdir()
    write_notebook(single / "lab.ipynb", honest)
    (single / "example.checklog").write_text(_line("q2", 1, 1))
    subs, _ = collect([str(flat), str(single / "lab.ipynb")])
    logs, problems = find_logs([str(flat), str(single / "lab.ipynb")], subs, QUESTIONS)
    assert sorted(logs) == ["doejane_12345", "lab"]
    assert [e["q"] for e in logs["lab"]["entries"]] == ["q2"]
    assert problems == [f"{flat / 'stray.checklog'}: a self-check log that belongs to no graded submission; skipped"]
