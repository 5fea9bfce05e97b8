"""APA-style sentences for a goal's result (APA Publication Manual, 7th ed., sec. 6.43-6.46).

One job: turn one row of :class:`~assessment.analysis.Analysis` into a sentence a coordinator can
paste into a self-study: means and SDs, the F test with its degrees of freedom, p without a
leading zero (``p < .001`` below .001), d_z with its 95 % confidence interval and Hake's g.
"""

import math

__all__ = ["apa_p", "apa_sentence"]


def _num(value, digits=2):
    """A number with ``digits`` decimals (a minus sign, not a hyphen)."""
    return f"{value:.{digits}f}".replace("-", "−")


def apa_p(p):
    """A p value as APA writes it: three decimals, no leading zero, ``< .001`` below.

    Parameters
    ----------
    p : float
        The p value.

    Returns
    -------
    str
        e.g. ``"= .014"`` or ``"< .001"``.

    Examples
    --------
    >>> apa_p(0.01359), apa_p(0.0004), apa_p(1.0)
    ('= .014', '< .001', '= 1.000')
    """
    if p < 0.001:
        return "< .001"
    text = f"{p:.3f}"
    return "= " + (text[1:] if text.startswith("0") else text)


def apa_sentence(row):
    """One sentence for a term × goal row of the analysis.

    Parameters
    ----------
    row : dict
        A row of ``assessment.analysis.Analysis.rows`` (with statistics).

    Returns
    -------
    str
        The sentence; for more than two phases the F test is over all of them, with the
        Greenhouse–Geisser p.

    Examples
    --------
    >>> row = {"term": "Fall 2008", "pooled": False, "goal": "Teams", "n": 13,
    ...        "phases": ["pre", "post"], "pre_mean": 3.23, "pre_sd": 0.5, "post_mean": 3.6,
    ...        "post_sd": 0.52, "F": 8.35, "df1": 1, "df2": 12, "p": 0.0136, "p_gg": 0.0136,
    ...        "d_z": 0.80, "d_z_ci": [0.17, 1.41], "g_hake": 0.211}
    >>> print(apa_sentence(row))
    Fall 2008, Teams (n = 13): pre M = 3.23 (SD = 0.50), post M = 3.60 (SD = 0.52); \
F(1, 12) = 8.35, p = .014, d_z = 0.80, 95 % CI [0.17, 1.41], Hake's g = 0.21.
    """
    first, last = row["phases"][0], row["phases"][-1]
    term = "All terms pooled" if row["pooled"] else row["term"]
    if not math.isfinite(row["F"]):
        test = f"F({row['df1']}, {row['df2']}) = ∞ (every student changed alike)"
    else:
        test = f"F({row['df1']}, {row['df2']}) = {_num(row['F'])}, p {apa_p(row['p'])}"
        if len(row["phases"]) > 2:
            test += f", Greenhouse–Geisser p {apa_p(row['p_gg'])}"
    lo, hi = row["d_z_ci"]
    effect = (f"d_z = {_num(row['d_z'])}, 95 % CI [{_num(lo)}, {_num(hi)}]"
              if math.isfinite(row["d_z"]) and math.isfinite(lo) else
              f"d_z = {'∞' if row['d_z'] > 0 else '−∞' if row['d_z'] < 0 else '0'}")
    hake = "" if math.isnan(row["g_hake"]) else f", Hake's g = {_num(row['g_hake'])}"
    return (f"{term}, {row['goal']} (n = {row['n']}): {first} M = {_num(row['pre_mean'])} "
            f"(SD = {_num(row['pre_sd'])}), {last} M = {_num(row['post_mean'])} "
            f"(SD = {_num(row['post_sd'])}); {test}, {effect}{hake}.")
