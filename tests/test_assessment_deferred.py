"""Goal scores and ids made only when read: a few rows of the scores, and the report's
statistics and figures, without making the rest; the same numbers as the made arrays."""

import numpy as np
import pytest

from assessment import plots
from assessment.analysis import analyze_scores
from assessment.paired import goal_scores
from assessment.survey import survey_from_arrays

from test_assessment_paired import GOALS, ITEMS, messy, reference


def _integer(seed):
    """Two phases of uint8 answers, students missing a phase here and there."""
    m = messy(seed, phases=("pre", "post"))
    answers = np.nan_to_num(m.scores, nan=3.0).astype(np.uint8)
    return survey_from_arrays(m.student, m.term, m.phase, ITEMS, answers, GOALS,
                              phases=["pre", "post"])


def _made(g):
    """Whether ``values`` or ``students`` of ``g`` are made (vars() holds what is stored)."""
    return {name: isinstance(vars(g)[name], np.ndarray) for name in ("values", "students")}


@pytest.mark.parametrize("survey", [_integer(5), messy(7, likert=False), messy(8)],
                         ids=["uint8, two phases", "float, three phases", "Likert floats"])
def test_rows_before_the_scores_are_made_equal_the_per_student_loop(survey):
    ref = reference(survey)
    rng = np.random.default_rng(1)
    scores = goal_scores(survey)
    for g in scores:
        r = ref[g.term, g.goal]["values"]
        # pooled: rows of several terms, out of order
        index = rng.choice(g.n, min(g.n, 9), replace=False)
        got = g.rows(index)
        assert _made(g)["values"] is False
        assert g.n == r.shape[0]
        assert got.dtype == np.float64 and got.shape == (index.size, len(survey.phases))
        assert np.allclose(got, r[index], rtol=1e-12, atol=0)
        assert np.array_equal(got, g.values[index])             # bit for bit: the made path
    assert any(g.pooled and g.n > max(h.n for h in scores if not h.pooled) for g in scores)


def test_statistics_and_figures_make_neither_scores_nor_ids(tmp_path, monkeypatch):
    survey = _integer(6)
    # fewer shown than students: the figure samples rows, as on a large survey
    monkeypatch.setattr(plots, "SHOWN", 5)
    lazy = analyze_scores(goal_scores(survey))
    plots.plot_differences(lazy, tmp_path / "lazy.svg")
    plots.plot_means(lazy, tmp_path / "lazy_means.svg")
    assert all(_made(g) == {"values": False, "students": False} for g in lazy.scores)
    # the same figures from scores made before the analysis
    made = goal_scores(survey)
    for g in made:
        g.values, g.students
    assert all(_made(g) == {"values": True, "students": True} for g in made)
    made = analyze_scores(made)
    assert made.rows == lazy.rows
    plots.plot_differences(made, tmp_path / "made.svg")
    plots.plot_means(made, tmp_path / "made_means.svg")
    assert (tmp_path / "lazy.svg").read_bytes() == (tmp_path / "made.svg").read_bytes()
    assert (tmp_path / "lazy_means.svg").read_bytes() == \
        (tmp_path / "made_means.svg").read_bytes()
