r"""Writing results: atomic files, gradebook CSV, the all-in-one JSON, Gradescope JSON.

Examples
--------
>>> safe_name("Jane Doe_12345")
'Jane_Doe_12345-ca0892'
>>> safe_name("alice")
'alice'
>>> safe_name("Jane_Doe_12345-ca0892")
'Jane_Doe_12345-ca0892-ca819a'
>>> print(printable("alice\x1b[2J.ipynb"))
alice\x1b[2J.ipynb
"""

import csv
import hashlib
import io
import json
import logging
import os
import re
import tempfile

from .feedback import question_text
from .manual_results import PENDING, gradescope_manual, manual_cells, manual_header
from .spreadsheet import safe_cell

__all__ = ["atomic_write", "safe_name", "gradebook_csv", "gradebook_rows", "gradescope_results",
           "GRADEBOOK_FIELDS", "printable", "TerminalFormatter"]

GRADEBOOK_FIELDS = ("student", "total", "max", "status", "message")
SUFFIX_RE = re.compile(r"-[0-9a-f]{6}$")
CONTROL_RE = re.compile("[\x00-\x1f\x7f-\x9f\u200e\u200f\u202a-\u202e\u2066-\u2069]")
"""Terminal control characters (escape sequences, C1 codes) and bidirectional overrides."""


def printable(text):
    """Return ``text`` with terminal control characters written out as ``\\xNN`` / ``\\uNNNN``.

    Parameters
    ----------
    text : str
        A line for the terminal, holding file names and identities.

    Returns
    -------
    str
        The line, safe to print as it is (lone surrogates escaped too).
    """
    text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return CONTROL_RE.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


class TerminalFormatter(logging.Formatter):
    """A log formatter whose lines cannot carry escape sequences from file names or identities."""

    def format(self, record):
        """Format the record, then neutralise it with :func:`printable`."""
        return printable(super().format(record))


def atomic_write(path, text):
    """Write ``text`` to ``path`` atomically (temporary file, fsync, rename).

    Parameters
    ----------
    path : str or Path
    text : str
    """
    path = os.fspath(path)
    folder = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=".part")
    try:
        # backslashreplace: a stray surrogate cannot make the write (and the batch) fail
        with os.fdopen(fd, "w", encoding="utf-8", errors="backslashreplace", newline="") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def safe_name(student):
    """Return a file-name-safe, collision-free version of a student identity.

    A name that needs no change is kept, unless it ends the way changed names do
    (``-`` and six hexadecimal digits): then it gets its own suffix too, so no identity
    can take the file of another.
    """
    clean = re.sub(r"[^A-Za-z0-9_.-]", "_", student).strip(".") or "student"
    if clean == student and not SUFFIX_RE.search(student):
        return clean
    return f"{clean}-{hashlib.sha1(student.encode('utf-8', 'backslashreplace')).hexdigest()[:6]}"


def _num(x):
    return "" if x is None else f"{x:g}"   # None: ungradable, no score (not a zero)


def gradebook_csv(results, lab):
    """Return the gradebook: one row per student, points per question, total, max, status.

    Parameters
    ----------
    results : list of dict
        Sorted by student.
    lab : grader.exercise.Lab

    Returns
    -------
    str
    """
    return gradebook_rows(results, [q.name for q in lab.questions], [m.name for m in lab.manual])


def gradebook_rows(results, names, manual=()):
    """Return the gradebook CSV text for question ``names`` (see :func:`gradebook_csv`).

    Parameters
    ----------
    results : list of dict
        Sorted by student (combined results when ``manual`` is not empty).
    names : list of str
        Question names, in the lab's order.
    manual : list of str
        Hand-marked questions: their columns (``pending`` until marked) and the
        ``autograded`` and ``manual`` parts come before ``total``.

    Returns
    -------
    str
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    manual = list(manual)
    writer.writerow(["student"] + names + (manual_header(manual) if manual else [])
                    + ["total", "max", "status", "message"])
    for r in results:
        scores = {q["name"]: q["score"] for q in r["questions"]}
        total = PENDING if r.get("pending") and r.get("autograded_score") is not None else _num(r["score"])
        # `make demo` and instructors print the gradebook: no escape sequence survives either
        writer.writerow([safe_cell(printable(r["student"]))]
                        + [_num(scores.get(n, 0.0)) for n in names]
                        + (manual_cells(r, manual) if manual else [])
                        + [total, _num(r["max_score"]), r["status"],
                           safe_cell(printable(r["message"]))])
    return buf.getvalue()


def gradescope_results(result, lab, *, execution_time=None):
    """Return one submission's results in Gradescope's ``results.json`` format.

    One test per question and case group (public; hidden and drawn), each with the
    visibility its question declares (``grader.exercise.Question.visibility``,
    ``hidden_visibility``); the two scores of a question add up to its score, and the
    total is the submission's score, as in the gradebook. A combined result
    (:mod:`grader.manual_results`) adds one test per hand-marked question already marked; a
    pending one is left to Gradescope's own manual grading and named in ``output``.

    Parameters
    ----------
    result : dict
    lab : grader.exercise.Lab
    execution_time : float, optional
        Seconds spent grading [s] (Gradescope's ``execution_time``).

    Returns
    -------
    dict
        ``score``, ``output``, ``visibility``, ``tests`` (``name``, ``score``, ``max_score``,
        ``status``, ``output``, ``visibility``), feedback under the reveal policy.
    """
    tests = []
    for q in result["questions"]:
        question = lab.question(q["name"])
        tests.extend(_group_tests(q, question))
    output = f"{result['status']}: {result['message']}" if result["message"] else result["status"]
    score = result["score"]
    if "manual" in result:  # marked questions are tests; a pending one is none (never a 0)
        manual_tests, marked, note = gradescope_manual(result, [m.describe() for m in lab.manual])
        tests.extend(manual_tests)
        auto = result["autograded_score"]
        score = None if auto is None else round(auto + marked, 4)
        output = "\n".join(x for x in (output, note) if x)
    out = {"score": score, "output": output, "visibility": "visible",
           "stdout_visibility": "hidden", "tests": tests}
    if execution_time is not None:
        out["execution_time"] = round(float(execution_time), 3)
    return out


def _group_tests(q, question):
    """The public and the hidden test of one question result."""
    n = len(q["cases"]) or (len(question.public) + len(question.hidden)
                            + (question.draw.n if question.draw else 0))
    n_public = len(question.public)
    public_max = round(q["points"] * n_public / n, 4) if n else 0.0
    groups = [("public", "public cases", public_max, question.visibility),
              ("hidden", "hidden cases", round(q["points"] - public_max, 4), question.hidden_visibility)]
    tests = []
    public_score = 0.0
    # the question's own score (credit rule, forbidden calls) split in proportion to the cases
    # passed, so neither part is negative and the two add up to the question's score
    passed_all = sum(c["passed"] for c in q["cases"])
    for group, label, max_score, visibility in groups:
        if max_score <= 0:
            continue
        cases = [c for c in q["cases"] if c["group"] == group]
        passed = sum(c["passed"] for c in cases)
        if group == "public":
            score = public_score = round(q["score"] * passed / passed_all, 4) if passed_all else 0.0
        else:
            score = round(q["score"] - public_score, 4)
        part = dict(q, cases=cases, score=score, points=max_score,
                    reason=q["reason"] if not q["cases"] else f"{passed} of {len(cases)} {label} correct")
        tests.append({"name": f"{q['name']}: {q['function']} ({label})", "score": score,
                      "max_score": max_score, "status": "passed" if score >= max_score else "failed",
                      "output": question_text(part, hint=question.hint), "visibility": visibility})
    return tests


_FLAT = json.JSONEncoder(ensure_ascii=False, sort_keys=True)
"""Encoder of the one-line parts: without ``indent``, the standard library encodes in C."""


def dumps(obj):
    """Serialise deterministically: sorted keys, one key or item a line, flat lists on one line.

    A list or tuple none of whose items is a list, tuple or dict (a signal, a row of
    numbers) is written on one line by the C encoder. ``json.dumps`` with ``indent``
    encodes in pure Python, about 1 us a number, and puts each on a line of its own: a
    batch of a lab whose cases take long signals (up to ``grader.feedback.MAX_STORED``
    numbers a value are stored) spent seconds there, in the results files and grades.json.

    Parameters
    ----------
    obj : object
        What ``json.dumps`` accepts.

    Returns
    -------
    str
        JSON text ending in a newline; ``json.loads`` of it equals ``json.loads`` of
        ``json.dumps(obj)``.

    Examples
    --------
    >>> print(dumps({"b": [1, 2.5], "a": {"c": [[1, 2], [3]], "d": []}}), end="")
    {
     "a": {
      "c": [
       [1, 2],
       [3]
      ],
      "d": []
     },
     "b": [1, 2.5]
    }
    """
    parts = []
    _dump(obj, 0, parts)
    parts.append("\n")
    return "".join(parts)


_NESTING = frozenset((list, tuple, dict))


def _dump(obj, depth, parts):
    pad = "\n" + " " * (depth + 1)
    if isinstance(obj, dict) and obj:
        parts.append("{")
        for i, key in enumerate(sorted(obj)):
            # json's rule for keys: strings as they are, numbers, booleans and None as text
            name = key if isinstance(key, str) else _FLAT.encode(key)
            parts.append(("," if i else "") + pad + _FLAT.encode(name) + ": ")
            _dump(obj[key], depth + 1, parts)
        parts.append(pad[:-1] + "}")
    elif isinstance(obj, (list, tuple)) and not _NESTING.isdisjoint(map(type, obj)):
        parts.append("[")
        for i, item in enumerate(obj):
            parts.append(("," if i else "") + pad)
            _dump(item, depth + 1, parts)
        parts.append(pad[:-1] + "]")
    else:
        parts.append(_FLAT.encode(obj))
