r"""Normalised gains of a pre/post test: Hake's class gain, the mean of the students' gains,
and Marx & Cummings's normalised change.

All three measure the gain as a share of the gain that was possible. With scores on a scale from
``low`` to ``high`` (1–5 for the surveys here; Hake and Marx–Cummings write percentages, 0–100)
and pre/post scores :math:`x, y`:

.. math::
    g_{Hake} = \frac{\bar y - \bar x}{high - \bar x}, \qquad
    g_i = \frac{y_i - x_i}{high - x_i}, \qquad
    c_i = \begin{cases} (y_i - x_i)/(high - x_i) & y_i > x_i \\ 0 & y_i = x_i \\
                        (y_i - x_i)/(x_i - low) & y_i < x_i \end{cases}

Hake's (1998) *g* is the class's average gain over its average possible gain; the mean of the
per-student :math:`g_i` leaves out the students whose pre score is the maximum (their possible
gain is 0), and counts them; Marx & Cummings's (2007) *c* also scores a loss as a share of the
possible loss, and leaves out the students at the maximum (or minimum) on both tests. Scores are
measured from ``low`` (Marx & Cummings's percentages start at 0), so that ``x - low`` is the
possible loss.

References
----------
1. Hake, R. R. (1998). Interactive-engagement versus traditional methods: a six-thousand-student
   survey of mechanics test data for introductory physics courses. *Am. J. Phys.* 66, 64–74.
2. Marx, J. D., Cummings, K. (2007). Normalized change. *Am. J. Phys.* 75, 87–91.
"""

import numpy as np

from .errors import InputError

__all__ = ["normalised_gains", "gain_sums", "gains_from"]


def normalised_gains(pre, post, *, low=1.0, high=5.0):
    r"""Hake's *g*, the mean per-student *g* and Marx–Cummings *c* of paired scores.

    Parameters
    ----------
    pre, post : array_like, shape (n,)
        Scores of the same students ``[points]``, within ``[low, high]``.
    low, high : float, optional
        Lowest and highest possible score ``[points]``; default 1 and 5.

    Returns
    -------
    dict
        ``g_hake``; ``g_mean`` and ``n_g`` (students it averages), ``n_at_max`` (left out: pre
        at the maximum); ``c_marx`` and ``n_c`` (students it averages), ``n_c_dropped`` (left
        out: the same extreme score on both tests). A value is ``nan`` when no student is left
        to average (or, for ``g_hake``, the class's mean pre score is the maximum).

    Raises
    ------
    InputError
        If ``low >= high``, the arrays differ in length or hold scores outside the scale.

    Notes
    -----
    Formulas in the module notes. Marx & Cummings (2007), Table I, scores a student with
    pre = post = 100 % or 0 % as "drop"; any other unchanged student has *c* = 0.

    Examples
    --------
    Three students on 0–100: 30 → 60 (g = c = 3/7), 60 → 40 (g = −20/40, c = −20/60) and
    100 → 100 (left out of both). Class: (200/3 − 190/3) / (100 − 190/3) = 1/11.

    >>> r = normalised_gains([30, 60, 100], [60, 40, 100], low=0, high=100)
    >>> round(r["g_hake"], 6), round(r["g_mean"], 6), round(r["c_marx"], 6)
    (0.090909, -0.035714, 0.047619)
    >>> r["n_at_max"], r["n_c_dropped"]
    (1, 1)
    """
    if not low < high:
        raise InputError(f"low must be < high; got low={low!r}, high={high!r}")
    x, y = np.asarray(pre, dtype=float).ravel(), np.asarray(post, dtype=float).ravel()
    if x.shape != y.shape:
        raise InputError(f"pre and post must have the same length; got {x.size} and {y.size}")
    # fmin/fmax: four reductions instead of four comparisons of every score (NaN ignored)
    if x.size and (min(np.fmin.reduce(x), np.fmin.reduce(y)) < low
                   or max(np.fmax.reduce(x), np.fmax.reduce(y)) > high):
        raise InputError(f"scores must be within [{low:g}, {high:g}]")
    return gains_from(x.size, x.mean(), y.mean(), *gain_sums(x, y, low=low, high=high),
                      high=high)


def gain_sums(x, y, *, low, high, weights=None):
    """The students' sums behind :func:`normalised_gains`, each student counted once or
    ``weights`` times.

    Parameters
    ----------
    x, y : numpy.ndarray of float, shape (n,)
        Pre and post scores ``[points]`` (validated by the caller).
    low, high : float
        Lowest and highest possible score ``[points]``.
    weights : numpy.ndarray of float, shape (n,), optional
        How many students have each pair ``(x, y)`` (default: one each).

    Returns
    -------
    tuple
        Students at the maximum in pre, the sum of their ``g_i`` over the others, the sum of
        the ``c_i``, and the students with the same extreme score on both tests.
    """
    diff, room = y - x, high - x
    at_max = room == 0
    # sums over every student, the excluded ones adding 0, instead of boolean-indexed copies
    with np.errstate(divide="ignore", invalid="ignore"):
        g = diff / room                  # each student's g; also c where the score went up
        g_terms = np.where(at_max, 0.0, g)
        # up: room > 0 and down: x > low follow; an unchanged student (0) includes the dropped
        c_terms = np.where(diff > 0, g, np.where(diff < 0, diff / (x - low), 0.0))
    dropped = (diff == 0) & (at_max | (x == low))
    if weights is None:
        return (int(np.count_nonzero(at_max)), g_terms.sum(), c_terms.sum(),
                int(np.count_nonzero(dropped)))
    return (int(weights[at_max].sum()), weights @ g_terms, weights @ c_terms,
            int(weights[dropped].sum()))


def gains_from(n, mean_x, mean_y, n_at_max, g_sum, c_sum, n_dropped, *, high):
    """:func:`normalised_gains` from the class means and :func:`gain_sums`.

    Parameters
    ----------
    n : int
        Students.
    mean_x, mean_y : float
        Mean pre and post score ``[points]``.
    n_at_max, g_sum, c_sum, n_dropped
        As :func:`gain_sums` returns them.
    high : float
        Highest possible score ``[points]``.

    Returns
    -------
    dict
        As :func:`normalised_gains`.
    """
    g_hake = (mean_y - mean_x) / (high - mean_x) if mean_x < high else np.nan
    n_g, n_c = n - n_at_max, n - n_dropped
    return {"g_hake": float(g_hake),
            "g_mean": float(g_sum / n_g) if n_g else float("nan"),
            "n_g": n_g, "n_at_max": n_at_max,
            "c_marx": float(c_sum / n_c) if n_c else float("nan"),
            "n_c": n_c, "n_c_dropped": n_dropped}
