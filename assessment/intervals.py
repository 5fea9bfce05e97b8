r"""Confidence intervals of the effect sizes and of Cronbach's α.

* :func:`d_z_interval`: exact interval of the standardised mean difference of paired scores,
  :math:`\delta_z = \mu_d / \sigma_d`, by inverting the noncentral t distribution of
  :math:`t = d_z \sqrt n` (df :math:`n - 1`): the limits are the noncentrality parameters
  :math:`\lambda` with :math:`P(T_{n-1,\lambda} \le t) = 1 - \gamma/2` and :math:`\gamma/2`,
  divided by :math:`\sqrt n` (Cumming & Finch 2001; Cumming 2012, ch. 11).
* :func:`d_av_interval`: :math:`d_{av} = d_z \, s_d / s_{av}`; its interval is the :math:`d_z`
  interval rescaled by :math:`s_d / s_{av}` (the approximate method of Algina & Keselman 2003
  for dependent samples, which treats the ratio of standardisers as fixed); :math:`g_{av}`'s
  interval is that times Hedges' :math:`J`.
* :func:`feldt_interval`: Feldt's (1965) interval of α,
  :math:`(1 - \hat\alpha)/(1 - \alpha) \sim F(n - 1, (n - 1)(m - 1))`, as
  ``pingouin.cronbach_alpha(ci=0.95)`` computes it.

References
----------
1. Cumming, G., Finch, S. (2001). A primer on the understanding, use, and calculation of
   confidence intervals that are based on central and noncentral distributions. *Educ.
   Psychol. Meas.* 61, 532–574.
2. Cumming, G. (2012). *Understanding the New Statistics*. Routledge.
3. Algina, J., Keselman, H. J. (2003). Approximate confidence intervals for effect sizes.
   *Educ. Psychol. Meas.* 63, 537–553.
4. Feldt, L. S. (1965). The approximate sampling distribution of Kuder-Richardson reliability
   coefficient twenty. *Psychometrika* 30, 357–370.
"""

import math
from statistics import NormalDist

from .distributions import NctMixture, f_ppf
from .errors import InputError

__all__ = ["d_z_interval", "d_av_interval", "feldt_interval"]


_CDF_NOISE = 1e-15
"""The error of :func:`~assessment.distributions.nct_cdf` near the limits (absolute): closer than
this to the target, a limit is found."""


def _check(confidence):
    if not 0 < confidence < 1:
        raise InputError(f"confidence must be within (0, 1); got {confidence!r}")


_CONVERGED = 1e-14
"""Newton's error after a step of δ is about :math:`C δ^2`, with C estimated from the last two
Newton steps as :math:`|δ| / δ_{prev}^2`: below this much of ``max(1, abs(λ))``, a limit is
found."""


def _start(t, df, target):
    r"""The λ of the normal approximation of T given λ (mean λ, SD :math:`s = \sqrt{1 +
    t^2/(2\,df)}`) with P(T <= t) = target, and s."""
    spread = math.sqrt(1.0 + t * t / (2.0 * df))
    return t - spread * NormalDist().inv_cdf(target), spread


def _ncp(mixture, target, lam, spread):
    r"""The noncentrality λ with P(T_{df, λ} <= t) = target (decreasing in λ).

    Newton steps on :meth:`assessment.distributions.NctMixture.cdf_slope` (the CDF and its
    derivative in λ from the same sums, at the mixture's t and df), from ``lam`` (see
    :func:`_start`, whose ``spread`` s is the step out of a one-sided bracket), each kept
    inside the bracket found so far (bisecting it otherwise), until the CDF is within its own
    error of the target, a step is below 1e-12 of ``max(1, abs(λ))``, or the error left after the
    step, estimated from the quadratic convergence of the last two steps,
    :math:`|δ|^3/δ_{prev}^2`, is below :data:`_CONVERGED` of it: two evaluations a limit,
    where a step of 1e-12 took three, regula falsi eight and bisection forty.
    """
    lo, hi = -math.inf, math.inf
    previous = 0.0                                # the last Newton step (0: none to go by)
    for _ in range(200):
        value, slope = mixture.cdf_slope(lam)
        f = value - target
        if abs(f) <= _CDF_NOISE:                  # as close as the CDF resolves
            return float(lam)
        if f > 0:                                 # f decreases: the root is above lam
            lo = lam
        else:
            hi = lam
        new = lam - f / slope if slope < 0 else math.nan
        step, scale = abs(new - lam), max(1.0, abs(lam))
        left = step * step * step / (previous * previous) if previous else math.inf
        if step <= 1e-12 * scale or left <= _CONVERGED * scale:
            return float(new)
        previous = step
        if not lo < new < hi:                     # out of the bracket: bisect, or step out
            new = (0.5 * (lo + hi) if math.isfinite(lo) and math.isfinite(hi)
                   else lam + math.copysign(spread, f))
            previous = 0.0                        # not a Newton step: no estimate from it
        lam = new
    raise ArithmeticError("noncentral t limit did not converge")


def d_z_interval(d_z, n, *, confidence=0.95):
    r"""Noncentral-t confidence interval of :math:`d_z` (paired scores).

    Parameters
    ----------
    d_z : float
        Observed :math:`\bar d / s_d`.
    n : int
        Number of pairs, >= 2.
    confidence : float, optional
        Level, in (0, 1); default 0.95.

    Returns
    -------
    tuple of float
        Lower and upper limit; ``(nan, nan)`` if ``d_z`` is not finite (zero SD of the
        differences, see :mod:`assessment.stats`).

    Raises
    ------
    InputError
        If ``n < 2`` or ``confidence`` is outside (0, 1).

    Notes
    -----
    At the limits, :math:`P(T_{n-1,\lambda_L} \le t) = 1 - \gamma/2` and
    :math:`P(T_{n-1,\lambda_U} \le t) = \gamma/2`; the interval is
    :math:`[\lambda_L, \lambda_U]/\sqrt n` (module references 1, 2). Each limit is found by
    Newton steps to about 1e-14 of ``max(1, abs(λ))``.

    Examples
    --------
    >>> lo, hi = d_z_interval(0.5, 20)
    >>> round(lo, 4), round(hi, 4)
    (0.0284, 0.96)
    """
    _check(confidence)
    if n < 2:
        raise InputError(f"n must be >= 2; got {n!r}")
    if not math.isfinite(d_z):
        return float("nan"), float("nan")
    t, df = d_z * math.sqrt(n), n - 1
    targets = (0.5 + confidence / 2, 0.5 - confidence / 2)
    (low, s_low), (high, s_high) = starts = [_start(t, df, p) for p in targets]
    # both limits' steps weigh the same incomplete betas: computed once, over the sums of
    # the starts a step of s further out
    mixture = NctMixture(df, t, lams=(low - s_low, high + s_high))
    lower, upper = (_ncp(mixture, p, *start) for p, start in zip(targets, starts))
    return lower / math.sqrt(n), upper / math.sqrt(n)


def d_av_interval(d_z_limits, sd_diff, sd_av, *, j=1.0):
    r"""Interval of :math:`d_{av}` (or :math:`g_{av}`) from the :math:`d_z` interval.

    Parameters
    ----------
    d_z_limits : tuple of float
        From :func:`d_z_interval`.
    sd_diff : float
        SD of the differences :math:`s_d` ``[points]``.
    sd_av : float
        The standardiser of :math:`d_{av}`, :math:`\sqrt{(s_{pre}^2 + s_{post}^2)/2}`
        ``[points]``.
    j : float, optional
        Hedges' factor for :math:`g_{av}` (:func:`assessment.stats.hedges_j`); default 1.

    Returns
    -------
    tuple of float
        The limits times :math:`j\, s_d / s_{av}`; ``nan`` if ``sd_av`` is 0.

    Examples
    --------
    >>> d_av_interval((0.1, 0.9), 1.0, 2.0)
    (0.05, 0.45)
    """
    if not sd_av > 0:
        return float("nan"), float("nan")
    scale = j * sd_diff / sd_av
    return d_z_limits[0] * scale, d_z_limits[1] * scale


def feldt_interval(alpha, n, m, *, confidence=0.95):
    r"""Feldt's confidence interval of Cronbach's α.

    Parameters
    ----------
    alpha : float
        Observed α.
    n : int
        Students, >= 2.
    m : int
        Items, >= 2.
    confidence : float, optional
        Level, in (0, 1); default 0.95.

    Returns
    -------
    tuple of float
        :math:`1 - (1 - \hat\alpha) F_{1-\gamma/2}` and :math:`1 - (1 - \hat\alpha)
        F_{\gamma/2}`, with F quantiles of :math:`F(n-1, (n-1)(m-1))`; ``nan`` if α is
        undefined.

    Raises
    ------
    InputError
        If ``confidence`` is outside (0, 1).

    Examples
    --------
    >>> lo, hi = feldt_interval(0.875, 4, 3)     # pingouin.cronbach_alpha: [0.175, 0.992]
    >>> round(float(lo), 3), round(float(hi), 3)
    (0.175, 0.992)
    """
    _check(confidence)
    if not math.isfinite(alpha) or n < 2 or m < 2:
        return float("nan"), float("nan")
    df1, df2 = n - 1, (n - 1) * (m - 1)
    tail = (1 - confidence) / 2
    # the F quantiles of scipy.stats.f.isf(tail) and f.isf(1 - tail)
    return (float(1 - (1 - alpha) * f_ppf(df1, df2, 1 - tail)),
            float(1 - (1 - alpha) * f_ppf(df1, df2, tail)))
