"""Collecting submissions: notebooks, folders and zips of LMS downloads.

Student identity comes only from where the instructor's download put a file:

- Canvas downloads (``doejane_12345_67890_lab1.ipynb``, ``doejane_LATE_12345_...``, or
  ``..._lab1.zip`` when the student uploaded a zip) give ``doejane_12345``;
- Moodle downloads (``Jane Doe_12345_assignsubmission_file_/lab1.ipynb``) give
  ``Jane Doe_12345``;
- a file inside a per-student sub-folder of a given folder gets the sub-folder's name;
- otherwise the file name without ``.ipynb`` (or ``.zip``).

A zip named on the command line is the LMS's own archive: its member paths are that
layout. A zip found inside a folder is a student's upload: it is one submission at the
place of the zip, and the paths inside it (which the student wrote) never decide whose
it is. A backslash is an ordinary character of a file name, never a folder separator.
When two files claim one identity, each is graded under ``identity/1``, ``identity/2``
... (no file name holds a ``/``, so these names are nobody's) and the clash is reported: it
is never settled against either student.

Files are read in bounded chunks, hashed, and read again only when graded (nothing is held
in memory meanwhile); zip members are never extracted. Inside a folder, symbolic links are
skipped with a problem line (a link planted in an unpacked download could make the grader
read any file it can, the master included). A file that cannot be read is that row's
problem, never the batch's.

Examples
--------
>>> identity("doejane_LATE_12345_67890_lab1.ipynb")
'doejane_12345'
>>> identity("Jane Doe_12345_assignsubmission_file_/lab1.ipynb")
'Jane Doe_12345'
>>> identity("alice.ipynb")
'alice'
>>> identity("alice\\\\mallory.ipynb")
'alice\\\\mallory'
"""

import hashlib
import logging
import re
import zipfile
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

from .notebook import MAX_NOTEBOOK_BYTES
from .protocol import clean_text

__all__ = ["Submission", "identity", "collect", "MAX_ARCHIVE_BYTES", "MAX_ZIP_MEMBERS"]

log = logging.getLogger(__name__)
CANVAS_RE = re.compile(r"^([a-z0-9]+)_(?:late_)?(\d+)_(\d+)_.*\.(?:ipynb|zip)$", re.I)
MOODLE_RE = re.compile(r"^(.+?)_(\d+)_assignsubmission_file_?$")
SKIP_PARTS = {".ipynb_checkpoints", "__MACOSX"}
MAX_ZIP_MEMBERS = 5000
MAX_ARCHIVE_BYTES = 1 << 30
"""Most bytes decompressed from one archive's notebooks; later members are skipped."""
CHUNK = 1 << 20


@dataclass
class Submission:
    """One submitted notebook.

    Attributes
    ----------
    student : str
    source : str
        Path (or ``archive.zip:member``) for messages.
    sha256 : str
    problem : str
        Non-empty when the submission cannot be graded (unreadable, too large ...).
    data : bytes
        The content, read again from the source on each access (at most
        ``MAX_NOTEBOOK_BYTES + 1`` bytes, so a size check still sees an oversized file).
    """

    student: str
    source: str
    reader: object = field(repr=False)
    sha256: str
    problem: str = ""

    @property
    def data(self):
        """The submission's bytes (empty when it cannot be read; see ``problem``)."""
        try:
            return self.reader()
        except (OSError, zipfile.BadZipFile, RuntimeError, ValueError, NotImplementedError):
            return b""


def _text(name):
    """A path component as printable, encodable text (undecodable bytes as ``\\xNN``)."""
    try:
        return name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeEncodeError:
        return clean_text(name)


def identity(relpath):
    """Return the student identity of a notebook at ``relpath`` (see module docstring).

    Parameters
    ----------
    relpath : str
        Path relative to what the instructor named (``/`` separates folders).

    Returns
    -------
    str
    """
    parts = [_text(p) for p in PurePosixPath(str(relpath)).parts if p not in ("", "/")]
    for part in parts[:-1]:
        m = MOODLE_RE.match(part)
        if m:
            return f"{m.group(1)}_{m.group(2)}"
    m = CANVAS_RE.match(parts[-1])
    if m:
        return f"{m.group(1).lower()}_{m.group(2)}"
    if len(parts) > 1:
        return parts[0]
    name = parts[-1]
    for suffix in (".ipynb", ".zip"):
        if name.lower().endswith(suffix):
            return name[:-len(suffix)]
    return name


def _is_notebook(parts):
    return parts[-1].lower().endswith(".ipynb") and not (set(parts) & SKIP_PARTS) \
        and not parts[-1].startswith("._")


def _read_file(path):
    with open(path, "rb") as fh:
        return fh.read(MAX_NOTEBOOK_BYTES + 1)


def _read_member(path, name):
    with zipfile.ZipFile(path) as zf, zf.open(name) as fh:
        return fh.read(MAX_NOTEBOOK_BYTES + 1)


def _digest(reader):
    """SHA-256 of what ``reader`` returns, read once (bounded); raises what reading raises."""
    return hashlib.sha256(reader()).hexdigest()


def _member_readers(path, problems):
    """``[(member name, reader)]`` of the notebooks in zip ``path`` (bounded in all)."""
    out, total = [], 0
    where = _text(str(path))
    try:
        with zipfile.ZipFile(path) as zf:
            members = [m for m in zf.infolist() if not m.is_dir()]
            if len(members) > MAX_ZIP_MEMBERS:
                problems.append(f"{where}: more than {MAX_ZIP_MEMBERS} files in the archive; skipped")
                return []
            for m in sorted(members, key=lambda m: m.filename):
                parts = PurePosixPath(m.filename).parts
                if not parts or not _is_notebook(parts):
                    continue
                if m.file_size > MAX_NOTEBOOK_BYTES:
                    problems.append(f"{where}:{_text(m.filename)}: larger than {MAX_NOTEBOOK_BYTES} "
                                    "bytes; skipped")
                    continue
                total += m.file_size
                if total > MAX_ARCHIVE_BYTES:
                    problems.append(f"{where}: more than {MAX_ARCHIVE_BYTES} bytes of notebooks; "
                                    f"{_text(m.filename)} and later members skipped")
                    break
                out.append((m.filename, lambda name=m.filename: _read_member(path, name)))
    except (zipfile.BadZipFile, OSError, NotImplementedError, RuntimeError, ValueError) as exc:
        problems.append(f"{where}: not a readable zip archive ({_text(str(exc))})")
        return []
    if not out:
        problems.append(f"{where}: the archive holds no .ipynb notebook")
    return out


def _from_zip(path, problems, owner=None):
    """Entries of a zip: the LMS's layout (``owner`` None) or all of one student's upload."""
    return [(owner if owner is not None else identity(name), f"{_text(str(path))}:{_text(name)}", reader)
            for name, reader in _member_readers(path, problems)]


def _from_folder(path, problems):
    out = []
    for f in sorted(path.rglob("*")):
        rel = f.relative_to(path)
        if f.is_symlink():
            if f.is_dir() or _is_notebook(rel.parts) or f.suffix.lower() == ".zip":
                problems.append(f"{_text(str(f))}: a symbolic link; skipped (only regular files are graded)")
            continue
        if f.is_file() and _is_notebook(rel.parts):
            out.append((identity(rel.as_posix()), _text(str(f)), lambda f=f: _read_file(f)))
        elif f.is_file() and f.suffix.lower() == ".zip":
            out.extend(_from_zip(f, problems, owner=identity(rel.as_posix())))
    if not out:
        problems.append(f"{_text(str(path))}: the folder holds no .ipynb notebook")
    return out


def _submission(student, where, reader):
    try:
        return Submission(student, where, reader, _digest(reader))
    except (OSError, zipfile.BadZipFile, RuntimeError, ValueError, NotImplementedError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else type(exc).__name__
        return Submission(student, where, reader, hashlib.sha256(b"").hexdigest(),
                          f"{where}: cannot be read ({_text(why)})")


def collect(paths):
    """Read every submission under ``paths``.

    Parameters
    ----------
    paths : list of str or Path
        Notebooks, folders, or zip archives.

    Returns
    -------
    submissions : list of Submission
        Sorted by student; an unreadable file is a submission with a ``problem``.
    problems : list of str
        One line per input that yields no submission (missing path, empty folder, bad
        zip) and per identity claimed more than once.
    """
    found, problems = [], []
    for p in paths:
        path = Path(p)
        if path.is_dir():
            found.extend(_from_folder(path, problems))
        elif path.is_file() and path.suffix.lower() == ".zip":
            found.extend(_from_zip(path, problems))
        elif path.is_file() and path.suffix.lower() == ".ipynb":
            found.append((identity(path.name), _text(str(path)), lambda path=path: _read_file(path)))
        elif path.exists():
            problems.append(f"{_text(str(path))}: not a notebook (.ipynb), folder or zip archive; skipped")
        else:
            problems.append(f"{_text(str(path))}: no such file or folder")
    by_student = {}
    for student, where, reader in found:
        by_student.setdefault(student, []).append((where, reader))
    subs = []
    for student in sorted(by_student):
        entries = sorted(by_student[student], key=lambda e: e[0])
        if len(entries) == 1:
            subs.append(_submission(student, *entries[0]))
            continue
        names = [f"{student}/{k}" for k in range(1, len(entries) + 1)]
        problems.append(f"identity clash: {len(entries)} submissions claim {student!r} ("
                        + ", ".join(f"{w} as {n!r}" for (w, _), n in zip(entries, names))
                        + "): each is graded under its own name; keep the right one and regrade")
        subs.extend(_submission(name, *entry) for name, entry in zip(names, entries))
    return sorted(subs, key=lambda s: s.student), problems
