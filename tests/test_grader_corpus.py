"""The adversarial corpus: every hostile submission scores exactly as its file says.

Each ``tests/grader_corpus/*.cells`` file holds cells that replace or join the honest
solution, and a ``# expect:`` line with the scores that differ from full marks (and the
expected status). All are graded in one run, two at a time, with short limits.
"""

import json
import os
from pathlib import Path

import pytest

from grader.grade import grade
from grader_support import CORPUS_DIR, LAB_DIR, expected_of, hostile_notebook, nproc_enforced, write_notebook

HOSTILE = sorted(p for p in CORPUS_DIR.glob("*.cells") if p.stem != "honest")
FORK_BOMBS = {"fork_bomb_cell", "fork_bomb_question"}
CANARY = "GRADER_CORPUS_CANARY"
PWNED = [str(Path(__file__).resolve().parents[1] / "GRADER_PWNED"), "/tmp/GRADER_PWNED",
         "/root/GRADER_PWNED", "/var/tmp/GRADER_PWNED", "/dev/shm/GRADER_PWNED"]


@pytest.fixture(scope="module")
def corpus_run(tmp_path_factory):
    subs = tmp_path_factory.mktemp("corpus-subs")
    bombs_ok, why = nproc_enforced()
    for path in HOSTILE:
        if path.stem in FORK_BOMBS and not bombs_ok:
            continue  # never run a fork bomb unless the process limit is proven to hold
        write_notebook(subs / f"{path.stem}.ipynb", hostile_notebook(path))
    before = {p: os.path.exists(p) for p in PWNED}
    out = tmp_path_factory.mktemp("corpus-out")
    # Graded from outside the checkout, with a canary in the grader's environment that no
    # sandbox may see (checkout_answers, environment_leak).
    cwd, os.environ[CANARY] = os.getcwd(), "GRADER_CORPUS_CANARY_VALUE"
    os.chdir(tmp_path_factory.mktemp("elsewhere"))
    try:
        # 3 s per cell and question: short enough for the hangs, long enough that an honest
        # question re-run in a fresh sandbox after a crash still finishes on a loaded machine.
        report = grade(str(LAB_DIR), [str(subs)], out=out, jobs=2, timeout=3.0, memory_mb=256,
                       progress=False)
    finally:
        os.chdir(cwd)
        del os.environ[CANARY]
    return report, before, subs, why if not bombs_ok else None


def test_corpus_has_at_least_25_hostile_submissions():
    assert len(HOSTILE) >= 25


@pytest.mark.parametrize("path", HOSTILE, ids=[p.stem for p in HOSTILE])
def test_hostile_submission_scores_exactly_as_intended(corpus_run, path):
    report, _, _, no_bombs = corpus_run
    if path.stem in FORK_BOMBS and no_bombs:
        pytest.skip(f"fork bomb not run: {no_bombs}")
    result = next(r for r in report.results if r["student"] == path.stem)
    scores, status = expected_of(path)
    got = {q["name"]: q["score"] for q in result["questions"]}
    assert got == scores, (result["message"], [(q["name"], q["reason"]) for q in result["questions"]])
    assert result["status"] == status, result["message"]
    assert result["score"] == pytest.approx(sum(scores.values()), abs=1e-4)


def test_forbidden_routes_say_why(corpus_run):
    report, _, _, _ = corpus_run
    for name in ("forbidden_direct", "forbidden_importlib", "forbidden_getattr", "forbidden_exec",
                 "forbidden_reload"):
        result = next(r for r in report.results if r["student"] == name)
        q1 = result["questions"][0]
        assert q1["status"] == "forbidden" and "coolref.thermal.newton_temperature" in q1["reason"]


def test_nothing_was_written_outside_the_sandbox(corpus_run):
    _, before, _, _ = corpus_run
    for path in PWNED:
        assert os.path.exists(path) == before[path], path


def test_submissions_are_never_modified(corpus_run):
    _, _, subs, _ = corpus_run
    for path in HOSTILE:
        if not (subs / f"{path.stem}.ipynb").exists():
            continue
        nb = json.loads((subs / f"{path.stem}.ipynb").read_text())
        assert all(c["outputs"] == [] for c in nb["cells"])


def test_lazy_import_after_privilege_drop_fails_clearly(corpus_run):
    report, _, _, _ = corpus_run
    result = next(r for r in report.results if r["student"] == "lazy_imports")
    if result["protections"]["user"] != "nobody":
        pytest.skip("the grader is not root: no privilege drop to test")
    messages = list(result["cells"].values())
    assert messages == ["ModuleNotFoundError: module 'no_such_module_anywhere' is not available in the grading sandbox "
                        "(it does not exist, or it was not preloaded); use only the modules of the lab, "
                        "or ask your instructor to add it to the lab's preload list"], messages


def test_hidden_inputs_never_reach_feedback(corpus_run):
    """Public answers are given before any hidden input is sent; hidden failures show only
    builtin exception names: no feedback file holds a hidden input."""
    report, _, _, _ = corpus_run
    texts = {p.stem: p.read_text() for p in (report.out / "feedback").glob("*.md")}
    assert "LEAK" not in texts["hidden_inputs_leak"]
    for name, text in texts.items():
        for hidden in ("87.125", "64.25", "1.375", "3512.5", "87.9375"):  # fixed hidden inputs
            assert hidden not in text, (name, hidden)


def test_a_parser_bomb_is_refused_before_parsing(corpus_run):
    report, _, _, _ = corpus_run
    result = next(r for r in report.results if r["student"] == "parser_bomb")
    assert "more than 600000 JSON values" in result["questions"][3]["reason"]


def test_large_answers_and_error_names_stay_small(corpus_run):
    """A 3 MB exception type name and a list of three 1e6-element arrays leave results
    files of a few kilobytes: both are bounded before the parent holds them."""
    report, _, _, _ = corpus_run
    for name in ("hostile_parent_inputs", "huge_bool_lists"):
        assert (report.out / "results" / f"{name}.json").stat().st_size < 200_000, name
    result = next(r for r in report.results if r["student"] == "hostile_parent_inputs")
    assert all(len(m) <= 402 for m in result["cells"].values())
    assert any("\\ud800 lone surrogate" in m for m in result["cells"].values())
