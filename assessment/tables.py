"""Tables laid out like Patil (2012), Tables 3.1 ("Mean (SD)") and 3.2 ("F (p)"), and the
full statistics table; each as Markdown and as CSV.

A table here is a header (list of str) and rows (lists of str); :func:`to_markdown` and
:func:`write_csv` render it. p values are written with three decimals, and ``<0.001`` where
three decimals would show 0.000.
"""

import csv
import math

from .paired import POOLED

__all__ = ["means_table", "f_table", "statistics_table", "check_table_rows", "to_markdown",
           "write_csv", "fmt_p", "fmt"]

_STAT_COLUMNS = ("term", "pooled", "goal", "n", "n_incomplete", "n_missing", "pre_mean", "pre_sd",
                 "post_mean", "post_sd", "mean_diff", "ci_low", "ci_high", "F", "df1", "df2",
                 "p", "eps_gg", "p_gg", "mauchly_W", "mauchly_p", "t", "t_p", "d_z", "d_av",
                 "g_av", "wilcoxon_W", "wilcoxon_p", "wilcoxon_method", "n_zero", "p_holm",
                 "alpha_pre", "alpha_post", "improvement_pct")


def fmt(value, digits=2):
    """Format a number with ``digits`` decimals; ``None``/``nan`` as ``"–"``.

    Parameters
    ----------
    value : float or None
        The number.
    digits : int, optional
        Decimals; default 2.

    Returns
    -------
    str
        The text.

    Examples
    --------
    >>> fmt(3.2345), fmt(None), fmt(float("inf"))
    ('3.23', '–', '∞')
    """
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if isinstance(value, float) and math.isinf(value):
        return "∞" if value > 0 else "−∞"
    return f"{value:.{digits}f}"


def fmt_p(p):
    """Format a p value with three decimals, ``<0.001`` below 0.0005.

    Parameters
    ----------
    p : float or None
        The p value.

    Returns
    -------
    str
        The text.

    Examples
    --------
    >>> fmt_p(0.01359), fmt_p(0.0004), fmt_p(None)
    ('0.014', '<0.001', '–')
    """
    if p is None or math.isnan(p):
        return "–"
    return "<0.001" if p < 0.0005 else f"{p:.3f}"


def _terms(analysis):
    """``(label, pooled)`` of the terms in table order, pooled last if present."""
    pooled = [(POOLED, True)] if any(r["pooled"] for r in analysis.rows) else []
    return [(term, False) for term in analysis.terms] + pooled


def means_table(analysis):
    """Table 3.1 layout: one row per term and phase, cells ``"mean (SD)"`` per goal.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.

    Returns
    -------
    tuple of (list of str, list of list of str)
        Header and rows.
    """
    header = ["Term", "Phase"] + list(analysis.goals)
    rows = []
    for term, pooled in _terms(analysis):
        for j, phase in enumerate(analysis.phases):
            cells = []
            for goal in analysis.goals:
                r = analysis.row(term, goal, pooled=pooled)
                cells.append(f"{fmt(r['means'][j])} ({fmt(r['sds'][j])})" if "means" in r else "–")
            rows.append([term, f"{phase} mean (SD)"] + cells)
    return header, rows


def f_table(analysis):
    """Table 3.2 layout: one row per term, cells ``"F (p)"`` per goal, and n.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.

    Returns
    -------
    tuple of (list of str, list of list of str)
        Header and rows; F is F(df1, df2) of the repeated-measures ANOVA; with more than two
        phases each cell also has the Greenhouse–Geisser p.
    """
    sphericity = len(analysis.phases) > 2       # then the Greenhouse-Geisser p beside p
    label = "F (p; p_GG)" if sphericity else "F (p)"
    header = ["Term"] + [f"{goal} {label}" for goal in analysis.goals] + ["n"]
    rows = []
    for term, pooled in _terms(analysis):
        cells, ns = [], []
        for goal in analysis.goals:
            r = analysis.row(term, goal, pooled=pooled)
            gg = f"; {fmt_p(r.get('p_gg'))}" if sphericity else ""
            cells.append(f"{fmt(r.get('F'))} ({fmt_p(r.get('p'))}{gg})")
            ns.append(str(r["n"]))
        rows.append([term] + cells + [ns[0] if len(set(ns)) == 1 else "/".join(ns)])
    return header, rows


def statistics_table(analysis):
    """Every statistic, one row per term × goal (machine-readable, full precision).

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.

    Returns
    -------
    tuple of (list of str, list of list of str)
        Header and rows; an undefined value is an empty cell.
    """
    def cell(value):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            return ""
        return repr(float(value)) if isinstance(value, float) else str(value)

    rows = [[cell(r.get(c)) for c in _STAT_COLUMNS] for r in analysis.rows]
    return list(_STAT_COLUMNS), rows


def check_table_rows(terms):
    """The consistency checker's result as a table.

    Parameters
    ----------
    terms : list of TermCheck
        From :func:`assessment.consistency.check_pairs`.

    Returns
    -------
    tuple of (list of str, list of list of str)
        Header and rows: one per pair, then its term's common df2 and n.
    """
    from .consistency import format_ranges

    header = ["term", "goal", "F", "p", "df1", "df2", "feasible df2", "term df2", "term n",
              "verdict"]
    rows = []
    for t in terms:
        common = format_ranges(t.df2, open_end=t.max_df2)
        n = format_ranges(t.n, open_end=t.max_df2 // t.df1 + 1)
        for pair in t.pairs:
            if pair.df2_reported is not None and not pair.possible and pair.df2.size:
                lo, hi = pair.p_at_df2
                verdict = (f"inconsistent at the reported df2 = {pair.df2_reported}: p = "
                           + (f"{lo:.4f}" if lo == hi else f"{lo:.4f}–{hi:.4f}"))
            elif not pair.possible:
                verdict = _impossible(pair)
                if pair.p_at_term:
                    lo, hi = pair.p_at_term
                    verdict += f"; at the term's df2 p = {lo:.4f}–{hi:.4f}"
            elif not t.df2.size:
                verdict = "no df2 common to the term"
            else:
                verdict = "consistent"
            if pair.decision_error:
                verdict += "; decision error: significance at .05 flips"
            rows.append([t.term, pair.goal, pair.F, pair.p, str(pair.df1),
                         "" if pair.df2_reported is None else str(pair.df2_reported),
                         format_ranges(pair.df2, open_end=t.max_df2), common, n, verdict])
    return header, rows


def to_markdown(header, rows):
    """Render a table as GitHub-flavoured Markdown.

    Parameters
    ----------
    header : list of str
        Column names.
    rows : list of list of str
        Cells.

    Returns
    -------
    str
        The table, ending with a newline.

    Examples
    --------
    >>> print(to_markdown(["a", "b"], [["1", "2"]]), end="")
    | a | b |
    |---|---|
    | 1 | 2 |
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c).replace("|", "\\|") for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_csv(path, header, rows):
    """Write a table as a UTF-8 CSV file.

    Parameters
    ----------
    path : str or os.PathLike
        Output file (replaced if it exists).
    header : list of str
        Column names.
    rows : list of list of str
        Cells.

    Returns
    -------
    None
    """
    with open(path, "w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(header)
        writer.writerows(rows)


def _impossible(pair):
    """Why no df2 gives a pair: its p is below or above every p its F can have, or between."""
    from .consistency import parse_p

    lowest, highest = pair.p_range
    interval = parse_p(pair.p)
    if interval.high <= lowest:
        # rounded down (3 significant digits) so that the bound stays true
        bound = math.floor(lowest / 10 ** (math.floor(math.log10(lowest)) - 2))
        bound *= 10 ** (math.floor(math.log10(lowest)) - 2)
        return f"impossible: p > {bound:.3g} for every df2"
    if interval.low > highest:
        bound = math.ceil(highest / 10 ** (math.floor(math.log10(highest)) - 2))
        bound *= 10 ** (math.floor(math.log10(highest)) - 2)
        return f"impossible: p < {bound:.3g} for every df2"
    return "impossible: p falls between the p of two consecutive df2"
