"""CSV output that never leaves a half-written file and never overwrites unasked."""

import csv
import os
import tempfile

__all__ = ["write_csv"]


def write_csv(path, header, rows, *, overwrite=False):
    """Write ``header`` and ``rows`` to ``path`` through a temporary file renamed into place.

    Parameters
    ----------
    path : str or os.PathLike
    header : sequence of str
    rows : iterable of sequence
        Values already formatted as the caller wants them.
    overwrite : bool
        Replace an existing file (default: refuse).

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    """
    if os.path.exists(path) and not overwrite:
        raise FileExistsError(f"{path}: exists; refusing to overwrite (use overwrite)")
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(header)
            writer.writerows(rows)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
