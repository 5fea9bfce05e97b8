"""The mutation audit: which mutants the operators make, and how the audit scores them.

Expected labels and scores are enumerated by hand from the small sources below.
"""

import json

import pytest

from grader.audit import audit, audit_markdown
from grader.cli import main
from grader.errors import AuthoringError, GraderError
from grader.mutate import mutants, solution_lines
from grader.notebook import code_cell, new_notebook


def _solution(body):
    return "def f(x, y):\n    # BEGIN SOLUTION\n" + body + "    # END SOLUTION\n"


def test_operators_make_the_hand_enumerated_mutants():
    labels = {m.label for m in mutants(_solution("    return 2.0 * x - y\n"))}
    assert labels == {
        "arith: 2.0 * x - y -> 2.0 * x + y",
        "negate: 2.0 * x - y -> -(2.0 * x) - y",
        "negate: 2.0 * x - y -> 2.0 * x - -y",
        "drop: 2.0 * x - y -> 2.0 * x",
        "drop: 2.0 * x - y -> -y",
        "arith: 2.0 * x -> 2.0 / x",
        "const: 2.0 -> 2.2", "const: 2.0 -> 3.0", "const: 2.0 -> 1.0",
        "const: 2.0 -> 275.15", "const: 2.0 -> -271.15",
    }


def test_comparison_index_and_argument_operators():
    src = _solution("    k = len(x) - 1\n    return g(x[k], y) if x[k] < y else 0.0\n")
    labels = {m.label for m in mutants(src)}
    assert "compare: x[k] < y -> x[k] >= y" in labels        # flipped
    assert "compare: x[k] < y -> x[k] <= y" in labels        # strictness
    assert "index: x[k] -> x[k + 1]" in labels and "index: x[k] -> x[k - 1]" in labels
    assert "args: g(x[k], y) -> g(y, x[k])" in labels
    assert "const: 1 -> 2" in labels and "const: 1 -> 0" in labels
    # an integer offset is moved by 'const' only: no second, redundant mutant of 'len(x) - 1'
    assert not any(label.startswith(("drop: len(x) - 1", "negate: len(x) - 1")) for label in labels)


def test_each_mutant_is_new_code_differing_on_one_line():
    src = _solution("    a = 1.5 * x\n    return a - y / 2.0\n")
    found = mutants(src)
    assert len({m.source for m in found}) == len(found)
    for m in found:
        compile(m.source, "mutant", "exec")
        body = m.diff.splitlines()[3:]                      # after the ---, +++ and @@ lines
        assert [line[0] for line in body] == ["-", "+"], m.diff


def test_scaffolding_tolerances_brackets_and_commutative_calls_are_left_alone():
    src = ("def f(x, y):\n    scale = 3.0 * x\n    # BEGIN SOLUTION\n"
           "    r = brentq(lambda w: w - x, 0.0, 5.0, xtol=1e-12)\n"
           "    s = solve_ivp(g, (0.0, y), [x], rtol=1e-9, atol=[1e-12, 1e-14])\n"
           "    return min(r, s)\n    # END SOLUTION\n")
    assert solution_lines(src) == {4, 5, 6}
    labels = [m.label for m in mutants(src)]
    consts = [label for label in labels if label.startswith("const:")]
    # only the start of solve_ivp's time span: 3.0 is scaffolding, brentq's 0.0 and 5.0 its
    # bracket, the rest tolerances
    assert consts == [f"const: 0.0 -> {v}" for v in ("1.0", "-1.0", "273.15", "-273.15")], consts
    assert not [label for label in labels if "brentq(" in label.split(" -> ")[0][:14]]
    assert not [label for label in labels if label.startswith("args: min(")]
    assert "arith: w - x -> w + x" in labels                  # the root's function still mutates
    assert "args: solve_ivp(g, (0.0, y), [x], rtol=1e-09, atol=[1e-12, 1e-14]) -> " \
           "solve_ivp((0.0, y), g, [x], rtol=1e-09, atol=[1e-12, 1e-14])" in labels


def test_unknown_operator_is_refused():
    with pytest.raises(ValueError, match="operators must be among"):
        mutants(_solution("    return x\n"), operators=["arith", "bogus"])


# --- the audit on a two-question lab written here -------------------------------------------

BAND = ("# QUESTION q1\ndef band(T, lo, hi):\n    # BEGIN SOLUTION\n"
        "    return min(max((T - lo) / (hi - lo), 0.0), 1.0)\n    # END SOLUTION\n")
COUNTDOWN = ("# QUESTION q2\ndef countdown(n):\n    # BEGIN SOLUTION\n    while n > 0:\n"
             "        n -= 1\n    return n\n    # END SOLUTION\n")
DEFINITION = '''
from grader.compare import Scalar
from grader.exercise import Case, Lab, Question


def ref_band(T, lo, hi):
    return min(max((T - lo) / (hi - lo), 0.0), 1.0){offset}


LAB = Lab(name="tiny", seed="s", questions=[
    Question("q1", function="band", points=2, reference=ref_band,
             compare=Scalar(rtol=1e-9, atol=1e-12),
             public=[Case(5.0, 0.0, 10.0)],
             hidden=[Case(-5.0, 0.0, 10.0), Case(15.0, 0.0, 10.0), Case(20.0, 0.0, 10.0){extra}],
             credit={credit!r}, equivalent={equivalent!r}),
    Question("q2", function="countdown", points=1, reference="master", public=[Case(3)]),
])
'''
WRONG_BAND = "arith: (T - lo) / (hi - lo) -> (T - lo) * (hi - lo)"


def _lab(folder, credit="share", equivalent=None, offset="", strong=False):
    """The tiny lab; ``strong`` adds an in-band case with lo != 0 (every other has lo = 0)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "exercises.py").write_text(DEFINITION.format(
        credit=credit, equivalent=equivalent or {}, offset=offset,
        extra=", Case(6.0, 2.0, 12.0)" if strong else ""))
    nb = new_notebook([code_cell("import math"), code_cell(BAND), code_cell(COUNTDOWN)])
    (folder / "master.ipynb").write_text(json.dumps(nb))
    return str(folder)


def _survivor(report, question, label):
    q = next(q for q in report.questions if q.name == question)
    return next((s for s in q.survivors if s["label"] == label), None)


def test_a_wrong_band_right_outside_it_survives_a_share_per_case(tmp_path):
    report = audit(_lab(tmp_path / "tiny"), timeout=1.0)
    assert not report.passed
    wrong = _survivor(report, "q1", WRONG_BAND)
    # 3 of its 4 cases lie outside the band, where the clip hides the product: 2 x 3/4
    assert wrong["score"] == pytest.approx(1.5)
    assert "+    return min(max((T - lo) * (hi - lo), 0.0), 1.0)" in wrong["diff"]
    assert wrong["equivalent"] is None
    assert f"`{WRONG_BAND}` keeps 1.5/2" in audit_markdown(report)


def test_all_or_nothing_credit_kills_it(tmp_path):
    report = audit(_lab(tmp_path / "tiny", credit="all"), questions=["q1"], timeout=1.0)
    assert _survivor(report, "q1", WRONG_BAND) is None
    # lo = 0 in every case, so 'T + lo' and 'T' for 'T - lo' are still right everywhere
    assert _survivor(report, "q1", "arith: T - lo -> T + lo")["score"] == 2
    assert _survivor(report, "q1", "drop: T - lo -> T")["score"] == 2


def test_one_in_band_case_with_lo_nonzero_kills_every_mutant(tmp_path):
    report = audit(_lab(tmp_path / "tiny", credit="all", strong=True), questions=["q1"],
                   timeout=1.0)
    assert report.passed and report.questions[0].survivors == []


def test_a_listed_equivalent_passes_and_a_stale_listing_fails(tmp_path):
    survivors = [s["label"] for s in audit(_lab(tmp_path / "a"), questions=["q1"],
                                           timeout=1.0).questions[0].survivors]
    listed = dict.fromkeys(survivors, "a reason")
    assert audit(_lab(tmp_path / "b", equivalent=listed), questions=["q1"], timeout=1.0).passed
    stale = dict(listed, **{"const: 9.0 -> 10.0": "no such mutant"})
    q = audit(_lab(tmp_path / "c", equivalent=stale), questions=["q1"], timeout=1.0).questions[0]
    assert q.stale == ["const: 9.0 -> 10.0"] and not q.passed


def test_hanging_mutants_are_stopped_and_score_nothing(tmp_path):
    report = audit(_lab(tmp_path / "tiny"), questions=["q2"], timeout=0.5)
    q2 = report.questions[0]
    # 'n += 1' and 'n -= 0' never leave the loop; every other mutant returns a wrong count
    assert q2.timeouts == 2 and q2.survivors == [] and q2.passed


def test_a_master_that_fails_its_own_cases_is_an_authoring_error(tmp_path):
    with pytest.raises(AuthoringError, match=r"question 'q1': the master's own solution scores 0/2"):
        audit(_lab(tmp_path / "tiny", offset=" + 0.125"), questions=["q1"])


def test_bad_arguments_name_themselves(tmp_path):
    lab = _lab(tmp_path / "tiny")
    with pytest.raises(GraderError, match="no question 'q9'"):
        audit(lab, questions=["q9"])
    with pytest.raises(ValueError, match="draws must be"):
        audit(lab, draws=0)


def test_cli_exit_codes_and_reports(tmp_path, capsys):
    weak, out = _lab(tmp_path / "weak"), tmp_path / "out"
    assert main(["audit", weak, "--question", "q1", "--out", str(out), "--timeout", "1"]) == 1
    assert "Verdict: FAIL" in (out / "audit.md").read_text()
    data = json.loads((out / "audit.json").read_text())
    assert data["passed"] is False and data["questions"][0]["survivors"]
    assert WRONG_BAND in capsys.readouterr().err
    strong = _lab(tmp_path / "strong", credit="all", strong=True)
    code = main(["audit", strong, "--question", "q1", "--timeout", "1"])
    err = capsys.readouterr().err
    assert code == 0, err
    assert main(["audit", str(tmp_path / "nowhere")]) == 2
