"""Which columns of a survey export are the student, the term, the phase and the items.

One job: look at a :class:`~assessment.table.Table`'s header and say which column is which, as
the exports of Google Forms, Qualtrics and Canvas name them (``docs/assessment.md`` lists the
layouts), and which columns are left out. Columns not in the item map (a timestamp, an e-mail
used as the id, Qualtrics' metadata, Canvas's points columns) are left out with a note naming
them, or refused with ``strict``.
"""

import re
from dataclasses import dataclass

import numpy as np

from .errors import InputError, where

__all__ = ["ID_ALIASES", "TERM_ALIASES", "PHASE_ALIASES", "Layout", "find_layout",
           "factorize", "factorize_rows"]

ID_ALIASES = ("student_id", "student id", "studentid", "student", "id", "sis_id",
              "sis user id", "email address", "email", "username", "recipientemail",
              "externalreference", "externaldatareference")
"""Names (case-insensitive) taken as the student id column, the first present wins (Canvas
``id`` before ``sis_id``; Google Forms ``Email Address``; Qualtrics ``RecipientEmail``)."""

TERM_ALIASES = ("term", "semester")
"""Names taken as the term column."""

PHASE_ALIASES = ("phase", "wave", "occasion")
"""Names taken as the phase column."""

_CANVAS_QUESTION = re.compile(r"^(\d+): ")


@dataclass
class Layout:
    """Where the keys and the items of one table are.

    Attributes
    ----------
    key : dict of str to int or None
        Column index of ``student_id``, ``term`` and ``phase`` (``None``: given as a constant).
    items : dict of str to int
        Item name of the map → column index.
    long : bool
        Long layout (``item`` and ``score`` columns) instead of wide.
    left_out : list of str
        Columns neither key nor mapped item.
    notes : list of str
        Which alias was taken for a key, which columns were left out.
    """

    key: dict
    items: dict
    long: bool
    left_out: list
    notes: list


def _lookup(header, explicit, aliases, path, what, option):
    """Index of a key column: the one named by the option, else the first alias present."""
    if explicit is not None:
        if explicit not in header:
            raise InputError(where(path, 1) + f"no column {explicit!r} (given by {option}); "
                             f"columns are: {', '.join(header)}")
        return header.index(explicit), None
    lower = [h.lower() for h in header]
    for alias in aliases:
        if alias in lower:
            j = lower.index(alias)
            note = None if header[j] == what else f"{path}: {what} from column {header[j]!r}"
            return j, note
    return None, None


def _item_of(name, mapped):
    """The mapped item a header names: itself, or a Canvas ``"12345: question text"``."""
    if name in mapped:
        return name
    match = _CANVAS_QUESTION.match(name)
    if match and match.group(1) in mapped:
        return match.group(1)
    return None


def find_layout(table, item_map, *, id_column=None, term_column=None, phase_column=None,
                term_given=False, phase_given=False, strict=False):
    """Find the key and item columns of a table.

    Parameters
    ----------
    table : Table
        The survey file.
    item_map : ItemMap
        Items to look for.
    id_column, term_column, phase_column : str, optional
        Column names given by the user (``--id-column`` …); default: the first alias of
        :data:`ID_ALIASES`, :data:`TERM_ALIASES`, :data:`PHASE_ALIASES` present.
    term_given, phase_given : bool, optional
        The term (phase) is given as a constant for the whole file (``--term``, ``--phase``),
        so the file must not have such a column.
    strict : bool, optional
        Refuse a column that is neither a key nor a mapped item (default: leave it out with a
        note).

    Returns
    -------
    Layout
        Column positions and notes.

    Raises
    ------
    InputError
        A key column is missing (with the option to pass), is given twice, an item appears in
        two columns, no mapped item is present, or (``strict``) a column is not in the map.
    """
    header, path = table.header, table.path
    notes, key = [], {}
    for what, explicit, aliases, given, option in (
            ("student_id", id_column, ID_ALIASES, False, "--id-column"),
            ("term", term_column, TERM_ALIASES, term_given, "--term-column"),
            ("phase", phase_column, PHASE_ALIASES, phase_given, "--phase-column")):
        j, note = _lookup(header, explicit, aliases, path, what, option)
        if given:
            if j is not None and explicit is None and header[j].lower() == what:
                raise InputError(where(path, 1, header[j]) + f"the file has a {what} column, "
                                 f"and --{what} gives one too: drop --{what}")
            key[what] = None
            continue
        if j is None:
            hint = f"--{what} VALUE for the whole file, or " if what != "student_id" else ""
            raise InputError(where(path, 1) + f"missing column {what!r} (give {hint}"
                             f"{option} NAME; columns are: {', '.join(header)})")
        if note:
            notes.append(note)
        key[what] = j
    long = {"item", "score"} <= set(header)
    mapped = set(item_map.items)
    items, left_out = {}, []
    used = {j for j in key.values() if j is not None}
    for j, name in enumerate(header):
        if j in used or (long and name in ("item", "score")):
            continue
        item = None if long else _item_of(name, mapped)
        if item is None:
            left_out.append(name)
            continue
        if item in items:
            raise InputError(where(path, 1, name) + f"item {item!r} is also column "
                             f"{items[item] + 1} ({header[items[item]]!r})")
        items[item] = j
    if left_out and strict:
        raise InputError(where(path, 1, left_out[0]) + f"column {left_out[0]!r} is not in the "
                         f"item map {item_map.path} (--strict-columns)")
    if left_out:
        notes.append(f"{path}: left out {len(left_out)} column(s) not in the item map: "
                     + ", ".join(left_out))
    if not long and not items:
        raise InputError(where(path, 1) + f"no column is an item of {item_map.path} (items "
                         f"are: {', '.join(item_map.items[:8])}{' …' if len(mapped) > 8 else ''})")
    return Layout(key, items, long, left_out, notes)


FEW = 32
"""Distinct cells up to which :func:`factorize` compares instead of sorting (terms, phases)."""


def _run_start_mask(words):
    """Whether each row of ``uint64`` words begins a run of equal rows (differs from the
    row before it)."""
    start = np.empty(words.shape[0], dtype=bool)
    start[:1] = True
    changed = words[1:] != words[:-1]
    start[1:] = changed.any(1) if words.shape[1] > 1 else changed[:, 0]
    return start


def _narrowed(codes, count, narrow):
    """``codes`` (of ``count`` distinct values) in the narrowest of ``int8``, ``int16`` and
    ``int32`` that holds them if ``narrow``, else as they are."""
    if not narrow:
        return codes
    for dtype in (np.int8, np.int16, np.int32):
        if count - 1 <= np.iinfo(dtype).max:
            return codes.astype(dtype)
    return codes


def _runs(words, start, narrow=False):
    """Codes and first rows of rows of ``uint64`` words that come in long runs of one value
    (a term column of a file sorted by term), else ``None``; ``start`` marks the first row
    of each run (:func:`_run_start_mask`); ``narrow``: see :func:`factorize_rows`.

    Only the runs' values are sorted (``np.unique``), and each run's code repeated over it:
    the same codes as ``np.unique`` of every row.
    """
    n = words.shape[0]
    # counted before they are listed: a column of short runs (student ids) stops here
    if np.count_nonzero(start) > n // 16 + 1:
        return None
    starts = np.flatnonzero(start)
    _, first, run_codes = np.unique(words[starts], axis=0, return_index=True,
                                    return_inverse=True)
    codes = np.repeat(_narrowed(run_codes.ravel(), first.size, narrow),
                      np.diff(np.append(starts, n)))
    return codes, starts[first]


def _few_distinct(words, start, narrow=False):
    """Codes and first rows of rows of ``uint64`` words with at most :data:`FEW` distinct
    values, else ``None``; ``start`` marks the first row of each run of equal rows;
    ``narrow``: see :func:`factorize_rows`.

    The distinct values are taken from the first rows; if the first of them are each value
    once and the column repeats those rows, their codes are repeated, else every row is looked
    up among them (``np.searchsorted``, a few comparisons each, cheaper than a sort of millions); a row
    whose value is not among them sends the column to the sort. The codes follow the sorted
    values, as ``np.unique``'s would (big-endian words sort as the bytes do).
    """
    n = words.shape[0]
    if n == 0:
        return None
    few = _runs(words, start, narrow)
    if few is not None:
        return few
    distinct, first = np.unique(words[:4096], axis=0, return_index=True)
    if distinct.shape[0] > FEW:
        return None
    period = distinct.shape[0]
    if int(first.max()) < period and (words[period:] == words[:-period]).all():
        # the first rows hold every value once and the column repeats them (each student's
        # phases in one order): their codes repeated, with one comparison of all rows
        _, codes = np.unique(words[:period], axis=0, return_inverse=True)
        return np.tile(_narrowed(codes.ravel(), period, narrow), -(-n // period))[:n], first
    if words.shape[1] == 1:
        codes = np.minimum(np.searchsorted(distinct[:, 0], words[:, 0]), distinct.shape[0] - 1)
        if (distinct[codes, 0] != words[:, 0]).any():
            return None
        return _narrowed(codes, period, narrow), first
    codes = np.full(n, -1, dtype=np.int8 if narrow else np.int64)     # FEW fit in int8
    for code, value in enumerate(distinct):
        codes[(words == value).all(1)] = code
    return (None if (codes < 0).any() else (codes, first))


def factorize(column):
    """Integer codes of a byte column, equal cells equal codes, and the distinct cells.

    Parameters
    ----------
    column : numpy.ndarray of dtype S
        Cells.

    Returns
    -------
    codes : numpy.ndarray of intp
        Code of each cell, in ``range(len(distinct))``.
    distinct : numpy.ndarray of dtype S
        The distinct cells; ``distinct[codes]`` is ``column``.

    Notes
    -----
    The cells are compared as 8-byte words (``uint64``; cells of 1, 2 or 4 bytes as one word
    that wide), one ``np.unique`` per word, which is several times faster than sorting byte
    strings.

    Examples
    --------
    >>> codes, distinct = factorize(np.array([b"s10", b"s2", b"s10"]))
    >>> distinct[codes].tolist()
    [b's10', b's2', b's10']
    """
    codes, first = factorize_rows(column)
    return codes, column[first]


def factorize_rows(column, narrow=False):
    """:func:`factorize` without gathering the distinct cells: the codes, and the first row
    of each code.

    Parameters
    ----------
    column : numpy.ndarray of dtype S
        The byte cells to code.
    narrow : bool, optional
        Codes in the narrowest of ``int8``, ``int16`` and ``int32`` that holds them, where
        they are repeated over runs of equal cells or come from comparisons (terms, phases,
        a student's adjacent rows): an eighth of the memory written for terms and phases
        and half for students (14 and 8 MB on 2 M rows), for a caller whose arithmetic on
        them names its wider type. Default False: ``intp``.

    Returns
    -------
    tuple of numpy.ndarray of int
        ``(codes, first)``: ``codes`` as :func:`factorize` gives them, and ``first[c]`` the
        first row holding code ``c`` (``column[first]`` are the distinct cells).

    Examples
    --------
    >>> factorize_rows(np.array([b"s10", b"s2", b"s10", b"s2"]))[1].tolist()
    [0, 1]
    """
    n, width = column.size, column.dtype.itemsize
    if width in (1, 2, 4) and column.flags.c_contiguous:
        # one word as wide as the cells (terms, phases): their bytes read big-endian, in
        # native order for the comparisons, instead of a cast of every cell to 8 bytes
        padded = column.view(f">u{width}").astype(f"u{width}").reshape(n, 1)
    else:
        words = -(-max(width, 1) // 8)
        padded = np.ascontiguousarray(column.astype(f"S{8 * words}")).view(">u8").reshape(
            n, words)
    start = _run_start_mask(padded)
    few = _few_distinct(padded, start, narrow)
    if few is not None:
        return few
    # a student's rows one after the other (pre, post): each run sorted once, not each row
    starts = np.flatnonzero(start)
    if starts.size == n:
        return _sorted_codes(padded)
    codes, first = _sorted_codes(padded[starts])
    return (np.repeat(_narrowed(codes, first.size, narrow), np.diff(np.append(starts, n))),
            starts[first])


def _sorted_codes(words):
    """Codes (ranks of the rows' values, as ``np.unique``'s) and the first row of each value
    of rows of ``uint64`` words, by sorting."""
    n, width = words.shape
    if width == 1:                               # one sort gives codes and first rows
        _, first, codes = np.unique(words[:, 0], return_index=True, return_inverse=True)
        return codes.ravel(), first
    codes = np.zeros(n, dtype=np.int64)
    for w in range(width):
        uniq, inverse = np.unique(words[:, w], return_inverse=True)
        codes = codes * uniq.size + inverse.ravel()
        if w < width - 1:
            uniq, codes = np.unique(codes, return_inverse=True)
            codes = codes.ravel()
    uniq, first, codes = np.unique(codes, return_index=True, return_inverse=True)
    return codes.ravel(), first
