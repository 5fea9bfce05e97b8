"""Batch grading: outputs, reveal policy, resume, SIGKILL, bad inputs, LMS downloads, CLI."""

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import pytest

from grader.cli import main
from grader.grade import grade
from grader_support import CORPUS_DIR, FULL, LAB_DIR, honest_cells, hostile_notebook, write_notebook

REPO = Path(__file__).resolve().parents[1]
HIDDEN_VALUES = ["87.125", "0.0371", "64.25", "18.75", "1.375", "3512.5", "87.9375"]


def _honest(path):
    return write_notebook(path, hostile_notebook(CORPUS_DIR / "change_cwd.cells"))


def _wrong(path):
    return write_notebook(path, hostile_notebook(CORPUS_DIR / "nan_inf.cells"))


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    subs = tmp_path_factory.mktemp("subs")
    _honest(subs / "alice.ipynb")
    _wrong(subs / "bob.ipynb")
    (subs / "carol.ipynb").write_text("{not json")
    (subs / "dave.ipynb").write_text(json.dumps({"cells": [], "nbformat": 3}))
    (subs / "erin.ipynb").write_bytes(b'{"cells": [], "nbformat": 4, "x": "\xff"}')
    (subs / "frank.ipynb").write_text(json.dumps({"cells": [{"cell_type": "markdown", "source": "hi"}],
                                                  "nbformat": 4, "metadata": {}}))
    before = {p.name: p.read_bytes() for p in subs.iterdir()}
    out = tmp_path_factory.mktemp("out")
    report = grade(str(LAB_DIR), [str(subs)], out=out, jobs=2, timeout=3, memory_mb=256,
                   gradescope=True, progress=False)
    return report, subs, out, before


def _gradebook(out):
    return list(csv.DictReader(io.StringIO((Path(out) / "gradebook.csv").read_text())))


def test_gradebook_rows_are_sorted_with_points_status_and_message(batch):
    _, _, out, _ = batch
    rows = _gradebook(out)
    assert [r["student"] for r in rows] == ["alice", "bob", "carol", "dave", "erin", "frank"]
    assert list(rows[0]) == ["student", "q1", "q2", "q3", "q4", "q5", "q6", "total", "max", "status", "message"]
    assert rows[0]["total"] == "10" and rows[0]["status"] == "graded"
    assert (rows[1]["q1"], rows[1]["q3"], rows[1]["q4"], rows[1]["total"]) == ("0", "0", "0", "5")
    assert rows[2]["status"] == "error" and "invalid JSON at line 1" in rows[2]["message"]
    assert "nbformat must be 4; got 3" in rows[3]["message"]
    assert "not UTF-8" in rows[4]["message"]
    assert "has no code" in rows[5]["message"]


def test_submissions_are_never_modified(batch):
    _, subs, _, before = batch
    assert {p.name: p.read_bytes() for p in subs.iterdir()} == before


def test_feedback_holds_only_that_students_results_and_no_hidden_values(batch):
    _, _, out, _ = batch
    text = (out / "feedback" / "bob.md").read_text()
    assert "Student: bob" in text and "alice" not in text
    assert "hidden 1: failed (NaN or infinite value)" in text
    assert "public 1 [hot start]: FAILED   inputs (90.0, 20.0, 0.1, 5.0)" in text
    for value in HIDDEN_VALUES:
        assert value not in text


def test_gradescope_results_follow_the_format(batch):
    _, _, out, _ = batch
    res = json.loads((out / "gradescope" / "bob" / "results.json").read_text())
    assert res["score"] == 5.0 and res["visibility"] == "visible"
    first = res["tests"][0]
    assert set(first) == {"name", "score", "max_score", "status", "output", "visibility"}
    assert first["name"] == "q1: newton_temperature (public cases)" and first["status"] == "failed"
    assert all(v not in json.dumps(res) for v in HIDDEN_VALUES)


def test_everything_json_records_seeds_and_hidden_cases(batch):
    _, _, out, _ = batch
    data = json.loads((out / "grades.json").read_text())
    alice = data["results"][0]
    assert isinstance(alice["seed"], int)
    groups = [c["group"] for c in alice["questions"][0]["cases"]]
    assert groups == ["public", "public"] + ["hidden"] * 4


def test_rerun_reuses_results_and_force_regrades_identically(batch, tmp_path):
    report, subs, out, _ = batch
    first = (out / "gradebook.csv").read_text()
    again = grade(str(LAB_DIR), [str(subs)], out=out, timeout=3, memory_mb=256, progress=False)
    assert again.graded == 0 and again.reused == 6
    forced = grade(str(LAB_DIR), [str(subs)], out=out, timeout=3, memory_mb=256, force=True,
                   progress=False)
    assert forced.graded == 6
    assert (out / "gradebook.csv").read_text() == first
    assert [r["seed"] for r in forced.results] == [r["seed"] for r in report.results]


def test_completed_handout_gets_full_marks_and_check_cells_are_inert(tmp_path):
    from grader.assign import assign
    from grader.notebook import cell_source, question_of_cell
    from grader_support import honest_cells
    paths = assign(str(LAB_DIR), out=tmp_path / "handout")
    nb = json.loads(paths["notebook"].read_text())
    honest = honest_cells()
    for cell in nb["cells"]:
        q = question_of_cell(cell_source(cell)) if cell["cell_type"] == "code" else None
        if q:
            cell["source"] = honest[q]
    sub = tmp_path / "student.ipynb"
    sub.write_text(json.dumps(nb))
    (result,) = grade(str(LAB_DIR), [str(sub)], out=tmp_path / "out", timeout=5, memory_mb=256,
                      progress=False).results
    assert result["score"] == 10.0 and result["cells"] == {} and result["status"] == "graded"


def test_lms_downloads_folders_and_zips(tmp_path):
    canvas = tmp_path / "canvas.zip"
    with zipfile.ZipFile(canvas, "w") as zf:
        zf.write(_honest(tmp_path / "a.ipynb"), "doejane_12345_67890_lab1.ipynb")
        zf.write(_wrong(tmp_path / "b.ipynb"), "roesam_LATE_222_333_lab1.ipynb")
        zf.writestr("__MACOSX/._x.ipynb", "junk")
    moodle = tmp_path / "moodle" / "Ann Lee_77_assignsubmission_file_"
    moodle.mkdir(parents=True)
    _honest(moodle / "lab.ipynb")
    empty = tmp_path / "empty"
    empty.mkdir()
    report = grade(str(LAB_DIR), [str(canvas), str(tmp_path / "moodle"), str(empty), str(tmp_path / "nope")],
                   out=tmp_path / "out", timeout=3, memory_mb=256, progress=False)
    assert [r["student"] for r in report.results] == ["Ann Lee_77", "doejane_12345", "roesam_222"]
    assert [r["score"] for r in report.results] == [10.0, 10.0, 5.0]
    assert any("empty: the folder holds no .ipynb notebook" in p for p in report.problems)
    assert any("nope: no such file or folder" in p for p in report.problems)


def test_an_identity_clash_is_reported_and_hurts_neither(tmp_path):
    """Two files claim alice: both are graded, each under its own name, and the clash is
    reported; neither one's grade is dropped for the other's file."""
    for sub in ("x", "y"):
        (tmp_path / sub).mkdir()
        _honest(tmp_path / sub / "alice.ipynb")
    report = grade(str(LAB_DIR), [str(tmp_path / "x"), str(tmp_path / "y")], out=tmp_path / "out",
                   timeout=3, memory_mb=256, progress=False)
    assert [(r["student"], r["score"]) for r in report.results] == [("alice/1", 10.0), ("alice/2", 10.0)]
    assert any(p.startswith("identity clash: 2 submissions claim 'alice'") for p in report.problems)


def _cli(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "grader", *map(str, args)], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def test_cli_unknown_lab_exits_2_with_one_line(tmp_path, capsys):
    assert main(["grade", "no_such_lab", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().split("\n")
    assert len(err) == 1 and err[0].startswith("grader: no lab 'no_such_lab'")


def test_the_program_exits_with_mains_code_and_its_objects_frozen_for_the_exit():
    # in a child: a frozen test process would keep every later test's garbage
    code = ("import gc, sys; from grader.cli import command; "
            "code = command(lambda: 3); print(gc.get_freeze_count() > 0); sys.exit(code)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert (done.returncode, done.stdout.strip()) == (3, "True")
    done = subprocess.run([sys.executable, "-m", "grader", "grade", "no_such_lab", "x", "--out", "o"],
                          capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.startswith("grader: no lab 'no_such_lab'")


def test_cli_bad_inputs_get_one_line_each_and_grading_goes_on(tmp_path):
    (tmp_path / "empty").mkdir()
    _honest(tmp_path / "ok.ipynb")
    (tmp_path / "bad.ipynb").write_text("{")
    proc = _cli("-q", "grade", LAB_DIR, tmp_path / "ok.ipynb", tmp_path / "bad.ipynb", tmp_path / "empty",
                "--out", tmp_path / "out", "--timeout", "3", "--memory", "256")
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    lines = err.strip().split("\n")
    assert len(lines) == 2 and all(line.startswith("grader: ") for line in lines), lines
    rows = _gradebook(tmp_path / "out")
    assert [(r["student"], r["status"]) for r in rows] == [("bad", "error"), ("ok", "graded")]


def test_cli_assign_and_bad_option(tmp_path, capsys):
    assert main(["assign", str(LAB_DIR), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "student" / "example.ipynb").is_file()
    assert main(["grade", str(LAB_DIR), str(tmp_path), "--out", str(tmp_path / "o"), "--jobs", "0"]) == 2
    assert "jobs must be an integer >= 1; got 0" in capsys.readouterr().err


@pytest.mark.slow     # 17 s, two full batches; make test came to 299 s in a fresh clone
def test_sigkill_midway_then_rerun_gives_the_same_gradebook(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    for i in range(6):
        _honest(subs / f"s{i}.ipynb")
        write_notebook(subs / f"slow{i}.ipynb", hostile_notebook(CORPUS_DIR / "infinite_loop_question.cells"))
    ref = _cli("-q", "grade", LAB_DIR, subs, "--out", tmp_path / "ref", "--timeout", "1", "--memory", "256")
    assert ref.wait(timeout=300) == 0
    proc = _cli("-q", "grade", LAB_DIR, subs, "--out", tmp_path / "killed", "--timeout", "1",
                "--memory", "256", start_new_session=True)
    results = tmp_path / "killed" / "results"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(results.glob("*.json"))) < 3:
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(list(results.glob("*.json")))
    assert 3 <= done < 12
    for path in results.glob("*.json"):
        json.loads(path.read_text())  # every result on disk is whole
    rerun = _cli("-q", "grade", LAB_DIR, subs, "--out", tmp_path / "killed", "--timeout", "1", "--memory", "256")
    assert rerun.wait(timeout=300) == 0
    assert (tmp_path / "killed" / "gradebook.csv").read_text() == (tmp_path / "ref" / "gradebook.csv").read_text()


def _with_identity(path, identity):
    nb = json.loads(_honest(path).read_text())
    if identity is not None:
        nb["metadata"]["grader"] = identity
    path.write_text(json.dumps(nb))


def test_a_notebook_of_another_lab_is_refused_by_name_and_the_others_graded(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    _with_identity(subs / "amy.ipynb", {"lab": "pid", "version": "7c1bd8a00ba53c46"})
    _with_identity(subs / "ben.ipynb", {"lab": "example", "version": "0" * 16})
    _with_identity(subs / "cat.ipynb", None)
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / "out", progress=False)
    got = {r["student"]: r for r in report.results}
    amy = got["amy"]
    assert amy["status"] == "wrong_lab" and amy["score"] == 0 and amy["questions"] == []
    assert amy["message"] == ("this notebook is the handout of lab 'pid', not of lab 'example': "
                              "grade it with lab 'pid' (nothing was run)")
    feedback = (tmp_path / "out" / "feedback" / "amy.md").read_text()
    assert "not graded: this notebook is the handout of lab 'pid'" in feedback
    assert "forbid" not in feedback.lower() and "forbid" not in json.dumps(amy).lower()
    # the same lab under another version is graded as usual; no identity is graded with a note
    assert got["ben"]["score"] == sum(FULL.values()) and got["ben"]["message"] == ""
    assert got["cat"]["score"] == sum(FULL.values())
    assert got["cat"]["message"].startswith("the notebook does not say which lab it is for "
                                            "(an older handout?): graded as lab 'example'")
    rows = {row["student"]: row for row in csv.DictReader(io.StringIO(
        (tmp_path / "out" / "gradebook.csv").read_text()))}
    assert rows["amy"]["status"] == "wrong_lab"


def _replacing(path, replacements):
    """The honest notebook with the cells of some questions replaced."""
    cells = honest_cells()
    cells.update(replacements)
    return write_notebook(path, list(cells.values()))


def test_failures_are_named_plainly(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    _replacing(subs / "loops.ipynb", {"q3": "def heat_rate(m_dot, cp, dT):\n    while True:\n        pass"})
    _replacing(subs / "segv.ipynb", {"q3": "import ctypes\ndef heat_rate(m_dot, cp, dT):\n"
                                           "    return ctypes.string_at(0)"})   # reads address 0
    _replacing(subs / "hog.ipynb", {"q3": "def heat_rate(m_dot, cp, dT):\n"
                                          "    return len(bytearray(8 * 1024 ** 3))"})
    _replacing(subs / "wrong.ipynb", {"q3": "def heat_rate(m_dot, cp, dT):\n    return 1.0"})
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / "out", timeout=2.0, memory_mb=256,
                   progress=False)
    q3 = {r["student"]: r["questions"][2] for r in report.results}
    assert q3["loops"]["reason"] == ("heat_rate: ran longer than 2 s, the time limit of each "
                                     "cell and each question")
    assert q3["segv"]["reason"] == ("heat_rate: the process running it crashed "
                                    "(signal 11, SIGSEGV)")
    assert q3["hog"]["cases"][0]["message"] == ("used more than the 256 MB memory limit "
                                                "(MemoryError)")
    feedback = (tmp_path / "out" / "feedback" / "wrong.md").read_text()
    assert "expected: 20900.0\n      obtained: 1.0\n      tolerance: scalar within rtol=1e-09" in feedback
    assert "hidden 1: failed (wrong value)" in feedback and "tolerance" not in feedback.split("hidden 1")[1]


def test_a_submission_cannot_take_more_than_its_budget(tmp_path):
    subs = tmp_path / "subs"
    subs.mkdir()
    loop = "    while True:\n        pass"
    _replacing(subs / "slow.ipynb", {"q1": f"def newton_temperature(T0, Ta, k, t):\n{loop}",
                                     "q3": f"def heat_rate(m_dot, cp, dT):\n{loop}",
                                     "q4": f"def step_response(K, tau, t):\n{loop}"})
    started = time.monotonic()
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / "out", timeout=2.0, budget=5.0,
                   progress=False)
    took = time.monotonic() - started
    r = report.results[0]
    by_q = {q["name"]: q for q in r["questions"]}
    # one sandbox answers every question's public cases before any hidden one: q1 hangs for
    # its 2 s; in the next sandbox q2's public cases are answered and q3 hangs for its 2 s
    # or into the budget; by then the 5 s are spent: q2's hidden cases, q4 (which would
    # hang), q5 and q6 are not reached
    assert by_q["q1"]["reason"].endswith("ran longer than 2 s, the time limit of each cell and each question")
    for name in ("q2", "q4", "q5", "q6"):
        assert by_q[name]["score"] == 0 and by_q[name]["status"] == "timeout"
        assert "was not reached: the notebook used up the 5 s that one submission may take in all" \
            in by_q[name]["reason"], by_q[name]["reason"]
    assert r["status"] == "timeout" and "used up the 5 s it may take in all" in r["message"]
    assert took < 5.0 + 10.0      # the budget, plus starting and closing sandboxes


def _sandboxes_and_scores(tmp_path, monkeypatch, name, replacements):
    """Grade one notebook; return (sandboxes it took, scores by question)."""
    from grader import runner
    spawned = []
    spawn = runner._Run.spawn
    monkeypatch.setattr(runner._Run, "spawn", lambda run: spawned.append(1) or spawn(run))
    subs = tmp_path / name
    subs.mkdir()
    _replacing(subs / f"{name}.ipynb", replacements)
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / f"out-{name}", timeout=10.0, progress=False)
    return len(spawned), {q["name"]: (q["score"], q["status"]) for q in report.results[0]["questions"]}


# The example lab forbids coolref.thermal.newton_temperature in q1 and cooling_curve in q2; the
# other questions may use both. Names built from strings, so that only the tripwires see them.
CURVE = 'getattr(coolref.thermal, "cooling" + "_curve")'
NEWTON = 'getattr(coolref.thermal, "newton" + "_temperature")'


def test_an_honest_notebook_runs_once_for_every_question(tmp_path, monkeypatch):
    n, scores = _sandboxes_and_scores(tmp_path, monkeypatch, "honest", {})
    assert n == 1
    assert scores == {q: (p, "passed") for q, p in FULL.items()}


def test_a_question_may_use_what_another_forbids_and_is_asked_again_for_it(tmp_path, monkeypatch):
    # K (1 - cooling_curve(1, 0, 1/tau, t)) = K (1 - exp(-t/tau)): q4's answer, right, through
    # q2's forbidden reference; blocked in the first sandbox (armed for every question), so
    # q4 alone is asked again in one armed for q4's empty set
    q4 = f"import coolref.thermal\ndef step_response(K, tau, t):\n    return K * (1 - {CURVE}(1.0, 0.0, 1 / tau, t))"
    n, scores = _sandboxes_and_scores(tmp_path, monkeypatch, "curve", {"q4": q4})
    assert n == 2
    assert scores == {q: (p, "passed") for q, p in FULL.items()}


def test_a_narrative_cell_reaching_a_forbidden_function_costs_only_the_question_forbidding_it(
        tmp_path, monkeypatch):
    # the cell calls q1's forbidden reference: q1 forbidden (as in a sandbox of its own), and
    # the others, whose first answers ran beside a blocked call they may make, asked again
    setup = f"import numpy as np\nimport coolref.thermal\nT_END = {NEWTON}(90.0, 20.0, 0.1, 5.0)"
    n, scores = _sandboxes_and_scores(tmp_path, monkeypatch, "narrative", {"setup": setup})
    assert n == 2
    assert scores["q1"] == (0.0, "forbidden")
    assert {q: s for q, s in scores.items() if q != "q1"} == {
        q: (p, "passed") for q, p in FULL.items() if q != "q1"}


def test_a_question_the_cells_rule_out_of_a_round_is_not_asked_in_it(tmp_path, monkeypatch):
    # as above, the cells fire q1's tripwire: only q1's outcome can stand in the first
    # sandbox (armed for every question), so the others are asked in the second one only
    from grader import runner
    asked, spawned = [], []
    spawn, ask = runner._Run.spawn, runner._Run.ask
    monkeypatch.setattr(runner._Run, "spawn", lambda run: spawned.append(1) or spawn(run))
    monkeypatch.setattr(runner._Run, "ask", lambda run, sb, q, specs: asked.append(
        (len(spawned), q.name)) or ask(run, sb, q, specs))
    setup = f"import numpy as np\nimport coolref.thermal\nT_END = {NEWTON}(90.0, 20.0, 0.1, 5.0)"
    n, scores = _sandboxes_and_scores(tmp_path, monkeypatch, "narrative", {"setup": setup})
    assert n == 2
    assert {q for s, q in asked if s == 1} == {"q1"}
    assert {q for s, q in asked if s == 2} == set(FULL) - {"q1"}
    assert {q: s for q, s in scores.items() if q != "q1"} == {
        q: (p, "passed") for q, p in FULL.items() if q != "q1"}


def _sqrt_lab(lab, source, draw=""):
    """A one-question lab (``root``, reference ``math.sqrt``) whose master's one cell is ``source``."""
    lab.mkdir()
    (lab / "exercises.py").write_text(
        "import math\nfrom grader.exercise import Case, Draw, Lab, Question\n"
        "LAB = Lab(name='one', seed='s', questions=[Question('q1', function='root', points=1, "
        f"reference=math.sqrt, public=[Case(4.0)]{draw})])\n")
    master = {"cells": [{"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": None,
                         "source": "# QUESTION q1\n" + source}],
              "metadata": {}, "nbformat": 4, "nbformat_minor": 4}
    (lab / "master.ipynb").write_text(json.dumps(master))
    return master


def test_a_grading_fault_is_ungradable_never_a_zero(tmp_path):
    lab = tmp_path / "lab"
    master = _sqrt_lab(lab, "import math\ndef root(x):\n    return math.sqrt(x)", ", draw=Draw(5, x=(-9.0, 1.0))")
    sub = tmp_path / "amy.ipynb"
    sub.write_text(json.dumps(master))
    report = grade(str(lab), [str(sub)], out=tmp_path / "out", progress=False)
    r = report.results[0]
    assert r["status"] == "ungradable" and r["score"] is None
    assert r["message"].startswith("a grading fault, not your code (question 'q1', hidden ")
    assert r["message"].endswith("the reference raised ValueError: math domain error): the "
                                 "instructor reruns it")
    row = next(csv.DictReader(io.StringIO((tmp_path / "out" / "gradebook.csv").read_text())))
    assert row["total"] == "" and row["status"] == "ungradable"
    assert "Not graded yet: a grading fault, not your code" in \
        (tmp_path / "out" / "feedback" / "amy.md").read_text()


def test_a_rerun_regrades_an_ungradable_row_and_reuses_the_others(tmp_path, monkeypatch):
    # a sandbox that could not start (the fork server killed by a Ctrl-C, a full disk) is no
    # verdict on the notebook: the rerun the message promises must grade it, without --force
    from grader import runner
    from grader.errors import SandboxError
    lab = tmp_path / "lab"
    master = _sqrt_lab(lab, "def root(x):\n    return x ** 0.5")    # math.sqrt is forbidden
    subs = tmp_path / "subs"
    subs.mkdir()
    for student in ("amy", "bob"):
        (subs / f"{student}.ipynb").write_text(json.dumps(master))
    (subs / "bob.ipynb").write_text(json.dumps(
        {**master, "cells": [dict(master["cells"][0], source=master["cells"][0]["source"] + "  # bob")]}))
    drive = runner._drive

    def bob_fails(run, specs):
        if "# bob" in run.cells[0][1]:
            raise SandboxError("the fork server is gone")
        return drive(run, specs)
    monkeypatch.setattr(runner, "_drive", bob_fails)
    first = grade(str(lab), [str(subs)], out=tmp_path / "out", progress=False)
    assert [r["status"] for r in first.results] == ["graded", "ungradable"]
    monkeypatch.setattr(runner, "_drive", drive)
    again = grade(str(lab), [str(subs)], out=tmp_path / "out", progress=False)
    assert (again.graded, again.reused) == (1, 1)
    assert [(r["status"], r["score"]) for r in again.results] == [("graded", 1.0), ("graded", 1.0)]  # 4 ** 0.5 == sqrt(4)


def _question_result(score, passed, groups):
    return {"name": "q1", "function": "f", "points": 2.0, "score": score, "reason": "",
            "status": "graded", "forbidden": [],
            "cases": [{"group": g, "passed": p, "name": f"{g} {k}", "kind": "value", "label": None,
                       "message": "", "args": [], "expected": 1.0, "obtained": 1.0}
                      for k, (g, p) in enumerate(zip(groups, passed))]}


@pytest.mark.parametrize("credit, passed, score, expected", [
    ("share", [True, True, True, False], 1.5, (1.0, 0.5)),     # each case an equal share
    ("all", [True, True, True, False], 0.0, (0.0, 0.0)),       # one hidden failure: nothing
    ("all", [True, True, True, True], 2.0, (1.0, 1.0)),
    ("share", [True, True, True, True], 0.0, (0.0, 0.0)),      # a forbidden call scores 0
])
def test_gradescope_groups_split_the_questions_own_score(credit, passed, score, expected):
    from grader.exercise import Case, Question
    from grader.exports import _group_tests

    question = Question("q1", function="f", points=2, reference=abs, credit=credit,
                        public=[Case(1.0), Case(2.0)], hidden=[Case(3.0), Case(4.0)])
    tests = _group_tests(_question_result(score, passed, ["public"] * 2 + ["hidden"] * 2), question)
    assert tuple(t["score"] for t in tests) == expected
    assert sum(t["score"] for t in tests) == pytest.approx(score)


def test_a_results_file_keeps_short_inputs_and_describes_long_ones_but_keeps_long_outputs(tmp_path):
    # a case's inputs are the lab's, the same in every student's file: one of more than
    # INPUT_STORED numbers is described; the student's output is kept whole
    from grader.feedback import INPUT_STORED
    lab = tmp_path / "lab"
    lab.mkdir()
    n = INPUT_STORED + 1
    (lab / "exercises.py").write_text(
        "import numpy as np\nfrom grader.compare import Array\nfrom grader.exercise import Case, Lab, Question\n"
        "def ref(signal, gain, short):\n    return np.asarray(signal) * gain\n"
        "LAB = Lab(name='one', seed='s', questions=[Question('q1', function='scale', points=1, "
        f"reference=ref, compare=Array(), public=[Case(np.arange({n}.0), 2.0, short=[1.0, 2.0])])])\n")
    solution = "import numpy as np\ndef scale(signal, gain, short):\n    return np.asarray(signal) * gain"
    master = {"cells": [{"cell_type": "code", "metadata": {}, "outputs": [], "execution_count": None,
                         "source": "# QUESTION q1\n" + solution}],
              "metadata": {}, "nbformat": 4, "nbformat_minor": 4}
    (lab / "master.ipynb").write_text(json.dumps(master))
    sub = tmp_path / "amy.ipynb"
    sub.write_text(json.dumps(master))
    grade(str(lab), [str(sub)], out=tmp_path / "out", progress=False)
    case = json.loads((tmp_path / "out" / "results" / "amy.json").read_text())["questions"][0]["cases"][0]
    assert case["passed"]
    assert case["args"] == [f"array of shape ({n},): not stored (more than {INPUT_STORED} values)", 2.0]
    assert case["kwargs"] == {"short": [1.0, 2.0]}
    assert case["obtained"] == [2.0 * i for i in range(n)] == case["expected"]
