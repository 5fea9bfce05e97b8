"""Writing results: atomic files, gradebook CSV, the all-in-one JSON, Gradescope JSON.

Examples
--------
>>> safe_name("Jane Doe_12345")
'Jane_Doe_12345-ca0892'
>>> safe_name("alice")
'alice'
>>> safe_name("Jane_Doe_12345-ca0892")
'Jane_Doe_12345-ca0892-ca819a'
"""

import csv
import hashlib
import io
import json
import os
import re
import tempfile

from .feedback import question_text

__all__ = ["atomic_write", "safe_name", "gradebook_csv", "gradescope_results", "GRADEBOOK_FIELDS"]

GRADEBOOK_FIELDS = ("student", "total", "max", "status", "message")
SUFFIX_RE = re.compile(r"-[0-9a-f]{6}$")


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
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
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
    return f"{clean}-{hashlib.sha1(student.encode()).hexdigest()[:6]}"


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
    names = [q.name for q in lab.questions]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["student"] + names + ["total", "max", "status", "message"])
    for r in results:
        scores = {q["name"]: q["score"] for q in r["questions"]}
        writer.writerow([r["student"]] + [_num(scores.get(n, 0.0)) for n in names]
                        + [_num(r["score"]), _num(r["max_score"]), r["status"], r["message"]])
    return buf.getvalue()


def gradescope_results(result, lab):
    """Return one submission's results in Gradescope's ``results.json`` format.

    Parameters
    ----------
    result : dict
    lab : grader.exercise.Lab

    Returns
    -------
    dict
        ``score``, ``output``, ``visibility``, ``tests`` (``name``, ``score``, ``max_score``,
        ``status``, ``output``, ``visibility``), feedback under the reveal policy.
    """
    hints = {q.name: q.hint for q in lab.questions}
    tests = []
    for q in result["questions"]:
        tests.append({"name": f"{q['name']}: {q['function']}", "score": q["score"],
                      "max_score": q["points"],
                      "status": "passed" if q["score"] >= q["points"] else "failed",
                      "output": question_text(q, hint=hints.get(q["name"], "")),
                      "visibility": "visible"})
    output = f"{result['status']}: {result['message']}" if result["message"] else result["status"]
    return {"score": result["score"], "output": output, "visibility": "visible",
            "stdout_visibility": "hidden", "tests": tests}


def dumps(obj):
    """Serialise deterministically (sorted keys, indented)."""
    return json.dumps(obj, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
