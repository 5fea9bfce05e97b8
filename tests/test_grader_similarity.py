"""Code similarity: fingerprints, base-code removal, ranking, the report's escaping, the CLI."""

import csv
import io
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from grader.cli import main
from grader.fingerprint import kgram_hashes, normalise, winnow
from grader.similarity import Settings, base_hashes, fingerprint_document, forbidden_sources, similarity
from grader.similarity_report import similarity_csv, similarity_html, write_report
from grader_support import LAB_DIR, write_notebook
from grader_support.lab1_variants import STYLES, disguise

REPO = Path(__file__).resolve().parents[1]
LAB1 = REPO / "labs" / "01_thermostat"

def _cells(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def _source(cell):
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def _write(path, nb):
    path.write_text(json.dumps(nb), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def lab1(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lab1")
    correct = json.loads((LAB1 / "submissions" / "correct.ipynb").read_text(encoding="utf-8"))
    untouched = json.loads((LAB1 / "submissions" / "untouched.ipynb").read_text(encoding="utf-8"))
    _write(folder / "ann.ipynb", correct)
    copy = json.loads(json.dumps(correct))
    for cell in _cells(copy):
        cell["source"] = disguise(_source(cell), lambda name: "v2")
    _write(folder / "bea.ipynb", copy)
    own = json.loads(json.dumps(untouched))
    for cell in _cells(own):
        first = _source(cell).split("\n", 1)[0]
        q = first.removeprefix("# QUESTION ").strip() if first.startswith("# QUESTION") else None
        if q in STYLES:  # a student who worked alone: other algorithms, other habits
            cell["source"] = first + "\n" + STYLES[q][0]
    _write(folder / "cem.ipynb", own)
    _write(folder / "dan.ipynb", untouched)
    _write(folder / "eve.ipynb", untouched)
    (folder / "fay.ipynb").write_text("{not json", encoding="utf-8")
    report = similarity(str(LAB1), [str(folder)])
    return report, {d.student: i for i, d in enumerate(report.documents)}


def _pair(report, index, x, y):
    want = {index[x], index[y]}
    return next((p for p in report.pairs if {p.a, p.b} == want), None)


def test_a_renamed_reformatted_copy_ranks_first_with_score_one(lab1):
    report, index = lab1
    top = report.pairs[0]
    assert {report.documents[top.a].student, report.documents[top.b].student} == {"ann", "bea"}
    # Renaming, re-spacing and re-commenting leave the normalised tokens as they were, so the
    # two fingerprint sets are equal and Dice's coefficient is exactly 1.
    assert top.score == 1.0
    assert top.fragments and top.fragments[0].tokens >= Settings().k + Settings().window - 1


def test_students_sharing_only_the_handout_are_not_paired(lab1):
    report, index = lab1
    assert _pair(report, index, "dan", "eve") is None
    assert report.sizes[index["dan"]] == 0 and report.sizes[index["eve"]] == 0
    assert report.base["forbidden"] == [str((REPO / "ecool" / "thermostat.py").resolve())]


def test_the_handout_is_what_makes_untouched_notebooks_differ_from_copies():
    # The same two untouched notebooks without base removal share every fingerprint.
    data = json.loads((LAB1 / "submissions" / "untouched.ipynb").read_text(encoding="utf-8"))
    cells = [(i, _source(c)) for i, c in enumerate(data["cells"]) if c["cell_type"] == "code"]
    doc = fingerprint_document("dan", "x", cells, np.empty(0, dtype=np.uint64), Settings())
    assert len(doc.hashes) > 100
    base = base_hashes([src for _, src in cells], Settings().k)
    assert len(fingerprint_document("dan", "x", cells, base, Settings()).hashes) == 0


def test_independent_work_scores_far_below_the_copy(lab1):
    report, index = lab1
    own = _pair(report, index, "ann", "cem")
    assert own is None or own.score < 0.5 * report.pairs[0].score


def test_unreadable_notebooks_are_left_out_with_a_line(lab1):
    report, index = lab1
    assert "fay" not in index
    assert any("fay.ipynb" in line and "invalid JSON" in line for line in report.problems)


def test_shared_run_at_the_guarantee_threshold_is_always_found():
    # Schleimer et al.: two texts sharing w + k - 1 tokens share a fingerprint; a shared run
    # shorter than k tokens cannot produce one. Random texts, seeded.
    rng = np.random.default_rng(7)
    k, w = 5, 4
    for _ in range(200):
        common = [f"t{x}" for x in rng.integers(0, 10**6, w + k - 1)]
        a = [f"a{x}" for x in rng.integers(0, 10**6, 30)] + common + [f"a{x}" for x in rng.integers(0, 10**6, 9)]
        b = [f"b{x}" for x in rng.integers(0, 10**6, 11)] + common + [f"b{x}" for x in rng.integers(0, 10**6, 40)]
        ha, hb = kgram_hashes(a, k), kgram_hashes(b, k)
        assert set(ha[winnow(ha, w)].tolist()) & set(hb[winnow(hb, w)].tolist())
        short = common[:k - 1]
        hs = kgram_hashes(["x"] * 5 + short + ["y"] * 5, k)
        assert not set(hs.tolist()) & set(hb.tolist())


def test_normalisation_keeps_structure_and_abstracts_names_and_literals():
    a = normalise("def f(x):\n    return x + 1  # add\n")
    b = normalise("def grow(value):\n\n    return value + 99\n")
    assert a.tokens == b.tokens == ["def", "N", "(", "N", ")", ":", ";", "{", "return", "N", "+", "0",
                                    ";", "}"]
    assert normalise("return x - 1\n").tokens != normalise("return x + 1\n").tokens
    broken = normalise("x = (1,\n")
    assert not broken.complete and broken.tokens[:3] == ["N", "=", "("]


def test_forbidden_sources_are_found_as_files_without_importing(tmp_path):
    pkg = tmp_path / "trap"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("raise RuntimeError('imported')\n")
    (pkg / "mod.py").write_text("raise RuntimeError('imported')\n")
    found = forbidden_sources(["trap.mod.func", "trap.mod.Class.method", "nowhere.x"], [str(tmp_path)])
    assert found == [(pkg / "mod.py").resolve()]
    assert "trap" not in sys.modules


def test_forbidden_sources_of_an_installed_package_need_no_sys_path_entry(monkeypatch):
    # However ecool is installed (editable or not), its files are found without the checkout
    # on sys.path and without importing it.
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", ".", str(REPO))])
    for name in [m for m in sys.modules if m == "ecool" or m.startswith("ecool.")]:
        monkeypatch.delitem(sys.modules, name)
    found = forbidden_sources(["ecool.results.SimulationResult.steady_state_error", "ecool.thermostat.play"])
    assert found == [(REPO / "ecool" / "results.py").resolve(), (REPO / "ecool" / "thermostat.py").resolve()]
    assert "ecool.results" not in sys.modules


def _example_subs(extra_a="", extra_b=""):
    """Two students of the example lab: the same heat_rate, renamed; one pasted forbidden code."""
    cells_a = ["import numpy as np",
               "def heat_rate(m_dot, cp, dT):\n    total = m_dot * cp * dT\n    if total < 0:\n"
               "        total = -total\n    scaled = total * 1.0 + 0.0\n    return float(scaled)\n" + extra_a]
    cells_b = ["import numpy as np",
               "def heat_rate(a, b, c):\n    q = a * b * c\n    if q < 0:\n        q = -q\n"
               "    s = q * 2.0 + 5.0\n    return float(s)\n" + extra_b]
    return cells_a, cells_b


def test_pasted_forbidden_library_code_is_not_evidence_between_students(tmp_path):
    pasted = (REPO / "tests" / "grader_lab" / "refpkg" / "coolref" / "thermal.py").read_text(encoding="utf-8")
    folder = tmp_path / "subs"
    folder.mkdir()
    write_notebook(folder / "ann.ipynb", ["import numpy as np", pasted])
    write_notebook(folder / "bob.ipynb", ["import numpy as np", pasted])
    report = similarity(str(LAB_DIR), [str(folder)])
    assert report.base["forbidden"] == [str((REPO / "tests/grader_lab/refpkg/coolref/thermal.py").resolve())]
    assert report.pairs == []


HOSTILE_NAME = '=HYPERLINK("x")<img src=x onerror=alert(1)>'


@pytest.fixture()
def hostile_report(tmp_path):
    a, b = _example_subs(extra_a='    note = "</pre><script>alert(1)</script>"\n',
                         extra_b='    text = "</pre><script>alert(1)</script>"\n')
    folder = tmp_path / "subs"
    (folder / HOSTILE_NAME).mkdir(parents=True)
    (folder / "bob").mkdir()
    write_notebook(folder / HOSTILE_NAME / "lab.ipynb", a)
    write_notebook(folder / "bob" / "lab.ipynb", b)
    return similarity(str(LAB_DIR), [str(folder)], settings=Settings(k=5, window=3))


def test_html_escapes_student_code_and_names_and_runs_nothing(hostile_report):
    page = similarity_html(hostile_report)
    assert hostile_report.pairs and hostile_report.pairs[0].score == 1.0
    assert "<script" not in page.lower() and "<img" not in page.lower()
    assert "&lt;/pre&gt;&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "&lt;img src=x onerror=alert(1)&gt;" in page
    assert "default-src 'none'" in page


def test_csv_is_ranked_and_formula_safe(hostile_report):
    rows = list(csv.reader(io.StringIO(similarity_csv(hostile_report))))
    assert rows[0][:4] == ["rank", "score", "student_a", "student_b"]
    names = {rows[1][2], rows[1][3]}
    assert "'" + HOSTILE_NAME in names and "bob" in names
    assert all(not cell.startswith(("=", "+", "-", "@")) for row in rows for cell in row)


def test_cli_writes_both_files(tmp_path, capsys):
    folder = tmp_path / "subs"
    folder.mkdir()
    a, b = _example_subs()
    write_notebook(folder / "ann.ipynb", a)
    write_notebook(folder / "bob.ipynb", b)
    out = tmp_path / "out"
    assert main(["similarity", str(LAB_DIR), str(folder), "--out", str(out), "--k", "5", "--window", "3"]) == 0
    assert (out / "similarity.html").is_file()
    rows = list(csv.DictReader((out / "similarity.csv").open(encoding="utf-8")))
    assert [(r["student_a"], r["student_b"], r["score"]) for r in rows] == [("ann", "bob", "1.0000")]


@pytest.mark.parametrize("args, message", [
    (["--k", "0"], "k must be an integer >= 1; got 0"),
    (["--common", "1"], "common must be an integer >= 2; got 1"),
    (["--base", "missing.py"], "base file missing.py: cannot be read"),
    (["--top", "0"], "top must be an integer >= 1; got 0"),
])
def test_cli_bad_options_exit_2_with_one_line(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    a, b = _example_subs()
    write_notebook(tmp_path / "ann.ipynb", a)
    write_notebook(tmp_path / "bob.ipynb", b)
    assert main(["similarity", str(LAB_DIR), "ann.ipynb", "bob.ipynb", "--out", "out"] + args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_needs_two_readable_submissions(tmp_path, capsys):
    a, _ = _example_subs()
    write_notebook(tmp_path / "ann.ipynb", a)
    assert main(["similarity", str(LAB_DIR), str(tmp_path / "ann.ipynb"), "--out", str(tmp_path / "o")]) == 2
    assert "at least two readable submissions; found 1" in capsys.readouterr().err


def test_a_huge_notebook_is_read_only_up_to_the_token_limit(tmp_path):
    folder = tmp_path / "subs"
    folder.mkdir()
    a, b = _example_subs()
    write_notebook(folder / "ann.ipynb", a)
    write_notebook(folder / "bob.ipynb", b + ["x = (1 +\n" * 5000, "y = 2\n" * 5000])
    report = similarity(str(LAB_DIR), [str(folder)], settings=Settings(k=5, window=3, max_tokens=500))
    assert [d.truncated for d in report.documents] == [False, True]
    assert any("bob.ipynb: more than 500 tokens; only the first were compared" in p for p in report.problems)
    assert report.pairs and report.pairs[0].score > 0


def test_write_report_creates_the_folder(hostile_report, tmp_path):
    paths = write_report(hostile_report, tmp_path / "new" / "dir")
    assert paths["csv"].read_text(encoding="utf-8").startswith("rank,score")
