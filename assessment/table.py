"""Read a survey CSV into byte columns, vectorised, keeping each row's line in the file.

One job: turn a (possibly large) CSV file into a header and one ``numpy`` array of cell bytes
per column, with the file line of every row, so that scores can be converted a column at a
time (:mod:`assessment.answers`) instead of a cell at a time.

Three paths give the same :class:`Table`:

* **the usual file** (key cells, then one-digit answers, every line alike, nothing to strip):
  :func:`assessment.digits.scan_digits`, a few whole-array operations, also handing on the
  answers' byte matrix so that they are converted without being gathered column by column.
  Any other file takes one of the two careful paths below (``read_table(path, fast=False)``
  always does), whose messages name file, row and column.
* **unquoted files** (no ``"`` anywhere, what spreadsheets and scripts usually write): the bytes
  are scanned with ``numpy`` in blocks of about 16 MB, lines and delimiters found with
  ``flatnonzero``, and each column gathered into a fixed-width byte array. No Python call per
  cell.
* **quoted files** (Google Forms, Qualtrics, Canvas quote their cells): Python's ``csv`` module,
  which handles quoted delimiters and line breaks inside cells; line numbers are the file's.

Both strip spaces around cells, skip blank lines, remove a UTF-8 byte-order mark and recognise
``;`` as the delimiter (both noted), and raise :class:`~assessment.errors.InputError` naming the
file and row for an empty file or a row of the wrong length. Qualtrics' two extra header rows
(question texts, then the ``{"ImportId": …}`` row) are recognised and skipped, with a note.
"""

import csv
import io
import logging
import mmap
import os
import re
from dataclasses import dataclass, field

import numpy as np

from .digits import line_dtype, scan_digits
from .errors import InputError, where

__all__ = ["Table", "read_table", "decode"]

log = logging.getLogger(__name__)

_BOM = b"\xef\xbb\xbf"
_BLOCK = 1 << 24        # bytes per block of the vectorised scan
_NEWLINE, _CR, _SPACE, _TAB = 10, 13, 32, 9


@dataclass
class Table:
    """The cells of a CSV file as byte columns.

    Attributes
    ----------
    path : str
        The file name, as used in messages.
    header : list of str
        Column names, stripped (a name may repeat: Canvas writes several ``1.0`` columns).
    columns : list of numpy.ndarray
        One array of dtype ``S`` (UTF-8 bytes, stripped) per header column, one cell per row
        (from the fast path, a :class:`~assessment.digits.ByteColumns`: the same, its answer
        columns made when first asked for).
    lines : numpy.ndarray of int
        File line of each row (the header is line 1 when it is the first line).
    notes : list of str
        What was unusual (byte-order mark, delimiter, Qualtrics rows), also logged.
    header_line : int
        File line of the header.
    digits : tuple or None
        ``(first, values)`` when the fast path read the file: ``values`` is the (rows, q)
        ``uint8`` matrix of the digits' values (0 to 9) of the q answer columns from column
        ``first`` on (``columns`` holds the same cells as text), else ``None``.
    """

    path: str
    header: list
    columns: list
    lines: np.ndarray
    notes: list = field(default_factory=list)
    header_line: int = 1
    digits: tuple = None

    def digit_values(self, columns):
        """The values of answer columns read by the fast path, without a copy.

        Parameters
        ----------
        columns : list of int
            Column indices.

        Returns
        -------
        numpy.ndarray of uint8 or None
            A (rows, len(columns)) view of ``digits`` when the columns are consecutive
            answer columns of the fast path, else ``None``.
        """
        if self.digits is None or not columns:
            return None
        first, values = self.digits
        a = columns[0] - first
        if a >= 0 and list(columns) == list(range(columns[0], columns[0] + len(columns))) \
                and a + len(columns) <= values.shape[1]:
            return values[:, a:a + len(columns)]
        return None

    @property
    def n_rows(self):
        """int: number of data rows."""
        return int(self.lines.size)

    def find(self, name):
        """Position of column ``name`` (first if repeated), or ``None``.

        Parameters
        ----------
        name : str
            Column name.

        Returns
        -------
        int or None
            Index into ``header``.
        """
        return self.header.index(name) if name in self.header else None

    def text(self, j):
        """Column ``j`` decoded to ``str`` (dtype ``U``).

        Parameters
        ----------
        j : int
            Column index.

        Returns
        -------
        numpy.ndarray of str
            The cells.
        """
        return decode(self.columns[j])


def decode(cells):
    """UTF-8 byte cells (dtype ``S``) as ``str`` (dtype ``U``).

    Parameters
    ----------
    cells : numpy.ndarray of dtype S
        The cells.

    Returns
    -------
    numpy.ndarray of str
        The same cells decoded: when every byte is ASCII, each byte widened to its code
        point (``U`` holds one 32-bit code point a character; no decoder called per cell,
        ten times faster than numpy's cast of each cell), else ``np.char.decode``.

    Examples
    --------
    >>> decode(np.array(["é".encode(), b"a"])).tolist()
    ['é', 'a']
    """
    cells, width = np.ascontiguousarray(cells), cells.dtype.itemsize
    if cells.size and width and cells.view(np.uint8).max(initial=0) < 128:
        return cells.view(np.uint8).reshape(cells.shape + (width,)).astype(np.uint32).view(
            f"U{width}").reshape(cells.shape)
    return np.char.decode(cells, "utf-8")


def _split_header(line, delimiter, path, number):
    """Header names of one line, stripped; an empty name is an error."""
    names = [c.strip() for c in next(csv.reader([line], delimiter=delimiter))]
    for position, name in enumerate(names, start=1):
        if not name:
            raise InputError(where(path, number) + f"header cell {position} is empty")
    return names


def _strip(c, s, e):
    """Move cell bounds ``[s, e)`` inwards past spaces and tabs (in place)."""
    for bound, step, probe in ((s, 1, 0), (e, -1, -1)):
        while True:
            inside = s < e
            at = np.where(inside, bound + probe, 0)
            pad = inside & ((c[at] == _SPACE) | (c[at] == _TAB))
            if not pad.any():
                break
            bound += step * pad


def _gather(c, s, e):
    """Cells ``c[s:e]`` as a fixed-width byte array (no Python call per cell)."""
    lengths = e - s
    width = int(lengths.max(initial=0))
    if width == 1 and lengths.min() == 1:       # every cell one byte (a Likert digit)
        return c[s].view("S1")
    if width <= 1:
        out = np.where(lengths > 0, c[np.minimum(s, c.size - 1)], 0).astype(np.uint8)
        return out.view("S1")
    offsets = np.arange(width, dtype=s.dtype)
    cells = np.take(c, s[:, None] + offsets, mode="clip")   # clip: past the end is masked
    cells[offsets >= lengths[:, None]] = 0
    return np.ascontiguousarray(cells).view(f"S{width}").ravel()


def _regular(delims, begins, stops, ncols):
    """Delimiters as an array (lines, ncols - 1) if every line has ``ncols - 1`` and none is
    blank (the usual file), else ``None``.

    Checked per line, not per delimiter: the sorted delimiters cut into consecutive chunks of
    ``ncols - 1``, each inside its own line, give every line at least ``ncols - 1``; as many
    as lines times ``ncols - 1`` in all, exactly that many.
    """
    if ncols < 2 or delims.size != begins.size * (ncols - 1):
        return None
    D = delims.reshape(-1, ncols - 1)
    if (D[:, 0] < begins).any() or (D[:, -1] >= stops).any():
        return None
    if ((stops - begins) == ncols - 1).any():      # a line of delimiters only: blank
        return None
    return D


def _split_lines(delims, begins, stops, ends, ncols, numbers, path):
    """Rows to keep (not blank) and their delimiters; raise at a row of the wrong length."""
    counts = np.diff(np.concatenate([[0], np.searchsorted(delims, ends)]))
    blank = (stops - begins) == counts
    bad = ~blank & (counts != ncols - 1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(where(path, int(numbers[i])) + f"{int(counts[i]) + 1} cells "
                         f"but the header has {ncols} columns")
    keep = ~blank
    D = (delims[np.repeat(keep, counts)] if not keep.all() else delims).reshape(-1, ncols - 1)
    return keep, D


def _scan(data, start, ncols, delimiter, path, first_line):
    """Columns and lines of the unquoted data in ``buf[start:]`` (blocks end at newlines)."""
    buf = np.frombuffer(data, dtype=np.uint8)
    parts, lines, line0, pos = [[] for _ in range(ncols)], [], first_line, start
    while pos < buf.size:
        stop = min(pos + _BLOCK, buf.size)
        if stop < buf.size:
            newline = data.find(b"\n", stop - 1)
            stop = buf.size if newline < 0 else newline + 1
        c = buf[pos:stop]
        ends = np.flatnonzero(c == _NEWLINE)
        if not ends.size or ends[-1] != c.size - 1:
            ends = np.append(ends, c.size)          # last line without a newline
        begins = np.concatenate([[0], ends[:-1] + 1])
        stops = ends - ((ends > begins) & (c[np.maximum(ends - 1, 0)] == _CR))
        delims = np.flatnonzero(c == delimiter).astype(np.int32)   # blocks are < 2 GB
        numbers = line0 + np.arange(ends.size)
        D = _regular(delims, begins, stops, ncols)
        if D is None:
            keep, D = _split_lines(delims, begins, stops, ends, ncols, numbers, path)
        else:
            keep = slice(None)
        b, e_line = begins[keep], stops[keep]
        padded = bool(((c == _SPACE) | (c == _TAB)).any())     # else nothing to strip
        starts = np.empty((b.size, ncols), dtype=np.int32)
        starts[:, 0], starts[:, 1:] = b, D + 1
        widths = np.empty_like(starts)
        widths[:, :-1] = D - starts[:, :-1]
        widths[:, -1] = e_line - starts[:, -1]
        single = (widths == 1).all(0) if not padded else np.zeros(ncols, dtype=bool)
        # one gather for the first byte of every cell: what one-byte columns are made of
        # (clipped: an empty last cell of a file without a final newline starts at its end)
        first = np.take(c, starts, mode="clip") if single.any() else None
        for j in range(ncols):
            if single[j]:
                parts[j].append(first[:, j].view("S1"))
                continue
            s, e = starts[:, j].copy(), starts[:, j] + widths[:, j]
            if padded:
                _strip(c, s, e)
            parts[j].append(_gather(c, s, e))
        lines.append(numbers[keep])
        line0 += ends.size
        pos = stop
    if not lines:
        return [np.array([], dtype="S1") for _ in range(ncols)], np.array([], dtype=np.int64)
    return [np.concatenate(p) for p in parts], np.concatenate(lines)


def _read_quoted(text, delimiter, path):
    """Header, rows and their lines of a quoted CSV text, with Python's csv module."""
    reader = csv.reader(io.StringIO(text, newline=""), delimiter=delimiter)
    header, header_line, rows, lines = None, 1, [], []
    for record in reader:
        line = reader.line_num
        cells = [cell.strip() for cell in record]
        if not any(cells):
            continue
        if header is None:
            header, header_line = cells, line
            for position, name in enumerate(header, start=1):
                if not name:
                    raise InputError(where(path, line) + f"header cell {position} is empty")
            continue
        if len(cells) != len(header):
            raise InputError(where(path, line) + f"{len(cells)} cells but the header has "
                             f"{len(header)} columns")
        rows.append(cells)
        lines.append(line)
    return header, header_line, rows, lines


def _encode(cells):
    """A list of str as a byte array (dtype ``S``)."""
    if not cells:
        return np.array([], dtype="S1")
    return np.char.encode(np.array(cells, dtype=str), "utf-8")


def _skip_qualtrics(header, rows, lines, path, notes):
    """Drop Qualtrics' question-text and ImportId rows (rows 2 and 3 of its exports)."""
    if len(rows) >= 2 and sum(cell.startswith('{"ImportId"') for cell in rows[1]) * 2 > len(
            header):
        notes.append(f"{path}: Qualtrics export: skipped its question-text row {lines[0]} and "
                     f"ImportId row {lines[1]}")
        return rows[2:], lines[2:]
    return rows, lines


def _content(name):
    """The bytes of file ``name``: mapped into memory (``mmap``, read-only) rather than
    copied, except where it cannot be mapped: an empty file, a pipe (``<(...)``,
    ``/dev/stdin``), a special file; those are read.

    A mapping shares the system's cached pages of the file: no copy of the file and none of
    the page faults of a fresh buffer its size (about 0.1 s of CPU for 100 MB). The result
    has what the reader uses of ``bytes`` (slices, ``find``, ``len``, the buffer).
    """
    with open(name, "rb") as handle:
        try:
            return mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
        except (ValueError, OSError):    # empty (ValueError), a pipe or a device (OSError)
            return handle.read()


def read_table(path, *, fast=True):
    """Read the CSV file at ``path`` into a :class:`Table`.

    Parameters
    ----------
    path : str or os.PathLike
        File to read (UTF-8, with or without a byte-order mark; ``,`` or ``;`` delimited).
    fast : bool, optional
        Try the fast path for the usual layout first (default True); False: the careful
        paths only (the same table, slower; for tests).

    Returns
    -------
    Table
        Header, byte columns, line of each row, notes.

    Raises
    ------
    InputError
        If the file is missing, a folder, not UTF-8, empty, has an empty header name, or a row
        with more or fewer cells than the header.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "s.csv")
    >>> _ = open(p, "w").write("id ,Q1\\n\\na, 3\\nb,\\n")
    >>> t = read_table(p)
    >>> t.header, [c.tolist() for c in t.columns], t.lines.tolist()
    (['id', 'Q1'], [[b'a', b'b'], [b'3', b'']], [3, 4])
    """
    name = os.fspath(path)
    try:
        data = _content(name)
    except FileNotFoundError:
        raise InputError(where(name) + "no such file") from None
    except IsADirectoryError:
        raise InputError(where(name) + "is a directory, not a CSV file") from None
    notes, digits = [], None
    if data[:len(_BOM)] == _BOM:
        data = data[len(_BOM):]
        notes.append(f"{name}: removed a UTF-8 byte-order mark")
    buf = np.frombuffer(data, dtype=np.uint8)
    if buf.size and buf.max() >= 128:
        try:
            str(data, "utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(where(name) + f"not UTF-8 text (byte {exc.start}); save it as "
                             "CSV UTF-8") from None
    if re.search(rb"\S", data) is None:      # empty, or white space only
        raise InputError(where(name) + "the file is empty")
    lead = re.match(rb"[\r\n]*", data).end()
    newline = data.find(b"\n", lead)
    first = data[lead:len(data) if newline < 0 else newline]
    first = first.decode("utf-8").rstrip("\r")
    delimiter = ";" if first.count(";") > first.count(",") else ","
    if delimiter != ",":
        notes.append(f"{name}: read with {delimiter!r} as the delimiter")
    if data.find(b'"') >= 0:
        header, header_line, rows, lines = _read_quoted(str(data, "utf-8"), delimiter, name)
        rows, lines = _skip_qualtrics(header, rows, lines, name, notes)
        columns = [_encode(list(col)) for col in zip(*rows)] if rows else [
            np.array([], dtype="S1") for _ in header]
        lines = np.array(lines, dtype=np.int64)
    else:
        header_line = data[:lead].count(b"\n") + 1
        header = _split_header(first, delimiter, name, header_line)
        body = len(data) if newline < 0 else newline + 1
        quick = scan_digits(data, body, len(header), ord(delimiter), header_line + 1) \
            if fast else None
        if quick is not None:
            columns, lines, digits = quick
        else:
            columns, lines = _scan(data, body, len(header), ord(delimiter), name,
                                   header_line + 1)
    for note in notes:
        log.warning(note)
    lines = lines.astype(line_dtype(int(lines[-1]) if lines.size else 0), copy=False)
    return Table(name, header, columns, lines, notes, header_line, digits)
