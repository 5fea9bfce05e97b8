"""A batch runs the master beside its first sandboxes, and judges beside the next ones.

``grader grade`` loads the lab with ``background=True``: the master's code runs in a thread
of the grader while the sandboxes run the notebooks, and the expected outputs are computed
in one more thread while the next submissions run. What a user sees must not change: the
same scores, and a master that fails stops the batch with one line, no result stored.
"""

import json
import os
import signal
import subprocess
import sys
import threading
import time
import types

import pytest

from grader import runner
from grader.cli import main
from grader.errors import MasterError
from grader.grade import grade
from grader.labs import load_lab
from grader.notebook import code_cell, new_notebook

SOLUTION = "# QUESTION q1\ndef root(x, k):\n    # BEGIN SOLUTION\n    return math.sqrt(x) * k\n    # END SOLUTION\n"


def _lab(folder, *master_cells):
    """A one-question lab whose master runs ``master_cells`` after the solution."""
    folder.mkdir()
    (folder / "exercises.py").write_text(
        "import math\nfrom grader.exercise import Case, Lab, Question\n"
        "LAB = Lab(name='one', seed='s', questions=[Question('q1', function='root', points=2, "
        "reference='master', public=[Case(4.0, 1.0)], hidden=[Case(9.0, 2.0)])])\n")
    cells = [code_cell("import math"), code_cell(SOLUTION)] + [code_cell(c) for c in master_cells]
    (folder / "master.ipynb").write_text(json.dumps(new_notebook(cells)))
    return str(folder)


def _submissions(folder, **bodies):
    folder.mkdir()
    for student, body in bodies.items():
        (folder / f"{student}.ipynb").write_text(json.dumps(new_notebook([code_cell(body)])))
    return str(folder)


RIGHT = "import math\ndef root(x, k):\n    return math.sqrt(x) * k"
WRONG = "def root(x, k):\n    return x * k"


@pytest.fixture
def gate(monkeypatch):
    """A module ``_master_gate`` a master can import: ``started`` is set when a sandbox starts."""
    gate = types.ModuleType("_master_gate")
    gate.started = threading.Event()
    monkeypatch.setitem(sys.modules, "_master_gate", gate)
    drive = runner._drive

    def drive_and_open(run, specs):
        gate.started.set()
        return drive(run, specs)
    monkeypatch.setattr(runner, "_drive", drive_and_open)
    return gate


def test_the_first_sandbox_runs_while_the_master_still_runs(tmp_path, gate):
    # the master can only finish once a sandbox has started: run first, it would wait 30 s
    # and raise; run beside the sandboxes, it finishes and every score is as usual
    lab = _lab(tmp_path / "lab", "import _master_gate\n"
                                 "assert _master_gate.started.wait(30), 'no sandbox ran beside the master'")
    subs = _submissions(tmp_path / "subs", amy=RIGHT, bob=WRONG)
    report = grade(lab, [subs], out=tmp_path / "out", jobs=2, progress=False)
    scores = {r["student"]: r["score"] for r in report.results}
    assert scores == {"amy": 2.0, "bob": 0.0}      # sqrt(4)*1 = 2 and sqrt(9)*2 = 6 vs 4 and 18


def test_a_master_failing_in_the_background_stops_the_batch_with_one_line(tmp_path, capsys):
    lab = _lab(tmp_path / "lab", "raise RuntimeError('the rig is unplugged')")
    subs = _submissions(tmp_path / "subs", amy=RIGHT, bob=WRONG, cy=RIGHT)
    out = tmp_path / "out"
    assert main(["-q", "grade", lab, subs, "--out", str(out), "--jobs", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["grader: master.ipynb, cell 2: the master solution raised RuntimeError: "
                   "the rig is unplugged"]
    assert not list((out / "results").glob("*.json"))     # nothing judged without a reference
    assert not (out / "gradebook.csv").exists()


def test_a_master_failure_is_reported_even_when_every_result_was_stored(tmp_path, capsys):
    lab = tmp_path / "lab"
    _lab(lab, "x = 1")
    subs = _submissions(tmp_path / "subs", amy=RIGHT)
    out = tmp_path / "out"
    assert main(["-q", "grade", str(lab), subs, "--out", str(out)]) == 0
    nb = json.loads((lab / "master.ipynb").read_text())
    nb["cells"][2]["source"] = "raise KeyError('gone')"
    (lab / "master.ipynb").write_text(json.dumps(nb))
    # a new master is a new lab version: amy is regraded, and the failure stops it
    assert main(["-q", "grade", str(lab), subs, "--out", str(out)]) == 2
    assert "cell 2: the master solution raised KeyError" in capsys.readouterr().err


def test_a_background_reference_waits_for_the_master_and_raises_its_error(tmp_path):
    ok = load_lab(_lab(tmp_path / "ok"), background=True)
    assert ok.references["q1"](16.0, 0.5) == pytest.approx(2.0)     # sqrt(16) * 0.5
    ok.wait_master()
    bad = load_lab(_lab(tmp_path / "bad", "1 / 0"), background=True)   # returns at once
    with pytest.raises(MasterError, match=r"cell 2: the master solution raised ZeroDivisionError"):
        bad.references["q1"](4.0, 1.0)
    with pytest.raises(MasterError, match="ZeroDivisionError"):
        bad.wait_master()


def test_no_result_is_stored_when_the_master_fails_not_even_an_unreadable_notebooks(tmp_path, capsys):
    # an unreadable notebook needs no reference: its row is ready before the master is known,
    # and must not be written, nor warned about, once the master has failed
    lab = _lab(tmp_path / "lab", "raise RuntimeError('the rig is unplugged')")
    subs = _submissions(tmp_path / "subs", bob=WRONG)
    (tmp_path / "subs" / "amy.ipynb").write_text("{not json")
    out = tmp_path / "out"
    assert main(["-q", "grade", lab, subs, "--out", str(out), "--jobs", "2"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["grader: master.ipynb, cell 2: the master solution raised RuntimeError: "
                   "the rig is unplugged"]
    assert not list((out / "results").glob("*.json"))


@pytest.mark.parametrize("exit_call", ["raise SystemExit(3)", "import sys\nsys.exit()"])
def test_a_master_that_exits_stops_the_batch_naming_its_cell(tmp_path, capsys, exit_call):
    # SystemExit is no Exception: it must not end the master's thread with no reference
    # (every row "a grading fault", exit 0), nor end the grader without a word
    lab = _lab(tmp_path / "lab", exit_call)
    subs = _submissions(tmp_path / "subs", amy=RIGHT)
    out = tmp_path / "out"
    assert main(["-q", "grade", lab, subs, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grader: master.ipynb, cell 2: the master solution "
                                               "raised SystemExit")
    assert not list((out / "results").glob("*.json"))
    with pytest.raises(MasterError, match="cell 2: the master solution raised SystemExit"):
        load_lab(lab, background=True).wait_master()


def test_the_submissions_a_master_failure_leaves_ungraded_add_no_line(tmp_path, capsys, caplog):
    # with one job, the second and third submissions wait for the first: the failure cancels
    # them, and a cancelled run is no error to report (each was logged with a traceback)
    lab = _lab(tmp_path / "lab", "raise RuntimeError('the rig is unplugged')")
    subs = _submissions(tmp_path / "subs", amy=RIGHT, bob=WRONG, cy=RIGHT)
    assert main(["-q", "grade", lab, subs, "--out", str(tmp_path / "out"), "--jobs", "1"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "grader: master.ipynb, cell 2: the master solution raised RuntimeError: the rig is unplugged"]
    assert [r.getMessage() for r in caplog.records if not r.name.startswith("grader")] == []


@pytest.mark.parametrize("where", [{"tier": "rlimits"}, {"isolate": False}])
def test_where_a_sandbox_may_write_the_graders_files_the_master_runs_before_any(tmp_path, gate, where):
    # under rlimits (or no isolation) a notebook can rewrite what the master reads while it
    # runs (a data file, a module it imports): the expected values would be the student's
    gate.overlapped = None
    lab = _lab(tmp_path / "lab", "import _master_gate\n_master_gate.overlapped = _master_gate.started.wait(1.5)")
    subs = _submissions(tmp_path / "subs", amy=RIGHT)
    report = grade(lab, [subs], out=tmp_path / "out", progress=False, **where)
    assert gate.overlapped is False
    assert report.results[0]["score"] == 2.0


def test_a_master_failure_ends_the_sandboxes_still_running(tmp_path, gate):
    # the master fails once a notebook that never ends is in its sandbox: the batch stops
    # then, not after that sandbox's 20 s timeout
    lab = _lab(tmp_path / "lab", "import _master_gate\n_master_gate.started.wait(30)\n"
                                 "raise RuntimeError('the rig is unplugged')")
    subs = _submissions(tmp_path / "subs", amy="while True:\n    pass")
    started = time.monotonic()
    with pytest.raises(MasterError, match="the rig is unplugged"):
        grade(lab, [subs], out=tmp_path / "out", timeout=20.0, progress=False)
    assert time.monotonic() - started < 10.0
    assert not list((tmp_path / "out" / "results").glob("*.json"))


def test_ctrl_c_mid_batch_stores_no_row_its_sandboxes_did_not_finish(tmp_path):
    # Ctrl-C signals the terminal's whole process group: a sandbox killed by it is no verdict
    # on the notebook, and a rerun would reuse a row stored from it ("q1: crash", 0 points)
    lab = _lab(tmp_path / "lab")
    slow = "import math, time\ndef root(x, k):\n    time.sleep(1.5)\n    return math.sqrt(x) * k"
    subs = _submissions(tmp_path / "subs", amy=slow, bob=slow)
    out = tmp_path / "out"
    # Ctrl-C as a terminal gives it: a child that inherits an ignored SIGINT (from a test
    # runner's worker) would never see it, and Python installs no handler then
    proc = subprocess.Popen([sys.executable, "-m", "grader", "-q", "grade", lab, subs, "--out", str(out)],
                            start_new_session=True, stderr=subprocess.DEVNULL,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 30
    while not (out / "results").is_dir() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(1.5)               # amy's sandbox is in her first case (1.5 s each)
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=10) != 0
    for path in (out / "results").glob("*.json"):       # rows that were finished, if any
        row = json.loads(path.read_text())
        assert (row["status"], row["score"]) == ("graded", 2.0), row["message"]
