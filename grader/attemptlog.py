"""The self-check attempt log: written by ``check()``, read (as hostile input) when grading.

Each ``check`` call appends one line per question it checked to ``<lab>.checklog`` in the
folder of the self-check file, which is the notebook's folder (the handout keeps the two side
by side, and Jupyter starts a notebook's kernel there), to be handed in with the notebook. A line holds exactly::

    {"t": "2026-12-15T13:05:00Z", "q": "q1", "passed": 2, "cases": 3, "src": "3f2a9c01b7de"}

the time (UTC, to the second), the question, how many public cases passed out of how many,
and the first 12 hex digits of the SHA-256 of the checked function's source text (empty when
the function was missing, or for a question on a variable). Nothing else: no name, no path,
no host, no code. The file stops growing at ``MAX_LOG_BYTES``, and writing it never
makes ``check`` fail (a read-only folder just means no log).

Reading trusts nothing: at most ``MAX_LOG_BYTES`` are read, every line is parsed on its
own and kept only if it has exactly these fields with valid values (a known question, a
count no larger than the cases, a time that parses); the rest are counted as rejected.
Nothing in a log is ever used for a score.

Examples
--------
>>> text = '{"t": "2026-12-15T13:05:00Z", "q": "q1", "passed": 2, "cases": 3, "src": "ab12"}\\n'
>>> parse_log(text.encode() + b"[[[not json\\n", {"q1"}).entries[0]["passed"]
2
>>> parse_log(text.encode() + b"[[[not json\\n", {"q1"}).rejected
1
"""

import hashlib
import inspect
import json
import os
import re
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

__all__ = ["LOG_SUFFIX", "MAX_LOG_BYTES", "MAX_CASES", "ParsedLog", "source_hash", "log_line",
           "log_folder", "record_attempts", "parse_log"]

LOG_SUFFIX = ".checklog"
MAX_LOG_BYTES = 256 * 1024
MAX_CASES = 10_000
FIELDS = {"t", "q", "passed", "cases", "src"}
HASH_RE = re.compile(r"^[0-9a-f]{0,64}$")
NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,63}$")


def source_hash(obj):
    """Return 12 hex digits of the SHA-256 of a function's source (empty when there is none).

    Parameters
    ----------
    obj : object
        The student's function; for anything else, or a function whose source cannot be
        found, the hash is of its compiled code, or empty.

    Returns
    -------
    str
    """
    if not callable(obj):
        return ""
    try:
        text = inspect.getsource(obj)
    except (OSError, TypeError):
        code = getattr(obj, "__code__", None)
        text = code.co_code.hex() + repr(code.co_consts) if code is not None else ""
    return hashlib.sha256(text.encode("utf-8", "replace")).hexdigest()[:12] if text else ""


def log_line(question, passed, cases, src, when):
    """Return one log line (with its newline).

    Parameters
    ----------
    question : str
    passed, cases : int
        Public cases passed, and checked.
    src : str
        :func:`source_hash` of the function.
    when : datetime
        Aware time of the check.

    Returns
    -------
    str
    """
    stamp = when.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    return json.dumps({"t": stamp, "q": question, "passed": int(passed), "cases": int(cases),
                       "src": src}) + "\n"


def log_folder(checks=None):
    """Return the folder of the log: that of the self-check file when it is named, else ``.``.

    Parameters
    ----------
    checks : str, optional
        The self-check file given to ``check``; ``GRADER_CHECKS`` is used when omitted.

    Returns
    -------
    Path
    """
    path = checks or os.environ.get("GRADER_CHECKS")
    return Path(path).parent if path else Path(".")


def record_attempts(lab, results, namespace, folder=".", when=None):
    """Append the outcome of one ``check`` call to ``<folder>/<lab>.checklog``.

    Parameters
    ----------
    lab : str
        Lab name (from the self-check file).
    results : list of dict
        The checked questions (``name``, ``function``, ``status``, ``cases``).
    namespace : dict
        Where the student's functions live.
    folder : str or Path
        The notebook's folder (the working folder by default).
    when : datetime, optional
        Now (UTC) by default.

    Returns
    -------
    bool
        True when the lines were written; False when the log is full or cannot be written.
    """
    when = when or datetime.now(timezone.utc)
    lines = []
    for q in results:
        cases = q.get("cases", [])
        passed = sum(1 for c in cases if c.get("passed"))
        src = source_hash(namespace.get(q["function"])) if q["status"] != "missing" else ""
        lines.append(log_line(q["name"], passed, len(cases), src, when))
    text = "".join(lines)
    path = Path(folder) / f"{Path(str(lab)).name}{LOG_SUFFIX}"
    try:
        size = path.stat().st_size if path.exists() else 0
        if size + len(text.encode("utf-8")) > MAX_LOG_BYTES:
            return False
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(text)
    except OSError:
        return False
    return True


@dataclass
class ParsedLog:
    """What could be read from a log.

    Attributes
    ----------
    entries : list of dict
        Valid lines in file order (``t`` as a datetime, ``q``, ``passed``, ``cases``, ``src``).
    rejected : int
        Lines that were not valid log lines.
    truncated : bool
        The file was larger than ``MAX_LOG_BYTES``; only its beginning was read.
    """

    entries: list = field(default_factory=list)
    rejected: int = 0
    truncated: bool = False


def _entry(line, questions):
    try:
        obj = json.loads(line)
    except (ValueError, RecursionError):
        return None
    if not isinstance(obj, dict) or set(obj) != FIELDS:
        return None
    t, q, passed, cases, src = (obj[k] for k in ("t", "q", "passed", "cases", "src"))
    if not (isinstance(q, str) and NAME_RE.match(q) and q in questions):
        return None
    if not (type(passed) is int and type(cases) is int and 0 <= passed <= cases <= MAX_CASES):
        return None
    if not (isinstance(src, str) and HASH_RE.match(src) and isinstance(t, str) and len(t) <= 40):
        return None
    try:
        when = datetime.strptime(t, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=timezone.utc)
    except ValueError:
        return None
    return {"t": when, "q": q, "passed": passed, "cases": cases, "src": src}


def parse_log(data, questions):
    """Parse log bytes totally: never raises, bounded in size.

    Parameters
    ----------
    data : bytes
        At most ``MAX_LOG_BYTES`` are looked at.
    questions : set of str
        The lab's question names (lines about other names are rejected).

    Returns
    -------
    ParsedLog
    """
    out = ParsedLog(truncated=len(data) > MAX_LOG_BYTES)
    text = data[:MAX_LOG_BYTES].decode("utf-8", "replace")
    lines = text.split("\n")
    if out.truncated:
        lines = lines[:-1]  # the cut may split the last line
    for line in lines:
        if not line.strip():
            continue
        entry = _entry(line, questions)
        if entry is None:
            out.rejected += 1
        else:
            out.entries.append(entry)
    return out
