"""The vectorised pairing and goal scores against a per-student loop, on messy small data."""

import numpy as np
import pytest

from assessment import stats
from assessment.analysis import analyze_scores
from assessment.paired import POOLED, block_rows, goal_scores
from assessment.survey import survey_from_arrays

GOALS = {"A": ["Q1", "Q2", "Q3"], "B": ["Q4", "Q6"], "C": ["Q5", "Q7", "Q8", "Q9"]}
ITEMS = ["Q1", "Q2", "Q3", "Q4", "Q5", "Q6", "Q7", "Q8", "Q9"]   # B is not contiguous


def messy(seed, terms=3, students=25, phases=("pre", "mid", "post"), shared_ids=True,
          likert=True):
    """Shuffled rows, missing answers, students without every phase."""
    rng = np.random.default_rng(seed)
    rows = []
    for t in range(terms):
        for s in range(students):
            sid = f"s{s}" if shared_ids else f"T{t}-s{s}"
            for phase in phases:
                if rng.random() < 0.08:
                    continue                      # this phase is missing
                raw = rng.normal(3 + 0.3 * phases.index(phase), 1, len(ITEMS))
                x = np.clip(np.rint(raw), 1, 5) if likert else np.clip(raw, 1, 5)
                x[rng.random(len(ITEMS)) < 0.03] = np.nan
                rows.append((sid, f"T{t}", phase, x))
    rng.shuffle(rows)
    student, term, phase, scores = zip(*rows)
    return survey_from_arrays(student, term, phase, ITEMS, np.array(scores), GOALS,
                              phases=list(phases))


def reference(survey, goals=GOALS):
    """Straightforward: dicts of student -> phase -> answers, one term and goal at a time."""
    col = {item: j for j, item in enumerate(survey.items)}
    out = {}
    for term in survey.terms:
        answers = {}
        for i in np.flatnonzero(survey.term == term):
            answers.setdefault(survey.student[i], {})[survey.phase[i]] = survey.scores[i]
        ids = sorted(answers)
        complete = [s for s in ids if all(p in answers[s] for p in survey.phases)]
        for goal, items in goals.items():
            cols = [col[c] for c in items]
            kept = [s for s in complete
                    if not any(np.isnan(answers[s][p][cols]).any() for p in survey.phases)]
            items_ = np.array([[answers[s][p][cols] for p in survey.phases] for s in kept])
            out[term, goal] = {"values": items_.mean(2), "items": items_,
                               "students": kept, "n_incomplete": len(ids) - len(complete),
                               "n_missing": len(complete) - len(kept)}
    for goal in goals:
        parts = [out[t, goal] for t in survey.terms]
        out[POOLED, goal] = {
            "values": np.concatenate([p["values"] for p in parts]),
            "items": np.concatenate([p["items"] for p in parts]),
            "students": sum((p["students"] for p in parts), []),
            "n_incomplete": sum(p["n_incomplete"] for p in parts),
            "n_missing": sum(p["n_missing"] for p in parts)}
    return out


def goal_scores_like_loop(survey, goals=GOALS):
    """The survey's goal scores, each group's scores (bit for bit), ids and counts checked
    against the per-student loop's (:func:`reference`)."""
    scores = goal_scores(survey)
    assert_like_loop(scores, reference(survey, goals))
    return scores


def assert_like_loop(scores, ref):
    """Every group's scores (bit for bit), ids and counts are the per-student loop's."""
    for g in scores:
        r = ref[g.term, g.goal]
        assert np.array_equal(g.values, r["values"])
        assert g.students.tolist() == r["students"]
        assert (g.n_incomplete, g.n_missing) == (r["n_incomplete"], r["n_missing"])


@pytest.mark.parametrize("seed,shared_ids,likert,terms", [
    (1, True, True, 3), (2, False, True, 3), (3, True, False, 2),
    (4, False, True, 40),           # ids unique per term and many terms: the np.unique path
])
def test_fast_goal_scores_equal_a_per_student_loop(seed, shared_ids, likert, terms):
    survey = messy(seed, terms=terms, students=12 if terms > 10 else 25,
                   shared_ids=shared_ids, likert=likert)
    ref = reference(survey)
    fast = goal_scores(survey)
    kept = goal_scores(survey, keep_items=True)
    assert [(g.term, g.goal) for g in fast] == [
        (t, goal) for t in survey.terms + [POOLED] for goal in GOALS]
    analysis = analyze_scores(fast)
    for g, gi in zip(fast, kept):
        r = ref[g.term, g.goal]
        assert g.values.shape == r["values"].shape
        assert np.allclose(g.values, r["values"], rtol=1e-12, atol=0)
        if likert:
            assert np.array_equal(g.values, r["values"])     # bit for bit on Likert answers
        assert g.students.tolist() == r["students"]
        assert (g.n_incomplete, g.n_missing) == (r["n_incomplete"], r["n_missing"])
        assert np.array_equal(gi.items, r["items"])
        row = analysis.row(g.term, g.goal, pooled=g.pooled)
        for j, phase in enumerate(survey.phases):
            expected = stats.cronbach_alpha(r["items"][:, j])
            assert row["alpha"][phase] == pytest.approx(expected, rel=1e-12, abs=1e-14, nan_ok=True)


@pytest.mark.parametrize("seed", [5, 6])
def test_integer_answers_with_students_missing_a_phase_equal_a_per_student_loop(seed):
    # uint8 answers (none missing) whose students lack a phase here and there: who is
    # present comes from the goal sums, and the excluded are counted as the loop counts them
    m = messy(seed, phases=("pre", "post"))
    answers = np.nan_to_num(m.scores, nan=3.0).astype(np.uint8)
    survey = survey_from_arrays(m.student, m.term, m.phase, ITEMS, answers, GOALS,
                                phases=["pre", "post"])
    scores = goal_scores_like_loop(survey)
    assert sum(g.n_incomplete for g in scores if not g.pooled) > 0


def test_evenly_spaced_rows_take_the_view_path_and_agree():
    # sorted by term, student, phase: every (term, phase) block is a slice of the rows
    rng = np.random.default_rng(9)
    n, k = 50, 2
    scores = np.clip(np.rint(rng.normal(3, 1, (2 * n * k, len(ITEMS)))), 1, 5)
    student = np.repeat(np.tile([f"s{i:03d}" for i in range(n)], 2), k)
    term = np.repeat(["T0", "T1"], n * k)
    phase = np.tile(["pre", "post"], 2 * n)
    survey = survey_from_arrays(student, term, phase, ITEMS, scores, GOALS)
    ref = reference(survey)
    for g in goal_scores(survey):
        assert np.array_equal(g.values, ref[g.term, g.goal]["values"])
        # every id in each term: the ids are the names, copied whole
        assert g.students.tolist() == ref[g.term, g.goal]["students"]
        for j in range(k):
            items = ref[g.term, g.goal]["items"][:, j]
            assert np.array_equal(g.item_sums[0][j], items.sum(0))
            assert np.array_equal(g.item_sums[1][j], (items**2).sum(0))


@pytest.mark.parametrize("drop", [None, 7, 0])
def test_block_rows_are_each_term_and_phase_rows_in_file_order(drop):
    # sorted by term, each term one order of the three phases per student (T1's starts
    # with post): slices; a row dropped (a student without a phase, also the first row)
    # breaks the pattern and the rows come from the sort; either way every block holds
    # exactly the rows of its term and phase, in file order
    n, phases = 6, ["pre", "mid", "post"]
    order = {"T0": phases, "T1": ["post", "pre", "mid"], "T2": phases}
    rows = [(f"s{i}", t, p) for t in order for i in range(n) for p in order[t]]
    if drop is not None:
        del rows[drop]
    student, term, phase = zip(*rows)
    scores = np.ones((len(rows), len(ITEMS)), dtype=np.uint8)
    survey = survey_from_arrays(student, term, phase, ITEMS, scores, GOALS, phases=phases)
    blocks, sizes = block_rows(survey)
    everything = np.arange(len(rows))
    for t, name in enumerate(order):
        for j, ph in enumerate(phases):
            expected = np.flatnonzero((np.array(term) == name) & (np.array(phase) == ph))
            assert everything[blocks[t * 3 + j]].tolist() == expected.tolist()
            assert sizes[t * 3 + j] == expected.size
    assert all(isinstance(b, slice) for b in blocks) or drop is not None


@pytest.mark.parametrize("top", [5, 9])
def test_block_item_sums_from_the_goal_sums_pass_equal_plain_sums(top):
    # sorted by term (terms of 2,500 to 9,000 students): the blocks are slices that the
    # 8,192-row chunks of the goal sums cut anywhere (a chunk of two terms' blocks, and
    # chunks wholly of one term's two interleaved blocks); each block's item sums and sums
    # of squares must be the integer sums over its rows
    rng = np.random.default_rng(top)
    sizes = [3000, 2500, 3500, 9000]
    student = [f"s{i}" for n in sizes for i in range(n) for _ in range(2)]
    term = [f"T{t}" for t, n in enumerate(sizes) for _ in range(2 * n)]
    phase = ["pre", "post"] * sum(sizes)
    answers = rng.integers(1, top + 1, (len(student), len(ITEMS)), dtype=np.uint8)
    survey = survey_from_arrays(student, term, phase, ITEMS, answers, GOALS)
    goal_scores(survey)
    wide = answers.astype(np.int64)
    for t in range(len(sizes)):
        for j, name in enumerate(survey.phases):
            rows = (np.array(term) == f"T{t}") & (np.array(phase) == name)
            total, squares = survey.block_sums[t * 2 + j]
            assert total.tolist() == wide[rows].sum(0).tolist()
            assert squares.tolist() == (wide[rows] ** 2).sum(0).tolist()


def test_without_item_sums_the_scores_are_the_same():
    survey = messy(5)
    for a, b in zip(goal_scores(survey), goal_scores(survey, item_sums=False)):
        assert b.item_sums is None and np.array_equal(a.values, b.values)
        assert (a.n_incomplete, a.n_missing) == (b.n_incomplete, b.n_missing)


def test_pooled_scores_are_the_terms_own_not_a_copy():
    # each goal's scores of all terms in one array: a term's values are a view of it, the
    # pooled term's the whole, in term order, each phase's scores contiguous
    survey = messy(6, terms=3)
    scores = goal_scores(survey)
    for goal in GOALS:
        parts = [g for g in scores if g.goal == goal and not g.pooled]
        pooled = next(g for g in scores if g.goal == goal and g.pooled)
        assert np.array_equal(pooled.values, np.concatenate([g.values for g in parts]))
        assert all(np.shares_memory(pooled.values, g.values) for g in parts)
        assert all(g.values[:, j].flags.c_contiguous for g in parts + [pooled]
                   for j in range(g.values.shape[1]))
        assert pooled.values.dtype == np.float64
    # every student complete: the pooled ids are the terms' own as well
    rng = np.random.default_rng(10)
    student = np.tile(np.repeat([f"s{i}" for i in range(20)], 2), 3)
    term, phase = np.repeat(["T0", "T1", "T2"], 40), np.tile(["pre", "post"], 60)
    complete = survey_from_arrays(student, term, phase, ITEMS,
                                  rng.integers(1, 6, (120, len(ITEMS))).astype(float), GOALS)
    scores = goal_scores(complete)
    pooled = [g for g in scores if g.pooled]
    assert all(np.shares_memory(p.students, g.students) for p in pooled for g in scores
               if not g.pooled)
    assert pooled[0].students.tolist() == [f"s{i}" for i in sorted(range(20), key=str)] * 3


def test_codes_given_in_any_order_keep_each_student_with_his_scores():
    # a caller's own student codes (here the reverse of the sorted ids) index the ids the
    # survey keeps for them, so each score stays with its student
    base = messy(5, terms=2)
    names = np.unique(base.student)
    codes = {"student": len(names) - 1 - np.searchsorted(names, base.student),
             "term": base.codes["term"], "phase": base.codes["phase"]}
    survey = survey_from_arrays(base.student, base.term, base.phase, ITEMS, base.scores, GOALS,
                                phases=base.phases, codes=codes)
    ref = reference(base)
    for g in goal_scores(survey):
        r = ref[g.term, g.goal]
        assert sorted(g.students.tolist()) == sorted(r["students"])
        got = dict(zip(g.students.tolist(), g.values.tolist()))
        assert got == dict(zip(r["students"], r["values"].tolist()))
