"""Turn answer cells into scores: numbers, the usual text scales, labels files, missing marks.

One job: convert the byte columns of :mod:`assessment.table` into a float matrix, one column at
a time (a 256-entry lookup for one-character cells, else one conversion per *distinct* cell),
and name file, row and column for the first cell that is not an answer.

* Numbers (``3``, ``3.0``; ``3,5`` in a ``;``-delimited file) within the scale.
* Missing: an empty cell, ``NA``, ``N/A``, ``n/a``, ``NaN``, ``-``, ``not applicable``.
* Text answers, case-insensitive, without options when the scale is 1–5 and every text answer of
  the survey is a label of one of :data:`SCALES` (the 5-point agreement scale, Qualtrics' "somewhat"
  variant, the 5-point frequency scale). Labels of two scales (``Disagree`` beside ``Somewhat
  disagree``: a 7-point scale?) are refused rather than guessed.
* Other labels with ``--labels FILE`` (columns ``label, value``; an empty value marks a label as
  missing, e.g. ``Prefer not to say``); the file then replaces the built-in scales.
"""

import math

import numpy as np

from .csvfile import read_csv
from .errors import InputError, where

__all__ = ["SCALES", "MISSING", "load_labels", "convert_columns", "integer_answers"]

SCALES = {
    "agreement": {"strongly disagree": 1, "disagree": 2, "neutral": 3,
                  "neither agree nor disagree": 3, "undecided": 3, "agree": 4,
                  "strongly agree": 5},
    "agreement (somewhat)": {"strongly disagree": 1, "somewhat disagree": 2,
                             "neither agree nor disagree": 3, "somewhat agree": 4,
                             "strongly agree": 5},
    "frequency": {"never": 1, "rarely": 2, "sometimes": 3, "often": 4, "always": 5},
}
"""Built-in 5-point text scales (label, lower case, → score)."""

MISSING = frozenset({"", "na", "n/a", "nan", "-", "not applicable"})
"""Cells (lower case) that mark a missing answer."""


def _key(text):
    """A label as compared: lower case, inner white space single."""
    return " ".join(text.lower().split())


def load_labels(path):
    """Read a labels file (columns ``label, value``).

    Parameters
    ----------
    path : str or os.PathLike
        CSV file; ``value`` is a number, or empty for a label that means "missing".

    Returns
    -------
    dict of str to float
        Label (lower case) → score (``nan`` for missing).

    Raises
    ------
    InputError
        Missing column, empty or repeated label, or a value that is not a number.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "labels.csv")
    >>> _ = open(p, "w").write("label,value\\nNot at all,1\\nA lot,3\\nNo answer,\\n")
    >>> load_labels(p)
    {'not at all': 1.0, 'a lot': 3.0, 'no answer': nan}
    """
    table = read_csv(path)
    i_label, i_value = table.column("label"), table.column("value")
    labels, seen = {}, {}
    for cells, line in zip(table.rows, table.lines):
        label, value = _key(cells[i_label]), cells[i_value]
        if not label:
            raise InputError(where(table.path, line, "label") + "empty label")
        if label in seen:
            raise InputError(where(table.path, line, "label")
                             + f"label {cells[i_label]!r} is already on row {seen[label]}")
        try:
            labels[label] = float(value) if value else math.nan
        except ValueError:
            raise InputError(where(table.path, line, "value")
                             + f"value {value!r} is not a number") from None
        seen[label] = line
    if not labels:
        raise InputError(where(table.path) + "the file lists no labels")
    return labels


def _number(text):
    """The number in an answer cell, or ``None``."""
    try:
        return float(text.replace(",", ".")) if text.count(",") == 1 else float(text)
    except ValueError:
        return None


class _Distinct:
    """The distinct cells of a byte column, and which rows hold each.

    Attributes
    ----------
    cells : list of bytes
        The distinct cells.
    codes : numpy.ndarray
        One code per row: for one-byte cells the byte itself (a bincount finds the distinct
        ones, no sort), else the index into :attr:`cells` (``np.unique``).
    """

    def __init__(self, col):
        if col.dtype.itemsize == 1:
            self.codes = col.view(np.uint8)
            self._ids = np.flatnonzero(np.bincount(self.codes, minlength=256))
            self.cells = [bytes([b]) if b else b"" for b in self._ids.tolist()]
        else:
            uniq, inverse = np.unique(col, return_inverse=True)
            self.cells, self.codes = uniq.tolist(), inverse.ravel()
            self._ids = np.arange(len(self.cells))

    def first_row(self, k):
        """Index of the first row holding distinct cell ``k``."""
        return int(np.argmax(self.codes == self._ids[k]))


def convert_columns(table, columns, *, scale=(1.0, 5.0), labels=None):
    """Scores of the given columns of a table.

    Parameters
    ----------
    table : Table
        From :func:`assessment.table.read_table`.
    columns : list of int
        Column indices of the items.
    scale : tuple of float, optional
        Lowest and highest possible score ``[points]``; default (1, 5).
    labels : dict of str to float, optional
        Text answers → scores (from :func:`load_labels`); default: the built-in
        :data:`SCALES`, allowed only on the 1–5 scale.

    Returns
    -------
    numpy.ndarray of float, shape (rows, len(columns))
        Scores, ``nan`` where missing.
    str or None
        Name of the built-in scale used for text answers (``None`` if none or ``labels``).

    Raises
    ------
    InputError
        Naming file, row and column of the first cell that is neither a number, a missing
        mark nor a known label, or that is outside the scale; or of two labels from
        different built-in scales.
    """
    answers = integer_answers(table, columns, scale=scale)
    if answers is not None:
        return answers.astype(float), None
    rows = table.n_rows
    out = np.empty((rows, len(columns)))
    parsed, texts = [], {}
    for j, c in enumerate(columns):
        distinct = _Distinct(table.columns[c])
        uniq = distinct.cells
        values = []
        for k, raw in enumerate(uniq):
            text = raw.decode("utf-8")
            key = _key(text)
            number = _number(text) if key not in MISSING else math.nan
            if number is None and (labels is None or key not in labels):
                texts.setdefault(key, (c, distinct, k, text))
            values.append(number)
        parsed.append((c, distinct, values))
    used = None
    if labels is None and texts:
        used = _choose_scale(table, texts, scale)
    mapping = labels if labels is not None else SCALES.get(used, {})
    tables, others = {}, []
    for j, (c, distinct, values) in enumerate(parsed):
        column, uniq = table.columns[c], distinct.cells
        for k, value in enumerate(values):
            text = uniq[k].decode("utf-8")
            if value is None:
                value = mapping.get(_key(text))
                if value is None:
                    _fail(table, c, distinct, k, f"answer {text!r} is not a number nor a label "
                          "of --labels")
                values[k] = value
            if not math.isnan(values[k]) and not (
                    math.isfinite(values[k]) and scale[0] <= values[k] <= scale[1]):
                _fail(table, c, distinct, k, f"score {text!r} is outside the scale "
                      f"[{scale[0]:g}, {scale[1]:g}]")
        if column.dtype.itemsize == 1:    # a 256-entry table from byte to score
            lookup = np.full(256, np.nan)
            lookup[[u[0] if u else 0 for u in uniq]] = values
            tables[j] = lookup
        else:
            others.append((j, np.asarray(values, dtype=float)[distinct.codes]))
    if tables:
        # one-byte columns: one gather from a (columns x 256) table into the row-major
        # matrix, instead of a column at a time (each of which strides over all of it)
        js = list(tables)
        codes = np.stack([table.columns[columns[j]].view(np.uint8) for j in js], axis=1)
        lookups = np.stack([tables[j] for j in js])
        digits = np.arange(ord("0"), ord("9") + 1)
        if np.array_equal(lookups[:, digits], np.broadcast_to(digits - ord("0"), (
                len(js), 10)), equal_nan=True) and np.isnan(np.delete(lookups, digits, 1)).all():
            # digits, each its own score (the usual Likert file): arithmetic, no gather
            scores = codes - float(ord("0"))
            blank = codes < ord("0")
            if blank.any():
                scores[blank] = np.nan
        else:
            scores = lookups[np.arange(len(js)), codes]
        if len(js) == len(columns):
            return scores, used
        out[:, js] = scores
    for j, values in others:
        out[:, j] = values
    return out, used


def integer_answers(table, columns, *, scale=(1.0, 5.0)):
    """The answers of the given columns as integers, if the fast reader found one digit each.

    Parameters
    ----------
    table, columns, scale
        As :func:`convert_columns` (the table, the items' column indices, the lowest and
        highest possible score ``[points]``).

    Returns
    -------
    numpy.ndarray of uint8, shape (rows, len(columns)), or None
        Each digit its own score (none missing; a view of the table's values), when the fast path of
        :func:`assessment.table.read_table` read these columns and every digit is within
        ``scale``; else ``None`` (:func:`convert_columns` then reads them, and names the first
        cell outside the scale).
    """
    digits = table.digit_values(columns)
    if digits is None or not digits.size or not (
            scale[0] <= int(digits.min()) and int(digits.max()) <= scale[1]):
        return None
    return digits


def _fail(table, column, distinct, k, message):
    """Raise for the first row whose cell is distinct value ``k``."""
    row = distinct.first_row(k)
    raise InputError(where(table.path, int(table.lines[row]), table.header[column]) + message)


def _choose_scale(table, texts, scale):
    """The one built-in scale holding every text answer, else raise at a cell."""
    def first(key):
        c, distinct, k, _ = texts[key]
        return distinct.first_row(k)

    ordered = sorted(texts, key=lambda key: (int(table.lines[first(key)]), key))
    if tuple(scale) != (1.0, 5.0):
        c, distinct, k, text = texts[ordered[0]]
        _fail(table, c, distinct, k, f"answer {text!r} is text: on a scale other than 1-5 give "
              "--labels FILE (columns label, value)")
    for key in ordered:
        if not any(key in labels for labels in SCALES.values()):
            c, distinct, k, text = texts[key]
            _fail(table, c, distinct, k, f"answer {text!r} is not a number nor a label of the "
                  "5-point agreement or frequency scales; give --labels FILE (columns label, "
                  "value)")
    for name, labels in SCALES.items():
        if all(key in labels for key in texts):
            return name
    a = ordered[0]
    b = next(key for key in ordered if not any(a in s and key in s for s in SCALES.values()))
    c, distinct, k, text = texts[b]
    _fail(table, c, distinct, k, f"answer {text!r} and {texts[a][3]!r} (row "
          f"{int(table.lines[first(a)])}, column {table.header[texts[a][0]]}) belong to "
          "different scales; give --labels FILE (columns label, value)")
