"""Holes found by attacking the grader, each closed where the behaviour lives."""

import csv
import functools
import io
import json
import os
import shutil
import sys
import types
import zipfile
from pathlib import Path

import pytest

from grader import tripwire
from grader.errors import ProtocolError
from grader.exports import gradebook_csv, safe_name
from grader.feedback import question_text
from grader.grade import grade
from grader.labs import load_lab
from grader.protocol import MAX_TOKENS, decode_message
from grader.submissions import collect
from grader_support import CORPUS_DIR, LAB_DIR, hostile_notebook, write_notebook


def test_decorated_forbidden_functions_cannot_be_unwrapped():
    """``__wrapped__``, the closure of a decorator and a cached function's original all
    carry the reference's behaviour: the tripwire disables them too."""
    mod = types.ModuleType("_grader_tripwire_demo")

    def checked(func):
        @functools.wraps(func)
        def wrapper(*args):
            return func(*args)
        return wrapper

    @checked
    def opening(x):
        return 2 * x

    @functools.lru_cache(maxsize=None)
    def cached(x):
        return 3 * x

    mod.opening, mod.cached = opening, cached
    sys.modules[mod.__name__] = mod
    try:
        inner = opening.__wrapped__
        original = cached.__wrapped__
        report = tripwire.install([f"{mod.__name__}.opening", f"{mod.__name__}.cached"])
        assert "1 wrapped function too" in report[f"{mod.__name__}.opening"]
        routes = [lambda: mod.opening(1), lambda: inner(1), lambda: opening.__wrapped__(1),
                  lambda: opening.__closure__[0].cell_contents(1), lambda: mod.cached(1),
                  lambda: original(1), lambda: cached(1)]
        for route in routes:
            with pytest.raises(RuntimeError, match=r"^\[forbidden\]"):
                route()
    finally:
        del sys.modules[mod.__name__]


def test_other_labs_and_the_repository_history_are_hidden(tmp_path):
    root = tmp_path / "labs"
    for name in ("01_one", "02_two"):
        shutil.copytree(LAB_DIR, root / name)
    shutil.copytree(LAB_DIR.parent / "refpkg", root / "refpkg")
    (root / "02_two" / "submissions").mkdir()
    (tmp_path / ".git").mkdir()
    hide = load_lab("01", labs_dir=root).hide
    assert str((root / "01_one").resolve()) in hide
    assert str((root / "02_two").resolve()) in hide   # another lab's master and submissions
    assert str((tmp_path / ".git").resolve()) in hide  # the history holds the same files


def test_symbolic_links_in_a_folder_are_not_followed(tmp_path):
    """A link to the master (or any file the grader can read) is not graded as a notebook."""
    subs = tmp_path / "subs"
    subs.mkdir()
    write_notebook(subs / "honest.ipynb", hostile_notebook(CORPUS_DIR / "change_cwd.cells"))
    os.symlink(LAB_DIR / "master.ipynb", subs / "mallory.ipynb")
    os.symlink(LAB_DIR, subs / "eve")
    found, problems = collect([subs])
    assert [s.student for s in found] == ["honest"]
    assert len(problems) == 2 and all("symbolic link" in p for p in problems)


def test_safe_names_never_collide():
    changed = safe_name("Jane Doe_12345")
    assert changed != "Jane Doe_12345"
    assert safe_name(changed) != changed  # an identity spelled like a changed name gets its own
    assert safe_name("alice") == "alice"


def test_a_message_with_too_many_values_is_refused_unparsed():
    line = b'{"op":"answer","x":[' + b"[]," * MAX_TOKENS + b"[]]}"
    with pytest.raises(ProtocolError, match="JSON values"):
        decode_message(line)
    with pytest.raises(ProtocolError) as err:
        decode_message('{"op":"a","secret 87.125":1,"secret 87.125":2}')
    assert "87.125" not in str(err.value)  # the sandbox's text is not echoed


def test_hidden_failures_name_builtin_exceptions_only():
    cases = [{"name": "hidden 1", "group": "hidden", "passed": False, "kind": "error",
              "message": "raised ZeroDivisionError: division by zero"},
             {"name": "hidden 2", "group": "hidden", "passed": False, "kind": "error",
              "message": "raised T0_87p125: x"}]
    text = question_text({"name": "q1", "function": "f", "points": 1.0, "score": 0.0,
                          "reason": "", "cases": cases})
    assert "raised ZeroDivisionError" in text and "87" not in text and "raised an error" in text


ROOT = Path(__file__).resolve().parents[1]
PLANT_OPENING = """# QUESTION q1
from ecool.plant import Plant
def opening(T, T_low, T_high, psi):
    params = PlantParameters().replace(T_low=T_low, T_high=T_high, psi=psi)
    return Plant(params).opening(T)
"""
DRIVE_DERIVATIVES = """# QUESTION q4
from ecool.plant import Plant
_plant = Plant(fidelity="full")
def spool_step(v_s, t):
    t = np.asarray(t, dtype=float)
    d = _plant._drive0
    def rhs(tk, s):
        y = _plant.initial_state()
        y[d:d + 3] = s
        dy = np.zeros(_plant.n_states)
        _plant._drive_derivatives(y, v_s, dy)
        return dy[d:d + 3]
    sol = solve_ivp(rhs, (0.0, float(t[-1])), [0.0, 0.0, 0.0], t_eval=t, method="LSODA",
                    rtol=1e-9, atol=1e-13)
    return sol.y[1]
"""


def _with_cell(lab, question, source, path):
    """The lab's correct example submission with the cell of ``question`` replaced."""
    nb = json.loads((ROOT / "labs" / lab / "submissions" / "correct.ipynb").read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        if cell["cell_type"] == "code" and "".join(cell["source"]).startswith(f"# QUESTION {question}\n"):
            cell["source"] = source
    path.write_text(json.dumps(nb), encoding="utf-8")
    return str(path)


@pytest.mark.slow
def test_copies_of_a_forbidden_equation_inside_ecool_are_forbidden(tmp_path):
    """Lab 1 q1 through Plant.opening (eq. 2.3 like thermostat.opening) scores nothing and
    says why; the honest submission, whose narrative runs simulations in every sandbox,
    keeps full marks (a simulation reaching the copy only raises there, no hit)."""
    cheat = _with_cell("01_thermostat", "q1", PLANT_OPENING, tmp_path / "cheat.ipynb")
    honest = str(ROOT / "labs" / "01_thermostat" / "submissions" / "correct.ipynb")
    report = grade(str(ROOT / "labs" / "01_thermostat"), [cheat, honest], out=tmp_path / "out",
                   jobs=2, timeout=30, memory_mb=512, progress=False)
    by = {r["student"]: r for r in report.results}
    q1 = by["cheat"]["questions"][0]
    assert (q1["score"], q1["status"]) == (0.0, "forbidden")
    assert "ecool.thermostat.opening" in q1["reason"]
    expected = json.loads((ROOT / "labs" / "01_thermostat" / "submissions" / "expected.json").read_text())
    assert by["correct"]["score"] == expected["correct"]["total"]


@pytest.mark.slow
def test_the_full_drive_derivatives_are_forbidden_with_the_spool_equation(tmp_path):
    """Lab 3 q4 integrated with Plant._drive_derivatives (eq. 2.14 like
    hydraulics.spool_acceleration, which q4 forbids) scores nothing."""
    cheat = _with_cell("03_spool", "q4", DRIVE_DERIVATIVES, tmp_path / "cheat.ipynb")
    report = grade(str(ROOT / "labs" / "03_spool"), [cheat], out=tmp_path / "out", timeout=30,
                   memory_mb=512, progress=False)
    q4 = report.results[0]["questions"][3]
    assert (q4["score"], q4["status"]) == (0.0, "forbidden"), q4["reason"]
    assert "ecool.hydraulics.spool_acceleration" in q4["reason"]


def test_a_same_equation_copy_is_forbidden_from_student_code_only():
    """Forbidding a function tagged with an equation disables every function of its
    package tagged the same: called by the student it records a hit and raises the
    forbidden marker; reached through the package's own code it raises without a hit."""
    pkg = types.ModuleType("_grader_eq_demo")
    code = ("def reference(x):\n    return 2 * x\n"
            "class Model:\n    def inlined(self, x):\n        return 2 * x\n"
            "    def public(self, x):\n        return self.inlined(x) + 1\n"
            "def unrelated(x):\n    return 3 * x\n")
    exec(compile(code, "<_grader_eq_demo>", "exec"), pkg.__dict__)
    for func in (pkg.reference, pkg.Model.inlined):
        func.__module__, func.__equations__ = pkg.__name__, ("9.9",)
    pkg.Model.public.__module__ = pkg.unrelated.__module__ = pkg.__name__
    sys.modules[pkg.__name__] = pkg
    try:
        start = len(tripwire.hits)
        report = tripwire.install([f"{pkg.__name__}.reference"])
        assert report[f"{pkg.__name__}.reference"].endswith(f"same equation: {pkg.__name__}.Model.inlined")
        with pytest.raises(RuntimeError, match=r"^\[unavailable\]"):
            pkg.Model().public(1.0)                      # through the package: no hit
        assert tripwire.hits[start:] == []
        with pytest.raises(RuntimeError, match=r"^\[forbidden\] _grader_eq_demo.Model.inlined"):
            pkg.Model().inlined(1.0)                     # from the student's code: a hit
        assert tripwire.hits[start:] == [f"{pkg.__name__}.reference"]
        assert pkg.unrelated(1.0) == 3.0
    finally:
        del sys.modules[pkg.__name__]


def test_the_static_scan_names_copies_and_re_exports_without_importing():
    """The parent's scan finds a same-equation copy and a re-export from its table of
    ecool's names, and never imports what a notebook names (ecool.__main__ runs the CLI)."""
    import ecool.thermostat  # noqa: F401 - what loading the lab imports
    from grader.forbidden import scan_source
    forbid = ["ecool.thermostat.opening"]
    assert scan_source("import ecool\necool.plant.Plant.opening", forbid) == forbid
    assert scan_source("from ecool import Plant\nPlant.opening", forbid) == forbid
    assert scan_source("from ecool.plant import Plant as P\nP.valve_opening", forbid) == forbid
    assert scan_source("import ecool\necool.plant.Plant.heat_flows", forbid) == []
    sys.modules.pop("ecool.__main__", None)
    assert scan_source("if False:\n    import ecool.__main__\n    ecool.__main__.x.y", forbid) == []
    assert "ecool.__main__" not in sys.modules


def _honest_notebook(path):
    return write_notebook(path, hostile_notebook(CORPUS_DIR / "change_cwd.cells"))


def test_identity_comes_from_the_download_layout_and_clashes_hurt_nobody(tmp_path):
    """mallory's zip holds alice/lab1.ipynb and bob/lab1.ipynb: both stay mallory's (a zip
    inside a folder is one student's upload), alice keeps her own row, no row for bob
    appears; a backslash in a file name is part of the name, not a folder."""
    subs = tmp_path / "subs"
    (subs / "alice").mkdir(parents=True)
    (subs / "mallory").mkdir()
    _honest_notebook(subs / "alice" / "lab1.ipynb")
    _honest_notebook(subs / "alice\\mallory.ipynb")
    with zipfile.ZipFile(subs / "mallory" / "upload.zip", "w") as zf:
        zf.write(_honest_notebook(tmp_path / "x.ipynb"), "alice/lab1.ipynb")
        zf.write(_honest_notebook(tmp_path / "y.ipynb"), "bob/lab1.ipynb")
    found, problems = collect([subs])
    assert [(s.student, s.problem) for s in found] == [
        ("alice", ""), ("alice\\mallory", ""), ("mallory/1", ""), ("mallory/2", "")]
    assert len(problems) == 1 and problems[0].startswith("identity clash: 2 submissions claim 'mallory'")


def test_gradebook_cells_never_run_as_formulas_and_logs_never_drive_the_terminal(tmp_path, capsys):
    from grader.cli import main
    lab = types.SimpleNamespace(questions=[], manual=[])   # gradebook_csv reads the names only
    rows = [{"student": s, "questions": [], "score": 0.0, "max_score": 0.0, "status": "error",
             "message": m} for s, m in [("=1+1", "-2+3"), ("@SUM(A1:A9)", "ok"),
                                        ('=HYPERLINK("http://evil","x")', "+1")]]
    table = list(csv.reader(io.StringIO(gradebook_csv(rows, lab))))
    assert [r[0] for r in table[1:]] == ["'=1+1", "'@SUM(A1:A9)", "'=HYPERLINK(\"http://evil\",\"x\")"]
    assert [r[-1] for r in table[1:]] == ["'-2+3", "ok", "'+1"]
    (tmp_path / "\x1b[2J\x1b]0;pwned\x07.ipynb").write_text("{")
    main(["-q", "grade", str(LAB_DIR), str(tmp_path / "\x1b[2J\x1b]0;pwned\x07.ipynb"),
          "--out", str(tmp_path / "out"), "--timeout", "3", "--memory", "256"])
    err = capsys.readouterr().err
    assert "\\x1b[2J\\x1b]0;pwned\\x07" in err and "\x1b" not in err and "\x07" not in err
    gradebook = (tmp_path / "out" / "gradebook.csv").read_text(encoding="utf-8")
    assert "\\x1b[2J" in gradebook and "\x1b" not in gradebook


def test_undecodable_names_and_huge_numbers_are_one_rows_problem(tmp_path):
    """A file name that is not UTF-8 and a notebook with a 5000-digit integer once ended
    the batch (UnicodeEncodeError writing results, ValueError from the digit limit)."""
    subs = tmp_path / "subs"
    subs.mkdir()
    nb = _honest_notebook(subs / "digits.ipynb")
    text = nb.read_text()
    nb.write_text(text.replace('"metadata": {}', '"metadata": {"n": ' + "7" * 5000 + "}", 1))
    os.rename(_honest_notebook(subs / "x.ipynb"), os.fsencode(subs) + b"/caf\xe9.ipynb")
    report = grade(str(LAB_DIR), [str(subs)], out=tmp_path / "out", timeout=5, memory_mb=256,
                   progress=False)
    by = {r["student"]: r for r in report.results}
    assert set(by) == {"caf\\xe9", "digits"}
    assert by["caf\\xe9"]["score"] == 10.0
    assert by["digits"]["status"] == "error" and "a number too long to read" in by["digits"]["message"]
    assert "caf\\xe9" in (tmp_path / "out" / "gradebook.csv").read_text(encoding="utf-8")


def test_zip_members_are_streamed_not_held(tmp_path, monkeypatch):
    """25 members of 4 MB (a 3.9 MB zip once took 4.1 GB): collecting holds one member at
    a time, and an archive's total is bounded."""
    import tracemalloc

    import grader.submissions as submissions
    member = json.dumps({"cells": [], "metadata": {"pad": " " * (4 << 20)}, "nbformat": 4})
    with zipfile.ZipFile(tmp_path / "canvas.zip", "w", zipfile.ZIP_DEFLATED) as zf:
        for k in range(25):
            zf.writestr(f"s{k:02d}_1_2_lab.ipynb", member)
    tracemalloc.start()
    found, _ = collect([tmp_path / "canvas.zip"])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert len(found) == 25 and peak < 24 << 20, peak      # 100 MB of members
    monkeypatch.setattr(submissions, "MAX_ARCHIVE_BYTES", 10 << 20)
    found, problems = collect([tmp_path / "canvas.zip"])
    assert len(found) == 2 and any("bytes of notebooks" in p for p in problems)


def test_instructor_mistakes_exit_2_with_one_line(tmp_path, capsys):
    from grader.cli import main
    sub = _honest_notebook(tmp_path / "ok.ipynb")
    (tmp_path / "file").write_text("x")
    broken = tmp_path / "lab"
    shutil.copytree(LAB_DIR, broken)
    (broken / "master.ipynb").unlink()
    os.symlink("/proc/self/mem", broken / "master.ipynb")      # exists, reading fails (EIO)
    cases = [(["--out", str(tmp_path / "file")], "is not a folder"),
             (["--out", str(tmp_path / "o"), "--timeout", "inf"], "timeout must be a number"),
             (["--out", "/proc/grader-out"], "cannot be written")]
    for extra, expected in cases:
        assert main(["grade", str(LAB_DIR), str(sub)] + extra) == 2
        err = capsys.readouterr().err.strip().split("\n")
        assert len(err) == 1 and expected in err[0], err
    assert main(["grade", str(broken), str(sub), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().split("\n")
    assert len(err) == 1 and "the lab cannot be read" in err[0], err


def test_an_unreadable_submission_is_one_row(tmp_path):
    ok = _honest_notebook(tmp_path / "ok.ipynb")
    os.symlink("/proc/self/mem", tmp_path / "bad.ipynb")
    report = grade(str(LAB_DIR), [str(ok), str(tmp_path / "bad.ipynb")], out=tmp_path / "out",
                   timeout=5, memory_mb=256, progress=False)
    by = {r["student"]: r for r in report.results}
    assert by["ok"]["score"] == 10.0
    assert by["bad"]["status"] == "error" and "cannot be read" in by["bad"]["message"]


def test_the_static_scan_is_bounded_in_size_and_time():
    """150,000 chains in 4.4 MB once took 21.6 minutes of the parent's CPU: the scan stops
    at its size and time budgets and says which cells it left (run-time tripwires hold)."""
    import time

    from grader.forbidden import scan_cells
    forbid = ["coolref.thermal.newton_temperature"]
    chain = "coolref.thermal.cooling_curve.x.y\n"
    cells = [(i, "import coolref\n" + chain * 5000) for i in range(30)]    # 30 x 170 kB
    start = time.monotonic()
    found = scan_cells(cells, forbid, max_chars=10**9, max_seconds=0.5)
    assert time.monotonic() - start < 5.0
    assert found == {} and found.skipped and found.skipped[-1] == 29
    found = scan_cells([(0, "x = 1\n" * 10), (1, "y = 2\n" * 400_000), (2, "z = 3")], forbid,
                       max_chars=1_000_000)
    assert found.skipped == [1, 2]


def test_cells_left_unscanned_are_named_in_the_row(tmp_path, monkeypatch):
    from grader import runner
    from grader.forbidden import scan_cells
    monkeypatch.setattr(runner, "scan_cells", functools.partial(scan_cells, max_chars=10))
    sub = _honest_notebook(tmp_path / "ok.ipynb")
    (result,) = grade(str(LAB_DIR), [str(sub)], out=tmp_path / "out", timeout=5, memory_mb=256,
                      progress=False).results
    assert result["score"] == 10.0 and "not scanned for forbidden names" in result["message"]


def test_a_grader_bug_costs_one_row_not_the_batch(tmp_path, monkeypatch):
    """Should judging still raise for some answer nobody foresaw, that row says so and
    the others are graded."""
    from grader import runner
    judge_question = runner._judge_question

    def fragile(question, answer, *rest):
        if isinstance(answer, dict) and any(r.get("value", {}).get("t") == "unsup"
                                            for r in answer["results"]):
            raise RuntimeError("unforeseen")      # wrong_types returns a complex number
        return judge_question(question, answer, *rest)

    monkeypatch.setattr(runner, "_judge_question", fragile)
    ok = _honest_notebook(tmp_path / "ok.ipynb")
    bad = write_notebook(tmp_path / "bad.ipynb", hostile_notebook(CORPUS_DIR / "wrong_types.cells"))
    report = grade(str(LAB_DIR), [str(ok), str(bad)], out=tmp_path / "out", timeout=5,
                   memory_mb=256, progress=False)
    by = {r["student"]: r for r in report.results}
    assert by["ok"]["score"] == 10.0
    assert (by["bad"]["status"], by["bad"]["message"]) == ("error", "internal grader error: RuntimeError")


def test_static_scans_on_several_threads_never_parse_at_once(monkeypatch):
    # CPython 3.11's AST converter counts its recursion per interpreter, so two parses at once
    # can raise a spurious SystemError (python/cpython#106905); a batch scans on --jobs threads.
    import ast
    import threading
    import time

    from grader import forbidden

    inside, most = [0], [0]
    count = threading.Lock()
    real_parse = ast.parse

    def slow_parse(source, *args, **kwargs):
        with count:
            inside[0] += 1
            most[0] = max(most[0], inside[0])
        time.sleep(0.02)        # long enough that unserialised threads overlap
        try:
            return real_parse(source, *args, **kwargs)
        finally:
            with count:
                inside[0] -= 1

    monkeypatch.setattr(forbidden.ast, "parse", slow_parse)
    found = []
    threads = [threading.Thread(target=lambda: found.append(
        forbidden.scan_source("import math\nmath.sqrt(2)", ["math.sqrt"]))) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert found == [["math.sqrt"]] * 4
    assert most[0] == 1
