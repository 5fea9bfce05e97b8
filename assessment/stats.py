r"""Statistical procedures for repeated-measures survey data, one function per procedure.

Every function takes the scores of the same students in each phase and returns a ``dict`` of
named numbers (one tidy row, like pingouin's one-row data frames). ``Y`` is an array of shape
``(n, k)``: *n* students (rows) by *k* phases in time order (columns); ``pre`` and ``post`` are
its first and last columns. :func:`rm_anova` and :func:`sphericity` also accept a stack of such
arrays, shape ``(..., n, k)``, and then return arrays (used to analyse many groups at once).

**Zero differences.** When every student's scores are the same in all phases (SD of the
differences 0) the F and t ratios are 0/0. They are then *defined*, not left as ``nan``:
``F = t = 0`` and ``p = 1`` if the phase means are equal (nothing changed), ``F = inf``,
``t = ±inf`` and ``p = 0`` if every student changed by the same non-zero amount. Effect sizes
follow the same rule. "Zero" means within rounding error, one criterion for F, t and the effect
sizes (so that ``F = t²`` holds in the degenerate case too): a sum of squares of *n k* residuals
counts as 0 when it is at most :data:`DEGENERATE_RTOL` × *n k* · max|y|², i.e. when every
residual is within 64 units in the last place of the largest score — what rounding leaves of an
exactly constant gain. (A bound of 10⁻¹² × max|y|², used before, called residuals up to 10⁻⁶
max|y| zero: scores near 10⁴ ± 0.01 then gave F = 0, p = 1.) Differences are rounded to 1e-9 before ranking, so that a goal
score ``4.6666…`` minus ``4.3333…`` ties with ``0.3333…``.

References
----------
1. Maxwell, S. E., Delaney, H. D. (2004). *Designing Experiments and Analyzing Data*, 2nd ed.,
   ch. 11 (one-way within-subjects ANOVA, Mauchly's test, ε-adjusted tests).
2. Greenhouse, S. W., Geisser, S. (1959). On methods in the analysis of profile data.
   *Psychometrika* 24, 95–112.
3. Mauchly, J. W. (1940). Significance test for sphericity of a normal n-variate
   distribution. *Ann. Math. Stat.* 11, 204–209.
4. Lakens, D. (2013). Calculating and reporting effect sizes to facilitate cumulative
   science. *Front. Psychol.* 4, 863. Cumming, G. (2012). *Understanding the New Statistics*.
5. Wilcoxon, F. (1945). Individual comparisons by ranking methods. *Biometrics Bull.* 1, 80–83.
6. Holm, S. (1979). A simple sequentially rejective multiple test procedure.
   *Scand. J. Stat.* 6, 65–70.
7. Cronbach, L. J. (1951). Coefficient alpha and the internal structure of tests.
   *Psychometrika* 16, 297–334.
8. Anderson, T. W. (2003). *An Introduction to Multivariate Statistical Analysis*, 3rd ed.,
   sec. 10.7 (second-order term of Mauchly's test; R's ``mauchly.test``).
"""

import numpy as np
from .distributions import chi2_sf, f_sf, ndtr, t_cdf, t_ppf
from .errors import InputError

__all__ = ["describe", "rm_anova", "sphericity", "paired_t", "effect_sizes", "wilcoxon",
           "holm", "pairwise_t", "cronbach_alpha", "cronbach_alpha_from_sums", "improvement",
           "hedges_j", "DEGENERATE_RTOL", "EXACT_WILCOXON_MAX", "rm_anova_two_from",
           "paired_t_from", "effect_sizes_from", "wilcoxon_normal", "signed_rank_sums"]

DEGENERATE_RTOL = (64 * np.finfo(float).eps) ** 2
"""A sum of squares of *n k* residuals at most this × *n k* · max|y|² counts as exactly zero
(every residual within 64 ulps of the largest score)."""

_FLAT_RTOL = 1e-12

EXACT_WILCOXON_MAX = 1000
"""The largest number of non-zero differences for the exact Wilcoxon p; above it the normal
approximation."""


def _matrix(Y, name="Y", min_n=2):
    """Return ``Y`` as a float array ``(..., n, k)``, raising on a bad shape or ``nan``."""
    Y = np.asarray(Y, dtype=float)
    if Y.ndim < 2:
        raise InputError(f"{name} must have shape (n, k) = (students, phases); got {Y.shape}")
    n, k = Y.shape[-2:]
    if n < min_n or k < 2:
        raise InputError(f"{name} needs n >= {min_n} students and k >= 2 phases; got n={n}, k={k}")
    if np.isnan(Y).any():
        raise InputError(f"{name} has missing values: drop incomplete students first")
    return Y


def _pair(pre, post):
    """Return ``(pre, post)`` as equal-length 1-D float arrays without ``nan`` (not copied
    when they are such arrays already: the columns of a Fortran-ordered (n, k) array)."""
    x, y = (np.asarray(a, dtype=float).ravel() for a in (pre, post))
    if x.size != y.size:
        raise InputError(f"pre and post must have the same length; got {x.size} and {y.size}")
    if x.size < 2:
        raise InputError(f"pre/post needs n >= 2 students and k >= 2 phases; got n={x.size}, "
                         "k=2")
    if np.isnan(x).any() or np.isnan(y).any():
        raise InputError("pre/post has missing values: drop incomplete students first")
    return x, y


def _scalar(a):
    """Return a 0-d result as a Python float, arrays unchanged."""
    a = np.asarray(a, dtype=float)
    return float(a) if a.ndim == 0 else a


def _abs_max(x, y):
    """Largest absolute score of two non-empty 1-D arrays, from their extremes (two
    reductions each, no array of absolute values)."""
    return max(max(-float(a.min()), float(a.max())) for a in (x, y))


def _tiny(n, k, ymax):
    """Largest sum of squares of ``n k`` scores up to ``ymax`` that counts as zero."""
    return DEGENERATE_RTOL * n * k * np.square(np.asarray(ymax, dtype=float))


def _ratio(num, den, ss_num, ss_den, tiny):
    """``num / den``; where ``ss_den <= tiny`` it is 0 if ``ss_num <= tiny`` too, else ``±inf``.

    ``ss_num`` and ``ss_den`` are the sums of squares behind numerator and denominator, so that
    F, t and the effect sizes are classified by one criterion (see the module notes).
    """
    num, den, ss_num, ss_den, tiny = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (num, den, ss_num, ss_den, tiny)))
    zero_den = ss_den <= tiny
    zero_num = ss_num <= tiny
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(zero_den, np.where(zero_num, 0.0, np.sign(num) * np.inf), num / den)
    return out[()] if out.ndim == 0 else out


def describe(Y):
    """Mean and standard deviation (ddof 1) of each phase.

    Parameters
    ----------
    Y : array_like, shape (n, k)
        Scores ``[points]``: students × phases.

    Returns
    -------
    dict
        ``n`` (int), ``mean`` and ``sd`` (lists of *k* floats) ``[points]``.

    Raises
    ------
    InputError
        If ``Y`` has fewer than 2 rows or columns, or missing values.

    Examples
    --------
    >>> describe([[3, 4], [4, 5], [2, 5]])  # doctest: +NUMBER
    {'n': 3, 'mean': [3.0, 4.667], 'sd': [1.0, 0.577]}
    """
    Y = _matrix(Y)
    return {"n": int(Y.shape[0]), "mean": Y.mean(0).tolist(), "sd": Y.std(0, ddof=1).tolist()}


def rm_anova(Y):
    r"""One-way repeated-measures ANOVA with Greenhouse–Geisser correction.

    Parameters
    ----------
    Y : array_like, shape (..., n, k)
        Scores ``[points]``: students × phases (leading axes: independent groups, analysed
        at once).

    Returns
    -------
    dict
        ``F``, ``df1`` :math:`= k-1`, ``df2`` :math:`= (k-1)(n-1)`, ``p``, ``eps_gg``,
        ``p_gg`` (p with both df multiplied by ε), ``mauchly_W``, ``mauchly_p``. Floats, or
        arrays of shape ``...`` for a stack.

    Raises
    ------
    InputError
        If ``n < 2``, ``k < 2`` or ``Y`` has missing values.

    Notes
    -----
    With phase means :math:`\bar y_{\cdot j}`, student means :math:`\bar y_{i\cdot}` and grand
    mean :math:`\bar y`,

    .. math::
        SS_A = n \sum_j (\bar y_{\cdot j} - \bar y)^2, \quad
        SS_E = \sum_{ij} (y_{ij} - \bar y_{i\cdot} - \bar y_{\cdot j} + \bar y)^2, \quad
        F = \frac{SS_A / (k-1)}{SS_E / ((k-1)(n-1))}

    For two phases :math:`F = t^2` of the paired t test, the ratio the thesis reports in
    Table 3.2 (Patil 2012). :math:`SS_E = 0` is handled as described in the module notes.
    Sphericity terms are those of :func:`sphericity`.

    Examples
    --------
    >>> r = rm_anova([[3, 4], [4, 5], [2, 5], [3, 3]])   # pingouin.rm_anova: F = 3.947
    >>> round(r["F"], 4), r["df1"], r["df2"], round(r["p"], 4)
    (3.9474, 1, 3, 0.1411)
    >>> rm_anova([[3, 3], [4, 4]])["p"]   # identical pre and post: no change
    1.0
    """
    Y = _matrix(Y)
    n, k = Y.shape[-2:]
    if k == 2:
        return _rm_anova_two(Y)
    col = Y.mean(-2, keepdims=True)
    row = Y.mean(-1, keepdims=True)
    grand = col.mean(-1, keepdims=True)
    ss_total = ((Y - grand) ** 2).sum((-2, -1))
    ss_effect = n * ((col - grand) ** 2).sum((-2, -1))
    ss_error = ((Y - row - col + grand) ** 2).sum((-2, -1))
    df1, df2 = k - 1, (k - 1) * (n - 1)
    tiny = _tiny(n, k, np.abs(Y).max((-2, -1)))
    F = _ratio(ss_effect / df1, ss_error / df2, ss_effect, ss_error, tiny)
    sph = sphericity(Y)
    eps = sph["eps_gg"]
    return {
        "F": _scalar(F), "df1": df1, "df2": df2, "p": _scalar(f_sf(df1, df2, F)),
        "eps_gg": eps, "p_gg": _scalar(f_sf(df1 * eps, df2 * eps, F)),
        "mauchly_W": sph["W"], "mauchly_p": sph["p"],
    }


def _rm_anova_two(Y):
    """Two phases: F = t^2 from the differences alone (fewer passes over large stacks)."""
    n = Y.shape[-2]
    d = Y[..., 1] - Y[..., 0]
    mean = d.mean(-1)
    ss_diff = np.square(d - mean[..., None]).sum(-1)
    return rm_anova_two_from(n, mean, ss_diff, np.abs(Y).max((-2, -1)))


def rm_anova_two_from(n, mean, ss_diff, ymax):
    """:func:`rm_anova` of two phases from the mean and the sum of squares of the differences.

    Parameters
    ----------
    n : int
        Students.
    mean, ss_diff : float or numpy.ndarray
        Mean of post − pre ``[points]`` and its sum of squares about it ``[points²]``.
    ymax : float or numpy.ndarray
        Largest absolute score ``[points]`` (the scale of "zero", see the module notes).

    Returns
    -------
    dict
        As :func:`rm_anova`.
    """
    # SS_A = n mean^2 / 2 and SS_E = ss_diff / 2 for two phases
    F = _ratio(n * mean**2, ss_diff / (n - 1), n * mean**2 / 2, ss_diff / 2,
               _tiny(n, 2, ymax))
    ones = _scalar(np.ones_like(np.asarray(F, dtype=float)))
    p = _scalar(f_sf(1, n - 1, F))
    return {"F": _scalar(F), "df1": 1, "df2": n - 1, "p": p, "eps_gg": ones, "p_gg": p,
            "mauchly_W": ones, "mauchly_p": ones}


def sphericity(Y):
    r"""Greenhouse–Geisser ε and Mauchly's test of sphericity.

    Parameters
    ----------
    Y : array_like, shape (..., n, k)
        Scores ``[points]``: students × phases.

    Returns
    -------
    dict
        ``eps_gg`` in :math:`[1/(k-1), 1]`, ``W`` (Mauchly's statistic), ``chi2``, ``dof``,
        ``p``. With two phases sphericity always holds: ε = W = p = 1, χ² = 0. When the
        differences have no variance at all, ε = W = p = 1 as well. With fewer students than
        phases (:math:`n < k`) the contrast covariance :math:`M` is singular and Mauchly's test
        is undefined: ``W``, ``chi2`` and ``p`` are ``nan`` (ε is still defined).

    Raises
    ------
    InputError
        If ``n < 2``, ``k < 2`` or ``Y`` has missing values.

    Notes
    -----
    With :math:`S` the covariance matrix of the phases and :math:`C` a :math:`k\times(k-1)`
    matrix of orthonormal contrasts, :math:`M = C^T S C`, :math:`p = k-1`:

    .. math::
        \varepsilon_{GG} = \frac{(\operatorname{tr} M)^2}{p \operatorname{tr}(M^2)}, \quad
        W = \frac{\det M}{(\operatorname{tr} M / p)^{p}}, \quad
        \chi^2 = -\Bigl(n - 1 - \frac{2p^2 + p + 2}{6p}\Bigr)\ln W

    with :math:`p(p+1)/2 - 1` degrees of freedom (refs. 2, 3 of the module), and the p value
    with the second-order term of the expansion (ref. 8), as R's ``mauchly.test`` and
    ``pingouin.sphericity`` compute it: with :math:`\nu = n - 1`,
    :math:`f = 1 - (2p^2 + p + 2)/(6p\nu)`,
    :math:`\omega_2 = (p+2)(p-1)(p-2)(2p^3 + 6p^2 + 3k + 2) / (288 (\nu p f)^2)`,

    .. math::
        P = P(\chi^2_{df} > \chi^2) + \omega_2 \bigl(P(\chi^2_{df+4} > \chi^2)
            - P(\chi^2_{df} > \chi^2)\bigr)

    (R writes *k*, the number of phases, in :math:`\omega_2` where Anderson has *p*; followed
    here as in R and pingouin).

    Examples
    --------
    >>> Y = [[1, 2, 4], [2, 2, 3], [3, 5, 6], [2, 4, 4], [1, 3, 5]]
    >>> s = sphericity(Y)
    >>> round(s["eps_gg"], 4), round(s["W"], 4), round(s["p"], 4)
    (0.8634, 0.8418, 0.7724)
    """
    Y = _matrix(Y)
    n, k = Y.shape[-2:]
    p = k - 1
    X = Y - Y.mean(-2, keepdims=True)
    S = np.einsum("...ij,...ik->...jk", X, X) / (n - 1)
    C = np.linalg.qr(np.vstack([np.ones(k), np.eye(k)[:-1] - np.eye(k)[1:]]).T)[0][:, 1:]
    M = np.einsum("ji,...jk,kl->...il", C, S, C)
    tr = np.trace(M, axis1=-2, axis2=-1)
    tr2 = np.einsum("...ij,...ji->...", M, M)
    # relative to the spread: M = C^T S C is 0 up to rounding (~eps trace S) when every
    # student's phases differ by the same amounts
    flat = tr <= _FLAT_RTOL * np.maximum(np.trace(S, axis1=-2, axis2=-1), 1e-300)
    with np.errstate(divide="ignore", invalid="ignore"):
        eps = np.where(flat, 1.0, tr**2 / (p * np.where(flat, 1.0, tr2)))
        W = np.where(flat, 1.0, np.linalg.det(M) / np.where(flat, 1.0, tr / p) ** p)
    W = np.clip(W, 0.0, 1.0)
    if n < k and p > 1:
        W = np.full_like(W, np.nan)   # rank(M) <= n - 1 < p: det M = 0 whatever the data
    dof = p * (p + 1) / 2 - 1
    if dof == 0:
        chi2, pval = np.zeros_like(W), np.ones_like(W)
    else:
        nu = n - 1
        f = np.float64(1 - (2 * p**2 + p + 2) / (6 * p * nu))    # 0 only where n < k
        with np.errstate(divide="ignore", invalid="ignore"):
            w2 = ((p + 2) * (p - 1) * (p - 2) * (2 * p**3 + 6 * p**2 + 3 * k + 2)
                  / (288 * (nu * p * f) ** 2))
            chi2 = -nu * f * np.log(W)
        p1, p2 = chi2_sf(dof, chi2), chi2_sf(dof + 4, chi2)
        pval = np.where(np.isnan(chi2), np.nan, p1 + w2 * (p2 - p1))
    return {"eps_gg": _scalar(eps), "W": _scalar(W), "chi2": _scalar(chi2), "dof": int(dof),
            "p": _scalar(pval)}


def paired_t(pre, post, *, confidence=0.95):
    r"""Paired t test of post − pre, with the confidence interval of the mean difference.

    Parameters
    ----------
    pre, post : array_like, shape (n,)
        Scores of the same students ``[points]``, in the same order.
    confidence : float, optional
        Level of the interval, in (0, 1); default 0.95.

    Returns
    -------
    dict
        ``n``, ``mean_diff`` and ``sd_diff`` ``[points]``, ``t``, ``df`` :math:`= n-1`,
        ``p`` (two-sided), ``ci_low``, ``ci_high`` ``[points]``.

    Raises
    ------
    InputError
        If fewer than 2 pairs, lengths differ, values are missing, or ``confidence`` is
        outside (0, 1).

    Notes
    -----
    .. math::
        t = \frac{\bar d}{s_d / \sqrt n}, \qquad
        \bar d \pm t_{1-\alpha/2,\,n-1}\, s_d/\sqrt n

    Examples
    --------
    >>> r = paired_t([3, 4, 2, 3], [4, 5, 5, 3])
    >>> round(r["t"], 4), round(r["p"], 4), round(r["ci_low"], 3), round(r["ci_high"], 3)
    (1.9868, 0.1411, -0.75, 3.25)
    """
    if not 0 < confidence < 1:
        raise InputError(f"confidence must be within (0, 1); got {confidence!r}")
    x, y = _pair(pre, post)
    d = y - x
    n = d.size
    mean, sd = d.mean(), d.std(ddof=1)
    return paired_t_from(n, mean, sd, np.square(d - mean).sum(), _abs_max(x, y),
                         confidence=confidence)


def paired_t_from(n, mean, sd, ss_d, ymax, *, confidence=0.95):
    """:func:`paired_t` from the moments of the differences.

    Parameters
    ----------
    n : int
        Pairs.
    mean, sd, ss_d : float
        Mean, SD (ddof 1) ``[points]`` and sum of squares about the mean ``[points²]`` of
        post − pre.
    ymax : float
        Largest absolute score ``[points]``.
    confidence : float, optional
        Level of the interval; default 0.95.

    Returns
    -------
    dict
        As :func:`paired_t`.
    """
    se = sd / np.sqrt(n)
    tiny = _tiny(n, 2, ymax)
    t = float(_ratio(mean, se, n * mean**2 / 2, ss_d / 2, tiny))
    half = t_ppf(n - 1, 0.5 + confidence / 2) * se
    return {"n": n, "mean_diff": float(mean), "sd_diff": float(sd), "t": t, "df": n - 1,
            "p": float(2 * t_cdf(n - 1, -abs(t))),
            "ci_low": float(mean - half), "ci_high": float(mean + half)}


def effect_sizes(pre, post):
    r"""Standardised mean differences of post − pre: Cohen's :math:`d_z`, :math:`d_{av}`, g.

    Parameters
    ----------
    pre, post : array_like, shape (n,)
        Scores of the same students ``[points]``.

    Returns
    -------
    dict
        ``d_z``, ``d_av``, ``g_av``, ``d_av_lakens`` (dimensionless; positive when post is
        higher), and ``sd_av`` ``[points]``, the standardiser of ``d_av``.

    Raises
    ------
    InputError
        If fewer than 2 pairs or values are missing.

    Notes
    -----
    .. math::
        d_z = \frac{\bar d}{s_d}, \qquad
        d_{av} = \frac{\bar y_{post} - \bar y_{pre}}{\sqrt{(s_{pre}^2 + s_{post}^2)/2}},
        \qquad g_{av} = d_{av}\Bigl(1 - \frac{3}{4(2n) - 9}\Bigr)

    :math:`d_z = t/\sqrt n` is the effect size of the paired test (Lakens 2013, eq. 6);
    :math:`d_{av}` compares with the spread of the scores themselves, standardised by the root
    mean square of the two SDs (Cumming 2012, ch. 11, "d_av"), which is what pingouin's
    ``compute_effsize(..., paired=True)`` returns. Lakens (2013, eq. 10) names
    :math:`d_{av}` the variant with the arithmetic mean :math:`(s_{pre} + s_{post})/2` as the
    standardiser; it is offered as ``d_av_lakens`` (equal to ``d_av`` when the SDs are equal,
    a little larger otherwise);
    :math:`g_{av}` applies Hedges' small-sample factor :func:`hedges_j` (Lakens 2013, eq. 4 with
    :math:`n_1 = n_2 = n`, as pingouin does). A zero denominator is handled as in the module
    notes.

    Examples
    --------
    >>> r = effect_sizes([3, 4, 2, 3], [4, 5, 5, 3])
    >>> {k: round(v, 4) for k, v in r.items()}
    {'d_z': 0.9934, 'd_av': 1.4049, 'g_av': 1.2216, 'd_av_lakens': 1.4093, 'sd_av': 0.8898}
    """
    x, y = _pair(pre, post)
    d = y - x
    mean = d.mean()
    mean_x, mean_y = x.mean(), y.mean()
    return effect_sizes_from(x.size, mean, np.square(d - mean).sum(), mean_x, mean_y,
                             np.square(x - mean_x).sum(), np.square(y - mean_y).sum(),
                             _abs_max(x, y))


def effect_sizes_from(n, mean, ss_d, mean_x, mean_y, ss_pre, ss_post, ymax):
    """:func:`effect_sizes` from the moments of the scores and of their differences.

    Parameters
    ----------
    n : int
        Pairs.
    mean, ss_d : float
        Mean ``[points]`` and sum of squares about it ``[points²]`` of post − pre.
    mean_x, mean_y, ss_pre, ss_post : float
        The same of pre and of post.
    ymax : float
        Largest absolute score ``[points]``.

    Returns
    -------
    dict
        As :func:`effect_sizes`.
    """
    tiny = _tiny(n, 2, ymax)
    ss_num = n * mean**2 / 2
    # sqrt(ss_d / (n - 1)) is d.std(ddof=1), the same operations, without a second pass
    d_z = float(_ratio(mean, np.sqrt(ss_d / (n - 1)), ss_num, ss_d / 2, tiny))
    sd_av = np.sqrt((ss_pre + ss_post) / (2 * (n - 1)))
    d_av = float(_ratio(mean_y - mean_x, sd_av, ss_num, ss_pre + ss_post, tiny))
    sd_mean = (np.sqrt(ss_pre) + np.sqrt(ss_post)) / (2 * np.sqrt(n - 1))
    d_lakens = float(_ratio(mean_y - mean_x, sd_mean, ss_num, ss_pre + ss_post, tiny))
    return {"d_z": d_z, "d_av": d_av, "g_av": d_av * hedges_j(n), "d_av_lakens": d_lakens,
            "sd_av": float(sd_av)}


def hedges_j(n):
    r"""Hedges' small-sample factor of :math:`d_{av}` for *n* pairs, as Lakens (2013) eq. 4.

    Parameters
    ----------
    n : int
        Number of students (pairs), >= 2.

    Returns
    -------
    float
        :math:`J = 1 - 3 / (4 (n_1 + n_2) - 9)` with :math:`n_1 = n_2 = n`, i.e.
        :math:`1 - 3/(8n - 9)`: Hedges' approximation :math:`1 - 3/(4\,df - 1)` with the
        :math:`df = 2n - 2` of the two standard deviations that :math:`d_{av}` averages.

    Notes
    -----
    This is the correction of Lakens (2013), formula 4, and of
    ``pingouin.compute_effsize(paired=True, eftype="hedges")``. It counts the 2n scores as
    independent; for matched groups Borenstein et al. (2009, ch. 4) use :math:`df = n - 1`
    instead, which corrects more (n = 13: J = 0.936 instead of 0.968). Report :math:`d_{av}`
    next to :math:`g_{av}` when n is small.

    Examples
    --------
    >>> round(hedges_j(13), 4), round(hedges_j(2), 4)
    (0.9684, 0.5714)
    """
    return 1.0 - 3.0 / (8.0 * n - 9.0)


def _exact_wilcoxon_cdf(w, ranks):
    """P(T+ <= w) under H0, given the ranks of the non-zero |differences| (ties averaged).

    Each rank carries a + or − sign with probability 1/2 independently (the permutation
    distribution of the signed-rank statistic, conditional on the observed ranks; without ties
    the ranks are 1 … m and this is Wilcoxon's exact distribution). Ranks are doubled to be
    integers, and the distribution of their sum is built one rank at a time.
    """
    twice = np.rint(2 * np.asarray(ranks)).astype(np.intp)
    # probabilities, not counts: 2**m overflows a float beyond m = 1023
    prob = np.zeros(int(twice.sum()) + 1)
    prob[0] = 1.0
    top = 0
    for r in np.sort(twice):      # only the reachable part [0, top] is updated
        prob[r:top + r + 1] += prob[:top + 1].copy()
        prob[:top + r + 1] *= 0.5
        top += r
    return float(min(1.0, prob[: int(np.floor(2 * w + 1e-9)) + 1].sum()))


def _average_ranks(a):
    """Ranks of ``a`` (ties averaged) and the size of each group of ties.

    One sort and a binary search of each value among the distinct ones (goal scores take few
    distinct values), not ``np.unique(..., return_inverse=True)``, whose stable argsort of
    every value costs several times as much.

    Examples
    --------
    >>> _average_ranks(np.array([0.5, 0.25, 0.5, 1.0]))
    (array([2.5, 1. , 2.5, 4. ]), array([1, 2, 1]))
    """
    s = np.sort(a)
    first = np.concatenate([[True], s[1:] != s[:-1]])
    distinct = s[first]
    tie_counts = np.diff(np.append(np.flatnonzero(first), s.size))
    average = np.cumsum(tie_counts) - (tie_counts - 1) / 2.0
    return average[np.searchsorted(distinct, a)], tie_counts


def _signed_rank_sums(d):
    """T+ and T− of the non-zero differences ``d`` (ranks of |d|, ties averaged), and the size
    of each group of ties.

    The positive and the negative differences are sorted apart, and each distinct |d| is
    counted in both by a binary search of the few distinct values (goal-score differences take
    few), not of every difference. The sums are exact (ranks are multiples of 1/2), so they
    equal those of :func:`_average_ranks`.

    Examples
    --------
    >>> _signed_rank_sums(np.array([0.5, -0.25, -0.5, 1.0]))
    (np.float64(6.5), np.float64(3.5), array([1, 2, 1]))
    """
    up, down = np.sort(d[d > 0]), np.sort(-d[d < 0])
    distinct = np.union1d(*(a[np.concatenate([[True], a[1:] != a[:-1]])] if a.size else a
                            for a in (up, down)))
    return signed_rank_sums(*(np.searchsorted(a, distinct, "right")
                              - np.searchsorted(a, distinct, "left") for a in (up, down)))


def signed_rank_sums(up, down):
    """T+ and T− from the counts of each distinct absolute difference, and the ties.

    Parameters
    ----------
    up, down : numpy.ndarray of int
        How many positive and how many negative differences have each distinct absolute
        value, the values in increasing order.

    Returns
    -------
    tuple
        T+, T− (ranks of the absolute differences, ties averaged; exact, as ranks are
        multiples of 1/2) and the size of each group of ties.
    """
    tie_counts = up + down
    average = np.cumsum(tie_counts) - (tie_counts - 1) / 2.0
    return (up * average).sum(), (down * average).sum(), tie_counts


def wilcoxon(pre, post):
    r"""Wilcoxon signed-rank test of post − pre; zero differences are dropped.

    Parameters
    ----------
    pre, post : array_like, shape (n,)
        Scores of the same students ``[points]``.

    Returns
    -------
    dict
        ``W`` = min(T+, T−), ``p`` (two-sided), ``n_nonzero``, ``n_zero`` (dropped),
        ``method`` (``"exact"``, ``"normal"`` or ``"none"``).

    Raises
    ------
    InputError
        If fewer than 2 pairs or values are missing.

    Notes
    -----
    Zero differences are removed before ranking (Wilcoxon 1945; scipy's
    ``zero_method="wilcox"``) and counted in ``n_zero``. Of the :math:`m` non-zero
    differences, ranks of :math:`|d|` (ties averaged) are summed by sign into :math:`T^+,
    T^-`.

    For :math:`m \le` :data:`EXACT_WILCOXON_MAX` (1000) the p value is exact,
    :math:`p = \min(1, 2 P(T^+ \le W))`, from the distribution of :math:`T^+` when each of the
    observed ranks is + or − with probability 1/2, built one rank at a time over the doubled
    (integer) ranks: :math:`O(m^3)` operations, about a second at m = 1000. Without ties that is
    Wilcoxon's distribution (scipy ``method="exact"``); with ties it is the exact conditional
    (permutation) distribution, which scipy computes by enumeration (``method=
    PermutationMethod()``, its ``"auto"`` choice for n ≤ 13). For :math:`m > 1000` the
    normal approximation with the tie correction and *no* continuity correction (scipy
    ``method="asymptotic", correction=False``; R's ``wilcox.test`` corrects by default):

    .. math::
        z = \frac{T^+ - m(m+1)/4}
                 {\sqrt{m(m+1)(2m+1)/24 - \sum_j (t_j^3 - t_j)/48}}

    If every difference is zero (:math:`m = 0`) the result is ``W = 0``, ``p = 1``,
    ``method = "none"``: no student changed.

    Examples
    --------
    >>> r = wilcoxon([3, 4, 2, 3, 1], [4, 6, 5, 3, 5])
    >>> r["W"], r["p"], r["n_nonzero"], r["n_zero"], r["method"]
    (0.0, 0.125, 4, 1, 'exact')
    """
    x, y = _pair(pre, post)
    d = np.round(y - x, 9)
    nonzero = d[d != 0]
    m = nonzero.size
    out = {"n_nonzero": int(m), "n_zero": int(d.size - m)}
    if m == 0:
        return {"W": 0.0, "p": 1.0, **out, "method": "none"}
    if m <= EXACT_WILCOXON_MAX:
        ranks, tie_counts = _average_ranks(np.abs(nonzero))
        t_plus = ranks[nonzero > 0].sum()
        W = float(min(t_plus, ranks[nonzero < 0].sum()))
        p = min(1.0, 2 * _exact_wilcoxon_cdf(W, ranks))
        method = "exact"
    else:
        W, p = wilcoxon_normal(*_signed_rank_sums(nonzero))
        method = "normal"
    return {"W": W, "p": float(p), **out, "method": method}


def wilcoxon_normal(t_plus, t_minus, tie_counts):
    """:func:`wilcoxon`'s normal approximation from the signed rank sums.

    Parameters
    ----------
    t_plus, t_minus : float
        Sums of the ranks of the positive and of the negative differences.
    tie_counts : numpy.ndarray of int
        Size of each group of tied absolute differences (their sum is m).

    Returns
    -------
    tuple of float
        ``W`` = min(T+, T−) and the two-sided ``p``.
    """
    m = int(tie_counts.sum())
    var = m * (m + 1) * (2 * m + 1) / 24 - (tie_counts**3 - tie_counts).sum() / 48
    z = (t_plus - m * (m + 1) / 4) / np.sqrt(var)
    return float(min(t_plus, t_minus)), float(2 * ndtr(-abs(z)))


def holm(p):
    r"""Holm's step-down adjustment of a family of p values.

    Parameters
    ----------
    p : array_like, shape (m,)
        Unadjusted p values, each in [0, 1].

    Returns
    -------
    numpy.ndarray, shape (m,)
        Adjusted p values, in the input order.

    Raises
    ------
    InputError
        If a p value is missing or outside [0, 1].

    Notes
    -----
    With :math:`p_{(1)} \le \dots \le p_{(m)}`,
    :math:`\tilde p_{(i)} = \max_{j \le i} \min\{1, (m - j + 1)\, p_{(j)}\}`.

    Examples
    --------
    >>> holm([0.01, 0.04, 0.03, 0.005]).tolist()
    [0.03, 0.06, 0.06, 0.02]
    """
    p = np.asarray(p, dtype=float)
    if np.isnan(p).any() or (p < 0).any() or (p > 1).any():
        raise InputError(f"p values must be within [0, 1]; got {p.tolist()!r}")
    m = p.size
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out = np.empty(m)
    out[order] = np.maximum.accumulate(scaled)
    return out


def pairwise_t(Y, phases):
    r"""Paired t tests between every two phases, Holm-corrected over the pairs.

    Parameters
    ----------
    Y : array_like, shape (n, k)
        Scores ``[points]``: students × phases.
    phases : sequence of str
        The *k* phase names.

    Returns
    -------
    list of dict
        One per pair (in the order (1, 2), (1, 3), …, (k−1, k)): ``a``, ``b`` (phase names),
        ``mean_diff`` (b − a) ``[points]``, ``t``, ``df``, ``p``, ``p_holm``, ``d_z``.

    Raises
    ------
    InputError
        As :func:`paired_t`.

    Notes
    -----
    Each pair is :func:`paired_t` of its two columns; Holm's step-down correction
    (:func:`holm`) runs over the :math:`k(k-1)/2` pairs of one term and goal, as
    ``pingouin.pairwise_tests(padjust="holm")``.

    Examples
    --------
    >>> Y = [[1, 2, 4], [2, 2, 3], [3, 5, 6], [2, 4, 4], [1, 3, 5]]
    >>> [(r["a"], r["b"], round(r["p_holm"], 4)) for r in pairwise_t(Y, ["pre", "mid", "post"])]
    [('pre', 'mid', 0.0498), ('pre', 'post', 0.021), ('mid', 'post', 0.0498)]
    """
    Y = _matrix(Y)
    k = Y.shape[1]
    out = []
    for a in range(k):
        for b in range(a + 1, k):
            t = paired_t(Y[:, a], Y[:, b])
            d_z = effect_sizes(Y[:, a], Y[:, b])["d_z"]
            out.append({"a": phases[a], "b": phases[b], "mean_diff": t["mean_diff"],
                        "t": t["t"], "df": t["df"], "p": t["p"], "d_z": d_z})
    for row, adjusted in zip(out, holm([r["p"] for r in out])):
        row["p_holm"] = float(adjusted)
    return out


def cronbach_alpha(items):
    r"""Cronbach's α of a set of items (students with a missing answer are left out).

    Parameters
    ----------
    items : array_like, shape (n, m)
        Answers ``[points]``: students × items of one goal and phase; ``nan`` = missing.

    Returns
    -------
    float
        α; ``nan`` if it is undefined: fewer than 2 items or 2 complete students, or no
        variance in the total score (e.g. every student answered 5 everywhere).

    Notes
    -----
    .. math::
        \alpha = \frac{m}{m-1}\Bigl(1 - \frac{\sum_i s_i^2}{s_X^2}\Bigr)

    with :math:`s_i^2` the item variances and :math:`s_X^2` the variance of the sum (ddof 1),
    over complete students (listwise, as ``pingouin.cronbach_alpha(nan_policy="listwise")``).

    Examples
    --------
    >>> round(cronbach_alpha([[3, 4, 3], [4, 5, 4], [2, 2, 3], [5, 4, 5]]), 4)
    0.875
    >>> cronbach_alpha([[5, 5], [5, 5]])
    nan
    """
    X = np.asarray(items, dtype=float)
    if X.ndim != 2:
        raise InputError(f"items must have shape (n, m) = (students, items); got {X.shape}")
    missing = np.isnan(X).any(1)
    X = np.ascontiguousarray(X[~missing] if missing.any() else X)
    n, m = X.shape
    if m < 2 or n < 2:
        return float("nan")
    sum_sq = np.einsum("ij,ij->", X, X)
    X = X - X.mean(0)     # centred once: item and total variances from the same residuals
    total = np.square(X.sum(1)).sum()
    if total <= DEGENERATE_RTOL * m * sum_sq:
        return float("nan")
    return float(m / (m - 1) * (1 - np.einsum("ij,ij->", X, X) / total))


def cronbach_alpha_from_sums(n, item_sum, item_sq, goal, *, check=True, goal_sd=None):
    r"""Cronbach's α from per-item sums and the goal scores, without the answers.

    Parameters
    ----------
    n : int
        Number of students (every one answered every item).
    item_sum, item_sq : array_like, shape (m,)
        :math:`\sum x_i` ``[points]`` and :math:`\sum x_i^2` ``[points²]`` of each item over
        the students.
    goal : array_like, shape (n,), or None
        Each student's goal score, the mean of the *m* items ``[points]``; ``None`` with
        ``goal_sd``.
    check : bool, optional
        Return ``None`` for ill-conditioned sums (default True); False computes α anyway.
    goal_sd : float, optional
        The SD (ddof 1) of the goal scores ``[points]``, when known already (the report's
        descriptives, from the pairs' counts): then ``goal`` is not passed over again.

    Returns
    -------
    float or None
        α, ``nan`` when undefined (as :func:`cronbach_alpha`), or ``None`` when the sums are
        too ill-conditioned to give α to 1e-12 (an item whose sum of squares about its mean is
        below 10⁻⁴ of :math:`\sum x_i^2`, possible only for scores off a grid): the caller then
        uses :func:`cronbach_alpha` on the answers.

    Notes
    -----
    The same α as :func:`cronbach_alpha`: item sums of squares
    :math:`SS_i = \sum x_i^2 - (\sum x_i)^2 / n`, total sum of squares
    :math:`m^2 \sum (g - \bar g)^2` (the total is *m* times the goal score). For scores on a
    grid (Likert points, halves) the sums are exact in floating point. α is undefined when the
    total sum of squares is at most :data:`DEGENERATE_RTOL` × *m* :math:`\sum_i \sum x_i^2`.

    Examples
    --------
    >>> X = np.array([[3, 4, 3], [4, 5, 4], [2, 2, 3], [5, 4, 5]], float)
    >>> round(cronbach_alpha_from_sums(4, X.sum(0), (X**2).sum(0), X.mean(1)), 4)
    0.875
    """
    item_sum = np.asarray(item_sum, dtype=float)
    item_sq = np.asarray(item_sq, dtype=float)
    m = item_sum.size
    if m < 2 or n < 2:
        return float("nan")
    ss_items = item_sq - item_sum**2 / n
    if check and (ss_items < 1e-4 * item_sq).any() and not (
            (item_sum == np.rint(item_sum)).all() and (item_sq == np.rint(item_sq)).all()):
        return None
    if goal_sd is None:
        goal = np.asarray(goal, dtype=float)
        total = m * m * np.square(goal - goal.mean()).sum()
    else:
        total = m * m * (n - 1) * goal_sd * goal_sd
    if total <= DEGENERATE_RTOL * m * item_sq.sum():
        return float("nan")
    return float(m / (m - 1) * (1 - ss_items.sum() / total))


def improvement(pre_mean, post_mean, *, scale_max=5.0):
    r"""The thesis's "improvement": mean gain as a percentage of the scale's maximum.

    Parameters
    ----------
    pre_mean, post_mean : float or array_like
        Mean scores ``[points]``.
    scale_max : float, optional
        Highest possible score ``[points]``; default 5 (the 5-point scale of the thesis).

    Returns
    -------
    float or numpy.ndarray
        :math:`100\,(\bar y_{post} - \bar y_{pre}) / y_{max}` ``[%]``.

    Raises
    ------
    InputError
        If ``scale_max`` is not positive.

    Notes
    -----
    Patil (2012), Sec. 3.3, reports the improvement per goal averaged over the four terms of
    Table 3.1 (7.0, 12.8, 25.4 and 17 %); from that table's rounded means the average is 7.05,
    12.85, 25.3 and 16.95 %.

    Examples
    --------
    >>> float(improvement([3.23, 2.99, 3.18, 3.52], [3.60, 3.57, 3.39, 3.77]).mean())
    7.05
    """
    if not scale_max > 0:
        raise InputError(f"scale_max must be > 0; got {scale_max!r}")
    gain = np.asarray(post_mean, dtype=float) - np.asarray(pre_mean, dtype=float)
    out = 100.0 * gain / scale_max
    return out[()] if out.ndim == 0 else out
