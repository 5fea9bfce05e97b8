"""Authoring mistakes stop the author, with one line naming the question and the fix."""

import pytest

from grader.errors import AuthoringError
from grader.exercise import Case, Question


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
