"""The student's self-check: teaching feedback on the public cases."""

import numpy as np
import pytest

from grader import check
from grader.assign import assign
from grader.errors import GraderError
from grader_support import LAB_DIR, honest_cells


@pytest.fixture(scope="module")
def checks(tmp_path_factory):
    return str(assign(str(LAB_DIR), out=tmp_path_factory.mktemp("handout"))["checks"])


def _honest_namespace():
    ns = {}
    for src in honest_cells().values():
        exec(src, ns)
    return ns


def test_honest_solution_passes_every_public_case(checks):
    report = check(namespace=_honest_namespace(), checks=checks)
    assert report.passed and "all public cases pass" in repr(report)


def test_missing_function_is_named(checks):
    report = check("q3", namespace={}, checks=checks)
    assert "no function named 'heat_rate' is defined yet" in repr(report)


def test_wrong_signature_is_explained(checks):
    ns = {"heat_rate": lambda m_dot, cp: m_dot * cp}
    text = repr(check("q3", namespace=ns, checks=checks))
    assert "wrong signature: heat_rate(m_dot, cp) takes 2 parameters, but it is called with m_dot, cp, dT" in text


def test_wrong_shape_shows_expected_and_obtained(checks):
    ns = {"step_response": lambda K, tau, t: np.zeros((len(t), 1))}
    text = repr(check("q4", namespace=ns, checks=checks))
    assert "expected shape (4,); obtained shape (4, 1)" in text
    assert "hint: y(t) = K (1 - exp(-t / tau))" in text


def test_wrong_curve_gives_expected_beside_obtained_and_a_plot(checks):
    ns = {"cooling_curve": lambda T0, Ta, k, t: np.full(len(t), Ta)}
    report = check("q2", namespace=ns, checks=checks)
    text = repr(report)
    assert "expected: [90.0," in text and "obtained: [20.0," in text
    assert "q2" in report.plots and report.plots["q2"].startswith(b"\x89PNG")
    assert "<img" in report._repr_html_()


def test_case_labels_and_inputs_are_shown(checks):
    ns = {"newton_temperature": lambda T0, Ta, k, t: 0.0}
    text = repr(check("q1", namespace=ns, checks=checks))
    assert "public 1 [hot start]: FAILED   inputs (90.0, 20.0, 0.1, 5.0)" in text


def test_unknown_question_lists_valid_ones(checks):
    with pytest.raises(GraderError, match="no question 'q9' in lab 'example'; valid: q1, q2"):
        check("q9", namespace={}, checks=checks)


def test_default_namespace_is_the_callers_globals(checks):
    report = check("q6", checks=checks)
    assert "no variable named 'FAN_POWER_W'" in repr(report)


def _calls_the_reference(route):
    """A q2 that gets its answer from the forbidden coolref.thermal.cooling_curve."""
    import importlib
    thermal = importlib.import_module("coolref.thermal")
    ref = getattr(thermal, "cooling" + "_curve") if route == "getattr" else thermal.cooling_curve
    return {"cooling_curve": lambda T0, Ta, k, t: ref(T0, Ta, k, t)}


@pytest.mark.parametrize("route", ["attribute", "getattr"])
def test_a_forbidden_call_is_reported_as_grading_will_score_it(checks, route):
    report = check("q2", namespace=_calls_the_reference(route), checks=checks)
    text = repr(report)
    assert ("q2 (cooling_curve): 0/3 - cooling_curve calls coolref.thermal.cooling_curve, "
            "which q2 forbids: it will score 0") in text
    assert "all public cases pass" not in text
    assert text.endswith("-> q2 uses a forbidden function and will score 0 "
                         "(the grade also uses hidden cases)")
    assert not report.passed


def test_a_cell_that_names_a_forbidden_function_is_reported(checks):
    ns = _honest_namespace()
    ns["In"] = ["", "from coolref.thermal import cooling_curve as cc\nprint(cc(1, 0, 1, 0))"]
    text = repr(check("q2", namespace=ns, checks=checks))
    assert ("a cell you ran names coolref.thermal.cooling_curve, which q2 forbids: if that cell "
            "is in the notebook you submit, it will score 0") in text


def test_a_question_without_public_cases_is_not_said_to_pass(checks):
    report = check(namespace=_honest_namespace(), checks=checks)
    text = repr(report)
    assert "q6 (FAN_POWER_W): defined; no public case, so it is checked only when graded " \
           "(its value would give the answer away)" in text
    assert text.endswith("-> all public cases pass in q1, q2, q3, q4, q5; q6 has no public case "
                         "and will be checked only when graded (the grade also uses hidden cases)")
    only = repr(check("q6", namespace=_honest_namespace(), checks=checks))
    assert "all public cases pass" not in only


def test_a_failing_public_case_shows_the_tolerance(checks):
    text = repr(check("q3", namespace={"heat_rate": lambda m_dot, cp, dT: 1.0}, checks=checks))
    assert "expected: 20900.0\n      obtained: 1.0\n      tolerance: scalar within rtol=1e-09, atol=1e-09" in text
