"""Normalised gains, effect-size and α intervals, Mauchly's second-order term, pairwise Holm,
the zero-variance rule: each against a hand calculation, a published rule or pingouin."""

import math

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from scipy import stats as st

from assessment import stats
from assessment.gains import normalised_gains
from assessment.intervals import d_av_interval, d_z_interval, feldt_interval


def test_hake_gain_of_a_class_by_hand():
    # Hake (1998): g = (%post - %pre) / (100 - %pre); a class from 40 % to 70 % has g = 0.5
    r = normalised_gains([30, 50], [60, 80], low=0, high=100)
    assert r["g_hake"] == pytest.approx(0.5)
    assert r["g_mean"] == pytest.approx((30 / 70 + 30 / 50) / 2)


@pytest.mark.parametrize("pre,post,c", [
    # Marx & Cummings (2007), Table I: gain over possible gain, loss over possible loss,
    # unchanged 0, and "drop" when both tests are at 100 % (or both at 0 %)
    (60, 80, 20 / 40), (80, 60, -20 / 80), (50, 50, 0.0), (100, 90, -10 / 100),
    (0, 30, 30 / 100), (100, 100, None), (0, 0, None),
])
def test_marx_cummings_rules_student_by_student(pre, post, c):
    r = normalised_gains([pre], [post], low=0, high=100)
    if c is None:
        assert r["n_c_dropped"] == 1 and math.isnan(r["c_marx"])
    else:
        assert r["c_marx"] == pytest.approx(c) and r["n_c"] == 1


def test_gains_on_a_1_to_5_scale_against_a_loop():
    rng = np.random.default_rng(5)
    pre = rng.integers(1, 6, 200) / 1.0
    post = np.clip(pre + rng.integers(-2, 3, 200), 1, 5)
    r = normalised_gains(pre, post)
    g = [(y - x) / (5 - x) for x, y in zip(pre, post) if x < 5]
    c = []
    for x, y in zip(pre, post):
        if x == y and x in (1, 5):
            continue
        c.append((y - x) / (5 - x) if y > x else (y - x) / (x - 1) if y < x else 0.0)
    assert r["g_mean"] == pytest.approx(np.mean(g), rel=1e-12)
    assert r["n_at_max"] == int((pre == 5).sum()) and r["n_g"] == len(g)
    assert r["c_marx"] == pytest.approx(np.mean(c), rel=1e-12)
    assert r["g_hake"] == pytest.approx((post.mean() - pre.mean()) / (5 - pre.mean()))


def test_d_z_interval_limits_are_where_the_noncentral_t_puts_them():
    for d, n in ((0.5, 20), (-1.2, 8), (0.05, 300), (2.5, 13)):
        lo, hi = d_z_interval(d, n)
        t = d * math.sqrt(n)
        assert st.nct.cdf(t, n - 1, lo * math.sqrt(n)) == pytest.approx(0.975, abs=1e-9)
        assert st.nct.cdf(t, n - 1, hi * math.sqrt(n)) == pytest.approx(0.025, abs=1e-9)
        assert lo < d < hi


def test_d_z_interval_limits_match_a_bracketing_root_finder_in_two_steps(monkeypatch):
    # the limits against scipy's brentq on scipy's noncentral t CDF (independent of ours), on
    # random inputs and the edges (n = 2, d = 0, large d); at the report's sizes (n 10⁵, 10⁶)
    # each limit takes two evaluations of the CDF (the quadratic-convergence stop)
    from scipy.optimize import brentq
    from scipy.special import nctdtr

    from assessment.distributions import NctMixture

    calls = []
    real = NctMixture.cdf_slope
    monkeypatch.setattr(NctMixture, "cdf_slope", lambda self, lam: calls.append(lam) or
                        real(self, lam))
    rng = np.random.default_rng(21)
    cases = [(0.0, 2), (0.0, 40), (3.0, 2), (-0.7, 3), (12.0, 40), (-2.0, 1000),
             *zip(rng.normal(0, 1.5, 12).tolist(), rng.integers(2, 5000, 12).tolist())]
    for d, n in cases + [(0.97, 100_000), (-0.31, 100_000), (0.55, 1_000_000)]:
        calls.clear()
        lo, hi = d_z_interval(d, n)
        t, df, s = d * math.sqrt(n), n - 1, math.sqrt(1 + d * d * n / (2 * (n - 1)))
        for limit, target in ((lo, 0.975), (hi, 0.025)):
            ref = brentq(lambda lam: nctdtr(df, lam, t) - target, t - 5 * s, t + 5 * s,
                         xtol=1e-15, rtol=1e-15)
            # scipy's own CDF error (1e-13 near λ = 500) moves its root by ~1e-12 of s
            assert limit * math.sqrt(n) == pytest.approx(ref, rel=1e-12, abs=1e-11 * s), (d, n)
        if n >= 100_000:
            assert len(calls) == 4, (d, n, calls)


def test_d_z_interval_approaches_the_large_sample_normal_interval():
    # large n: SE(d_z) = sqrt(1/n + d²/(2n)) (Hedges & Olkin 1985, ch. 5)
    d, n = 0.4, 20_000
    lo, hi = d_z_interval(d, n)
    se = math.sqrt(1 / n + d * d / (2 * n))
    assert (lo, hi) == pytest.approx((d - 1.959964 * se, d + 1.959964 * se), abs=2e-4)


@pytest.mark.slow
def test_d_z_interval_covers_95_percent():
    rng = np.random.default_rng(12)
    delta, n, hits, reps = 0.6, 15, 0, 2000
    for _ in range(reps):
        x = rng.normal(delta, 1, n)
        lo, hi = d_z_interval(x.mean() / x.std(ddof=1), n)
        hits += lo <= delta <= hi
    assert abs(hits / reps - 0.95) < 0.015       # 3.1 SE of a binomial at 2,000 draws


def test_d_av_interval_rescales():
    assert d_av_interval((0.2, 0.8), 1.5, 3.0, j=0.9) == pytest.approx((0.09, 0.36))
    assert all(math.isnan(v) for v in d_av_interval((0.2, 0.8), 1.5, 0.0))


def test_feldt_interval_matches_pingouin():
    rng = np.random.default_rng(2)
    for n, m in ((12, 3), (40, 5), (200, 9)):
        ability = rng.normal(3, 0.8, (n, 1))
        X = np.clip(np.rint(ability + rng.normal(0, 0.8, (n, m))), 1, 5)
        alpha, ci = pg.cronbach_alpha(pd.DataFrame(X))
        lo, hi = feldt_interval(stats.cronbach_alpha(X), n, m)
        assert (round(lo, 3), round(hi, 3)) == pytest.approx(tuple(ci), abs=1e-12)


@pytest.mark.parametrize("k", [4, 5])
def test_mauchly_p_with_the_second_order_term_matches_pingouin(k):
    rng = np.random.default_rng(k)
    n = 14
    Y = rng.normal(0, 1, (n, 1)) + np.arange(k) * 0.3 + rng.normal(0, 1, (n, k)) * np.linspace(
        0.5, 2, k)
    ours = stats.sphericity(Y)
    ref = pg.sphericity(pd.DataFrame(Y))
    assert ours["W"] == pytest.approx(ref.W, rel=1e-10)
    assert ours["p"] == pytest.approx(ref.pval, rel=1e-10)
    first_order = st.chi2.sf(ours["chi2"], ours["dof"])
    assert abs(ours["p"] - first_order) > 1e-6           # the term is there


@pytest.mark.parametrize("k", [3, 4])
def test_pairwise_holm_matches_pingouin(k):
    rng = np.random.default_rng(30 + k)
    n = 18
    Y = np.clip(np.rint(rng.normal(3, 0.8, (n, 1)) + np.arange(k) * 0.25
                        + rng.normal(0, 0.7, (n, k))), 1, 5)
    names = [f"t{j + 1}" for j in range(k)]
    df = pd.DataFrame({"s": np.repeat(np.arange(n), k), "w": np.tile(names, n),
                       "y": Y.ravel()})
    ref = pg.pairwise_tests(df, dv="y", within="w", subject="s", padjust="holm")
    p_corr = ref["p_corr"] if "p_corr" in ref else ref["p-corr"]
    expected = {frozenset((a, b)): p for a, b, p in zip(ref["A"], ref["B"], p_corr)}
    for row in stats.pairwise_t(Y, names):
        assert row["p_holm"] == pytest.approx(expected[frozenset((row["a"], row["b"]))],
                                              rel=1e-9)


def test_zero_variance_rule_is_relative_to_rounding_not_to_the_score_size():
    # scores near 1e4 with a spread of 0.01: F must be that of the same data shifted to 0
    rng = np.random.default_rng(4)
    Y = rng.normal(0, 0.01, (30, 2)) + np.array([0, 0.004])
    shifted = stats.rm_anova(Y + 1e4)
    assert shifted["F"] > 0
    assert shifted["F"] == pytest.approx(stats.rm_anova(Y)["F"], rel=1e-6)
    assert stats.paired_t(Y[:, 0] + 1e4, Y[:, 1] + 1e4)["t"] ** 2 == pytest.approx(
        shifted["F"], rel=1e-6)
    X = rng.normal(0, 0.01, (40, 3)) + rng.normal(0, 0.01, (40, 1))
    assert stats.cronbach_alpha(X + 1e4) == pytest.approx(stats.cronbach_alpha(X), rel=1e-6)
    # an exactly constant gain stays degenerate: F infinite
    base = rng.integers(1, 5, 25).astype(float) / 3
    assert math.isinf(stats.rm_anova(np.column_stack([base, base + 1 / 3]))["F"])


def test_d_av_lakens_uses_the_mean_of_the_two_sds():
    pre, post = [3, 4, 2, 3], [4, 5, 5, 3]
    s1, s2 = np.std(pre, ddof=1), np.std(post, ddof=1)
    r = stats.effect_sizes(pre, post)
    assert r["d_av_lakens"] == pytest.approx((np.mean(post) - np.mean(pre)) / ((s1 + s2) / 2))
    assert r["d_av"] == pytest.approx((np.mean(post) - np.mean(pre))
                                      / math.sqrt((s1**2 + s2**2) / 2))
