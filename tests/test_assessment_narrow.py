"""Terms' and phases' codes as int8: the same codes as numpy's, and block labels, keys and
goal scores that do not wrap around when term x phase passes 127."""

import numpy as np
import pytest

from assessment.analysis import analyze_scores
from assessment.columns import factorize_rows
from assessment.paired import block_rows, goal_scores
from assessment.survey import load_survey, survey_from_arrays

from test_assessment_paired import GOALS, ITEMS, assert_like_loop, goal_scores_like_loop, reference


def _narrowest(count):
    """The narrowest signed type of int8, int16, int32 holding codes 0 .. count - 1."""
    return next(t for t in (np.int8, np.int16, np.int32) if count - 1 <= np.iinfo(t).max)


@pytest.mark.parametrize("layout", ["runs", "pairs", "repeating", "shuffled"])
# cells of one word as wide as them (two hex digits: at most 256 values), or of two words
@pytest.mark.parametrize("distinct, width", [(d, w) for w in (2, 12)
                                             for d in (2, 5, 32, 100, 127, 128, 200, 32768, 40_000)
                                             if w > 2 or d <= 256])
def test_narrow_codes_are_numpys_codes(distinct, layout, width):
    rng = np.random.default_rng(distinct)
    names = np.array([f"{'x' * (width - 2)}{v:02x}".encode() for v in range(distinct)])
    if layout == "runs":                # a file sorted by term
        column = np.repeat(names[rng.permutation(distinct)], 3 if distinct > 1000 else 100)
    elif layout == "pairs":             # a student's pre and post rows one after the other
        column = np.repeat(names[rng.permutation(distinct)], 2)
    elif layout == "repeating":         # each student's phases in one order
        column = np.tile(names[rng.permutation(distinct)], 3 if distinct > 1000 else 50)
    else:
        column = names[rng.integers(0, distinct, 20_000)]
    codes, first = factorize_rows(column, narrow=True)
    _, index, inverse = np.unique(column, return_index=True, return_inverse=True)
    assert codes.tolist() == inverse.ravel().tolist()
    assert first.tolist() == index.tolist()
    assert factorize_rows(column)[0].dtype == np.intp
    assert np.iinfo(codes.dtype).max >= index.size - 1
    # the narrowest type wherever the codes are repeated over runs or come from comparisons
    if layout in ("runs", "pairs") or index.size <= 32:
        assert codes.dtype == _narrowest(index.size)


def test_more_term_phase_blocks_than_int8_holds_pair_as_a_loop_does(tmp_path):
    # 32 terms x 5 phases, rows shuffled: int8 codes, block labels up to 159 (sorted, not
    # sliced), keys of student x term x phase up to 32 * 32 * 5
    rng = np.random.default_rng(4)
    phases = [f"w{j}" for j in range(5)]
    lines = ["student_id,term,phase," + ",".join(ITEMS)]
    for t in range(32):
        for s in range(6):
            for phase in phases:
                if rng.random() < 0.9:
                    answers = ",".join(str(v) for v in rng.integers(1, 6, len(ITEMS)))
                    lines.append(f"s{s},T{t:02d},{phase},{answers}")
    body = lines[1:]
    rng.shuffle(body)
    survey_csv, items_csv = tmp_path / "survey.csv", tmp_path / "items.csv"
    survey_csv.write_text("\n".join(lines[:1] + body) + "\n")
    items_csv.write_text("item,goal\n" + "".join(f"{item},{goal}\n" for goal, items in
                                                 GOALS.items() for item in items))
    survey = load_survey(survey_csv, items_csv, phases=phases)
    assert all(c.dtype == np.int8 for c in survey.codes.values())
    rows, sizes = block_rows(survey)
    assert len(rows) == 160 and sum(sizes) == len(body)
    for b, block in enumerate(rows):           # each block holds its term and phase's rows
        t, j = divmod(b, 5)
        assert (survey.term[block] == survey.terms[t]).all()
        assert (survey.phase[block] == phases[j]).all()
    scores = goal_scores_like_loop(survey)
    assert sum(g.n for g in scores if not g.pooled) > 0


def test_goal_sums_past_255_pair_as_a_loop_does():
    # uint8 answers up to 9 on a goal of 30 items: sums up to 270, kept in uint16 (a uint8
    # sum would wrap around); students missing a phase here and there
    rng = np.random.default_rng(12)
    items = [f"Q{i}" for i in range(1, 33)]
    goals = {"wide": items[:30], "narrow": items[30:]}
    student, term, phase, answers = [], [], [], []
    for t in range(2):
        for s in range(40):
            for p in ("pre", "post"):
                if rng.random() < 0.1:
                    continue
                student.append(f"s{s}")
                term.append(f"T{t}")
                phase.append(p)
                answers.append(rng.integers(8 if p == "post" else 5, 10, len(items)))
    survey = survey_from_arrays(student, term, phase, items,
                                np.array(answers, dtype=np.uint8), goals)
    ref = reference(survey, goals)
    scores = goal_scores(survey)
    assert max(g.values.max() for g in scores if g.goal == "wide") * 30 > 255
    assert_like_loop(scores, ref)
    stats = analyze_scores(scores, scale_max=9.0)    # from the pairs' counts of the sums
    for g in scores:
        row = stats.row(g.term, g.goal, pooled=g.pooled)
        assert row["pre_mean"] == pytest.approx(ref[g.term, g.goal]["values"][:, 0].mean())
