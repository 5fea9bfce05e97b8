"""assessment.distributions against scipy.special (the independent reference) and closed forms.

scipy is accurate to about 1e-14 up to df 10⁶ (checked against 30-digit mpmath on the worst
points while writing this module); at df 10⁷ it is not (its F survival function at (10, 10⁷,
1.1) is off by 3e-10 relative), so there the expected values are closed forms.
"""

import math
import sys
import subprocess

import numpy as np
import pytest
from scipy import special as sp

from assessment import distributions as D

DFS = [0.5, 1, 2, 3, 5, 9.5, 10, 17.3, 30, 99, 1000, 99_999, 999_999]
REL = 1e-12


def close(ours, ref, rel=REL):
    ours, ref = np.asarray(ours, float), np.asarray(ref, float)
    return np.all(np.abs(ours - ref) <= rel * np.abs(ref))


@pytest.mark.parametrize("d1", DFS)
def test_f_sf_matches_scipy_from_centre_to_far_tail(d1):
    F = np.array([1e-8, 1e-3, 0.1, 0.5, 0.9, 1.0, 1.01, 1.1, 2.0, 5.0, 30.0, 1e3, 1e6])
    for d2 in DFS:
        ref = sp.fdtrc(d1, d2, F)
        keep = ref > 1e-300
        assert close(D.f_sf(d1, d2, F)[keep], ref[keep]), (d1, d2)


def test_f_sf_edges_and_closed_form_at_df_1e7():
    assert D.f_sf(3, 7, 0.0) == 1.0 and D.f_sf(3, 7, math.inf) == 0.0
    assert math.isnan(D.f_sf(0, 7, 1.0)) and math.isnan(D.f_sf(3, 7, math.nan))
    # d1 = 2: P(F > f) = (1 + 2 f/d2)^(-d2/2), exactly
    for d2 in (1e7, 3e6, 17.0):
        for f in (0.5, 1.0, 1.001, 3.0, 20.0):
            assert D.f_sf(2, d2, f) == pytest.approx(math.exp(-d2 / 2 * math.log1p(2 * f / d2)),
                                                     rel=REL)


def test_f_sf_broadcasts_like_scipy():
    d1 = np.array([[1.0], [2.5]])
    F = np.array([0.5, 1.5, 4.0])
    ours = D.f_sf(d1, 40.0, F)
    assert ours.shape == (2, 3) and close(ours, sp.fdtrc(d1, 40.0, F))
    assert isinstance(D.f_sf(1, 10, 2.0), np.floating)


@pytest.mark.parametrize("k", DFS)
def test_chi2_sf_matches_scipy(k):
    x = np.array([1e-6, 0.01, 0.5, 1, 2, 5, 10, 50, 200, 1e3, 1e5, 1e6, 1.01e6, 1.1e7])
    ref = sp.chdtrc(k, x)
    keep = ref > 1e-300
    assert close(D.chi2_sf(k, x)[keep], ref[keep])


def test_chi2_sf_closed_form_even_df():
    # Q(n, x/2) = e^(-x/2) Σ_{j<n} (x/2)^j / j!  for k = 2n
    for k in (2, 4, 10, 60):
        for x in (0.3, 7.0, 80.0, 400.0):
            h = x / 2
            want = math.exp(-h) * math.fsum(h**j / math.factorial(j) for j in range(k // 2))
            assert D.chi2_sf(k, x) == pytest.approx(want, rel=REL)
    assert D.chi2_sf(3, 0.0) == 1.0 and D.chi2_sf(3, math.inf) == 0.0


@pytest.mark.parametrize("nu", DFS)
def test_t_cdf_and_quantile_match_scipy(nu):
    t = np.array([-1e4, -40, -8, -3, -1.96, -1, -0.1, 0, 0.3, 2, 10])
    ref = sp.stdtr(nu, t)
    keep = ref > 1e-300
    assert close(D.t_cdf(nu, t)[keep], ref[keep])
    for p in (1e-12, 1e-5, 0.025, 0.3, 0.5, 0.9, 0.975):
        assert D.t_ppf(nu, p) == pytest.approx(sp.stdtrit(nu, p), rel=REL, abs=1e-300)


def test_t_cdf_closed_forms():
    for t in (-1e-5, -0.7, -30.0):
        # ν = 1: Cauchy; ν = 2: ½ + t / (2 √(2 + t²))
        assert D.t_cdf(1, t) == pytest.approx(0.5 + math.atan(t) / math.pi, rel=REL)
        assert D.t_cdf(2, t) == pytest.approx(0.5 + t / (2 * math.sqrt(2 + t * t)), rel=REL)
    # ν = 2 quantile: t = (2p − 1) / √(2 p (1 − p))
    for p in (0.001, 0.025, 0.975):
        assert D.t_ppf(2, p) == pytest.approx((2 * p - 1) / math.sqrt(2 * p * (1 - p)), rel=REL)
    assert D.t_cdf(5, -math.inf) == 0.0 and D.t_cdf(5, math.inf) == 1.0
    assert math.isnan(D.t_ppf(5, 1.0)) and math.isnan(D.t_ppf(0, 0.5))


@pytest.mark.parametrize("d1", DFS)
def test_f_ppf_inverts_scipys_cdf(d1):
    # the quantile is checked through scipy's CDF: scipy's own fdtri is off by 2e-11 at
    # (10⁷, 10, 0.001), its fdtr is not
    for d2 in DFS:
        for p in (1e-10, 0.001, 0.025, 0.5, 0.975, 0.999):
            q = D.f_ppf(d1, d2, p)
            got = sp.fdtr(d1, d2, q) if p < 0.5 else sp.fdtrc(d1, d2, q)
            want = p if p < 0.5 else 1 - p
            # the CDF moves by pdf * dq: allow the rounding of q itself
            assert got == pytest.approx(want, rel=1e-11), (d1, d2, p)


def test_f_ppf_closed_form_and_feldt_sizes():
    # d1 = d2 = 2: F = p / (1 − p)
    for p in (0.025, 0.5, 0.975):
        assert D.f_ppf(2, 2, p) == pytest.approx(p / (1 - p), rel=REL)
    # Feldt's interval at the benchmark's size: F(n − 1, 20 (n − 1)), n = 10⁵ and 10⁶
    for n in (100_000, 1_000_000):
        for p in (0.025, 0.975):
            assert D.f_ppf(n - 1, 20 * (n - 1), p) == pytest.approx(
                sp.fdtri(n - 1, 20 * (n - 1), p), rel=REL)


@pytest.mark.parametrize("nu", [1, 3, 10, 29, 99, 999, 99_999, 999_999])
def test_nct_cdf_matches_scipy_in_the_central_range(nu):
    for lam in (-30, -5, -1, 0, 0.4, 1, 3, 10, 50, 158, 500):
        spread = math.sqrt(1 + lam * lam / (2 * nu))
        for k in (-3, -2, -1, 0, 1, 2, 3):
            t = lam + k * spread
            ref = sp.nctdtr(nu, lam, t)
            if 1e-6 < ref < 1 - 1e-6:
                # absolute: the limits of a confidence interval need the CDF near γ/2, 1 − γ/2
                # (4e-13 at λ = 500 is ours, 3e-13 at (10, 500, 388.19) scipy's, by mpmath)
                tol = 1e-14 if abs(lam) <= 10 else 1e-12
                assert D.nct_cdf(nu, lam, t) == pytest.approx(ref, abs=tol), (nu, lam, t)


@pytest.mark.parametrize("nu,t", [(1, -3.0), (1, 2.5), (29, -1.0), (29, 0.0), (99_999, 300.0),
                                   (999_999, -950.0)])
def test_nct_mixture_keeps_its_betas_over_many_noncentralities(nu, t):
    # one (ν, t), λ inside the range it was made for, then beyond it (the betas extended on
    # either side), in the central range that confidence limits use: each against scipy,
    # the slope against scipy's central difference
    spread = math.sqrt(1 + t * t / (2 * nu))
    mixture = D.NctMixture(nu, t, lams=(t - spread, t + spread))
    for k in (0, -1, 1, 0.3, 4, -4, 2):
        lam = t - k * spread
        tol = 1e-14 if abs(lam) <= 10 else 1e-12
        value, slope = mixture.cdf_slope(lam)
        assert value == pytest.approx(sp.nctdtr(nu, lam, t), abs=tol), (nu, t, lam)
        h = 1e-4 * spread
        ref = (sp.nctdtr(nu, lam + h, t) - sp.nctdtr(nu, lam - h, t)) / (2 * h)
        assert slope == pytest.approx(ref, rel=1e-6, abs=1e-12), (nu, t, lam)
        # a fresh mixture (betas over this λ's sums alone) agrees to rounding
        assert value == pytest.approx(D.nct_cdf(nu, lam, t), abs=tol)


def test_nct_cdf_reduces_to_t_and_normal():
    for nu in (4, 50, 10_000):
        for t in (-2.0, 0.5, 3.0):
            assert D.nct_cdf(nu, 0.0, t) == pytest.approx(sp.stdtr(nu, t), abs=1e-15)
    assert D.nct_cdf(7, 1.3, 0.0) == pytest.approx(D.ndtr(-1.3), abs=1e-16)


def test_ndtr_matches_scipy_to_the_far_tail():
    x = [-38.0, -20.0, -5.0, -1.0, 0.0, 1.0, 5.0]
    for v in x:
        assert D.ndtr(v) == pytest.approx(sp.ndtr(v), rel=REL)


def test_the_report_does_not_import_scipy():
    code = ("import sys, assessment.analysis, assessment.report, assessment.survey; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
