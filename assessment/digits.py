"""The fast path of :mod:`assessment.table`: key cells, then one-digit answers, every line alike.

One job: recognise the usual survey file — no quotes, no spaces around cells, no blank lines, every line
``key, …, key, d, d, …, d`` with the same number of one-digit answers at its end — and cut it
into the same byte columns as the careful reader (:func:`assessment.table.read_table` with
``fast=False``), in a few whole-array operations: one search for the newlines, one gather of
each line's fixed-width tail of answers, one of its key cells. Anything else (a text answer,
an empty or two-digit cell, a space to strip, a ``\\r``, a row of another length) makes
:func:`scan_digits` return ``None`` and the careful reader reads the file, so that its messages
(file, row, column) are the only ones a user ever sees; ``tests/test_assessment_fastread.py``
checks that both readers give the same table.
"""

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = ["scan_digits", "ByteColumns", "line_dtype"]

_NEWLINE, _ZERO = 10, 48
_PADDING = (9, 32)              # tab and space: the careful reader strips them off cells


def line_dtype(last):
    """The type of the rows' file line numbers up to ``last``: 4 bytes while they fit (8 MB
    less written on 2 M rows than ``int64``), the same for every reader of a file.

    Examples
    --------
    >>> line_dtype(2_000_001), line_dtype(2**31)
    (dtype('int32'), dtype('int64'))
    """
    return np.dtype(np.int32 if last < 2**31 else np.int64)


def _every_window(buf, width):
    """All ``buf.size - width + 1`` windows of ``width`` bytes of ``buf``, without a copy, as
    one ``V{width}`` item each: numpy copies a gathered item whole, about twice as fast as a
    row of a strided (windows, width) byte view."""
    return np.ndarray(shape=(buf.size - width + 1,), dtype=f"V{width}", buffer=buf,
                      strides=(1,))


def _windows(buf, starts, width):
    """``buf[s:s + width]`` for each start, as an (n, width) array; zeros past the end.

    Each line is one item of :func:`_every_window`, so that numpy copies whole lines instead
    of gathering every byte by index; the rows that reach past the end of ``buf`` (only the
    last lines can) come from a padded copy of its last bytes.
    """
    n = starts.size
    if width == 0 or n == 0:
        return np.zeros((n, width), dtype=np.uint8)
    limit = buf.size - width                  # rows starting after it reach past the end
    cut = int(np.searchsorted(starts, limit, side="right"))   # starts increase
    if cut == n:
        return _every_window(buf, width)[starts].view(np.uint8).reshape(n, width)
    low = int(starts[cut])
    rest = np.concatenate([buf[low:], np.zeros(width, dtype=np.uint8)])
    out = np.empty((n, width), dtype=np.uint8)
    if cut:
        out[:cut] = _every_window(buf, width)[starts[:cut]].view(np.uint8).reshape(cut, width)
    out[cut:] = _every_window(rest, width)[starts[cut:] - low].view(np.uint8).reshape(
        n - cut, width)
    return out


@lru_cache(maxsize=None)
def _masks(width):
    """The ``width + 1`` masks of :func:`_blank_past` (row L: ones before L), one
    ``V{width}`` item each (made once per width, read-only)."""
    masks = np.tri(width + 1, width, -1, dtype=np.uint8).view(f"V{width}").ravel()
    masks.flags.writeable = False
    return masks


def _blank_past(rows, lengths):
    """Zero the bytes of each row past its length (in place): a shorter cell of an ``S``
    column is padded with zeros.

    The 0/1 mask of each row is gathered whole from a table of the ``width + 1`` possible
    masks (one ``V{width}`` item each), a third of the time of a broadcast comparison whose
    inner loop is only a row of a few bytes long.
    """
    n, width = rows.shape
    if not width:
        return
    mask = _masks(width)[lengths].view(np.uint8).reshape(n, width)
    np.multiply(rows, mask, out=rows)


def _cells(buf, begins, bounds, j, keys):
    """Byte column ``j`` of the key region: cells ``[bounds[j], bounds[j + 1])``;
    ``keys`` are the lines' key windows (:func:`_keys`), whose first bytes are the first
    column's (copied from them, not gathered from the file again)."""
    start = bounds[j] + (j > 0)                # past the delimiter before it
    lengths = bounds[j + 1] - start
    width = int(lengths.max(initial=0))
    if width == 0:
        return np.zeros(begins.size, dtype="S1")
    rows = np.ascontiguousarray(keys[:, :width]) if j == 0 else _windows(
        buf, begins + start, width)
    if int(lengths.min()) < width:             # (cells all as wide need no blanking)
        _blank_past(rows, lengths)
    return rows.view(f"S{width}").ravel()


def _padded_edge(keys, at_delimiter, key_length):
    """Whether a key cell begins or ends with a space or a tab (inner ones, as in
    ``Fall 2008``, are the cell's own)."""
    pad = np.zeros(keys.shape, dtype=bool)
    for b in _PADDING:
        pad |= keys == b
    if not pad.any():
        return False
    n, width = keys.shape
    edge = np.zeros((n, width + 2), dtype=bool)          # a boundary on either side
    edge[:, 0] = True
    edge[:, 1:-1] = at_delimiter
    edge[np.arange(n), key_length + 1] = True
    return bool((pad & (edge[:, :-2] | edge[:, 2:])).any())


def _tail_length(first, delimiter, ncols):
    """How many cells at the end of the first line are one digit (the answers)."""
    cells = first.split(bytes([delimiter]))
    if len(cells) != ncols:
        return 0
    q = 0
    for cell in reversed(cells):
        if len(cell) != 1 or not 48 <= cell[0] <= 57:
            break
        q += 1
    return q if q < ncols else 0             # at least one key cell before them


_CHUNK = 1 << 20
"""Bytes of the file per chunk of whole lines: a chunk's temporaries (its lines' tails, keys
and delimiters) stay in the processor's cache instead of being arrays as long as the file."""


def _line_bounds(buf, pos, stop, end):
    """Begin and end (its newline, or ``end``) of each line of ``buf[pos:stop]``."""
    ends = np.flatnonzero(buf[pos:stop] == _NEWLINE)
    if stop == end:                      # the last line: its final newlines were cut off
        ends = np.append(ends, stop - pos)
    ends += pos
    begins = np.empty_like(ends)
    begins[0], begins[1:] = pos, ends[:-1] + 1
    return begins, ends


def _answers(buf, ends, delimiter, values):
    """The values of each line's tail of delimiter-digit pairs into ``values``; False if a
    tail is not such pairs.

    Read as a big-endian 16-bit word, a pair is ``256 * delimiter + digit``: less the pair of
    the delimiter and ``"0"``, it is the digit's value, 0 to 9, and any other pair (another
    mark, a byte that is not a digit) comes out above 9 (modulo 2**16), so that one maximum
    checks every pair.
    """
    width = 2 * values.shape[1]
    tail = _every_window(buf, width)[ends - width]
    digits = np.subtract(tail.view(">u2").reshape(values.shape), 256 * delimiter + _ZERO,
                         dtype=np.uint16)
    if int(digits.max()) > 9:
        return False
    values[...] = digits
    return True


def _keys(buf, begins, key_length, p, delimiter):
    """The ``p`` key cells of each line ``[begin, begin + key_length)`` as byte columns, or
    ``None`` if a line has not ``p - 1`` delimiters there or a cell has a space at an edge."""
    width = int(key_length.max())
    # windows a power of two wide: a delimiter's row and column are a shift and a mask
    shift = max(width - 1, 0).bit_length()
    keys = _windows(buf, begins, 1 << shift)
    _blank_past(keys, key_length)
    at_delimiter = keys == delimiter
    # row-major positions of the delimiters: p - 1 in every row if there are n (p - 1) in
    # all and the first and last of each consecutive p - 1 are in the same row, that row
    # (checked on the positions, not by a sum along rows, slow on a few bytes a row)
    flat = np.flatnonzero(at_delimiter)
    n = begins.size
    if flat.size != n * (p - 1):
        return None
    if p > 1:
        row = (flat >> shift).reshape(n, p - 1)
        number = np.arange(n)
        if (row[:, 0] != number).any() or (row[:, -1] != number).any():
            return None
    if _padded_edge(keys, at_delimiter, key_length):
        return None
    # a row per bound (each cell's are then contiguous, not a column of every line's)
    bounds = np.empty((p + 1, n), dtype=np.int64)
    bounds[0], bounds[-1] = 0, key_length
    bounds[1:-1] = (flat & ((1 << shift) - 1)).reshape(n, p - 1).T
    return [_cells(buf, begins, bounds, j, keys) for j in range(p)]


class ByteColumns(Sequence):
    """The byte columns of a table the fast path read: its key columns, and each answer
    column's one-byte cells made from the answers' values when it is first asked for.

    The report takes the values (``Table.digits``), not the cells, unless a value is outside
    the scale (:func:`assessment.answers.convert_columns` then reads the cells, and names the
    first such): made up front, the cells were a pass over the whole answer matrix into a
    copy of it (42 MB of fresh pages on the benchmark survey).

    Parameters
    ----------
    keys : list of numpy.ndarray
        The byte columns before the answers.
    values : numpy.ndarray of uint8, shape (rows, q)
        The values 0 to 9 of the q answer columns that follow them.
    """

    def __init__(self, keys, values):
        self._keys, self._values, self._cells = keys, values, {}

    def __len__(self):
        return len(self._keys) + self._values.shape[1]

    def __getitem__(self, j):
        if isinstance(j, slice):
            return [self[i] for i in range(len(self))[j]]
        j = range(len(self))[j]                  # from the end if negative; IndexError past it
        if j < len(self._keys):
            return self._keys[j]
        if j not in self._cells:
            self._cells[j] = (self._values[:, j - len(self._keys)] + np.uint8(_ZERO)).view("S1")
        return self._cells[j]


def _put(column, cells, n, most):
    """``cells`` written into rows ``n`` on of a byte column made for ``most`` rows (made, or
    made wider and its ``n`` rows so far copied, when ``cells`` are wider than it): the
    chunks' cells without a list of them and their concatenation (a copy of every key)."""
    if column.size < most or column.itemsize < cells.itemsize:
        wider = np.empty(most, dtype=f"S{max(cells.itemsize, column.itemsize)}")
        wider[:n] = column[:n]
        column = wider
    column[n:n + cells.size] = cells
    return column


def scan_digits(data, start, ncols, delimiter, first_line):
    """The byte columns of an unquoted body in the usual layout, or ``None``.

    Parameters
    ----------
    data : bytes
        The whole file (without a byte-order mark).
    start : int
        Offset of the first data line (just after the header's newline).
    ncols : int
        Number of header columns.
    delimiter : int
        The delimiter byte (``ord(",")`` or ``ord(";")``).
    first_line : int
        File line number of the first data line.

    Returns
    -------
    tuple or None
        ``(columns, lines, digits)``: the byte columns as :func:`assessment.table.read_table`
        gives them (a :class:`ByteColumns`), the file line of each row, and
        ``(first, values)`` with ``values`` the (rows, q) ``uint8`` values (0 to 9) of the q
        answer columns starting at column ``first`` (for
        :func:`assessment.answers.integer_answers` to take as they are). ``None`` if any
        line is not in the layout.

    Notes
    -----
    The body is read a chunk of whole lines (``_CHUNK`` bytes) at a time, so that each
    step works in the cache; the answers' values go straight into one array made for the
    whole file (sized for the most lines it could hold; pages never written cost no
    memory).

    Examples
    --------
    >>> columns, lines, (first, values) = scan_digits(b"id,Q1,Q2\\na,3,4\\nbb,5,1\\n", 9, 3,
    ...                                               ord(","), 2)
    >>> [c.tolist() for c in columns], lines.tolist(), first, values.tolist()
    ([[b'a', b'bb'], [b'3', b'5'], [b'4', b'1']], [2, 3], 1, [[3, 4], [5, 1]])
    >>> scan_digits(b"id,Q1\\na,3\\nb,x\\n", 6, 2, ord(","), 2) is None
    True
    """
    end = len(data)
    while end > start and data[end - 1] == _NEWLINE:     # final newline(s): no row there
        end -= 1
    if end <= start:
        return None
    first_end = data.find(b"\n", start, end)
    q = _tail_length(data[start:end if first_end < 0 else first_end], delimiter, ncols)
    if q == 0:
        return None
    p = ncols - q
    buf = np.frombuffer(data, dtype=np.uint8, count=end)
    most = (end - start) // (2 * q + 1) + 1          # a line holds at least its tail
    values = np.empty((most, q), dtype=np.uint8)
    keys = [np.empty(0, dtype="S1")] * p
    pos, n = start, 0
    while pos < end:
        stop = min(pos + _CHUNK, end)
        if stop < end:
            newline = data.find(b"\n", stop - 1, end)
            stop = end if newline < 0 else newline + 1
        begins, ends = _line_bounds(buf, pos, stop, end)
        key_length = ends - 2 * q - begins           # the keys, up to the delimiter before Q1
        if int(key_length.min()) < 0:
            return None
        m = ends.size
        if not _answers(buf, ends, delimiter, values[n:n + m]):
            return None
        cells = _keys(buf, begins, key_length, p, delimiter)
        if cells is None:
            return None
        for j, column in enumerate(cells):
            keys[j] = _put(keys[j], column, n, most)
        n += m
        pos = stop
    values = values[:n]
    columns = ByteColumns([column[:n] for column in keys], values)
    lines = np.arange(first_line, first_line + n, dtype=line_dtype(first_line + n))
    return columns, lines, (p, values)
