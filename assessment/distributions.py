r"""The distribution functions of the report, in plain Python and numpy.

``scipy.special`` costs half a second of CPU to import (most of it scipy's array-API layer),
about a tenth of a whole report on 2 M rows; the report needs only these few functions, each
of them a short, standard algorithm. scipy stays the independent reference of the tests
(``tests/test_assessment_distributions.py``: agreement to 1e-12 relative over the parameters
the report meets, df up to 10⁷).

* :func:`ndtr` — normal CDF, from ``math.erfc``.
* :func:`chi2_sf` — :math:`P(\chi^2_k > x) = Q(k/2, x/2)`, the regularised upper incomplete
  gamma function: its series for :math:`x < a + 1`, else its continued fraction (ref. 1,
  §6.2, Lentz's method).
* :func:`f_sf`, :func:`t_cdf` — through the regularised incomplete beta function
  :math:`I_x(a, b)`: DiDonato & Morris's continued fraction (ref. 2, ``bfrac``) on the side of
  the mean where it converges.
* :func:`t_ppf`, :func:`f_ppf` — quantiles by safeguarded Newton steps on those CDFs, from the
  normal quantile (``statistics.NormalDist.inv_cdf``, Wichura's AS 241).
* :func:`nct_cdf` — noncentral t CDF, the Poisson mixture of incomplete beta functions of
  Lenth's AS 243 (ref. 3), with weights from their mode outwards as Benton & Krishnamoorthy
  (ref. 4) do, the incomplete betas by recurrence, the sums vectorised (numpy).

For large parameters the power terms :math:`x^a y^b / B(a, b)` and :math:`x^a e^{-x} /
\Gamma(a)` are formed as DiDonato & Morris (ref. 2, ``brcomp``) do, from
:math:`z - \ln(1 + z)` and the remainder of Stirling's series, not from differences of
``lgamma`` values near :math:`10^6` (which would lose five digits at df = 10⁶).

References
----------
1. Press, W. H., Teukolsky, S. A., Vetterling, W. T., Flannery, B. P. (2007). *Numerical
   Recipes*, 3rd ed., §6.1 (Stirling's series), §6.2, §6.4.
2. DiDonato, A. R., Morris, A. H. (1992). Algorithm 708: significant digit computation of the
   incomplete beta function ratios. *ACM Trans. Math. Softw.* 18, 360–373.
3. Lenth, R. V. (1989). Algorithm AS 243: cumulative distribution function of the non-central
   t distribution. *Appl. Stat.* 38, 185–189.
4. Benton, D., Krishnamoorthy, K. (2003). Computing discrete mixtures of continuous
   distributions: noncentral chisquare, noncentral t and the distribution of the square of
   the sample multiple correlation coefficient. *Comput. Stat. Data Anal.* 43, 249–267.
5. Wichura, M. J. (1988). Algorithm AS 241: the percentage points of the normal distribution.
   *Appl. Stat.* 37, 477–484.
"""

import math
from functools import lru_cache, wraps
from statistics import NormalDist

import numpy as np

__all__ = ["ndtr", "chi2_sf", "f_sf", "f_ppf", "t_cdf", "t_ppf", "nct_cdf", "nct_cdf_slope",
           "NctMixture", "elementwise"]

_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)
_EPS = 1e-16            # relative change at which a series or continued fraction has converged
_FPMIN = 1e-300         # Lentz's method: a denominator this small is taken as 0 + FPMIN
_MAXITER = 100_000
# Stirling's series of ln Γ(x): B_2k / (2k (2k - 1) x^(2k-1)), k = 1..8 (ref. 1, §6.1); at
# x >= 10 the next term is below 2e-18
_STIRLING = (1 / 12, -1 / 360, 1 / 1260, -1 / 1680, 1 / 1188, -691 / 360360, 1 / 156,
             -3617 / 122400)


def elementwise(function):
    """Broadcast a function of floats over numpy arrays (a float64 array or scalar back).

    Parameters
    ----------
    function : callable
        Of floats, returning a float.

    Returns
    -------
    callable
        Of array_likes, broadcast together.
    """
    @wraps(function)
    def apply(*args):
        arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
        flat = [a.ravel().tolist() for a in arrays]
        out = np.array([function(*v) for v in zip(*flat)], dtype=float).reshape(arrays[0].shape)
        return out[()] if out.ndim == 0 else out
    return apply


def _stirling_rest(x):
    """ln Γ(x) − ((x − ½) ln x − x + ½ ln 2π), x > 0."""
    if x >= 10:
        z, term, total = 1.0 / (x * x), 1.0 / x, 0.0
        for c in _STIRLING:
            total += c * term
            term *= z
        return total
    return math.lgamma(x) - ((x - 0.5) * math.log(x) - x + _HALF_LOG_2PI)


def _rlog1(z):
    """z − ln(1 + z), z > −1, without cancellation near 0 (ref. 2's ``rlog1``)."""
    if abs(z) > 0.5:
        return z - math.log1p(z)
    # ln(1 + z) = 2 atanh(s), s = z / (2 + z): z - ln(1 + z) = z²/(2 + z) - 2 (s³/3 + s⁵/5 ...)
    s = z / (2 + z)
    s2, power, total, k = s * s, s * s * s, 0.0, 3
    while True:
        term = power / k
        total += term
        if abs(term) <= _EPS * abs(total):
            break
        power *= s2
        k += 2
    return z * z / (2 + z) - 2 * total


def _lgamma_ratio(a, b):
    """ln Γ(a + b) − ln Γ(a), a, b > 0, accurate when a is large and b small."""
    if a >= 10:
        return ((a - 0.5) * math.log1p(b / a) + b * math.log(a + b) - b
                + _stirling_rest(a + b) - _stirling_rest(a))
    return math.lgamma(a + b) - math.lgamma(a)


def _log_beta_power(a, b, x, y):
    """ln(x^a y^b / B(a, b)), with y = 1 − x given apart (each to full relative precision)."""
    if x <= 0 or y <= 0:
        return -math.inf
    if a >= 10 and b >= 10:
        # ref. 2, brcomp: x/x0 = 1 - λ/a, y/y0 = 1 + λ/b about x0 = a/(a + b), so that the
        # first-order terms a ln(x/x0) + b ln(y/y0) cancel exactly
        lam = a - (a + b) * x if a <= b else (a + b) * y - b
        e, f = -lam / a, lam / b
        # far from x0, ln(x/x0) from x itself: 1 + e would keep only the digits of e
        u = e - math.log(x * (a + b) / a) if abs(e) > 0.6 else _rlog1(e)
        v = f - math.log(y * (a + b) / b) if abs(f) > 0.6 else _rlog1(f)
        return (-(a * u + b * v)
                + 0.5 * math.log(a * b / (a + b)) - _HALF_LOG_2PI
                - (_stirling_rest(a) + _stirling_rest(b) - _stirling_rest(a + b)))
    log_x = math.log1p(-y) if y < 0.5 else math.log(x)
    log_y = math.log1p(-x) if x < 0.5 else math.log(y)
    if a >= 10:          # ln B(a, b) = ln Γ(b) − (ln Γ(a + b) − ln Γ(a))
        return a * log_x + b * log_y - math.lgamma(b) + _lgamma_ratio(a, b)
    if b >= 10:
        return a * log_x + b * log_y - math.lgamma(a) + _lgamma_ratio(b, a)
    return a * log_x + b * log_y - (math.lgamma(a) + math.lgamma(b) - math.lgamma(a + b))


def _lentz(a_of, b_of, b0):
    """b0 + a1/(b1 + a2/(b2 + …)) by the modified Lentz method (ref. 1, §5.2)."""
    f = b0 if abs(b0) >= _FPMIN else _FPMIN
    c, d = f, 0.0
    for m in range(1, _MAXITER):
        am, bm = a_of(m), b_of(m)
        d = bm + am * d
        d = 1.0 / (d if abs(d) >= _FPMIN else _FPMIN)
        c = bm + am / c
        c = c if abs(c) >= _FPMIN else _FPMIN
        delta = c * d
        f *= delta
        if abs(delta - 1.0) <= _EPS:
            return f
    raise ArithmeticError("continued fraction did not converge")


def _beta_fraction(a, b, x, y, lam):
    """I_x(a, b) / (x^a y^b / B(a, b)) for λ = (a + b) y − b >= 0 (x below the mean): the
    continued fraction of ref. 2 (``bfrac``) in terms of λ, which stays accurate where x is
    within rounding of 1 (large a, b = ½: the t distribution at df 10⁶), unlike the
    fraction in x alone (ref. 1, eq. 6.4.5), which there loses the digits of 1 − x."""
    c, c0, c1, yp1 = 1 + lam, b / a, 1 + 1 / a, y + 1
    n, p, s = 0.0, 1.0, a + 1
    an, bn, anp1, bnp1 = 0.0, 1.0, 1.0, c / c1
    r = c1 / c
    for _ in range(_MAXITER):
        n += 1
        t = n / a
        w = n * (b - n) * x
        e = a / s
        alpha = p * (p + c0) * e * e * (w * x)
        beta = n + w / s + (1 + t) / (c1 + 2 * t) * (c + n * yp1)
        p = 1 + t
        s += 2
        an, anp1 = anp1, alpha * an + beta * anp1
        bn, bnp1 = bnp1, alpha * bn + beta * bnp1
        r0, r = r, anp1 / bnp1
        if abs(r - r0) <= 10 * _EPS * r:
            return r
        an, bn, anp1, bnp1 = an / bnp1, bn / bnp1, r, 1.0      # rescaled against overflow
    raise ArithmeticError("continued fraction did not converge")


def ibeta(a, b, x, y):
    r"""Regularised incomplete beta function and its complement.

    Parameters
    ----------
    a, b : float
        Shape parameters, > 0.
    x, y : float
        Argument in [0, 1] and :math:`1 - x`, each given to full precision.

    Returns
    -------
    tuple of float
        :math:`I_x(a, b)` and :math:`1 - I_x(a, b)`; the one on the side of ``x`` away from
        the mean is computed directly (full relative precision in that tail), the other as 1
        minus it.
    """
    if x <= 0:
        return 0.0, 1.0
    if y <= 0:
        return 1.0, 0.0
    power = math.exp(_log_beta_power(a, b, x, y))
    lam = (a + b) * y - b if a > b else a - (a + b) * x     # from the more precise of x, y
    if lam >= 0:
        lower = power * _beta_fraction(a, b, x, y, lam)
        return lower, 1.0 - lower
    upper = power * _beta_fraction(b, a, y, x, -lam)
    return 1.0 - upper, upper


def _gamma_q(a, x):
    """Q(a, x) = Γ(a, x)/Γ(a), the regularised upper incomplete gamma function (ref. 1, §6.2)."""
    if x <= 0:
        return 1.0
    if math.isinf(x):
        return 0.0
    if a >= 10:     # ln(x^a e^-x / Γ(a)) with Stirling's remainder (as _log_beta_power)
        log_power = -a * _rlog1((x - a) / a) + 0.5 * math.log(a) - _HALF_LOG_2PI - _stirling_rest(a)
    else:
        log_power = a * math.log(x) - x - math.lgamma(a)
    power = math.exp(log_power)
    if x < a + 1:          # P(a, x) = x^a e^-x / Γ(a + 1) Σ x^n / ((a + 1)…(a + n))
        term = total = 1.0 / a
        n = a
        while True:
            n += 1
            term *= x / n
            total += term
            if abs(term) <= _EPS * abs(total):
                return 1.0 - power * total
    # 1/(x + 1 - a - 1(1 - a)/(x + 3 - a - 2(2 - a)/(x + 5 - a - …)))
    return power / _lentz(lambda m: -m * (m - a), lambda m: x + 2 * m + 1 - a, x + 1 - a)


def ndtr(x):
    """Standard normal CDF (what ``scipy.special.ndtr`` computes).

    Parameters
    ----------
    x : float
        Argument.

    Returns
    -------
    float
        :math:`\\Phi(x) = \\tfrac12 \\operatorname{erfc}(-x/\\sqrt 2)`, relative precision in
        the lower tail.
    """
    return 0.5 * math.erfc(-x / math.sqrt(2.0))


@elementwise
def chi2_sf(k, x):
    """Survival function of the χ² distribution (``scipy.stats.chi2.sf``).

    Parameters
    ----------
    k : array_like
        Degrees of freedom, > 0 (need not be whole).
    x : array_like
        Value; at most 0 gives 1.

    Returns
    -------
    float or ndarray
        :math:`P(\\chi^2_k > x)`; ``nan`` where an argument is ``nan`` or ``k <= 0``.
    """
    if math.isnan(k) or math.isnan(x) or k <= 0:
        return math.nan
    return _gamma_q(k / 2, x / 2)


def _f_terms(d1, d2, F):
    """x = d2/(d2 + d1 F) and y = d1 F/(d2 + d1 F), each to full precision."""
    return d2 / (d2 + d1 * F), d1 * F / (d2 + d1 * F)


@elementwise
def f_sf(d1, d2, F):
    """Survival function of the F distribution (``scipy.stats.f.sf``, ``special.fdtrc``).

    Parameters
    ----------
    d1, d2 : array_like
        Degrees of freedom, > 0 (need not be whole: the Greenhouse–Geisser test).
    F : array_like
        Value; at most 0 gives 1, ``inf`` gives 0.

    Returns
    -------
    float or ndarray
        :math:`P(F_{d_1, d_2} > F) = I_{d_2/(d_2 + d_1 F)}(d_2/2, d_1/2)`; ``nan`` where an
        argument is ``nan`` or a df is at most 0.
    """
    if math.isnan(d1) or math.isnan(d2) or math.isnan(F) or d1 <= 0 or d2 <= 0:
        return math.nan
    if F <= 0:
        return 1.0
    if math.isinf(F):
        return 0.0
    return ibeta(d2 / 2, d1 / 2, *_f_terms(d1, d2, F))[0]


def _quantile(tail, slope, q, x, increasing):
    """x with ``tail(x) = q``, q in (0, ½], for a tail probability monotone in x: Newton steps on
    ln tail(x) − ln q (nearly linear in a tail, where the probability itself is not), each kept
    inside the bracket found so far (halving it, or stepping out of an open one, otherwise).
    ``slope(x)`` is |d tail / dx|."""
    lo, hi, target = -math.inf, math.inf, math.log(q)
    for _ in range(400):
        prob = tail(x)
        f = (math.log(prob) if prob > 0 else -math.inf) - target
        f = f if increasing else -f                     # increasing in x from here on
        if f == 0:
            return x
        if f > 0:
            hi = x
        else:
            lo = x
        g = slope(x) / prob if prob > 0 else 0.0
        new = x - f / g if g > 0 and math.isfinite(f) else math.nan
        # converged: a step, or the bracket, within rounding of x (absolute near 0, where x
        # is ln F of an F near 1)
        scale = 4 * _EPS * max(abs(x), 1.0)
        if abs(new - x) <= scale or hi - lo <= 2 * scale:
            return new
        if not lo < new < hi:
            new = (0.5 * (lo + hi) if math.isfinite(lo) and math.isfinite(hi)
                   else x + math.copysign(max(1.0, abs(x)), -f))
        x = new
    raise ArithmeticError("quantile did not converge")


# the report asks for the same few quantiles again and again (Feldt's interval for every phase
# of every term of the same size)
@lru_cache(maxsize=1024)
def f_ppf(d1, d2, p):
    """Quantile of the F distribution (``scipy.stats.f.ppf``, ``special.fdtri``).

    Parameters
    ----------
    d1, d2 : float
        Degrees of freedom, > 0.
    p : float
        Lower-tail probability, in (0, 1).

    Returns
    -------
    float
        F with :math:`P(F_{d_1, d_2} \\le F) = p`, by Newton steps on :math:`\\ln F` from
        :math:`\\ln F \\approx N(1/d_2 - 1/d_1,\\, 2/d_1 + 2/d_2)`; ``nan`` outside the domain.
    """
    if not (0 < p < 1 and d1 > 0 and d2 > 0):
        return math.nan

    def terms(u):    # x = 1/(1 + e^w), y = 1/(1 + e^-w), w = ln(d1 F/d2), without overflow
        w = u + math.log(d1 / d2)
        e = math.exp(-abs(w))
        small, large = e / (1 + e), 1 / (1 + e)
        return (small, large) if w > 0 else (large, small)

    def slope(u):    # d cdf / d ln F = x^(d2/2) y^(d1/2) / B(d2/2, d1/2)
        return math.exp(_log_beta_power(d2 / 2, d1 / 2, *terms(u)))

    lower = p < 0.5                                  # solve in the smaller tail
    side = 1 if lower else 0                         # ibeta gives (upper, lower) of F here
    z = NormalDist().inv_cdf(p)
    u = _quantile(lambda u: ibeta(d2 / 2, d1 / 2, *terms(u))[side], slope,
                  p if lower else 1 - p, 1 / d2 - 1 / d1 + z * math.sqrt(2 / d1 + 2 / d2), lower)
    return math.exp(min(u, 709.0))


def _t_lower(nu, t):
    """P(T_ν <= −|t|) = ½ I_{ν/(ν + t²)}(ν/2, ½)."""
    return 0.5 * ibeta(nu / 2, 0.5, nu / (nu + t * t), t * t / (nu + t * t))[0]


@elementwise
def t_cdf(nu, t):
    """CDF of Student's t distribution (``scipy.stats.t.cdf``, ``special.stdtr``).

    Parameters
    ----------
    nu : array_like
        Degrees of freedom, > 0.
    t : array_like
        Value.

    Returns
    -------
    float or ndarray
        :math:`P(T_\\nu \\le t)`, full relative precision for t < 0; ``nan`` outside the
        domain.
    """
    if math.isnan(nu) or math.isnan(t) or nu <= 0:
        return math.nan
    if math.isinf(t):
        return 0.0 if t < 0 else 1.0
    tail = _t_lower(nu, t)
    return tail if t <= 0 else 1.0 - tail


def _t_pdf(nu, t):
    return math.exp(_lgamma_ratio(nu / 2, 0.5) - 0.5 * math.log(nu * math.pi)
                    - (nu + 1) / 2 * math.log1p(t * t / nu))


@lru_cache(maxsize=1024)
def t_ppf(nu, p):
    """Quantile of Student's t distribution (``scipy.stats.t.ppf``, ``special.stdtrit``).

    Parameters
    ----------
    nu : float
        Degrees of freedom, > 0.
    p : float
        Lower-tail probability, in (0, 1).

    Returns
    -------
    float
        t with :math:`P(T_\\nu \\le t) = p`, by Newton steps from the Cornish–Fisher
        expansion about the normal quantile (computed in the lower tail and reflected);
        ``nan`` outside the domain.
    """
    if not (0 < p < 1 and nu > 0):
        return math.nan
    if p == 0.5:
        return 0.0
    q = min(p, 1 - p)
    z = NormalDist().inv_cdf(q)
    start = z + (z**3 + z) / (4 * nu) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * nu**2)
    # in the lower tail, so that the probability keeps its relative precision
    t = _quantile(lambda v: _t_lower(nu, v) if v <= 0 else 1 - _t_lower(nu, v),
                  lambda v: _t_pdf(nu, v), q, min(start, -1e-300), True)
    return t if p < 0.5 else -t


def nct_cdf(nu, lam, t):
    r"""CDF of the noncentral t distribution (``scipy.stats.nct.cdf``, ``special.nctdtr``).

    Parameters
    ----------
    nu : float
        Degrees of freedom, > 0.
    lam : float
        Noncentrality parameter.
    t : float
        Value.

    Returns
    -------
    float
        :math:`P(T_{\nu,\lambda} \le t)`, *absolute* error below 1e-14 for
        :math:`|\lambda| \le 10`, growing to 4e-13 at :math:`\lambda = 500`, df 10⁵ (the
        sensitivity of :math:`x^a y^b` to the last bit of the double x, y at such a, b), and
        against 30-digit references. It is used for confidence limits, in the central
        1e-6 … 1 − 1e-6 of the distribution, not for tail probabilities.

    Notes
    -----
    For :math:`t \ge 0`, with :math:`x = t^2/(\nu + t^2)` and :math:`m = \lambda^2/2`,

    .. math::
        P = \Phi(-\lambda) + \tfrac12 \sum_{i \ge 0} \Bigl[P_i I_x(i + \tfrac12, \tfrac\nu2)
            + \tfrac{\lambda}{\sqrt 2} Q_i I_x(i + 1, \tfrac\nu2)\Bigr], \quad
        P_i = \frac{e^{-m} m^i}{i!}, \quad Q_i = \frac{e^{-m} m^i}{\Gamma(i + 3/2)},

    and :math:`P(T_{\nu,\lambda} \le t) = 1 - P(T_{\nu,-\lambda} \le -t)` for t < 0. The sum
    runs over the mode of the weights ± 10 standard deviations (the rest is below 1e-21 of
    it); the incomplete betas from their value at the lowest index by
    :math:`I_x(a + 1, b) = I_x(a, b) - x^a y^b / (a B(a, b))`.
    """
    return nct_cdf_slope(nu, lam, t)[0]


def nct_cdf_slope(nu, lam, t):
    r""":func:`nct_cdf` and its derivative in λ, for Newton steps on the noncentrality.

    Parameters
    ----------
    nu, lam, t : float
        As :func:`nct_cdf`.

    Returns
    -------
    tuple of float
        :math:`P(T_{\nu,\lambda} \le t)` and :math:`\partial P / \partial \lambda` (< 0)
        (:meth:`NctMixture.cdf_slope`; for many λ at one t, keep a :class:`NctMixture`).
    """
    return NctMixture(nu, t).cdf_slope(lam)


def _window(lam):
    """Indices ``(start, stop)`` of the sums of :func:`nct_cdf` at noncentrality ``lam``: the
    mode of the Poisson weights ± 10 of their standard deviations (and 10 more)."""
    mode = math.floor(lam * lam / 2)
    width = math.ceil(10 * math.sqrt(lam * lam / 2) + 10)
    return max(0, mode - width), mode + width + 1


class NctMixture:
    r"""The noncentral t CDF at one (ν, t), for many noncentralities λ.

    The sums of :func:`nct_cdf` weigh the incomplete betas :math:`I_x(i + \frac12,
    \frac\nu2)` and :math:`I_x(i + 1, \frac\nu2)`, which depend on ν and t alone (x = t²/(ν +
    t²), the same for −t), by Poisson weights of λ. The betas are computed once, over the
    indices of every λ asked for so far: the Newton steps of both limits of a confidence
    interval (:mod:`assessment.intervals`) then compute only the weights anew, and one
    continued fraction each for the first betas instead of one per step.

    Parameters
    ----------
    nu : float
        Degrees of freedom, > 0.
    t : float
        Value.
    lams : iterable of float, optional
        Noncentralities whose sums to cover at once (e.g. the ends of the range the limits
        are looked for in), so that the betas need not be extended later.
    """

    def __init__(self, nu, t, lams=()):
        self.nu, self.t = nu, t
        self._x, self._y = t * t / (nu + t * t), nu / (nu + t * t)
        self._start, self._betas = 0, None
        windows = [_window(lam) for lam in lams]
        if windows:
            self._betas_over(min(w[0] for w in windows), max(w[1] for w in windows))

    def _betas_over(self, start, stop):
        """:math:`I_x(i + \\frac12, \\frac\\nu2)` and :math:`I_x(i + 1, \\frac\\nu2)` for
        ``start <= i < stop``, then the two differences of them that :meth:`cdf_slope` weighs,
        as views of the kept ones (extended to cover them if need be)."""
        have = self._start + (self._betas[0].size if self._betas is not None else 0)
        if self._betas is None or not self._start <= start < stop <= have:
            lo, hi = (start, stop) if self._betas is None else (min(start, self._start),
                                                                 max(stop, have))
            b, x, y = self.nu / 2, self._x, self._y
            i = np.arange(lo, hi, dtype=float)
            sums, steps = [], []
            for a in (i + 0.5, i + 1.0):
                # I_x(a_j, b) = I_x(a_0, b) - Σ_{l<j} T_l, T_l = x^a y^b/(a B(a, b)),
                # T_{l+1}/T_l = x (a + b)/(a + 1)
                a0 = float(a[0])
                T = np.empty_like(a)
                T[0] = math.exp(_log_beta_power(a0, b, x, y)) / a0
                T[1:] = T[0] * np.cumprod(x * (a[:-1] + b) / (a[:-1] + 1))
                sums.append(ibeta(a0, b, x, y)[0] - np.concatenate(([0.0], np.cumsum(T[:-1]))))
                steps.append(T)
            # the slope's sums (see cdf_slope): I_x(i + 3/2, ν/2) - I_x(i + 1/2, ν/2) = -T_i,
            # and (i + 1)/(i + 3/2) I_x(i + 2, ν/2) - I_x(i + 1, ν/2) with a = i + 1
            a = i + 1.0
            self._start = lo
            self._betas = [*sums, -steps[0], -(0.5 * sums[1] + a * steps[1]) / (a + 0.5)]
        first = start - self._start
        return [s[first:first + stop - start] for s in self._betas]

    def cdf_slope(self, lam):
        r""":math:`P(T_{\nu,\lambda} \le t)` and its derivative in λ.

        Parameters
        ----------
        lam : float
            Noncentrality parameter.

        Returns
        -------
        tuple of float
            :math:`P` (:func:`nct_cdf`) and :math:`\partial P / \partial \lambda` (< 0),
            the latter from :math:`\partial P_i/\partial\lambda = \lambda (P_{i-1} - P_i)`,
            :math:`\partial Q_i/\partial\lambda = \lambda (Q_{i-1}\, i/(i + \frac12) - Q_i)`.
        """
        flip = self.t < 0          # P(t; λ) = 1 − P(−t; −λ): the same slope
        lam = -lam if flip else lam
        base = ndtr(-lam)
        base_slope = -math.exp(-lam * lam / 2) / math.sqrt(2 * math.pi)
        if self.t == 0:
            return base, base_slope
        m = lam * lam / 2
        mode = math.floor(m)
        start, stop = _window(lam)
        i = np.arange(start, stop, dtype=float)
        k = mode - start                                    # the mode's position in i
        # Poisson weights outwards from the mode: P_{i+1} = P_i m/(i+1), Q_{i+1} = Q_i m/(i+3/2)
        log_p = -m if mode == 0 else (-mode * _rlog1((m - mode) / mode)
                                      - 0.5 * math.log(2 * math.pi * mode)
                                      - _stirling_rest(mode))
        weights = []
        for log_mode, shift in ((log_p, 1.0), (log_p - _lgamma_ratio(mode + 1, 0.5), 1.5)):
            w = np.empty_like(i)
            w[k] = math.exp(log_mode)
            w[k + 1:] = w[k] * np.cumprod(m / (i[k:-1] + shift))
            w[:k] = (w[k] * np.cumprod((i[k - 1::-1] + shift) / m))[::-1] if k else w[:k]
            weights.append(w)
        (p, q), (half, whole, d_half, d_whole) = weights, self._betas_over(start, stop)
        p_term, q_term = float(p @ half), float(q @ whole)
        value = base + 0.5 * (p_term + lam / math.sqrt(2) * q_term)
        # Σ_i (P_{i-1} - P_i) I_i = Σ_i P_i (I_{i+1} - I_i), an index shifted (the weights
        # past the window's edges are negligible, as its edges are), and the same for Q with
        # its factor i/(i + 1/2): two products with differences kept beside the betas
        slope = base_slope + 0.5 * (lam * float(p @ d_half)
                                    + (q_term + lam * lam * float(q @ d_whole)) / math.sqrt(2))
        return (1.0 - value, slope) if flip else (value, slope)
