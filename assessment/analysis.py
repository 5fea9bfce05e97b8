"""Every statistic of the coordinator's report, per term and goal and pooled over terms.

One job: run the procedures of :mod:`assessment.stats` on each
:class:`~assessment.paired.GoalScores` and collect one flat row (a ``dict``) per term × goal, plus the notes a reader needs
(who was excluded, which statistics are undefined and why). Holm's correction runs over the goals
of each term; the pooled "improvement" is the average of the terms' improvements, the figure
Patil (2012), Sec. 3.3, reports.
"""

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from . import stats
from .counted import paired_statistics
from .gains import normalised_gains
from .intervals import d_av_interval, d_z_interval, feldt_interval
from .items import item_table
from .paired import POOLED, goal_scores

__all__ = ["Analysis", "analyze", "analyze_scores", "JSON_FIELDS", "to_json_dict"]

log = logging.getLogger(__name__)

JSON_FIELDS = ("goal", "n", "pre_mean", "pre_sd", "post_mean", "post_sd", "F", "df1", "df2",
               "p", "p_gg", "t", "d_z", "d_z_ci", "d_av", "d_av_ci", "g_av", "g_av_ci",
               "d_av_lakens", "g_hake", "g_mean", "n_at_max", "c_marx", "wilcoxon_W",
               "wilcoxon_p", "p_holm", "alpha_pre", "alpha_pre_ci", "alpha_post",
               "alpha_post_ci", "improvement_pct", "pairwise")
"""Keys of each goal in ``report.json``, in order."""


@dataclass
class Analysis:
    """Results of :func:`analyze`.

    Attributes
    ----------
    rows : list of dict
        One per term × goal (pooled last), with the keys of :data:`JSON_FIELDS` and more
        (``term``, ``phases``, ``means``, ``sds``, ``eps_gg``, ``p_gg``, ``mauchly_W``,
        ``mauchly_p``, ``t_p``, ``mean_diff``, ``ci_low``, ``ci_high``, ``n_zero``,
        ``wilcoxon_method``, ``n_incomplete``, ``n_missing``, ``alpha`` per phase).
    phases : list of str
        Phases in time order.
    terms : list of str
        Terms, in order (without the pooled one).
    goals : list of str
        Goals, in map order.
    notes : list of str
        Exclusions, undefined statistics and their reasons, in plain words.
    scale_max : float
        Top of the scale ``[points]``.
    scores : list of GoalScores
        The paired scores the rows were computed from (for plots).
    excluded : list of tuple of str
        ``(student_id, term, reason)`` of every student left out of a goal (one entry per
        student and reason) and of every row dropped as a repeat, in term order.
    scale_min : float
        Bottom of the scale ``[points]``.
    item_table : tuple or None
        Per-item descriptives (:func:`assessment.items.item_table`), when analysed from a
        survey.
    """

    rows: list
    phases: list
    terms: list
    goals: list
    notes: list = field(default_factory=list)
    scale_max: float = 5.0
    scores: list = field(default_factory=list)
    excluded: list = field(default_factory=list)
    scale_min: float = 1.0
    item_table: tuple = None

    def row(self, term, goal, *, pooled=False):
        """Return the row of ``term`` and ``goal``.

        Parameters
        ----------
        term, goal : str
            Keys.
        pooled : bool, optional
            The row of all terms pooled (then ``term`` is ignored); default False, so that a
            term named ``pooled`` is never mistaken for it.

        Returns
        -------
        dict
            The row.

        Raises
        ------
        KeyError
            If there is no such row.
        """
        for row in self.rows:
            if row["goal"] == goal and row["pooled"] == pooled and (
                    pooled or row["term"] == term):
                return row
        raise KeyError((term, goal))


def _alpha(g, j, sd):
    """Cronbach's α of phase ``j``, whose goal scores' SD is ``sd``: from the item sums, or
    from the answers if kept."""
    if g.item_sums is not None:
        alpha = stats.cronbach_alpha_from_sums(g.n, g.item_sums[0][j],
                                               g.item_sums[1][j], None,
                                               check=g.items is not None, goal_sd=sd)
        if alpha is not None:
            return alpha
    if g.items is None:
        raise ValueError(f"{g.term}, {g.goal}: neither item sums nor items for Cronbach's "
                         "alpha (goal_scores(..., item_sums=False))")
    return stats.cronbach_alpha(g.items[:, j])


def _one(g, scale_min, scale_max):
    """The statistics of one GoalScores as a row, and notes about it."""
    label = f"{g.term}, {g.goal}"
    row = {"term": g.term, "pooled": g.pooled, "goal": g.goal, "phases": g.phases,
           "n": int(g.n),
           "n_incomplete": g.n_incomplete, "n_missing": g.n_missing}
    notes = []
    if g.n_incomplete or g.n_missing:
        notes.append(f"{label}: excluded {g.n_incomplete} student(s) without every phase and "
                     f"{g.n_missing} with a missing answer (listwise deletion)")
    if row["n"] < 2:
        notes.append(f"{label}: only {row['n']} complete student(s); no statistics")
        return row, notes
    if g.pairs is not None:     # two phases of integer sums: once over the distinct pairs
        # (the scores themselves are never made)
        desc, anova, t, w, effects, gains = paired_statistics(g.pairs, low=scale_min,
                                                              high=scale_max)
    else:
        Y = g.values
        pre, post = Y[:, 0], Y[:, -1]
        desc, anova = stats.describe(Y), stats.rm_anova(Y)
        t, w = stats.paired_t(pre, post), stats.wilcoxon(pre, post)
        effects = stats.effect_sizes(pre, post)
        gains = normalised_gains(pre, post, low=scale_min, high=scale_max)
    alphas = {phase: _alpha(g, j, desc["sd"][j]) for j, phase in enumerate(g.phases)}
    n, m = row["n"], g.item_sums[0].shape[1] if g.item_sums is not None else g.items.shape[2]
    d_z_ci = d_z_interval(effects["d_z"], n)
    row.update({
        "means": desc["mean"], "sds": desc["sd"],
        "pre_mean": desc["mean"][0], "pre_sd": desc["sd"][0],
        "post_mean": desc["mean"][-1], "post_sd": desc["sd"][-1],
        **{key: anova[key] for key in ("F", "df1", "df2", "p", "eps_gg", "p_gg",
                                        "mauchly_W", "mauchly_p")},
        "t": t["t"], "t_p": t["p"], "mean_diff": t["mean_diff"], "sd_diff": t["sd_diff"],
        "ci_low": t["ci_low"], "ci_high": t["ci_high"],
        **effects, "d_z_ci": list(d_z_ci),
        "d_av_ci": list(d_av_interval(d_z_ci, t["sd_diff"], effects["sd_av"])),
        "g_av_ci": list(d_av_interval(d_z_ci, t["sd_diff"], effects["sd_av"],
                                      j=stats.hedges_j(n))),
        **gains,
        "alpha_pre_ci": list(feldt_interval(alphas[g.phases[0]], n, m)),
        "alpha_post_ci": list(feldt_interval(alphas[g.phases[-1]], n, m)),
        "pairwise": stats.pairwise_t(g.values, g.phases) if len(g.phases) > 2 else None,
        "wilcoxon_W": w["W"], "wilcoxon_p": w["p"], "wilcoxon_method": w["method"],
        "n_zero": w["n_zero"],
        "alpha": alphas, "alpha_pre": alphas[g.phases[0]], "alpha_post": alphas[g.phases[-1]],
        "improvement_pct": float(stats.improvement(desc["mean"][0], desc["mean"][-1],
                                                   scale_max=scale_max)),
    })
    if gains["n_at_max"]:
        notes.append(f"{label}: {gains['n_at_max']} student(s) at the maximum {scale_max:g} "
                     f"in {g.phases[0]} left out of the mean per-student gain g_mean "
                     "(no gain possible); Hake's class g counts them")
    if t["sd_diff"] == 0:
        notes.append(f"{label}: every student changed by the same amount "
                     f"({t['mean_diff']:+.3g}); F = t = {row['F']:g}, p = {row['p']:g} by "
                     "definition (SD of the differences is 0)")
    for phase, alpha in alphas.items():
        if math.isnan(alpha):
            notes.append(f"{label}: Cronbach's alpha undefined in phase {phase} (fewer than "
                         "two items, or no variance in the total score)")
    if len(g.phases) > 2 and math.isnan(row["mauchly_p"]):
        notes.append(f"{label}: Mauchly's test undefined with {row['n']} student(s) and "
                     f"{len(g.phases)} phases (needs n >= k); read the Greenhouse-Geisser "
                     f"p = {row['p_gg']:.3g}")
    elif len(g.phases) > 2 and row["mauchly_p"] < 0.05:
        notes.append(f"{label}: Mauchly's test rejects sphericity (p = {row['mauchly_p']:.3f});"
                     f" read the Greenhouse-Geisser p = {row['p_gg']:.3g}")
    return row, notes


def analyze_scores(scores, *, scale_max=5.0, scale_min=1.0):
    """Compute every statistic for a list of paired goal scores.

    Parameters
    ----------
    scores : list of GoalScores
        As returned by :func:`assessment.paired.goal_scores`.
    scale_max : float, optional
        Top of the scale ``[points]`` for the improvement figure and the normalised gains;
        default 5.
    scale_min : float, optional
        Bottom of the scale ``[points]`` (Marx–Cummings's possible loss); default 1.

    Returns
    -------
    Analysis
        Rows and notes.

    Examples
    --------
    >>> import numpy as np
    >>> from assessment.paired import GoalScores
    >>> Y = np.array([[3.0, 4.0], [4.0, 5.0], [2.0, 5.0], [3.0, 3.0]])
    >>> g = GoalScores("T", "G", ["pre", "post"], Y, Y[:, :, None], np.array(list("abcd")), 0, 0)
    >>> r = analyze_scores([g]).row("T", "G")
    >>> round(r["F"], 3), r["df2"], r["improvement_pct"]
    (3.947, 3, 25.0)
    """
    rows, notes = [], []
    for g in scores:
        row, more = _one(g, scale_min, scale_max)
        rows.append(row)
        notes.extend(more)
    families = list(dict.fromkeys((r["pooled"], r["term"]) for r in rows))
    for key in families:
        family = [r for r in rows if (r["pooled"], r["term"]) == key and "p" in r]
        if family:
            # p_gg = p with two phases; with more, Holm runs on the sphericity-corrected p
            for r, adjusted in zip(family, stats.holm([r["p_gg"] for r in family])):
                r["p_holm"] = float(adjusted)
    for r in rows:
        if r["pooled"] and "p" in r:
            gains = [x["improvement_pct"] for x in rows
                     if x["goal"] == r["goal"] and not x["pooled"] and "p" in x]
            r["improvement_pct"] = float(np.mean(gains))
    for note in notes:
        log.warning(note)
    phases = scores[0].phases if scores else []
    goals = list(dict.fromkeys(g.goal for g in scores))
    terms = [term for pooled, term in families if not pooled]
    return Analysis(rows, phases, terms, goals, notes, scale_max, list(scores),
                    _excluded(scores), scale_min)


def _excluded(scores):
    """Every ``(student_id, term, reason)`` of the terms' scores, each once, in term order."""
    seen = {}
    for g in scores:
        for student, reason in (g.excluded or []) if not g.pooled else []:
            seen.setdefault((g.term, student, reason), None)
    return [(student, term, reason) for term, student, reason in seen]


def analyze(survey, *, scale_max=None):
    """Compute every statistic of a validated survey.

    Parameters
    ----------
    survey : Survey
        See :func:`assessment.survey.load_survey`.
    scale_max : float, optional
        Top of the scale ``[points]``; default: the scale the survey was validated against
        (5 for the default 1–5).

    Returns
    -------
    Analysis
        Rows per term × goal and pooled, with notes (loading notes first).

    Examples
    --------
    >>> from assessment.survey import survey_from_arrays
    >>> s = survey_from_arrays(list("aabb"), ["T"] * 4, ["pre", "post"] * 2, ["Q1"],
    ...                        [[3], [4], [2], [4]], {"G": ["Q1"]})
    >>> a = analyze(s)
    >>> a.row("T", "G")["improvement_pct"]
    30.0
    """
    result = analyze_scores(goal_scores(survey),
                            scale_max=survey.scale[1] if scale_max is None else scale_max,
                            scale_min=survey.scale[0])
    result.notes[:0] = list(survey.notes)
    result.excluded += list(survey.dropped)
    result.item_table = item_table(survey)
    return result


def _clean(value):
    """A JSON-safe value: non-finite floats become ``None``, also inside lists and dicts."""
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def to_json_dict(analysis):
    """The ``report.json`` structure: terms with their goals, and the pooled term.

    Parameters
    ----------
    analysis : Analysis
        From :func:`analyze`.

    Returns
    -------
    dict
        ``{"terms": [{"term", "goals": [...]}], "pooled": {"term", "goals"} or None}``; each
        goal has exactly the keys of :data:`JSON_FIELDS`. A statistic that is undefined
        (see the notes) or infinite is ``None``.

    Examples
    --------
    >>> from assessment.survey import survey_from_arrays
    >>> s = survey_from_arrays(list("aabb"), ["T"] * 4, ["pre", "post"] * 2, ["Q1"],
    ...                        [[3], [4], [2], [3]], {"G": ["Q1"]})
    >>> d = to_json_dict(analyze(s))
    >>> d["terms"][0]["goals"][0]["F"], d["pooled"]   # same gain for all: F infinite
    (None, None)
    """
    def term_dict(term, pooled=False):
        goals = [{key: _clean(r.get(key)) for key in JSON_FIELDS}
                 for r in analysis.rows if r["pooled"] == pooled and (pooled or r["term"] == term)]
        return {"term": term, "goals": goals}

    pooled = any(r["pooled"] for r in analysis.rows)
    return {"terms": [term_dict(t) for t in analysis.terms],
            "pooled": term_dict(POOLED, True) if pooled else None}
