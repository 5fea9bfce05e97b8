"""Load pre/post survey CSVs and the item → learning-goal map, and validate them.

Two survey layouts are read (see ``docs/assessment.md``):

* **wide**: ``student_id, term, phase, Q1, …, Qk``, one row per student per phase;
* **long**: ``student_id, term, phase, item, score``, one row per answer.

Scores must be numbers within the scale (1–5 by default). An empty cell is a missing answer: the
student is then left out of that goal's analysis (listwise deletion), and counted. A repeated
student × term × phase, a non-numeric or out-of-range score, an item absent from the map or a
missing column is an :class:`~assessment.errors.InputError` naming file, row and column.
"""

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from .csvfile import read_csv
from .errors import InputError, where

__all__ = ["ItemMap", "Survey", "load_items", "load_survey", "survey_from_arrays",
           "KEY_COLUMNS", "PHASE_ORDER"]

log = logging.getLogger(__name__)

KEY_COLUMNS = ("student_id", "term", "phase")
"""Columns every survey file has, in either layout."""

PHASE_ORDER = ("pre", "start", "mid", "middle", "post", "end")
"""Known phase names, in time order; other names keep their order of first appearance."""


@dataclass
class ItemMap:
    """Which survey item measures which learning goal.

    Attributes
    ----------
    goals : dict of str to list of str
        Goal name → its items, goals in their order of first appearance in the map.
    path : str
        File the map was read from (used in messages).
    """

    goals: dict
    path: str = "<items>"

    @property
    def items(self):
        """list of str: every mapped item, goal by goal."""
        return [item for items in self.goals.values() for item in items]


@dataclass
class Survey:
    """Validated survey answers, one row per student × term × phase.

    Attributes
    ----------
    student, term, phase : numpy.ndarray of str
        Keys of each row.
    items : list of str
        Item names, the columns of ``scores``.
    scores : numpy.ndarray of float, shape (rows, items)
        Answers; ``nan`` where the answer is missing.
    item_map : ItemMap
        Item → goal map (every item of the survey is in it).
    phases : list of str
        Phases in time order.
    terms : list of str
        Terms in order of first appearance.
    path : str
        Survey file name.
    scale : tuple of float
        Lowest and highest possible score ``[points]``.
    notes : list of str
        What loading noticed (BOM, delimiter, layout), for the report.
    """

    student: np.ndarray
    term: np.ndarray
    phase: np.ndarray
    items: list
    scores: np.ndarray
    item_map: ItemMap
    phases: list
    terms: list
    path: str = "<survey>"
    scale: tuple = (1.0, 5.0)
    notes: list = field(default_factory=list)
    codes: dict = field(default_factory=dict, repr=False)
    """Integer codes of ``student``, ``term`` (index in ``terms``) and ``phase`` (index in
    ``phases``) per row, made once so that pairing needs no string comparisons."""


def load_items(path):
    """Read the item → goal map (columns ``item, goal``).

    Parameters
    ----------
    path : str or os.PathLike
        CSV file with one row per item.

    Returns
    -------
    ItemMap
        Goals in order of first appearance, each with its items.

    Raises
    ------
    InputError
        Missing column, empty item or goal, or an item listed twice.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> p = os.path.join(d, "items.csv")
    >>> _ = open(p, "w").write("item,goal\\nQ1,Growth\\nQ2,Growth\\nQ3,Teams\\n")
    >>> load_items(p).goals
    {'Growth': ['Q1', 'Q2'], 'Teams': ['Q3']}
    """
    table = read_csv(path)
    i_item, i_goal = table.column("item"), table.column("goal")
    goals, seen = {}, {}
    for cells, line in zip(table.rows, table.lines):
        item, goal = cells[i_item], cells[i_goal]
        if not item:
            raise InputError(where(table.path, line, "item") + "empty item name")
        if not goal:
            raise InputError(where(table.path, line, "goal") + f"item {item!r} has no goal")
        if item in seen:
            raise InputError(
                where(table.path, line, "item")
                + f"item {item!r} is already mapped on row {seen[item]}"
            )
        seen[item] = line
        goals.setdefault(goal, []).append(item)
    if not goals:
        raise InputError(where(table.path) + "the map lists no items")
    return ItemMap(goals, table.path)


def _parse_score(text, path, line, column, scale):
    """Return the score in a cell as a float (``nan`` if empty), or raise."""
    if text == "" or text.upper() in ("NA", "NAN"):
        return math.nan
    try:
        value = float(text.replace(",", ".")) if text.count(",") == 1 else float(text)
    except ValueError:
        raise InputError(where(path, line, column) + f"score {text!r} is not a number") from None
    if not math.isfinite(value) or not scale[0] <= value <= scale[1]:
        raise InputError(
            where(path, line, column)
            + f"score {text!r} is outside the scale [{scale[0]:g}, {scale[1]:g}]"
        )
    return value


def _order_phases(names, phases):
    """Return the phases in time order (explicit ``phases`` wins)."""
    if phases is not None:
        return list(phases)
    known = [p for p in PHASE_ORDER if p in {n.lower() for n in names}]
    lower = {n.lower(): n for n in names}
    if len(known) == len(names):
        return [lower[p] for p in known]
    log.info("phases not all of %s: kept in order of first appearance", PHASE_ORDER)
    return list(names)


def _check_keys(table):
    """Return the column indices of the key columns, raising if one is missing."""
    return [table.column(name) for name in KEY_COLUMNS]


def _read_wide(table, item_map, scale):
    """Rows and scores of a wide-layout table."""
    keys = _check_keys(table)
    items = [name for name in table.header if name not in KEY_COLUMNS]
    if not items:
        raise InputError(where(table.path, 1) + "no item columns after student_id, term, phase")
    mapped = set(item_map.items)
    for name in items:
        if name not in mapped:
            raise InputError(
                where(table.path, 1, name) + f"item {name!r} is not in the item map {item_map.path}"
            )
    columns = [table.header.index(name) for name in items]
    records, scores = [], []
    for cells, line in zip(table.rows, table.lines):
        records.append((tuple(cells[k] for k in keys), line))
        scores.append([_parse_score(cells[c], table.path, line, table.header[c], scale)
                       for c in columns])
    return records, items, np.array(scores, dtype=float).reshape(len(records), len(items))


def _read_long(table, item_map, scale):
    """Rows and scores of a long-layout table, pivoted to wide."""
    keys = _check_keys(table)
    i_item, i_score = table.column("item"), table.column("score")
    mapped = set(item_map.items)
    rows, answers, items = {}, {}, []
    for cells, line in zip(table.rows, table.lines):
        item = cells[i_item]
        if item not in mapped:
            raise InputError(
                where(table.path, line, "item")
                + f"item {item!r} is not in the item map {item_map.path}"
            )
        key = tuple(cells[k] for k in keys)
        if (key, item) in answers:
            raise InputError(
                where(table.path, line, "item") + f"{_describe(key)} answered {item!r} "
                f"already on row {answers[(key, item)][1]}"
            )
        if item not in items:
            items.append(item)
        rows.setdefault(key, line)
        answers[(key, item)] = (_parse_score(cells[i_score], table.path, line, "score", scale),
                                line)
    records = list(rows.items())
    scores = np.full((len(records), len(items)), np.nan)
    column = {item: j for j, item in enumerate(items)}
    index = {key: i for i, (key, _) in enumerate(records)}
    for (key, item), (value, _) in answers.items():
        scores[index[key], column[item]] = value
    return records, items, scores


def _describe(key):
    """Human-readable student × term × phase."""
    return f"student {key[0]!r}, term {key[1]!r}, phase {key[2]!r}"


def load_survey(path, items, *, scale=(1, 5), phases=None):
    """Read and validate a survey file in the wide or the long layout.

    Parameters
    ----------
    path : str or os.PathLike
        Survey CSV. The layout is long if the header has ``item`` and ``score`` columns.
    items : ItemMap or str or os.PathLike
        The item → goal map, or the path of its CSV (see :func:`load_items`).
    scale : tuple of float, optional
        Lowest and highest possible score ``[points]``; default (1, 5).
    phases : sequence of str, optional
        Phases in time order. By default ``pre``/``mid``/``post`` (and ``start``/``middle``/
        ``end``) are put in that order, other names in order of first appearance.

    Returns
    -------
    Survey
        The validated answers.

    Raises
    ------
    InputError
        Empty file, missing column, a score that is not a number or outside ``scale``, a
        repeated student × term × phase, an item absent from the map, a phase not in
        ``phases``, or fewer than two phases.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> _ = open(os.path.join(d, "i.csv"), "w").write("item,goal\\nQ1,G\\nQ2,G\\n")
    >>> _ = open(os.path.join(d, "s.csv"), "w").write(
    ...     "student_id,term,phase,Q1,Q2\\n"
    ...     "a,F08,pre,3,4\\na,F08,post,5,5\\nb,F08,pre,2,x\\n")
    >>> load_survey(os.path.join(d, "s.csv"), os.path.join(d, "i.csv"))
    Traceback (most recent call last):
    ...
    assessment.errors.InputError: ...s.csv, row 4, column Q2: score 'x' is not a number
    """
    item_map = items if isinstance(items, ItemMap) else load_items(items)
    table = read_csv(path)
    if not table.rows:
        raise InputError(where(table.path) + "the file has a header but no rows")
    reader = _read_long if {"item", "score"} <= set(table.header) else _read_wide
    records, item_names, scores = reader(table, item_map, scale)
    seen = {}
    for key, line in records:
        if key in seen:
            raise InputError(
                where(table.path, line, "student_id")
                + f"{_describe(key)} is repeated (first on row {seen[key]})"
            )
        if not all(key):
            empty = KEY_COLUMNS[[bool(k) for k in key].index(False)]
            raise InputError(where(table.path, line, empty) + "empty key cell")
        seen[key] = line
    keys = np.array([key for key, _ in records], dtype=str).reshape(len(records), 3)
    names = list(dict.fromkeys(keys[:, 2]))
    ordered = _order_phases(names, phases)
    for key, line in records:
        if key[2] not in ordered:
            raise InputError(
                where(table.path, line, "phase")
                + f"phase {key[2]!r} is not one of {', '.join(ordered)}"
            )
    survey = survey_from_arrays(keys[:, 0], keys[:, 1], keys[:, 2], item_names, scores,
                                item_map, phases=ordered, path=table.path, scale=scale)
    survey.notes = list(table.notes)
    return survey


def survey_from_arrays(student, term, phase, items, scores, item_map, *, phases=None,
                       path="<arrays>", scale=(1, 5)):
    """Build a :class:`Survey` from arrays already in memory (no file).

    Parameters
    ----------
    student, term, phase : array_like of str
        Keys of each row; student × term × phase must be unique.
    items : list of str
        Item names, the columns of ``scores``; all must be in ``item_map``.
    scores : array_like of float, shape (rows, items)
        Answers, ``nan`` where missing.
    item_map : ItemMap or dict
        Item → goal map, or a ``{goal: [items]}`` dict.
    phases : sequence of str, optional
        Phases in time order (default: as :func:`load_survey`).
    path : str, optional
        Name used in messages.
    scale : tuple of float, optional
        Lowest and highest possible score ``[points]`` (not checked here); default (1, 5).

    Returns
    -------
    Survey
        Keys and scores, not copied.

    Raises
    ------
    InputError
        Fewer than two phases, or an item absent from the map.

    Examples
    --------
    >>> s = survey_from_arrays(["a", "a"], ["T", "T"], ["post", "pre"], ["Q1"],
    ...                        [[5.0], [3.0]], {"G": ["Q1"]})
    >>> s.phases, s.terms
    (['pre', 'post'], ['T'])
    """
    if not isinstance(item_map, ItemMap):
        item_map = ItemMap(dict(item_map))
    student, term, phase = (np.asarray(a, dtype=str) for a in (student, term, phase))
    scores = np.asarray(scores, dtype=float)
    missing = [item for item in item_map.items if item not in items]
    if missing:
        log.warning("%s: mapped items absent from the survey: %s", path, ", ".join(missing))
    unmapped = set(items) - set(item_map.items)
    if unmapped:
        raise InputError(where(path, 1) + f"items not in the map: {', '.join(sorted(unmapped))}")
    ordered = _order_phases(list(dict.fromkeys(phase.tolist())), phases)
    if len(ordered) < 2:
        raise InputError(
            where(path, column="phase")
            + f"need at least two phases (e.g. pre and post); found {', '.join(ordered)}"
        )
    terms = list(dict.fromkeys(term.tolist()))
    codes = {"student": np.unique(student, return_inverse=True)[1].ravel(),
             "term": _codes(term, terms), "phase": _codes(phase, ordered)}
    return Survey(student, term, phase, list(items), scores, item_map, ordered, terms, path,
                  tuple(float(v) for v in scale), codes=codes)


def _codes(values, names):
    """Index of each value in ``names``."""
    uniq, inverse = np.unique(values, return_inverse=True)
    position = {name: j for j, name in enumerate(names)}
    return np.array([position[u] for u in uniq.tolist()], dtype=np.intp)[inverse.ravel()]
