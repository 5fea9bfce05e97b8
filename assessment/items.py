"""Per-item descriptives: mean and SD of every item in every term and phase.

One job: the per-item table of the report, from every answer of the phase (not only the
students paired for the goal analysis), one term × phase block of whole rows at a time, so that
a survey of millions of rows is read once.
"""

import numpy as np

from .paired import block_rows, block_totals

__all__ = ["item_table"]


def item_table(survey):
    """Mean (SD) and count of the answers to each item, per term and phase.

    Parameters
    ----------
    survey : Survey
        Validated answers (:func:`assessment.survey.load_survey`).

    Returns
    -------
    tuple of (list of str, list of list of str)
        Header ``Term, Goal, Item, <phase> M (SD), …, n <phase>, …`` and one row per term
        and item (items goal by goal, in map order); SD with ddof 1, ``–`` below two answers.

    Examples
    --------
    >>> from assessment.survey import survey_from_arrays
    >>> s = survey_from_arrays(list("aabb"), ["T"] * 4, ["pre", "post"] * 2, ["Q1"],
    ...                        [[3], [4], [2], [5]], {"G": ["Q1"]})
    >>> item_table(s)[1]
    [['T', 'G', 'Q1', '2.50 (0.71)', '4.50 (0.71)', '2', '2']]
    """
    k, n_terms = len(survey.phases), len(survey.terms)
    column = {item: j for j, item in enumerate(survey.items)}
    header = (["Term", "Goal", "Item"] + [f"{p} M (SD)" for p in survey.phases]
              + [f"n {p}" for p in survey.phases])
    n = np.zeros((n_terms, k, len(column)))
    mean = np.full((n_terms, k, len(column)), np.nan)
    sd = np.full((n_terms, k, len(column)), np.nan)
    # a term x phase block at a time: whole rows gathered (a column of the row-major score
    # matrix would stride through all of it once per item)
    block_of, sizes = block_rows(survey)
    for b in range(n_terms * k):
        rows, size = block_of[b], sizes[b]
        total, squares = block_totals(survey, rows, b)    # shared with the goal scores
        with np.errstate(invalid="ignore", divide="ignore"):
            if not np.isnan(total).any():   # every answer there: no masks, no pass here
                count = np.full(total.size, size)
                m = total / size
                # from the raw sum of squares: on a bounded scale the cancellation is far
                # below the table's two decimals
                var = (squares - count * m * m) / (count - 1)
            else:
                X = survey.scores[rows]
                ok = ~np.isnan(X)
                count = ok.sum(0)
                m = np.where(ok, X, 0.0).sum(0) / count
                dev = np.where(ok, X - m, 0.0)
                var = np.einsum("ij,ij->j", dev, dev) / (count - 1)
        t, j = divmod(b, k)
        n[t, j], mean[t, j] = count, m
        sd[t, j] = np.where(count > 1, np.sqrt(np.maximum(var, 0.0)), np.nan)
    rows = []
    for t, term in enumerate(survey.terms):
        for goal, items in survey.item_map.goals.items():
            for item in (i for i in items if i in column):
                j = column[item]
                cells = [f"{m:.2f} ({s:.2f})" if c > 1 else (f"{m:.2f} (–)" if c else "–")
                         for m, s, c in zip(mean[t, :, j], sd[t, :, j], n[t, :, j])]
                rows.append([term, goal, item] + cells + [str(int(c)) for c in n[t, :, j]])
    return header, rows
