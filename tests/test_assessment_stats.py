"""Cross-checks of assessment.stats against pingouin, statsmodels and scipy.

Expected values come from those independent implementations (or from a closed form written in
the test), never from our own output.
"""

import math
import warnings

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from scipy import stats as st
from statsmodels.stats.anova import AnovaRM
from statsmodels.stats.multitest import multipletests

from assessment import stats

TOL = dict(rel=1e-9, abs=1e-12)


def likert(seed, n, k=2, gain=0.6, items=4):
    """Seeded goal scores: means of `items` 1-5 answers, so ties are common."""
    rng = np.random.default_rng(seed)
    ability = rng.normal(3, 0.8, n)
    cols = []
    for j in range(k):
        raw = ability[:, None] + gain * j + rng.normal(0, 0.7, (n, items))
        cols.append(np.clip(np.rint(raw), 1, 5).mean(1))
    return np.column_stack(cols)


def long(Y):
    n, k = Y.shape
    return pd.DataFrame({"s": np.repeat(np.arange(n), k), "w": np.tile(np.arange(k), n),
                         "y": Y.ravel()})


DATASETS = [likert(1, 30), likert(2, 13), likert(3, 200, gain=0.1), likert(4, 8, gain=-0.3),
            likert(5, 2)]


@pytest.mark.parametrize("Y", DATASETS, ids=lambda Y: f"n{len(Y)}")
def test_rm_anova_matches_pingouin_and_statsmodels(Y):
    ours = stats.rm_anova(Y)
    ref = pg.rm_anova(long(Y), dv="y", within="w", subject="s", detailed=True)
    assert ours["F"] == pytest.approx(ref.loc[0, "F"], **TOL)
    assert ours["p"] == pytest.approx(ref.loc[0, "p_unc"], **TOL)
    assert (ours["df1"], ours["df2"]) == (ref.loc[0, "DF"], ref.loc[1, "DF"])
    sm = AnovaRM(long(Y), "y", "s", within=["w"]).fit().anova_table
    assert ours["F"] == pytest.approx(sm["F Value"].iloc[0], **TOL)
    assert ours["p"] == pytest.approx(sm["Pr > F"].iloc[0], **TOL)


@pytest.mark.parametrize("Y", DATASETS, ids=lambda Y: f"n{len(Y)}")
def test_paired_t_matches_scipy_and_pingouin_and_is_sqrt_f(Y):
    pre, post = Y[:, 0], Y[:, 1]
    ours = stats.paired_t(pre, post)
    ref = st.ttest_rel(post, pre)
    assert ours["t"] == pytest.approx(ref.statistic, **TOL)
    assert ours["p"] == pytest.approx(ref.pvalue, **TOL)
    assert ours["t"] ** 2 == pytest.approx(stats.rm_anova(Y)["F"], rel=1e-9)
    ci = pg.ttest(post, pre, paired=True)["CI95"].iloc[0]
    # pingouin rounds its CI to 2 decimals
    assert ours["ci_low"] == pytest.approx(ci[0], abs=0.005 + 1e-12)
    assert ours["ci_high"] == pytest.approx(ci[1], abs=0.005 + 1e-12)
    lo, hi = ref.confidence_interval(0.95)
    assert (ours["ci_low"], ours["ci_high"]) == pytest.approx((lo, hi), rel=1e-9)


@pytest.mark.parametrize("Y", DATASETS, ids=lambda Y: f"n{len(Y)}")
def test_effect_sizes_match_pingouin(Y):
    pre, post = Y[:, 0], Y[:, 1]
    ours = stats.effect_sizes(pre, post)
    assert ours["d_z"] == pytest.approx(
        pg.compute_effsize(post, pre, paired=True, eftype="cohen_dz"), **TOL)
    # pingouin's paired "cohen" is d_av, not d_z
    assert ours["d_av"] == pytest.approx(pg.compute_effsize(post, pre, paired=True), **TOL)
    assert ours["g_av"] == pytest.approx(
        pg.compute_effsize(post, pre, paired=True, eftype="hedges"), **TOL)
    assert ours["d_z"] == pytest.approx(stats.paired_t(pre, post)["t"] / np.sqrt(len(Y)))


def test_d_z_and_d_av_differ_when_pre_and_post_correlate():
    Y = likert(7, 40)
    r = stats.effect_sizes(Y[:, 0], Y[:, 1])
    assert abs(r["d_z"] - r["d_av"]) > 0.1


def exact_signed_rank_p(d):
    """Two-sided exact p of the signed-rank test, tie group by tie group in integers.

    Under H0 the number of positive signs in a tie group of size t is Binomial(t, 1/2), the
    groups independent; T+ is the sum over groups of (average rank × positives). The
    distribution is convolved group by group with exact integer binomial counts (Python ints),
    not rank by rank in floats as the package does.
    """
    d = d[d != 0]
    values, counts = np.unique(np.abs(d), return_counts=True)
    avg = np.cumsum(counts) - (counts - 1) / 2
    t_obs = sum(avg[np.searchsorted(values, abs(v))] for v in d if v > 0)
    ways = {0: 1}
    for a, c in zip(avg, counts):
        step = round(2 * a)
        binom = [math.comb(int(c), k) for k in range(int(c) + 1)]
        new = {}
        for t, w in ways.items():
            for k, b in enumerate(binom):
                new[t + step * k] = new.get(t + step * k, 0) + w * b
        ways = new
    total = 2 ** int(counts.sum())
    lo = sum(w for t, w in ways.items() if t <= round(2 * t_obs))
    hi = sum(w for t, w in ways.items() if t >= round(2 * t_obs))
    return min(1.0, 2 * min(lo, hi) / total)


@pytest.mark.parametrize("Y", DATASETS, ids=lambda Y: f"n{len(Y)}")
def test_wilcoxon_with_ties_and_zeros_is_exact_up_to_1000_nonzero(Y):
    pre, post = Y[:, 0], Y[:, 1]
    ours = stats.wilcoxon(pre, post)
    d = np.round(post - pre, 9)
    nonzero = d[d != 0]
    assert ours["n_zero"] == int((d == 0).sum())
    # W does not depend on how p is found: the asymptotic calls skip scipy's permutations
    # (seconds at 13 differences with ties), which the exact p below is checked against.
    assert ours["W"] == pytest.approx(st.wilcoxon(nonzero, method="asymptotic").statistic, **TOL)
    assert ours["W"] == pytest.approx(
        pg.wilcoxon(post, pre, method="asymptotic")["W_val"].iloc[0], **TOL)
    if nonzero.size <= stats.EXACT_WILCOXON_MAX:
        assert ours["method"] == "exact"
        assert ours["p"] == pytest.approx(exact_signed_rank_p(nonzero), rel=1e-9)
    else:
        assert ours["method"] == "normal"
        ref = st.wilcoxon(nonzero, method="asymptotic", correction=False)
        assert ours["p"] == pytest.approx(ref.pvalue, rel=1e-9)
    if d.size <= 10:
        # scipy's "auto" with ties or zeros: exhaustive permutation for n <= 13 (slow)
        assert ours["p"] == pytest.approx(st.wilcoxon(post, pre).pvalue, rel=1e-9)


def test_wilcoxon_exact_without_ties_matches_scipy():
    rng = np.random.default_rng(11)
    pre = rng.normal(3, 1, 15)
    post = pre + rng.normal(0.4, 1, 15)
    ours = stats.wilcoxon(pre, post)
    ref = st.wilcoxon(post, pre, method="exact")
    assert ours["method"] == "exact"
    assert (ours["W"], ours["p"]) == pytest.approx((ref.statistic, ref.pvalue), rel=1e-12)


def test_wilcoxon_ties_and_zeros_small_sample_matches_scipy_permutation():
    pre = np.array([3, 3, 4, 2, 3, 4, 2, 1, 3, 3, 2, 4], float)
    post = np.array([4, 3, 5, 3, 4, 4, 4, 3, 4, 2, 3, 5], float)
    ours = stats.wilcoxon(pre, post)
    assert (ours["n_zero"], ours["method"]) == (2, "exact")
    ref = st.wilcoxon(post, pre, method=st.PermutationMethod(n_resamples=np.inf))
    assert (ours["W"], ours["p"]) == pytest.approx((ref.statistic, ref.pvalue), rel=1e-12)
    assert ours["p"] == pytest.approx(exact_signed_rank_p(post - pre), rel=1e-12)
    # the normal approximation used before gave 0.0129 here instead of 0.0176
    normal = st.wilcoxon(post, pre, method="asymptotic", correction=False).pvalue
    assert abs(normal - ours["p"]) > 0.004


def test_wilcoxon_large_tied_sample_is_exact_and_near_the_normal_approximation():
    Y = likert(21, 120, gain=0.2)
    ours = stats.wilcoxon(Y[:, 0], Y[:, 1])
    d = np.round(Y[:, 1] - Y[:, 0], 9)
    assert ours["method"] == "exact" and ours["n_nonzero"] > 50
    assert ours["p"] == pytest.approx(exact_signed_rank_p(d), rel=1e-9)
    # the normal approximation is off by a third here (p about 3e-5): why exact matters
    assert ours["W"] == st.wilcoxon(d, zero_method="wilcox").statistic


def test_wilcoxon_beyond_the_exact_limit_is_normal_without_continuity_correction():
    rng = np.random.default_rng(8)
    pre = rng.integers(1, 6, 3000).astype(float)
    post = np.clip(pre + rng.integers(-1, 3, 3000), 1, 5)
    ours = stats.wilcoxon(pre, post)
    assert ours["n_nonzero"] > stats.EXACT_WILCOXON_MAX
    d = post - pre
    ref = st.wilcoxon(d, zero_method="wilcox", method="asymptotic", correction=False)
    assert ours["method"] == "normal"
    assert (ours["W"], ours["p"]) == pytest.approx((ref.statistic, ref.pvalue), rel=1e-12)


def test_holm_matches_statsmodels_and_pingouin():
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = rng.uniform(0, 0.2, 4)
        ref = multipletests(p, method="holm")[1]
        assert stats.holm(p) == pytest.approx(ref, rel=1e-12)
        assert stats.holm(p) == pytest.approx(pg.multicomp(p, method="holm")[1], rel=1e-12)


def test_cronbach_alpha_matches_pingouin_listwise():
    rng = np.random.default_rng(5)
    ability = rng.normal(3, 1, 60)
    X = np.clip(np.rint(ability[:, None] + rng.normal(0, 0.8, (60, 5))), 1, 5)
    X[[3, 17], [1, 4]] = np.nan
    ref = pg.cronbach_alpha(pd.DataFrame(X), nan_policy="listwise")[0]
    assert stats.cronbach_alpha(X) == pytest.approx(ref, rel=1e-12)


def test_cronbach_alpha_from_sums_with_the_goal_sd_matches_pingouin():
    # the goal scores' SD given (the report's descriptives) instead of the scores: the same α
    rng = np.random.default_rng(6)
    ability = rng.normal(3, 1, 80)
    X = np.clip(np.rint(ability[:, None] + rng.normal(0, 0.8, (80, 4))), 1, 5)
    ref = pg.cronbach_alpha(pd.DataFrame(X))[0]
    goal = X.mean(1)
    got = stats.cronbach_alpha_from_sums(80, X.sum(0), (X**2).sum(0), None,
                                         goal_sd=float(goal.std(ddof=1)))
    assert got == pytest.approx(ref, rel=1e-12)
    assert np.isnan(stats.cronbach_alpha_from_sums(80, [400.0] * 4, [2000.0] * 4, None,
                                                   goal_sd=0.0))


def test_cronbach_alpha_undefined_cases_are_nan():
    assert np.isnan(stats.cronbach_alpha(np.full((10, 3), 5.0)))
    assert np.isnan(stats.cronbach_alpha(np.arange(10.0)[:, None]))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_three_phases_gg_and_mauchly_match_pingouin(seed):
    rng = np.random.default_rng(seed)
    n = 25
    base = rng.normal(3, 0.8, n)
    Y = np.column_stack([base + rng.normal(0, s, n) + m
                         for m, s in [(0, 0.3), (0.4, 0.6), (0.9, 1.1)]])
    df = long(Y)
    ours = stats.rm_anova(Y)
    ref = pg.rm_anova(df, dv="y", within="w", subject="s", correction=True)
    assert ours["F"] == pytest.approx(ref["F"].iloc[0], rel=1e-9)
    assert (ours["df1"], ours["df2"]) == (2, 48)
    assert ours["eps_gg"] == pytest.approx(ref["eps"].iloc[0], rel=1e-9)
    assert ours["p_gg"] == pytest.approx(ref["p_GG_corr"].iloc[0], rel=1e-9)
    sph = pg.sphericity(df, dv="y", within="w", subject="s")
    assert ours["mauchly_W"] == pytest.approx(sph.W, rel=1e-9)
    assert ours["mauchly_p"] == pytest.approx(sph.pval, rel=1e-9)
    sm = AnovaRM(df, "y", "s", within=["w"]).fit().anova_table
    assert ours["p"] == pytest.approx(sm["Pr > F"].iloc[0], rel=1e-9)


def test_batched_rm_anova_equals_one_by_one():
    Ys = np.stack([likert(s, 20, k=3) for s in range(6)])
    batch = stats.rm_anova(Ys)
    for i, Y in enumerate(Ys):
        one = stats.rm_anova(Y)
        for key in ("F", "p", "eps_gg", "p_gg", "mauchly_W", "mauchly_p"):
            assert batch[key][i] == pytest.approx(one[key], rel=1e-10)


def test_identical_pre_and_post_is_no_change_not_nan():
    Y = np.column_stack([likert(8, 12)[:, 0]] * 2)
    r = stats.rm_anova(Y)
    assert (r["F"], r["p"]) == (0.0, 1.0)
    t = stats.paired_t(Y[:, 0], Y[:, 1])
    assert (t["t"], t["p"], t["ci_low"], t["ci_high"]) == (0.0, 1.0, 0.0, 0.0)
    e = stats.effect_sizes(Y[:, 0], Y[:, 1])
    assert e["d_z"] == 0.0 and e["d_av"] == 0.0
    w = stats.wilcoxon(Y[:, 0], Y[:, 1])
    assert (w["W"], w["p"], w["method"], w["n_zero"]) == (0.0, 1.0, "none", 12)
    # the references have nothing to say here: pingouin silently drops its F and p columns
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = pg.rm_anova(long(Y), dv="y", within="w", subject="s")
    assert "F" not in ref or np.isnan(ref["F"].iloc[0])


def test_constant_gain_is_infinite_f_and_zero_p():
    pre = likert(9, 10)[:, 0]
    r = stats.rm_anova(np.column_stack([pre, pre + 0.5]))
    assert (r["F"], r["p"]) == (np.inf, 0.0)
    t = stats.paired_t(pre, pre - 0.25)
    assert (t["t"], t["p"]) == (-np.inf, 0.0)
    assert stats.effect_sizes(pre, pre + 0.5)["d_z"] == np.inf


def test_n2_small_sample():
    Y = np.array([[2.0, 4.0], [3.0, 4.5]])
    r = stats.rm_anova(Y)
    d = Y[:, 1] - Y[:, 0]
    t = d.mean() / (d.std(ddof=1) / np.sqrt(2))      # closed form
    assert r["F"] == pytest.approx(t**2) and r["df2"] == 1
    assert r["p"] == pytest.approx(2 * st.t.sf(t, 1))
    assert stats.wilcoxon(Y[:, 0], Y[:, 1])["p"] == pytest.approx(0.5)   # 2 * (1/4)


@pytest.mark.parametrize("bad", [[[1.0, 2.0]], [[1.0], [2.0]], [[1.0, np.nan], [2.0, 3.0]]])
def test_bad_matrices_raise_value_error(bad):
    with pytest.raises(ValueError, match="n >= 2|missing"):
        stats.rm_anova(bad)


def test_improvement_reproduces_table_3_1_averages():
    # Patil (2012), Table 3.1: pre and post means of the four terms, per goal
    pre = {"Personal Growth": [3.23, 2.99, 3.18, 3.52], "Team Building": [4.34, 3.88, 4.03, 4.03],
           "Mechanics/Engineering": [2.89, 2.38, 2.56, 2.66],
           "Human Factors": [3.38, 4.05, 3.74, 4.56]}
    post = {"Personal Growth": [3.60, 3.57, 3.39, 3.77], "Team Building": [5.00, 4.73, 4.68, 4.44],
            "Mechanics/Engineering": [4.61, 3.78, 3.64, 3.52],
            "Human Factors": [4.92, 4.68, 4.52, 5.00]}
    got = [round(float(stats.improvement(pre[g], post[g]).mean()), 2) for g in pre]
    assert got == [7.05, 12.85, 25.3, 16.95]
    # the thesis's own text (7.0, 12.8, 25.4, 17 %) agrees to within its rounding but for
    # Mechanics/Engineering, where 25.4 is not what the table gives
    assert [abs(a - b) < 0.06 for a, b in zip(got, [7.0, 12.8, 25.4, 17.0])] == \
        [True, True, False, True]


@pytest.mark.parametrize("n", [30_000, 100_000])
def test_large_n_one_student_off_the_common_gain_is_finite_and_f_is_t_squared(n):
    # every student gains 1 point but one gains 1 + 1/9: the differences do vary, so F and t
    # are finite; the zero-variance rule must not fire (it used to give F = inf for n >= 30,000)
    pre = np.full(n, 3.0)
    post = np.full(n, 4.0)
    post[0] += 1 / 9
    ref = st.ttest_rel(post, pre)
    r = stats.rm_anova(np.column_stack([pre, post]))
    t = stats.paired_t(pre, post)
    assert np.isfinite(r["F"]) and r["F"] == pytest.approx(ref.statistic**2, rel=1e-9)
    assert t["t"] == pytest.approx(ref.statistic, rel=1e-9)
    d = post - pre
    assert stats.effect_sizes(pre, post)["d_z"] == pytest.approx(d.mean() / d.std(ddof=1))
    Y3 = np.column_stack([pre, post, post + 0.5])
    assert np.isfinite(stats.rm_anova(Y3)["F"])
    sm = AnovaRM(long(Y3[:150]), "y", "s", within=["w"]).fit().anova_table
    assert stats.rm_anova(Y3[:150])["F"] == pytest.approx(sm["F Value"].iloc[0], rel=1e-9)


def test_degenerate_rule_is_the_same_for_f_t_and_effect_sizes():
    # goal scores with rounding noise (4.666... - 4.333...) and a common gain of 1/3
    pre = np.array([13, 10, 8, 14], float) / 3
    post = pre + 1 / 3
    r = stats.rm_anova(np.column_stack([pre, post]))
    t = stats.paired_t(pre, post)
    e = stats.effect_sizes(pre, post)
    assert (r["F"], r["p"], t["t"], t["p"], e["d_z"]) == (np.inf, 0.0, np.inf, 0.0, np.inf)
    assert np.isfinite(e["d_av"])       # the scores themselves do vary
    assert e["d_av"] == pytest.approx((1 / 3) / np.sqrt((pre.var(ddof=1) + post.var(ddof=1)) / 2))


def test_g_av_uses_lakens_eq4_with_n1_equal_n2_equal_n():
    pre, post = np.array([3, 4, 2, 3, 5.0]), np.array([4, 5, 5, 3, 4.0])
    e = stats.effect_sizes(pre, post)
    # by hand: means 3.4 and 4.2, variances 1.3 and 0.7, n = 5
    d_av = 0.8 / np.sqrt((1.3 + 0.7) / 2)
    assert e["d_av"] == pytest.approx(d_av, rel=1e-12)
    assert e["g_av"] == pytest.approx(d_av * (1 - 3 / (4 * (5 + 5) - 9)), rel=1e-12)
    assert stats.hedges_j(13) == pytest.approx(1 - 3 / 95)


def test_ci_of_mean_difference_by_hand():
    pre, post = np.array([3, 4, 2, 3.0]), np.array([4, 5, 5, 3.0])
    t = stats.paired_t(pre, post)
    # d = 1, 1, 3, 0: mean 1.25, sd sqrt(1.5833...), t_{0.975, 3} = 3.182446305
    half = 3.182446305284263 * np.sqrt(19 / 12) / 2
    assert (t["ci_low"], t["ci_high"]) == pytest.approx((1.25 - half, 1.25 + half), rel=1e-12)


def test_mauchly_undefined_with_fewer_students_than_phases():
    Y = np.array([[1, 2, 4.0], [2, 2, 5.0]])       # n = 2 < k = 3: M is singular
    r = stats.rm_anova(Y)
    assert np.isnan(r["mauchly_W"]) and np.isnan(r["mauchly_p"])
    assert r["eps_gg"] == pytest.approx(0.5)        # rank-1 M: GG's lower bound 1/(k-1)
    # (pingouin's sphericity divides by zero here; statsmodels gives F and p)
    sm = AnovaRM(long(Y), "y", "s", within=["w"]).fit().anova_table
    assert r["F"] == pytest.approx(sm["F Value"].iloc[0], rel=1e-9)
    assert r["p"] == pytest.approx(sm["Pr > F"].iloc[0], rel=1e-9)
    assert r["p_gg"] == pytest.approx(st.f.sf(r["F"], 2 * 0.5, 2 * 0.5), rel=1e-9)


@pytest.mark.parametrize("levels", [3, 12, 5000])
def test_average_ranks_match_scipy_rankdata(levels):
    # goal-score differences take few distinct values (many ties); raw data take many
    a = np.abs(np.round(np.random.default_rng(levels).normal(0, 1, 20_000) * levels) / levels)
    ranks, ties = stats._average_ranks(a)
    np.testing.assert_array_equal(ranks, st.rankdata(a))
    assert ties.tolist() == np.unique(a, return_counts=True)[1].tolist()


@pytest.mark.parametrize("levels", [3, 12, 5000])
def test_signed_rank_sums_match_scipy_rankdata(levels):
    # the normal-approximation path's T+ and T- without ranking every difference
    d = np.round(np.random.default_rng(levels).normal(0.2, 1, 20_000) * levels) / levels
    d = d[d != 0]
    ranks = st.rankdata(np.abs(d))
    t_plus, t_minus, ties = stats._signed_rank_sums(d)
    assert t_plus == ranks[d > 0].sum() and t_minus == ranks[d < 0].sum()
    assert ties.tolist() == np.unique(np.abs(d), return_counts=True)[1].tolist()
