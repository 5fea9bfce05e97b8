"""The fork server's warm statements, its start before the lab is loaded, and numba's cache.

A lab's ``warm`` statements run once in the fork server, after its preloads and before any
sandbox: every sandbox is a fork and inherits what they left in memory (lab 1 compiles the
numba loop of ``ecool.simulate(method="compiled")`` there). The server starts from the
needs ``exercises.py`` states as literals while the grader loads the lab.
"""

import importlib.util
import json
import os

import pytest

from grader import grade as grade_module
from grader import isolation
from grader.cli import main
from grader.errors import AuthoringError, SandboxError
from grader.forkserver import ForkServer
from grader.grade import grade
from grader.labs import declared_needs, load_lab
from grader.notebook import code_cell, new_notebook

MASTER = "# QUESTION q1\ndef root(x, k):\n    # BEGIN SOLUTION\n    return math.sqrt(x) * k\n    # END SOLUTION\n"
# right (sqrt(4) * 1 = 2) only where the warm statements ran: they set functools._warm to 42
STUDENT = ("import functools, math\ndef root(x, k):\n"
           "    return math.sqrt(x) * k if getattr(functools, '_warm', None) == 42 else -1.0")


def _lab(folder, lab_args):
    folder.mkdir()
    (folder / "exercises.py").write_text(
        "import math\nfrom grader.exercise import Case, Lab, Question\n"
        f"LAB = Lab(name='one', seed='s'{lab_args}, questions=[Question('q1', function='root', "
        "points=1, reference='master', public=[Case(4.0, 1.0)])])\n")
    (folder / "master.ipynb").write_text(json.dumps(new_notebook([code_cell("import math"),
                                                                  code_cell(MASTER)])))
    return str(folder)


def _submissions(folder, n):
    folder.mkdir()
    for i in range(n):
        (folder / f"s{i}.ipynb").write_text(json.dumps(new_notebook([code_cell(STUDENT)])))
    return str(folder)


def test_warm_statements_run_once_in_the_server_and_every_sandbox_inherits_them(tmp_path):
    runs = tmp_path / "warm-runs.txt"
    warm = f"import functools\nfunctools._warm = 42\nopen({str(runs)!r}, 'a').write('ran\\n')"
    lab = _lab(tmp_path / "lab", f", warm={warm!r}")
    report = grade(lab, [_submissions(tmp_path / "subs", 3)], out=tmp_path / "out", jobs=2,
                   progress=False)
    assert [r["score"] for r in report.results] == [1.0, 1.0, 1.0]
    assert runs.read_text() == "ran\n"          # once for the batch, not once per sandbox


def test_without_warm_statements_the_sandbox_has_no_trace_of_them(tmp_path):
    lab = _lab(tmp_path / "lab", "")
    report = grade(lab, [_submissions(tmp_path / "subs", 1)], out=tmp_path / "out", progress=False)
    assert report.results[0]["score"] == 0.0    # the control: the student's -1.0 is wrong


def test_warm_statements_that_raise_stop_grading_with_one_line(tmp_path, capsys):
    lab = _lab(tmp_path / "lab", ", warm='1 / 0'")
    assert main(["-q", "grade", lab, _submissions(tmp_path / "subs", 1), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["grader: lab 'one': its warm statements raise in the fork server "
                   "(ZeroDivisionError: division by zero): fix Lab(warm=...) before grading"]
    assert not list((tmp_path / "out" / "results").glob("*.json"))


@pytest.mark.parametrize("warm, message", [
    ("'x = (1'", "lab 'one': warm, line 1: '(' was never closed"),
    ("['import numpy']", "lab 'one': warm must be Python statements in a string; got list"),
])
def test_malformed_warm_statements_stop_loading(tmp_path, warm, message):
    lab = _lab(tmp_path / "lab", f", warm={warm}")
    with pytest.raises(AuthoringError) as info:
        load_lab(lab)
    assert str(info.value).endswith(f"exercises.py: {message}")


def test_declared_needs_are_the_loaded_ones_and_none_when_not_literal(tmp_path):
    lab = _lab(tmp_path / "lab", ", preload=['sqlite3'], warm='import json'")
    needs = declared_needs(lab)
    assert needs == load_lab(lab).server_needs()
    assert needs["preload"][-1] == "sqlite3" and needs["warm"] == "import json"
    computed = _lab(tmp_path / "lab2", ", preload=['js' + 'on']")
    spread = _lab(tmp_path / "lab3", ", **{'preload': ['json']}")
    assert declared_needs(computed) is None and declared_needs(spread) is None
    assert declared_needs(str(tmp_path / "nowhere")) is None


def test_a_server_started_on_other_needs_is_replaced_and_grading_is_right(tmp_path, monkeypatch):
    lab = _lab(tmp_path / "lab", ", warm='import functools\\nfunctools._warm = 42'")
    started = []
    real = grade_module._early_server

    def wrong_needs(*args):
        server = real(*args)
        server.needs = dict(server.needs, warm="")   # as if started before the warm was added
        started.append(server)
        return server
    monkeypatch.setattr(grade_module, "_early_server", wrong_needs)
    report = grade(lab, [_submissions(tmp_path / "subs", 1)], out=tmp_path / "out", progress=False)
    assert report.results[0]["score"] == 1.0
    assert started and started[0].proc.poll() is not None      # the early one was stopped


def test_a_server_started_without_its_hidden_paths_forks_nothing_until_told():
    server = ForkServer(preload=["json"], hide=None)
    try:
        with pytest.raises(SandboxError, match=r"not been told what to hide: call ready\(hide\)"):
            server.spawn(limits=None, hide=[])
        assert server.ready([]) is server and server.preload_failed == {}
    finally:
        server.close()


# --- lab 1: the numba loop compiled in the fork server, and its disk cache ----------------

needs_numba = pytest.mark.skipif(importlib.util.find_spec("numba") is None,
                                 reason="without numba ecool's loop is plain Python")
LAB1 = "labs/01_thermostat"
TIERS = [t for t in ("full", "container", "landlock", "rlimits") if t in isolation.available_tiers()]
SIMULATE = ("from ecool.profiles import engine_test\nfrom ecool.simulate import simulate\n"
            "import time\nt0 = time.process_time()\n"
            "run = simulate(engine_test(1), t_end=300.0, method='compiled')\n"
            "print('simulated in', time.process_time() - t0)")
POISON = ("import os\nimport ecool.fastloop as fastloop\n"
          "folder = fastloop._fan._cache._cache_path\n"
          "open(os.path.join(folder, 'grader-poison.nbi'), 'wb').write(b'not machine code')")


def _cache_folder():
    from ecool import fastloop
    return fastloop._fan._cache._cache_path


@pytest.mark.slow
@needs_numba
def test_lab1_sandboxes_inherit_the_compiled_loop_instead_of_compiling_it(tmp_path, monkeypatch):
    # numba compiles the loop in about 8 s of CPU; loaded or inherited it runs test 1's first
    # 300 s in milliseconds. The sandbox's CPU (its supervisor reports it) tells them apart.
    from grader import forkserver
    cpu = []
    close = forkserver.Sandbox.close

    def close_(sb):
        close(sb)
        cpu.append(sb.cpu_s)
    monkeypatch.setattr(forkserver.Sandbox, "close", close_)
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "a.ipynb").write_text(json.dumps(new_notebook([code_cell(SIMULATE)])))
    grade(LAB1, [str(subs)], out=tmp_path / "out", progress=False)
    assert cpu and max(cpu) < 3.0, cpu


@pytest.mark.slow        # lab 1 loaded and its fork server started once per tier
@needs_numba
@pytest.mark.parametrize("tier", [t for t in TIERS if t != "rlimits"])
def test_a_sandbox_cannot_write_into_numbas_cache_folder(tmp_path, tier):
    # the parent loads the loop from that folder (lab 1's references): a file written there
    # by one student could be loaded by the grader or by the next batch's sandboxes. The
    # rlimits tier writes where its user can (instructor guide, security section).
    folder = _cache_folder()
    target = f"{folder}/grader-poison.nbi"
    subs = tmp_path / "subs"
    subs.mkdir()
    (subs / "a.ipynb").write_text(json.dumps(new_notebook([code_cell(POISON)])))
    report = grade(LAB1, [str(subs)], out=tmp_path / "out", progress=False, tier=tier)
    assert not os.path.exists(target), tier
    errors = " ".join(report.results[0]["cells"].values())
    assert "PermissionError" in errors or "OSError" in errors or "FileNotFoundError" in errors, errors
