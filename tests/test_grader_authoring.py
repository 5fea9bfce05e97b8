"""Authoring mistakes stop the author, with one line naming the question and the fix."""

import json

import pytest

from grader.assign import assign
from grader.cli import main
from grader.errors import AuthoringError
from grader.exercise import Case, Draw, Question
from grader.labs import load_lab
from grader.notebook import code_cell, new_notebook


def test_a_function_question_needs_a_public_case_or_a_reason():
    with pytest.raises(AuthoringError, match=r"question 'q7': no public case, so the self-check "
                                             r"cannot check it; add one, or say why with no_public="):
        Question("q7", function="f", points=1, reference=abs, hidden=[Case(1.0)])
    q = Question("q7", function="f", points=1, reference=abs, hidden=[Case(1.0)],
                 no_public="each case runs a 40 s simulation")
    assert q.no_public == "each case runs a 40 s simulation"


def test_credit_and_equivalent_are_validated():
    with pytest.raises(AuthoringError, match="question 'q1': credit must be 'share' or 'all'; got 'most'"):
        Question("q1", function="f", points=1, reference=abs, public=[Case(1.0)], credit="most")
    with pytest.raises(AuthoringError, match="question 'q1': equivalent must map each mutant label "
                                             "to a non-empty reason"):
        Question("q1", function="f", points=1, reference=abs, public=[Case(1.0)],
                 equivalent={"const: 1.0 -> 2.0": " "})


@pytest.mark.parametrize("credit, passed, n, points", [
    ("share", 2, 3, 2.0), ("share", 0, 3, 0.0), ("all", 2, 3, 0.0), ("all", 3, 3, 3.0)])
def test_score_follows_the_credit_rule(credit, passed, n, points):
    q = Question("q1", function="f", points=3, reference=abs, public=[Case(1.0)], credit=credit)
    assert q.score(passed, n) == points


# --- checks at load (assign and grade) and at assign, on a one-question lab written here ----

MASTER = "# QUESTION q1\ndef root(x, k):\n    # BEGIN SOLUTION\n    return math.sqrt(x) * k\n    # END SOLUTION\n"


def _one_question_lab(folder, *, question="", lab=""):
    folder.mkdir()
    (folder / "exercises.py").write_text(
        "import math\nfrom grader.exercise import Case, Draw, Lab, Question\n"
        f"LAB = Lab(name='one', seed='s'{lab}, questions=[Question('q1', function='root', "
        f"points=1, reference='master', public=[Case(4.0, 1.0)]{question})])\n")
    nb = new_notebook([code_cell("import math"), code_cell(MASTER)])
    (folder / "master.ipynb").write_text(json.dumps(nb))
    return str(folder)


@pytest.mark.parametrize("question, lab, message", [
    (", forbid=['math.sqroot']", "",
     "exercises.py: question 'q1': forbid entry 'math.sqroot' does not resolve to a module "
     "attribute: fix its spelling (nothing would be forbidden)"),
    ("", ", preload=['numpyy']",
     "exercises.py: preload module 'numpyy' cannot be imported (no such module): install it, "
     "or fix or remove it in Lab(preload=...)"),
    (", draw=Draw(2, x=(0.0, 9.0), kk=(1.0, 2.0))", "",
     "exercises.py: question 'q1': Draw names (x, kk) are not the function's parameters in "
     "order (x, k): rename them; drawn values are passed by position"),
])
def test_authoring_mistakes_stop_loading_with_one_line(tmp_path, question, lab, message):
    folder = _one_question_lab(tmp_path / "lab", question=question, lab=lab)
    with pytest.raises(AuthoringError) as info:
        load_lab(folder)
    assert str(info.value) == message
    assert "\n" not in str(info.value)


def test_draw_names_are_checked_against_declared_params_at_definition():
    with pytest.raises(AuthoringError, match=r"question 'q1': Draw names \(k, x\) are not the "
                                             r"function's parameters in order \(x, k\)"):
        Question("q1", function="f", points=1, reference=abs, public=[Case(1.0, 1.0)],
                 params=("x", "k"), draw=Draw(2, k=(0.0, 1.0), x=(0.0, 1.0)))


def test_a_reference_raising_on_a_drawn_case_stops_assign(tmp_path, capsys):
    folder = _one_question_lab(tmp_path / "lab", question=", draw=Draw(3, x=(-9.0, 1.0), k=(1.0, 2.0))")
    load_lab(folder)                      # the public case is fine; only draws can fail
    with pytest.raises(AuthoringError, match=r"^question 'q1', hidden \d: the reference raised "
                                             r"ValueError: math domain error \(on test submission "
                                             r"\d at assign: narrow the Draw ranges or fix the "
                                             r"reference\)$"):
        assign(folder, out=tmp_path / "out", install_from="ecool-labs")
    # an install source given, so that the only line is the authoring error's
    assert main(["assign", folder, "--out", str(tmp_path / "out2"), "--install-from", "ecool-labs"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("grader: question 'q1', hidden ")
    assert not (tmp_path / "out2" / "student").exists()


def test_a_preload_module_that_fails_to_import_stops_grading(tmp_path, capsys):
    folder = _one_question_lab(tmp_path / "lab", lab=", preload=['broken'], python_path=['pkg']")
    (tmp_path / "lab" / "pkg").mkdir()
    (tmp_path / "lab" / "pkg" / "broken.py").write_text("raise ImportError('needs libfoo')\n")
    sub = tmp_path / "subs" / "amy.ipynb"
    sub.parent.mkdir()
    sub.write_text(json.dumps(new_notebook([code_cell("def root(x, k):\n    return 2.0 * k")])))
    assert main(["-q", "grade", folder, str(sub), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "grader: lab 'one': preload module 'broken' does not import in the sandbox" in err
    assert "fix it in Lab(preload=...) before grading" in err
