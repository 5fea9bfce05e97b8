"""Read a small CSV file the way spreadsheets write it, and say what was unusual.

One job: turn a file into a header and rows of strings, with the file's line number of each row.
A UTF-8 byte-order mark is removed and a semicolon delimiter is recognised (both with a logged
warning, never silently); an empty file, a missing header or a row of the wrong length is an
:class:`~assessment.errors.InputError` naming the file and row.
"""

import csv
import io
import logging
import os
from dataclasses import dataclass, field

from .errors import InputError, where

__all__ = ["CsvTable", "read_csv", "parse_csv_text"]

log = logging.getLogger(__name__)

_BOM = "\ufeff"


@dataclass
class CsvTable:
    """The content of a CSV file as strings.

    Attributes
    ----------
    path : str
        The file name, as used in messages.
    header : list of str
        Column names, stripped of surrounding white space.
    rows : list of list of str
        Data rows, each as long as ``header``; cells stripped.
    lines : list of int
        File line of each row (the header is line 1).
    notes : list of str
        What was unusual about the file (BOM, delimiter), also logged as warnings.
    """

    path: str
    header: list
    rows: list
    lines: list
    notes: list = field(default_factory=list)

    def column(self, name):
        """Return the index of column ``name``.

        Parameters
        ----------
        name : str
            Column name.

        Returns
        -------
        int
            Position of the column in ``header``.

        Raises
        ------
        InputError
            If the file has no such column.

        Examples
        --------
        >>> t = parse_csv_text("a,b\\n1,2\\n", "t.csv")
        >>> t.column("b")
        1
        >>> t.column("c")
        Traceback (most recent call last):
        ...
        assessment.errors.InputError: t.csv, row 1: missing column 'c' (columns are: a, b)
        """
        try:
            return self.header.index(name)
        except ValueError:
            raise InputError(
                where(self.path, 1)
                + f"missing column {name!r} (columns are: {', '.join(self.header)})"
            ) from None


def _detect_delimiter(first_line):
    """Return ``";"`` if the header line is semicolon-separated, else ``","``."""
    if first_line.count(";") > first_line.count(","):
        return ";"
    return ","


def parse_csv_text(text, path="<text>"):
    """Parse CSV text into a :class:`CsvTable`.

    Parameters
    ----------
    text : str
        The whole file content.
    path : str, optional
        Name used in messages.

    Returns
    -------
    CsvTable
        Header, rows and their line numbers. Blank lines are skipped.

    Raises
    ------
    InputError
        If the text is empty, the header has an empty or repeated name, or a row has more or
        fewer cells than the header.

    Examples
    --------
    >>> t = parse_csv_text("\\ufeffitem;goal\\nQ1;Team Building\\n", "map.csv")
    >>> t.header, t.rows, t.lines
    (['item', 'goal'], [['Q1', 'Team Building']], [2])
    >>> t.notes
    ['map.csv: removed a UTF-8 byte-order mark', "map.csv: read with ';' as the delimiter"]
    >>> parse_csv_text("", "empty.csv")
    Traceback (most recent call last):
    ...
    assessment.errors.InputError: empty.csv: the file is empty
    """
    notes = []
    if text.startswith(_BOM):
        text = text[len(_BOM):]
        notes.append(f"{path}: removed a UTF-8 byte-order mark")
    if not text.strip():
        raise InputError(where(path) + "the file is empty")
    first = text.lstrip("\r\n").splitlines()[0]
    delimiter = _detect_delimiter(first)
    if delimiter != ",":
        notes.append(f"{path}: read with {delimiter!r} as the delimiter")
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    header, rows, lines = None, [], []
    for record in reader:
        line = reader.line_num
        if not any(cell.strip() for cell in record):
            continue
        cells = [cell.strip() for cell in record]
        if header is None:
            header = cells
            _check_header(header, path, line)
            continue
        if len(cells) != len(header):
            raise InputError(
                where(path, line)
                + f"{len(cells)} cells but the header has {len(header)} columns"
            )
        rows.append(cells)
        lines.append(line)
    for note in notes:
        log.warning(note)
    return CsvTable(path, header, rows, lines, notes)


def _check_header(header, path, line):
    """Raise if a header name is empty or repeated."""
    seen = set()
    for position, name in enumerate(header, start=1):
        if not name:
            raise InputError(where(path, line) + f"header cell {position} is empty")
        if name in seen:
            raise InputError(where(path, line, name) + "column name appears twice")
        seen.add(name)


def read_csv(path):
    """Read the CSV file at ``path``.

    Parameters
    ----------
    path : str or os.PathLike
        File to read (UTF-8, with or without a byte-order mark).

    Returns
    -------
    CsvTable
        See :func:`parse_csv_text`.

    Raises
    ------
    InputError
        If the file does not exist, is not UTF-8 text, or is malformed.

    Examples
    --------
    >>> read_csv("no/such/file.csv")
    Traceback (most recent call last):
    ...
    assessment.errors.InputError: no/such/file.csv: no such file
    """
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8", newline="") as handle:
            text = handle.read()
    except FileNotFoundError:
        raise InputError(where(name) + "no such file") from None
    except IsADirectoryError:
        raise InputError(where(name) + "is a directory, not a CSV file") from None
    except UnicodeDecodeError as exc:
        raise InputError(
            where(name) + f"not UTF-8 text (byte {exc.start}); save it as CSV UTF-8"
        ) from None
    return parse_csv_text(text, name)
