"""Figures of the coordinator's report, written as SVG (:mod:`assessment.svg`).

* :func:`plot_means`: mean score per phase with its 95 % confidence interval, one panel per goal,
  terms side by side, on the instrument's own scale (1–5, not from 0).
* :func:`plot_differences`: each student's change (last − first phase), with the mean change
  and its 95 % confidence interval, one panel per goal.
"""

import numpy as np

from .distributions import t_ppf
from .svg import COLORS, Figure

__all__ = ["plot_means", "plot_differences"]

SHOWN = 500
"""Students drawn per term and goal in :func:`plot_differences` (an evenly spaced sample
above)."""

_GOLDEN = (5 ** 0.5 - 1) / 2
"""The golden ratio's fraction: the points' offsets ``i * _GOLDEN mod 1`` spread evenly over
their slot whatever their number (Weyl's sequence), as random offsets do only on average."""


def _shown(n):
    """The students drawn of ``n``: all up to :data:`SHOWN`, else every ``n / SHOWN``-th in
    the group's order (students in id order): a sample spread over the whole group, the same
    on every run, without a random generator (importing ``numpy.random`` costs a report of
    2,000,000 rows about 2 % of its time)."""
    return None if n <= SHOWN else np.arange(SHOWN) * n // SHOWN


def _jitter(size, half):
    """``size`` horizontal offsets in ``[-half, half)``, spread evenly (:data:`_GOLDEN`)."""
    return (np.arange(size) * _GOLDEN % 1.0 - 0.5) * (2 * half)


def _ci_half(n, sd, confidence=0.95):
    """Half width of the t confidence interval of a mean of ``n`` values of SD ``sd`` (0 if
    n < 2)."""
    if n < 2:
        return 0.0
    return float(t_ppf(n - 1, 0.5 + confidence / 2) * sd / np.sqrt(n))


def _summary(analysis, g):
    """Each phase's mean and SD and the change's (last − first phase) of one group's scores
    ``[points]``: the report's own, from the group's row (computed once, from the pairs'
    counts for Likert answers), not again over every student; from the scores for a group
    without statistics (a single student, whose SDs no interval uses)."""
    row = analysis.row(g.term, g.goal, pooled=g.pooled)
    if "means" in row:
        return row["means"], row["sds"], row["mean_diff"], row["sd_diff"]
    Y = g.values
    return Y.mean(0).tolist(), [0.0] * Y.shape[1], float((Y[:, -1] - Y[:, 0]).mean()), 0.0


def _panels(analysis, title):
    """A figure with one panel per goal, and ``(goal, groups)`` for each panel."""
    fig = Figure(len(analysis.goals), title)
    panels = [(goal, [g for g in analysis.scores if g.goal == goal and g.n])
              for goal in analysis.goals]
    return fig, panels


def _terms(groups):
    """x limits and tick labels of a panel with one slot per term."""
    return (-0.6, max(len(groups), 1) - 0.4), [g.term for g in groups]


def plot_means(analysis, path):
    """Save the pre/post (or all-phase) means with 95 % CIs per goal and term.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    path : str or os.PathLike
        SVG file to write.

    Returns
    -------
    None
    """
    fig, panels = _panels(analysis, "Mean goal score per phase (error bars: 95 % CI)")
    k = len(analysis.phases)
    width = 0.8 / max(k, 1)
    low, high = analysis.scale_min, analysis.scale_max
    pad = 0.05 * (high - low)
    colors = [COLORS[j % len(COLORS)] for j in range(k)]
    for i, (goal, groups) in enumerate(panels):
        xlim, labels = _terms(groups)
        # the instrument's own scale: a bar or an axis from 0 would be off it
        ax = fig.panel(i, xlim, (low - pad, high + pad))
        ax.axes(xticks=range(len(groups)), xlabels=labels,
                yticks=np.arange(np.ceil(low), np.floor(high) + 1).tolist(),
                ylabel=f"mean score ({low:g}–{high:g})", title=goal)
        x = np.arange(len(groups))
        summaries = [_summary(analysis, g) for g in groups]
        for j in range(k):
            means = [means[j] for means, *_ in summaries]
            half = [_ci_half(g.n, sds[j])
                    for g, (_, sds, *_) in zip(groups, summaries)]
            ax.errorbars(x + (j - (k - 1) / 2) * width, means, half, color=colors[j])
        if i == 0:
            ax.legend(analysis.phases, colors)
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(fig.to_svg())


def plot_differences(analysis, path):
    """Save each student's change with the mean change and its 95 % CI, per goal and term.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    path : str or os.PathLike
        SVG file to write.

    Returns
    -------
    None
    """
    fig, panels = _panels(analysis, "Paired differences (red: mean and 95 % CI)")
    first, last = analysis.phases[0], analysis.phases[-1]
    span = analysis.scale_max - analysis.scale_min
    for i, (goal, groups) in enumerate(panels):
        xlim, labels = _terms(groups)
        ax = fig.panel(i, xlim, (-span * 1.05, span * 1.05))   # every possible change
        ax.axes(xticks=range(len(groups)), xlabels=labels,
                yticks=np.arange(-np.floor(span), np.floor(span) + 1).tolist(),
                ylabel=f"{last} − {first}", title=goal)
        ax.hline(0)
        means, halves = [], []
        for t, g in enumerate(groups):
            n = g.n
            # a sample shows the spread as well as every point would, in a small file (only
            # its scores are made)
            pick = _shown(n)
            Y = g.values if pick is None else g.rows(pick)
            shown = Y[:, -1] - Y[:, 0]
            ax.points(t + _jitter(shown.size, 0.25), shown, color="#7f7f7f", radius=1.6,
                      opacity=0.4)
            *_, mean, sd = _summary(analysis, g)
            means.append(mean)
            halves.append(_ci_half(n, sd))
        ax.errorbars(np.arange(len(groups)), means, halves, color="#d62728")
    with open(path, "w", encoding="utf-8") as handle:
        handle.write(fig.to_svg())
