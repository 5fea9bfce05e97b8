"""Load pre/post survey CSVs and the item → learning-goal map, and validate them.

Layouts read (see ``docs/assessment.md``):

* **wide**: ``student_id, term, phase, Q1, …, Qk``, one row per student per phase;
* **long**: ``student_id, term, phase, item, score``, one row per answer;
* **exports** of Google Forms, Qualtrics and Canvas: key columns found by their usual names
  (:mod:`assessment.columns`), other columns left out with a note, text answers read on the
  usual scales (:mod:`assessment.answers`), the term and phase given for the whole file when
  the export has no such column.

An empty cell (or ``N/A``, ``-``) is a missing answer: the student is then left out of that
goal's analysis (listwise deletion), and named. A repeated student × term × phase, an answer
that is not a score, phases whose order is not known from their names, or a missing column is
an :class:`~assessment.errors.InputError` naming file, row and column.
"""

import os
from dataclasses import dataclass, field

import numpy as np

from .answers import SCALES, convert_columns, integer_answers, load_labels
from .columns import factorize, factorize_rows, find_layout
from .csvfile import read_csv
from .errors import InputError, where
from .phases import order_phases
from .table import decode, read_table

__all__ = ["ItemMap", "Survey", "load_items", "load_survey", "survey_from_arrays",
           "KEY_COLUMNS", "DUPLICATES"]

KEY_COLUMNS = ("student_id", "term", "phase")
"""The key of a row, student × term × phase."""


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
        Keys of each row (properties: made from ``codes`` when first asked for, if the
        survey was read from a file).
    items : list of str
        Item names, the columns of ``scores``.
    scores : numpy.ndarray of float, shape (rows, items)
        Answers; ``nan`` where the answer is missing (a property: made from ``answers`` when
        first asked for, if the survey holds those).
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

    _student: np.ndarray
    _term: np.ndarray
    _phase: np.ndarray
    items: list
    _scores: np.ndarray
    item_map: ItemMap
    phases: list
    terms: list
    path: str = "<survey>"
    scale: tuple = (1.0, 5.0)
    notes: list = field(default_factory=list)
    codes: dict = field(default_factory=dict, repr=False)
    """Integer codes of ``student``, ``term`` (index in ``terms``) and ``phase`` (index in
    ``phases``) per row, made once so that pairing needs no string comparisons."""
    dropped: list = field(default_factory=list)
    """Rows dropped as repeats (``--duplicates first|last``): ``(student, term, reason)``."""
    files: list = field(default_factory=list)
    """Survey files read, in order."""
    row_file: np.ndarray = None
    """Index in ``files`` of each row (``None`` for arrays)."""
    row_line: np.ndarray = None
    """File line of each row (``None`` for arrays)."""
    block_rows: tuple = field(default=None, repr=False)
    """The rows of each term × phase block, kept by :func:`assessment.paired.block_rows`
    once computed."""
    block_sums: dict = field(default_factory=dict, repr=False)
    """Per-item sums and sums of squares of each term × phase block, kept by
    :func:`assessment.paired.block_totals` once computed."""
    answers: np.ndarray = field(default=None, repr=False)
    """The answers as ``uint8`` integers, shape (rows, items), when each is an integer and
    none is missing (a Likert file read by the fast reader), else ``None``: goal scores and
    item sums are then integer sums, exact, without a float matrix eight times the size."""
    student_names: np.ndarray = field(default=None, repr=False)
    """The student id each value of ``codes["student"]`` stands for (``student_names[c]``);
    in sorted order where the survey made the codes."""

    @property
    def scores(self):
        """The answers as floats, ``nan`` where missing: an array of ``(rows, items)``, made
        from the integer answers on first use and kept."""
        if self._scores is None:
            self._scores = self.answers.astype(float)
        return self._scores

    @property
    def student(self):
        """The ``student_id`` of each row (an array of str)."""
        if self._student is None:
            self._student = self.student_names[self.codes["student"]]
        return self._student

    @property
    def term(self):
        """The term of each row (an array of str)."""
        if self._term is None:
            self._term = np.array(self.terms, dtype=str)[self.codes["term"]]
        return self._term

    @property
    def phase(self):
        """The phase of each row (an array of str)."""
        if self._phase is None:
            self._phase = np.array(self.phases, dtype=str)[self.codes["phase"]]
        return self._phase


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


def _constant(value, n):
    """A byte column holding ``value`` in each of ``n`` rows."""
    return np.full(n, str(value).encode("utf-8"))


def _key_column(table, j, name, given):
    """The bytes of a key column (or of the value given for the whole file); empty refused."""
    if j is None:
        return _constant(given, table.n_rows)
    col = table.columns[j]
    # an empty cell is all zero bytes: only a column with a cell whose first byte is zero is
    # compared whole (a comparison of strings, a few times slower than of one byte a cell)
    if col.flags.c_contiguous and col.size and not (
            col.view(np.uint8)[::col.dtype.itemsize] == 0).any():
        return col
    empty = col == b""
    if empty.any():
        row = int(np.argmax(empty))
        raise InputError(where(table.path, int(table.lines[row]), table.header[j])
                         + f"empty {name} cell")
    return col


def _read_file(path, item_map, *, scale, labels, term, phase, options):
    """Keys (bytes), item names, scores (``uint8`` if :func:`integer_answers` read them, else
    float), lines and notes of one survey file."""
    table = read_table(path)
    if not table.n_rows:
        raise InputError(where(table.path) + "the file has a header but no rows")
    layout = find_layout(table, item_map, term_given=term is not None,
                         phase_given=phase is not None, **options)
    keys = [_key_column(table, layout.key[name], name, given)
            for name, given in (("student_id", None), ("term", term), ("phase", phase))]
    if layout.long:
        keys, items, scores, lines = _pivot_long(table, keys, item_map, scale, labels)
    else:
        items = [item for item in item_map.items if item in layout.items]
        columns = [layout.items[i] for i in items]
        scores, used = integer_answers(table, columns, scale=scale), None
        if scores is None:
            scores, used = convert_columns(table, columns, scale=scale, labels=labels)
        lines = table.lines
        if used:
            layout.notes.append(f"{table.path}: text answers read on the {used} scale "
                                f"({', '.join(f'{k} = {v}' for k, v in SCALES[used].items())})")
    return keys, items, scores, lines, table.notes + layout.notes


def _pivot_long(table, keys, item_map, scale, labels):
    """Long layout (one answer per row) to one row per student x term x phase."""
    i_item, i_score = table.header.index("item"), table.header.index("score")
    names = table.text(i_item)
    mapped = set(item_map.items)
    unknown = ~np.isin(names, list(mapped))
    if unknown.any():
        row = int(np.argmax(unknown))
        raise InputError(where(table.path, int(table.lines[row]), "item")
                         + f"item {names[row]!r} is not in the item map {item_map.path}")
    values, _ = convert_columns(table, [i_score], scale=scale, labels=labels)
    key_codes = [factorize(k)[0] for k in keys]
    combined = (key_codes[0] * (key_codes[1].max() + 1) + key_codes[1]) * (
        key_codes[2].max() + 1) + key_codes[2]
    groups, first, group = np.unique(combined, return_index=True, return_inverse=True)
    group = group.ravel()
    items = [item for item in item_map.items if item in set(names.tolist())]
    column = {item: j for j, item in enumerate(items)}
    item_code = np.array([column[n] for n in names.tolist()], dtype=np.intp)
    cell = group * len(items) + item_code
    order = np.argsort(cell, kind="stable")
    repeated = np.flatnonzero(cell[order][1:] == cell[order][:-1])
    if repeated.size:
        a, b = sorted((int(order[repeated[0]]), int(order[repeated[0] + 1])))
        raise InputError(where(table.path, int(table.lines[b]), "item")
                         + f"{_describe([k[b].decode() for k in keys])} answered "
                         f"{names[b]!r} already on row {int(table.lines[a])}")
    scores = np.full((groups.size, len(items)), np.nan)
    scores[group, item_code] = values[:, 0]
    return [k[first] for k in keys], items, scores, table.lines[first]


def _describe(key):
    """Human-readable student x term x phase."""
    return f"student {str(key[0])!r}, term {str(key[1])!r}, phase {str(key[2])!r}"


DUPLICATES = ("error", "first", "last")
"""What ``load_survey(duplicates=...)`` does with a repeated student x term x phase."""


def _resolve_duplicates(codes, files, lines, text, paths, duplicates):
    """Rows to keep and the dropped rows' descriptions; raise for ``"error"``."""

    def key_of(r):                                 # student, term and phase of row r
        return [str(t[c[r]]) for t, c in zip(text, codes)]

    # in place: each temporary is as long as the file
    key = np.multiply(codes[0], codes[1].max() + 1, dtype=np.int64)
    key += codes[1]
    key *= codes[2].max() + 1
    key += codes[2]
    top = int(key.max())
    if top < 16 * key.size + 1024:                 # marked, not sorted: as many keys as rows
        seen = np.zeros(top + 1, dtype=bool)
        seen[key] = True
        if np.count_nonzero(seen) == key.size:
            return None, []
    order = np.argsort(key, kind="stable")         # file order within equal keys
    same = key[order][1:] == key[order][:-1]
    if not same.any():
        return None, []
    if duplicates == "error":
        i = int(np.flatnonzero(same)[0])
        a, b = int(order[i]), int(order[i + 1])
        first = f"row {int(lines[a])}" + ("" if files[a] == files[b]
                                          else f" of {paths[files[a]]}")
        raise InputError(where(paths[files[b]], int(lines[b]), "student_id")
                         + f"{_describe(key_of(b))} is repeated (first "
                         f"on {first}; --duplicates first|last keeps one)")
    start = np.concatenate([[True], ~same])       # first of each run of equal keys
    stop = np.concatenate([~same, [True]])        # last of each run
    kept = order[start if duplicates == "first" else stop]
    keep = np.zeros(key.size, dtype=bool)
    keep[kept] = True
    dropped = [(student, term,
                f"row {int(lines[r])} of {paths[files[r]]} dropped: same student, term and "
                f"phase {phase!r} as a kept row (--duplicates {duplicates})")
               for r in np.flatnonzero(~keep).tolist() for student, term, phase in [key_of(r)]]
    return keep, dropped


def load_survey(path, items, *, scale=(1, 5), phases=None, term=None, phase=None,
                labels=None, duplicates="error", id_column=None, term_column=None,
                phase_column=None, strict_columns=False):
    """Read and validate one or more survey files (wide or long layout, or an export).

    Parameters
    ----------
    path : str or os.PathLike, or a list of them
        Survey CSV file(s); several files are stacked (e.g. a pre and a post export). A file's
        layout is long if its header has ``item`` and ``score`` columns.
    items : ItemMap or str or os.PathLike
        The item → goal map, or the path of its CSV (see :func:`load_items`).
    scale : tuple of float, optional
        Lowest and highest possible score ``[points]``; default (1, 5).
    phases : sequence of str, optional
        Phases in time order. By default known names are put in order by meaning
        (:func:`assessment.phases.order_phases`); unknown names are an error.
    term : str, optional
        The term of every row, for files without a term column.
    phase : str or list of str, optional
        The phase of every row of the file (one per file), for exports without a phase
        column.
    labels : str or os.PathLike or dict, optional
        Text answer → score (a ``label, value`` CSV, see ``assessment.answers.
        load_labels``); default the built-in 5-point scales.
    duplicates : {"error", "first", "last"}, optional
        A repeated student x term x phase is an error (default), or the first or the last row
        is kept, the others listed as dropped.
    id_column, term_column, phase_column : str, optional
        Names of the key columns when they are not among the known aliases
        (:mod:`assessment.columns`).
    strict_columns : bool, optional
        Refuse columns that are neither keys nor mapped items (default: leave them out, with
        a note naming them).

    Returns
    -------
    Survey
        The validated answers.

    Raises
    ------
    InputError
        Naming file, row and column: empty file, missing column, an answer that is not a
        number, a missing mark or a known label, a score outside ``scale``, a repeated
        student x term x phase, phase names whose order is not known, fewer than two phases.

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
    assessment.errors.InputError: ...s.csv, row 4, column Q2: answer 'x' is not a number nor \
a label of the 5-point agreement or frequency scales; give --labels FILE (columns label, value)
    """
    if duplicates not in DUPLICATES:
        raise InputError(f"duplicates must be one of {', '.join(DUPLICATES)}; got {duplicates!r}")
    item_map = items if isinstance(items, ItemMap) else load_items(items)
    paths = [os.fspath(p) for p in (path if isinstance(path, (list, tuple)) else [path])]
    per_file = phase if isinstance(phase, (list, tuple)) else [phase] * len(paths)
    if len(per_file) != len(paths):
        raise InputError(f"--phase is given {len(per_file)} time(s) for {len(paths)} survey "
                         "file(s); give one per file, in the order of the files")
    if labels is not None and not isinstance(labels, dict):
        labels = load_labels(labels)
    scale = tuple(float(v) for v in scale)
    options = {"id_column": id_column, "term_column": term_column,
               "phase_column": phase_column, "strict": strict_columns}
    parts = [_read_file(p, item_map, scale=scale, labels=labels, term=term, phase=ph,
                        options=options) for p, ph in zip(paths, per_file)]
    names = [i for i in item_map.items if any(i in part[1] for part in parts)]
    column = {item: j for j, item in enumerate(names)}
    blocks, files, notes = [], [], []
    for f, (keys, its, scores, lines, more) in enumerate(parts):
        if its == names:
            blocks.append(scores)
        else:
            block = np.full((scores.shape[0], len(names)), np.nan)
            block[:, [column[i] for i in its]] = scores
            blocks.append(block)
        # the first file's numbers zeros, pages the system maps only when they are read
        files.append(np.zeros(scores.shape[0], dtype=np.int32) if f == 0 else
                     np.full(scores.shape[0], f, dtype=np.int32))
        notes += more
    scores, files = _stacked(blocks), _stacked(files)
    keys = [_stacked([part[0][k] for part in parts]) for k in range(3)]
    lines = _stacked([part[3] for part in parts])
    # narrow codes (the block labels, groups and keys name their wider types)
    codes, firsts = zip(*(factorize_rows(k, narrow=True) for k in keys))
    text = [decode(k[first]) for k, first in zip(keys, firsts)]
    keep, dropped = _resolve_duplicates(codes, files, lines, text, paths, duplicates)
    if keep is not None:
        scores, files, lines = (a[keep] for a in (scores, files, lines))
        codes = [c[keep] for c in codes]
        # a dropped row may have been a term's or a phase's first
        firsts = [None] + [_first_rows(c, len(t)) for c, t in zip(codes[1:], text[1:])]
        notes.append(f"{len(dropped)} repeated row(s) dropped (--duplicates {duplicates}); "
                     "listed with the excluded students")
    first_seen = firsts[2]
    found = [str(text[2][codes[2][i]]) for i in np.sort(first_seen)]
    ordered = order_phases(found, phases, path=", ".join(paths))
    row_codes, terms = _row_codes(codes, text, ordered, firsts[1])
    survey = survey_from_arrays(None, None, None, names, scores, item_map, phases=ordered,
                                path=", ".join(paths), scale=scale, codes=row_codes,
                                keys=(text[0], terms))
    survey.notes[:0] = notes
    survey.dropped = dropped
    survey.row_file, survey.row_line, survey.files = files, lines, paths
    return survey


def _stacked(arrays):
    """The arrays one after another; of one file, its array itself (a concatenation of one
    array copies it: about 50 MB of keys, lines and file numbers on 2 M rows)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


FIRST_BY_SEARCH = 64
"""Codes up to which ``_first_rows`` searches for each instead of sorting them."""


def _first_rows(codes, count):
    """The first row holding each of the codes ``0 .. count - 1`` (each held by some row).

    A few codes (terms, phases) are each found by one comparison and an ``argmax``, which
    stops at the first match; that is several times faster than the stable sort of every
    row that ``np.unique(codes, return_index=True)`` takes, which gives the same rows.
    """
    if count > FIRST_BY_SEARCH:
        return np.unique(codes, return_index=True)[1]
    return np.array([int(np.argmax(codes == c)) for c in range(count)], dtype=np.intp)


def _row_codes(codes, text, ordered, firsts):
    """Survey codes from factorized keys (terms by first appearance, ``firsts`` the first row
    of each term code; phases in time order), and the terms in that order."""
    by_appearance = np.argsort(firsts, kind="stable")
    term_rank = np.empty(firsts.size, dtype=np.intp)
    term_rank[by_appearance] = np.arange(firsts.size)
    position = {name: j for j, name in enumerate(ordered)}
    phase_rank = np.array([position[str(name)] for name in text[2]], dtype=np.intp)
    return ({"student": codes[0], "term": _renumbered(codes[1], term_rank),
             "phase": _renumbered(codes[2], phase_rank)},
            [str(text[1][c]) for c in by_appearance])


def _renumbered(codes, rank):
    """``rank[codes]``, as narrow as ``codes``: the codes themselves when ``rank`` keeps every
    code (terms whose bytes sort as they appear), not a copy as long as the file."""
    return codes if np.array_equal(rank, np.arange(rank.size)) else \
        rank.astype(codes.dtype)[codes]


def survey_from_arrays(student, term, phase, items, scores, item_map, *, phases=None,
                       path="<arrays>", scale=(1, 5), codes=None, keys=None):
    """Build a :class:`Survey` from arrays already in memory (no file).

    Parameters
    ----------
    student, term, phase : array_like of str
        Keys of each row; student × term × phase must be unique.
    items : list of str
        Item names, the columns of ``scores``; all must be in ``item_map``.
    scores : array_like of float, shape (rows, items)
        Answers, ``nan`` where missing; a ``uint8`` array is kept as the integer
        :attr:`Survey.answers` (none missing).
    item_map : ItemMap or dict
        Item → goal map, or a ``{goal: [items]}`` dict.
    phases : sequence of str, optional
        Phases in time order (default: as :func:`load_survey`).
    path : str, optional
        Name used in messages.
    scale : tuple of float, optional
        Lowest and highest possible score ``[points]`` (not checked here); default (1, 5).
    codes : dict, optional
        ``{"student", "term", "phase"}`` integer codes of the rows, as :attr:`Survey.codes`
        (:func:`load_survey` has them already); default: computed here.
    keys : tuple, optional
        ``(student_names, terms)``, the sorted distinct ids and the terms in order that
        ``codes`` index, given with ``codes`` instead of ``student``, ``term`` and ``phase``
        (then ``None``): the per-row arrays are made from the codes only if asked for.

    Returns
    -------
    Survey
        Keys and scores, not copied. A goal none of whose items is present is named in
        ``Survey.notes``.

    Raises
    ------
    InputError
        Fewer than two phases, phase names whose order is not known (without ``phases``),
        or an item absent from the map.

    Examples
    --------
    >>> s = survey_from_arrays(["a", "a"], ["T", "T"], ["post", "pre"], ["Q1"],
    ...                        [[5.0], [3.0]], {"G": ["Q1"]})
    >>> s.phases, s.terms
    (['pre', 'post'], ['T'])
    """
    if not isinstance(item_map, ItemMap):
        item_map = ItemMap(dict(item_map))
    if keys is None:
        student, term, phase = (np.asarray(a, dtype=str) for a in (student, term, phase))
    answers = scores if isinstance(scores, np.ndarray) and scores.dtype == np.uint8 else None
    scores = None if answers is not None else np.asarray(scores, dtype=float)
    notes = []
    missing = [item for item in item_map.items if item not in items]
    if missing:
        notes.append(f"{path}: mapped item(s) absent from the survey: {', '.join(missing)}")
    for goal, its in item_map.goals.items():
        if not any(item in items for item in its):
            notes.append(f"goal {goal!r}: none of its items ({', '.join(its)}) is in {path}; "
                         "left out of the analysis")
    unmapped = set(items) - set(item_map.items)
    if unmapped:
        raise InputError(where(path, 1) + f"items not in the map: {', '.join(sorted(unmapped))}")
    if codes is None:
        ordered = order_phases(list(dict.fromkeys(phase.tolist())), phases, path=path)
    else:
        ordered = list(phases)
    if len(ordered) < 2:
        raise InputError(
            where(path, column="phase")
            + f"need at least two phases (e.g. pre and post); found {', '.join(ordered)}"
        )
    if keys is not None:
        names, terms = keys
    elif codes is None:
        terms = list(dict.fromkeys(term.tolist()))
        names, inverse = np.unique(student, return_inverse=True)
        codes = {"student": inverse.ravel(), "term": _codes(term, terms),
                 "phase": _codes(phase, ordered)}
    else:
        firsts = _first_rows(codes["term"], int(codes["term"].max(initial=-1)) + 1)
        terms = [str(term[i]) for i in firsts]
        # the caller's codes need not be the sorted ids' ranks: the id each code stands for
        names = np.empty(int(codes["student"].max(initial=-1)) + 1, dtype=student.dtype)
        names[codes["student"]] = student
    return Survey(student, term, phase, list(items), scores, item_map, ordered, terms, path,
                  tuple(float(v) for v in scale), notes, codes=codes, answers=answers,
                  student_names=names)


def _codes(values, names):
    """Index of each value in ``names``."""
    uniq, inverse = np.unique(values, return_inverse=True)
    position = {name: j for j, name in enumerate(names)}
    return np.array([position[u] for u in uniq.tolist()], dtype=np.intp)[inverse.ravel()]
