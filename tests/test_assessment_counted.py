"""Statistics from the counts of each (pre, post) pair (assessment.counted) against the
per-student statistics of assessment.stats and assessment.gains.

The per-student functions are the reference (themselves checked against scipy and pingouin in
tests/test_assessment_stats.py): on surveys of integer answers, the analysis computed from the
pairs' counts must agree with the one computed with every student's scores to 1e-12 relative,
for every statistic of every term and of the pooled term — with ties, zero differences, students
at the top and the bottom of the scale, every student changing by the same amount, and both
Wilcoxon methods (exact up to 1000 non-zero differences, normal above).
"""

import math

import numpy as np
import pytest

from assessment import paired
from assessment.analysis import analyze_scores
from assessment.counted import pair_counts
from assessment.survey import survey_from_arrays


def assert_close(a, b, path="", rel=1e-12):
    """``a`` and ``b`` (nested dicts, lists, numbers) equal, floats to ``rel`` (nan = nan)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for key in a:
            assert_close(a[key], b[key], f"{path}.{key}", rel)
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, f"{path}[{i}]", rel)
    elif isinstance(a, float) and isinstance(b, float):
        assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=rel, abs=0), path
    elif not isinstance(a, (np.ndarray, paired.GoalScores)):
        assert a == b, path


def _survey(rng, students, items, *, top=5, same_gain=False):
    """Two terms of integer answers (uint8) 1..top, pre and post, shuffled rows."""
    student, term, phase, rows = [], [], [], []
    for t in ("F08", "S09"):
        pre = rng.integers(1, top + 1, (students, items))
        post = np.clip(pre + rng.integers(-1, 3, (students, items)), 1, top)
        if same_gain:                       # every student up by exactly one point per item
            pre = rng.integers(1, top, (students, 1)).repeat(items, 1)
            post = pre + 1
        for s in range(students):
            for name, answers in (("pre", pre[s]), ("post", post[s])):
                student.append(f"s{s}")
                term.append(t)
                phase.append(name)
                rows.append(answers)
    order = rng.permutation(len(rows))
    names = [f"Q{j + 1}" for j in range(items)]
    goals = {"A": names[: max(1, items // 2)], "B": names[max(1, items // 2):] or names[:1]}
    if not goals["B"] or goals["B"] == goals["A"]:
        goals = {"A": names}
    return survey_from_arrays(np.array(student)[order], np.array(term)[order],
                              np.array(phase)[order], names,
                              np.array(rows, dtype=np.uint8)[order], goals)


@pytest.mark.parametrize("students, items, top, same_gain, methods", [
    (800, 4, 5, False, {"exact", "normal"}),    # exact per term (m <= 1000), pooled normal
    (3000, 5, 5, False, {"normal"}),
    (40, 1, 5, False, {"exact"}),     # one item per goal: many ties, students at the maximum
    (300, 3, 9, False, {"exact"}),    # answers up to 9
    (50, 2, 5, True, {"exact"}),      # every difference the same: F, t, effect sizes infinite
])
def test_counts_give_the_per_student_statistics(students, items, top, same_gain, methods):
    rng = np.random.default_rng(students + items)
    survey = _survey(rng, students, items, top=top, same_gain=same_gain)
    counted = paired.goal_scores(survey)
    assert all(g.pairs is not None for g in counted)
    per_student = [paired.GoalScores(**{**vars(g), "pairs": None}) for g in counted]
    ours = analyze_scores(counted, scale_max=float(top))
    reference = analyze_scores(per_student, scale_max=float(top))
    assert ours.notes == reference.notes
    assert {r["wilcoxon_method"] for r in reference.rows} == methods
    for a, b in zip(ours.rows, reference.rows):
        assert_close(a, b, f"{a['term']}, {a['goal']}")


def test_pair_counts_count_each_students_pair():
    sums = np.array([[3, 3, 4, 0], [4, 4, 2, 8]])
    counts = pair_counts(sums, 2, 9).counts
    expected = np.zeros((9, 9), dtype=int)
    for pre, post in zip(*sums):           # one student at a time
        expected[pre, post] += 1
    np.testing.assert_array_equal(counts, expected)


def test_float_scores_keep_the_per_student_path():
    rng = np.random.default_rng(3)
    survey = _survey(rng, 20, 3)
    floats = survey_from_arrays(survey.student, survey.term, survey.phase, survey.items,
                                survey.answers.astype(float), survey.item_map)
    assert all(g.pairs is None for g in paired.goal_scores(floats))
