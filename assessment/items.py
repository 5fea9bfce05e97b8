"""Per-item descriptives: mean and SD of every item in every term and phase.

One job: the per-item table of the report, from every answer of the phase (not only the
students paired for the goal analysis), by weighted ``np.bincount`` over term × phase, so that a
survey of millions of rows needs one pass per item.
"""

import numpy as np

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
    label = survey.codes["term"] * k + survey.codes["phase"]
    column = {item: j for j, item in enumerate(survey.items)}
    header = (["Term", "Goal", "Item"] + [f"{p} M (SD)" for p in survey.phases]
              + [f"n {p}" for p in survey.phases])
    stats = {}
    for item, j in column.items():
        x = survey.scores[:, j]
        ok = ~np.isnan(x)
        size = n_terms * k
        n = np.bincount(label[ok], minlength=size)
        s = np.bincount(label[ok], weights=x[ok], minlength=size)
        mean = np.divide(s, n, out=np.full(size, np.nan), where=n > 0)
        dev = x[ok] - mean[label[ok]]
        ss = np.bincount(label[ok], weights=dev * dev, minlength=size)
        sd = np.sqrt(np.divide(ss, n - 1, out=np.full(size, np.nan), where=n > 1))
        stats[item] = (n.reshape(n_terms, k), mean.reshape(n_terms, k), sd.reshape(n_terms, k))
    rows = []
    for t, term in enumerate(survey.terms):
        for goal, items in survey.item_map.goals.items():
            for item in (i for i in items if i in column):
                n, mean, sd = (a[t] for a in stats[item])
                cells = [f"{m:.2f} ({s:.2f})" if c > 1 else (f"{m:.2f} (–)" if c else "–")
                         for m, s, c in zip(mean, sd, n)]
                rows.append([term, goal, item] + cells + [str(int(c)) for c in n])
    return header, rows
