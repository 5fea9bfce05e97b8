r"""Check published (F, p) pairs for consistency: which df2 can give each p at its precision.

A p value written with *r* decimals stands for the interval :math:`[p - h, p + h)`,
:math:`h = 0.5\cdot 10^{-r}`; ``"0.000"`` therefore means :math:`p < 0.0005`, and ``"<0.001"``
means :math:`p < 0.001`. For each pair the checker lists every denominator degree of freedom
:math:`df_2` (up to ``max_df2``) with :math:`P(F_{df_1, df_2} \ge F) ` in that interval, taking
the reported F as exact (``f_rounded=True`` also lets F vary within its own rounding). For a
one-factor repeated-measures design with *k* phases, :math:`df_2 = (k-1)(n-1)`, so each
:math:`df_2` names a number of students :math:`n = df_2/df_1 + 1`. Within a term the pairs
should share a :math:`df_2`; a pair that no :math:`df_2` reproduces is flagged.

An optional ``df2`` column checks a pair at its reported df2 as well. Like statcheck (Nuijten et
al. 2016) the checker flags a *decision error*: the reported p and the p that F gives (at the
reported df2, else at the term's common df2) lie on different sides of .05.

On Patil (2012), Table 3.2 (shipped as ``assessment/data/table_3_2.csv``) the checker finds
n = 13, 21, 22–23 and 25–26 for the four terms, and flags Spring 2011's "F = 8.54, p = 0.002":
every p that F = 8.54 can have with df1 = 1 exceeds 0.00347, its limit as df2 → ∞.

References
----------
1. Nuijten, M. B., Hartgerink, C. H. J., van Assen, M. A. L. M., Epskamp, S., Wicherts, J. M.
   (2016). The prevalence of statistical reporting errors in psychology (1985–2013).
   *Behav. Res. Methods* 48, 1205–1226.
"""

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy import special as _sp

from .csvfile import read_csv
from .errors import InputError, where

__all__ = ["PValue", "parse_p", "feasible_df2", "check_pairs", "check_table", "TermCheck",
           "PairCheck", "format_ranges"]

def _f_sf(F, df1, df2):
    """P(F(df1, df2) > F), as ``scipy.stats.f.sf`` computes it (the same ``fdtrc``), without
    importing scipy.stats (a third of a second)."""
    return _sp.fdtrc(df1, df2, np.maximum(F, 0.0))


_P_PATTERN = re.compile(r"^\s*(<|<=|≤)?\s*(\d*\.?\d*)\s*$")


@dataclass(frozen=True)
class PValue:
    """A reported p value as the interval of true values it stands for.

    Attributes
    ----------
    text : str
        As written.
    low, high : float
        The true p lies in ``[low, high)``.
    """

    text: str
    low: float
    high: float


def parse_p(text):
    """Read a p value as written in a table into the interval it stands for.

    Parameters
    ----------
    text : str
        ``"0.014"``, ``".014"``, ``"0.000"`` (means < 0.0005) or ``"<0.001"``.

    Returns
    -------
    PValue
        The interval.

    Raises
    ------
    ValueError
        If the text is not a p value in [0, 1].

    Examples
    --------
    >>> parse_p("0.014")
    PValue(text='0.014', low=0.0135, high=0.0145)
    >>> parse_p("0.000").high, parse_p("<0.001").high
    (0.0005, 0.001)
    """
    match = _P_PATTERN.match(str(text))
    number = match.group(2) if match else ""
    if not number or number == ".":
        raise ValueError(f"p must be a number such as 0.014 or <0.001; got {text!r}")
    value = float(number)
    if not 0 <= value <= 1:
        raise ValueError(f"p must be within [0, 1]; got {text!r}")
    if match.group(1):
        return PValue(str(text), 0.0, value)
    decimals = len(number.split(".")[1]) if "." in number else 0
    half = 0.5 * 10.0**-decimals
    # "1" or "1.000" covers p = 1 itself (F = 0): the interval is open above
    high = round(value + half, decimals + 2) if value + half < 1 else math.inf
    return PValue(str(text), round(max(value - half, 0.0), decimals + 2), high)


def _decimals(text):
    """Number of decimals written in a number."""
    text = str(text).strip()
    return len(text.split(".")[1]) if "." in text else 0


def feasible_df2(F, p, *, df1=1, max_df2=10_000, f_rounded=False):
    """Every df2 that reproduces a reported (F, p) pair at the precision written.

    Parameters
    ----------
    F : float or str
        Reported F ratio (a string keeps its number of decimals, for ``f_rounded``).
    p : str or PValue
        Reported p value, as written (see :func:`parse_p`).
    df1 : int, optional
        Numerator degrees of freedom; default 1 (two phases).
    max_df2 : int, optional
        Largest df2 tried; default 10 000 (a range reaching it is open-ended).
    f_rounded : bool, optional
        If true, F may be anywhere in its rounding interval too; default False (F exact).

    Returns
    -------
    numpy.ndarray of int
        The feasible df2 in increasing order (empty if the pair is impossible).

    Raises
    ------
    ValueError
        If ``df1`` or ``max_df2`` is not a positive integer, F is negative, or p is not a p.

    Examples
    --------
    >>> feasible_df2(8.35, "0.014").tolist()     # Patil (2012), Table 3.2, Fall 2008
    [12]
    >>> feasible_df2(8.54, "0.002").tolist()     # Spring 2011: impossible
    []
    >>> feasible_df2("3.27", "0.083", f_rounded=True).tolist()
    [23, 24, 25]
    """
    pv = p if isinstance(p, PValue) else parse_p(p)
    for name, value in (("df1", df1), ("max_df2", max_df2)):
        if int(value) != value or value < 1:
            raise ValueError(f"{name} must be a positive integer; got {value!r}")
    value = float(F)
    if not value >= 0:
        raise ValueError(f"F must be a number >= 0; got {F!r}")
    df2 = np.arange(1, int(max_df2) + 1)
    if f_rounded:
        half = 0.5 * 10.0 ** -_decimals(F)
        p_max = _f_sf(max(value - half, 0.0), df1, df2)
        p_min = _f_sf(value + half, df1, df2)
        ok = (p_max >= pv.low) & (p_min < pv.high)
    else:
        pvals = _f_sf(value, df1, df2)
        ok = (pvals >= pv.low) & (pvals < pv.high)
    return df2[ok]


def format_ranges(values, *, open_end=None):
    """Write sorted integers as ranges: ``[12, 21, 22, 23]`` → ``"12, 21–23"``.

    Parameters
    ----------
    values : sequence of int
        Increasing integers.
    open_end : int, optional
        A range that reaches this value is written open-ended (``"8–∞"``).

    Returns
    -------
    str
        The ranges, or ``"none"``.

    Examples
    --------
    >>> format_ranges([12, 21, 22, 23])
    '12, 21–23'
    >>> format_ranges([8, 9, 10], open_end=10)
    '≥ 8'
    """
    values = [int(v) for v in values]
    if not values:
        return "none"
    parts, start = [], values[0]
    for prev, cur in zip(values, values[1:] + [None]):
        if cur is not None and cur == prev + 1:
            continue
        if open_end is not None and prev >= open_end:
            parts.append(f"≥ {start}")
        else:
            parts.append(str(start) if start == prev else f"{start}–{prev}")
        start = cur
    return ", ".join(parts)


@dataclass
class PairCheck:
    """One reported pair and the df2 that reproduce it.

    Attributes
    ----------
    term, goal, F, p : str
        As reported.
    df1 : int
        Numerator degrees of freedom.
    df2 : numpy.ndarray of int
        Feasible df2 (empty: impossible).
    p_at_term : tuple of float or None
        Range of p this F gives over the term's common df2 (``None`` if there are none).
    p_limit : float
        p of this F as df2 → ∞ (the smallest p it can have when F > 1).
    p_range : tuple of float
        Smallest and largest p this F gives over df2 = 1 … ``max_df2`` and df2 → ∞.
    df2_reported : int or None
        The df2 reported with the pair (optional ``df2`` column).
    p_at_df2 : tuple of float or None
        Range of p at the reported df2 (one value unless F may vary within its rounding).
    decision_error : bool
        The reported p and the p of F (at the reported df2, else over the term's common df2)
        lie on different sides of .05.
    """

    term: str
    goal: str
    F: str
    p: str
    df1: int
    df2: np.ndarray
    p_at_term: tuple = None
    p_limit: float = math.nan
    p_range: tuple = (math.nan, math.nan)
    df2_reported: int = None
    p_at_df2: tuple = None
    decision_error: bool = False

    @property
    def possible(self):
        """bool: whether some df2 reproduces the pair (the reported df2, if there is one)."""
        if self.df2_reported is not None:
            return bool(np.isin(self.df2_reported, self.df2))
        return self.df2.size > 0


@dataclass
class TermCheck:
    """The pairs of one term and the df2 they share.

    Attributes
    ----------
    term : str
        Term label.
    pairs : list of PairCheck
        Its pairs, in input order.
    df2 : numpy.ndarray of int
        df2 common to all its *possible* pairs.
    df1 : int
        Numerator degrees of freedom (of the first pair).
    max_df2 : int
        Largest df2 tried.
    """

    term: str
    pairs: list
    df2: np.ndarray
    df1: int
    max_df2: int

    @property
    def n(self):
        """numpy.ndarray of int: student counts :math:`df_2/df_1 + 1` of the common df2."""
        whole = self.df2[self.df2 % self.df1 == 0]
        return whole // self.df1 + 1

    @property
    def flagged(self):
        """list of PairCheck: pairs no df2 can give."""
        return [pair for pair in self.pairs if not pair.possible]


def check_pairs(records, *, max_df2=10_000, f_rounded=False):
    """Check reported (F, p) pairs term by term.

    Parameters
    ----------
    records : iterable of dict
        Each with ``term``, ``goal``, ``F``, ``p`` (strings as reported) and optionally
        ``df1`` (default 1).
    max_df2 : int, optional
        Largest df2 tried; default 10 000.
    f_rounded : bool, optional
        Let F vary within its rounding too (see :func:`feasible_df2`); default False.

    Returns
    -------
    list of TermCheck
        One per term, in order of first appearance.

    Examples
    --------
    >>> rows = [{"term": "S11", "goal": "PG", "F": "8.54", "p": "0.002"},
    ...         {"term": "S11", "goal": "TB", "F": "15.79", "p": "0.001"},
    ...         {"term": "S11", "goal": "HF", "F": "3.27", "p": "0.083"}]
    >>> t = check_pairs(rows)[0]
    >>> t.n.tolist(), [p.goal for p in t.flagged]
    ([25, 26], ['PG'])
    """
    terms = {}
    for rec in records:
        df1 = int(rec.get("df1") or 1)
        df2 = feasible_df2(rec["F"], rec["p"], df1=df1, max_df2=max_df2, f_rounded=f_rounded)
        limit = float(_sp.chdtrc(df1, max(df1 * float(rec["F"]), 0.0)))
        every = _f_sf(float(rec["F"]), df1, np.arange(1, int(max_df2) + 1))
        span = (float(min(every.min(), limit)), float(max(every.max(), limit)))
        pair = PairCheck(str(rec["term"]), str(rec["goal"]), str(rec["F"]), str(rec["p"]),
                         df1, df2, None, limit, span)
        if rec.get("df2") is not None:
            pair.df2_reported = int(rec["df2"])
            pair.p_at_df2 = _p_range(rec["F"], df1, pair.df2_reported, f_rounded)
        terms.setdefault(pair.term, []).append(pair)
    out = []
    for term, pairs in terms.items():
        common = None
        for pair in pairs:
            if pair.possible:
                common = pair.df2 if common is None else np.intersect1d(common, pair.df2)
        common = np.array([], dtype=int) if common is None else common
        for pair in pairs:
            if common.size:
                pv = _f_sf(float(pair.F), pair.df1, common)
                pair.p_at_term = (float(pv.min()), float(pv.max()))
            pair.decision_error = _decision_error(pair)
        out.append(TermCheck(term, pairs, common, pairs[0].df1, max_df2))
    return out


def _p_range(F, df1, df2, f_rounded):
    """Smallest and largest p that F gives at one df2 (F within its rounding if asked)."""
    value = float(F)
    if not f_rounded:
        p = float(_f_sf(value, df1, df2))
        return p, p
    half = 0.5 * 10.0 ** -_decimals(F)
    return (float(_f_sf(value + half, df1, df2)),
            float(_f_sf(max(value - half, 0.0), df1, df2)))


SIGNIFICANCE = 0.05
"""Level at which a decision error is judged (statcheck's default)."""


def _decision_error(pair):
    """Whether reported and recomputed p fall on different sides of .05 (see the module)."""
    computed = pair.p_at_df2 if pair.p_at_df2 is not None else pair.p_at_term
    if computed is None or pair.possible:
        return False
    reported = parse_p(pair.p)
    said_significant = reported.high <= SIGNIFICANCE or (
        reported.low < SIGNIFICANCE and float(_P_PATTERN.match(pair.p).group(2)) < SIGNIFICANCE)
    if said_significant:
        return computed[0] >= SIGNIFICANCE
    return computed[1] < SIGNIFICANCE


def check_table(path, *, max_df2=10_000, f_rounded=False):
    """Read a ``TABLE.csv`` of reported pairs and check it.

    Parameters
    ----------
    path : str or os.PathLike
        CSV with columns ``term, goal, F, p`` and optionally ``df1``; p as reported.
    max_df2 : int, optional
        Largest df2 tried; default 10 000.
    f_rounded : bool, optional
        See :func:`feasible_df2`; default False.

    Returns
    -------
    list of TermCheck
        See :func:`check_pairs`.

    Raises
    ------
    InputError
        Missing column, an F that is not a non-negative number, a p that is not a p value,
        or a df1 that is not a positive integer, naming the row and column.

    Examples
    --------
    >>> from importlib.resources import files
    >>> terms = check_table(files("assessment") / "data" / "table_3_2.csv")
    >>> [(t.term, format_ranges(t.n)) for t in terms]
    [('Fall 2008', '13'), ('Fall 2009', '21'), ('Spring 2010', '22–23'), ('Spring 2011', '25–26')]
    >>> [(p.term, p.goal, p.F, p.p) for t in terms for p in t.flagged]
    [('Spring 2011', 'Personal Growth', '8.54', '0.002')]
    """
    table = read_csv(path)
    cols = {name: table.column(name) for name in ("term", "goal", "F", "p")}
    optional = {name: table.header.index(name) for name in ("df1", "df2")
                if name in table.header}
    records = []
    for cells, line in zip(table.rows, table.lines):
        rec = {name: cells[i] for name, i in cols.items()}
        try:
            if not math.isfinite(float(rec["F"])) or not float(rec["F"]) >= 0:
                raise ValueError
        except ValueError:
            raise InputError(where(table.path, line, "F")
                             + f"F {rec['F']!r} is not a finite number >= 0") from None
        try:
            parse_p(rec["p"])
        except ValueError as exc:
            raise InputError(where(table.path, line, "p") + str(exc)) from None
        for name, i in optional.items():
            text = cells[i]
            if not text:
                continue
            if not text.isdigit() or int(text) < 1:
                raise InputError(where(table.path, line, name)
                                 + f"{name} must be a positive integer; got {text!r}")
            rec[name] = int(text)
        records.append(rec)
    if not records:
        raise InputError(where(table.path) + "the file has a header but no rows")
    return check_pairs(records, max_df2=max_df2, f_rounded=f_rounded)
