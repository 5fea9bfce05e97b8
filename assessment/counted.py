"""Paired statistics of two-phase goal scores from the counts of each (pre, post) pair.

One job: when every goal score is an integer sum of answers over the goal's *m* items divided
by *m* (integer answers, none missing: a Likert file read by the fast reader), a term's *n*
students take few distinct (pre, post) pairs, at most :math:`(m \\cdot top + 1)^2` for answers
up to *top*. The statistics of the report that would each pass over the *n* students — means
and SDs, the two-phase ANOVA, the paired t, the effect sizes, Wilcoxon's signed rank sums, the
normalised gains — are then computed once from the pairs' counts, with the formulas of
:mod:`assessment.stats` and :mod:`assessment.gains` (their ``*_from`` functions and
:func:`~assessment.gains.gain_sums`), each sum over the students a sum over the pairs weighted
by their counts; the pooled term's counts are the sum of its terms'. The results agree with
the per-student computation to rounding (``tests/test_assessment_counted.py``: 1e-12 relative).
"""

from dataclasses import dataclass

import numpy as np

from . import stats
from .errors import InputError
from .gains import gain_sums, gains_from

__all__ = ["PairCounts", "pair_counts", "paired_statistics"]


@dataclass
class PairCounts:
    """How many students have each (first phase, last phase) pair of goal scores.

    Attributes
    ----------
    m : int
        Items of the goal: a score is ``level / m``.
    counts : numpy.ndarray of int, shape (levels, levels)
        ``counts[a, b]``: students with score ``a / m`` in the first phase and ``b / m`` in
        the last.
    """

    m: int
    counts: np.ndarray


def pair_counts(sums, m, levels):
    """The pairs' counts of two-phase goal scores from the students' answer sums.

    Parameters
    ----------
    sums : numpy.ndarray, shape (2, n)
        Each student's sum of the goal's answers in the first and the last phase, integers in
        ``range(levels)`` (of any numeric dtype).
    m : int
        Items of the goal (a score is the sum / m).
    levels : int
        Number of possible sums, ``m * top + 1`` for answers up to ``top``.

    Returns
    -------
    PairCounts

    Examples
    --------
    >>> pair_counts(np.array([[3, 3, 4], [4, 4, 2]]), 2, 5).counts[3]
    array([0, 0, 0, 0, 2])
    """
    pre, post = (np.asarray(s, dtype=np.intp) for s in (sums[0], sums[-1]))
    counts = np.bincount(pre * levels + post, minlength=levels * levels)
    return PairCounts(m, counts.reshape(levels, levels))


def _wilcoxon(x, y, w, n):
    """:func:`assessment.stats.wilcoxon` from the pairs ``(x, y)`` held by ``w`` students."""
    d = np.round(y - x, 9)
    nonzero = d != 0
    m = int(w[nonzero].sum())
    out = {"n_nonzero": m, "n_zero": n - m}
    if m == 0:
        return {"W": 0.0, "p": 1.0, **out, "method": "none"}
    if m <= stats.EXACT_WILCOXON_MAX:         # few students: the exact test, per student
        counts = w.astype(np.intp)
        return stats.wilcoxon(np.repeat(x, counts), np.repeat(y, counts))
    distinct, which = np.unique(np.abs(d[nonzero]), return_inverse=True)
    up = d[nonzero] > 0
    counts = [np.bincount(which.ravel(), weights=np.where(sign, w[nonzero], 0.0),
                          minlength=distinct.size).astype(np.int64) for sign in (up, ~up)]
    W, p = stats.wilcoxon_normal(*stats.signed_rank_sums(*counts))
    return {"W": W, "p": p, **out, "method": "normal"}


def paired_statistics(pairs, *, low, high, confidence=0.95):
    """The report's per-student statistics of two phases, from the pairs' counts.

    Parameters
    ----------
    pairs : PairCounts
        At least two students.
    low, high : float
        Lowest and highest possible score ``[points]`` (the normalised gains').
    confidence : float, optional
        Level of the t interval of the mean difference; default 0.95.

    Returns
    -------
    tuple of dict
        As :func:`~assessment.stats.describe`, :func:`~assessment.stats.rm_anova`,
        :func:`~assessment.stats.paired_t`, :func:`~assessment.stats.wilcoxon`,
        :func:`~assessment.stats.effect_sizes` and
        :func:`~assessment.gains.normalised_gains` return them for the students' scores.

    Raises
    ------
    InputError
        If a score is outside ``[low, high]``.
    """
    a, b = np.nonzero(pairs.counts)
    w = pairs.counts[a, b].astype(float)
    x, y = a / pairs.m, b / pairs.m
    n = int(pairs.counts.sum())
    if min(x.min(), y.min()) < low or max(x.max(), y.max()) > high:
        raise InputError(f"scores must be within [{low:g}, {high:g}]")
    mean_x, mean_y = (w @ x) / n, (w @ y) / n
    ss_x, ss_y = w @ np.square(x - mean_x), w @ np.square(y - mean_y)
    d = y - x
    mean = (w @ d) / n
    ss_d = w @ np.square(d - mean)
    ymax = max(float(np.abs(x).max()), float(np.abs(y).max()))
    desc = {"n": n, "mean": [float(mean_x), float(mean_y)],
            "sd": [float(np.sqrt(ss_x / (n - 1))), float(np.sqrt(ss_y / (n - 1)))]}
    return (desc, stats.rm_anova_two_from(n, mean, ss_d, ymax),
            stats.paired_t_from(n, mean, np.sqrt(ss_d / (n - 1)), ss_d, ymax,
                                confidence=confidence),
            _wilcoxon(x, y, w, n),
            stats.effect_sizes_from(n, mean, ss_d, mean_x, mean_y, ss_x, ss_y, ymax),
            gains_from(n, mean_x, mean_y, *gain_sums(x, y, low=low, high=high, weights=w),
                       high=high))
