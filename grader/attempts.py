"""Self-check attempts per student and question, from the logs handed in with the notebooks.

A log (:mod:`grader.attemptlog`) belongs to the student whose identity its file name gives
when read like a notebook's (``doejane_12345_67890_thermostat.checklog`` in a Canvas download,
a file in a Moodle or per-student folder: :func:`grader.submissions.identity`); a log whose
name gives no graded identity belongs to the one submission in the same folder, if there is
exactly one (a notebook and its log handed in side by side). Logs are read in memory, at
most ``grader.attemptlog.MAX_LOG_BYTES`` each, symbolic links skipped, and parsed
totally; they never change a score. Written for the instructor::

    OUT/attempts.csv   student, question, attempts, tries_before_pass, passed_self_check,
                       versions (distinct function sources checked), first, last
    OUT/attempts.md    questions by attempts (most tried first), logs found, lines rejected
"""

import csv
import io
import logging
import statistics
import zipfile
from collections import Counter
from pathlib import Path, PurePosixPath

from .attemptlog import LOG_SUFFIX, MAX_LOG_BYTES, parse_log
from .exports import atomic_write
from .spreadsheet import safe_cell
from .submissions import SKIP_PARTS, identity

__all__ = ["find_logs", "summarise", "attempts_csv", "attempts_markdown", "write_attempts",
           "ATTEMPT_FIELDS"]

log = logging.getLogger(__name__)
ATTEMPT_FIELDS = ("student", "question", "attempts", "tries_before_pass", "passed_self_check",
                  "versions", "first", "last")
MAX_LOGS = 5000


def _is_log(parts):
    return parts[-1].lower().endswith(LOG_SUFFIX) and not (set(parts) & SKIP_PARTS) \
        and not parts[-1].startswith("._")


def _as_notebook(relpath):
    return relpath[: -len(LOG_SUFFIX)] + ".ipynb"


def _read(path):
    with open(path, "rb") as fh:
        return fh.read(MAX_LOG_BYTES + 1)


def _candidates(path, problems):
    """Yield ``(where, relpath, folder key, bytes)`` for the logs under one input path."""
    if path.is_dir():
        for f in sorted(path.rglob(f"*{LOG_SUFFIX}")):
            rel = f.relative_to(path)
            if f.is_symlink():
                problems.append(f"{f}: a symbolic link; skipped")
            elif f.is_file() and _is_log(rel.parts):
                yield str(f), rel.as_posix(), str(f.parent), _read(f)
    elif path.is_file() and path.suffix.lower() == ".zip":
        try:
            with zipfile.ZipFile(path) as zf:
                members = [m for m in zf.infolist() if not m.is_dir()
                           and _is_log(PurePosixPath(m.filename).parts or ("",))][:MAX_LOGS]
                for m in members:
                    with zf.open(m) as fh:
                        data = fh.read(MAX_LOG_BYTES + 1)
                    yield (f"{path}:{m.filename}", m.filename,
                           f"{path}:{PurePosixPath(m.filename).parent}", data)
        except (zipfile.BadZipFile, OSError, NotImplementedError, RuntimeError):
            return  # the notebooks' own collection already reports the archive
    elif path.is_file():
        for f in sorted(path.parent.glob(f"*{LOG_SUFFIX}")):
            if f.is_file() and not f.is_symlink():
                yield str(f), f.name, str(f.parent), _read(f)


def _folder_key(source, inputs):
    for p in inputs:
        prefix = f"{p}:"
        if p.suffix.lower() == ".zip" and source.startswith(prefix):
            return f"{p}:{PurePosixPath(source[len(prefix):]).parent}"
    return str(Path(source).parent)


def find_logs(paths, submissions, questions):
    """Return each student's parsed log entries.

    Parameters
    ----------
    paths : list of str
        The inputs given to ``grader grade``.
    submissions : list of grader.submissions.Submission
    questions : set of str
        The lab's question names.

    Returns
    -------
    logs : dict
        Student -> ``{"entries": [...], "files": n, "rejected": n, "truncated": bool}``.
    problems : list of str
        Logs that belong to no submission, or were skipped.
    """
    inputs = [Path(p) for p in paths]
    students = {s.student for s in submissions if not s.problem}
    by_folder = {}
    for s in submissions:
        if not s.problem:
            by_folder.setdefault(_folder_key(s.source, inputs), []).append(s.student)
    logs, problems, seen = {}, [], set()
    for path in inputs:
        for where, rel, folder, data in _candidates(path, problems):
            if where in seen:
                continue
            seen.add(where)
            student = identity(_as_notebook(rel))
            if student not in students:
                owners = by_folder.get(folder, [])
                if len(owners) != 1:
                    problems.append(f"{where}: a self-check log that belongs to no graded submission; skipped")
                    continue
                student = owners[0]
            parsed = parse_log(data, questions)
            entry = logs.setdefault(student, {"counts": Counter(), "files": 0, "rejected": 0, "truncated": False})
            # A resubmission repeats the earlier log: take each line as often as one file has it.
            entry["counts"] |= Counter((e["t"], e["q"], e["passed"], e["cases"], e["src"]) for e in parsed.entries)
            entry["files"] += 1
            entry["rejected"] += parsed.rejected
            entry["truncated"] |= parsed.truncated
    for entry in logs.values():
        entry["entries"] = [{"t": t, "q": q, "passed": p, "cases": c, "src": s}
                            for (t, q, p, c, s) in sorted(entry.pop("counts").elements())]
    return logs, problems


def summarise(logs, questions):
    """Return one row per student and question tried.

    Parameters
    ----------
    logs : dict
        From :func:`find_logs`.
    questions : list of str
        In the lab's order.

    Returns
    -------
    list of dict
        Keys ``ATTEMPT_FIELDS``; ``tries_before_pass`` is the number of checks before the
        first one that passed every public case (None when none did).
    """
    rows = []
    for student in sorted(logs):
        entries = logs[student]["entries"]
        for q in questions:
            mine = [e for e in entries if e["q"] == q]
            if not mine:
                continue
            first_pass = next((i for i, e in enumerate(mine) if e["cases"] and e["passed"] == e["cases"]), None)
            rows.append({"student": student, "question": q, "attempts": len(mine),
                         "tries_before_pass": first_pass, "passed_self_check": first_pass is not None,
                         "versions": len({e["src"] for e in mine if e["src"]}),
                         "first": mine[0]["t"].strftime("%Y-%m-%dT%H:%M:%SZ"),
                         "last": mine[-1]["t"].strftime("%Y-%m-%dT%H:%M:%SZ")})
    return rows


def attempts_csv(rows):
    """Return the rows of :func:`summarise` as CSV text.

    Parameters
    ----------
    rows : list of dict
        From :func:`summarise`.

    Returns
    -------
    str
        Columns ``ATTEMPT_FIELDS``; the student's identity formula-safe.
    """
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(ATTEMPT_FIELDS)
    for r in rows:
        writer.writerow([safe_cell(r["student"]), r["question"], r["attempts"],
                         "" if r["tries_before_pass"] is None else r["tries_before_pass"],
                         "yes" if r["passed_self_check"] else "no", r["versions"], r["first"], r["last"]])
    return buf.getvalue()


def attempts_markdown(rows, logs, questions, students):
    """Return the instructor's summary: the most-tried questions first.

    Parameters
    ----------
    rows : list of dict
        From :func:`summarise`.
    logs : dict
        From :func:`find_logs`.
    questions : list of str
    students : list of str
        Every graded student.

    Returns
    -------
    str
    """
    lines = ["# Self-check attempts", "",
             f"{len(logs)} of {len(students)} students handed in a self-check log. An attempt is "
             "one `check` of the question; tries before passing count the checks before the "
             "first that passed every public case. The logs are the students' own files: "
             "read them as a picture of the work, not as evidence, and never as a grade.", "",
             "| question | students | attempts | median per student | passed in self-check | "
             "median tries before passing |", "|---|---|---|---|---|---|"]
    per_q = {q: [r for r in rows if r["question"] == q] for q in questions}
    for q in sorted(questions, key=lambda q: (-sum(r["attempts"] for r in per_q[q]), questions.index(q))):
        mine = per_q[q]
        if not mine:
            lines.append(f"| {q} | 0 | 0 | - | - | - |")
            continue
        tries = [r["tries_before_pass"] for r in mine if r["tries_before_pass"] is not None]
        median_tries = f"{statistics.median(tries):g}" if tries else "-"
        lines.append(f"| {q} | {len(mine)} | {sum(r['attempts'] for r in mine)} | "
                     f"{statistics.median(r['attempts'] for r in mine):g} | {len(tries)} | {median_tries} |")
    odd = [f"- {s}: {v['rejected']} lines rejected" + (", log cut at its size limit" if v["truncated"] else "")
           for s, v in sorted(logs.items()) if v["rejected"] or v["truncated"]]
    if odd:
        lines += ["", "Logs with lines that are not valid log lines (edited by hand, or damaged):", ""] + odd
    missing = sorted(set(students) - set(logs))
    if missing:
        lines += ["", f"No log: {', '.join(missing)}."]
    return "\n".join(lines) + "\n"


def write_attempts(paths, submissions, lab, out):
    """Find the logs of a grading run and write ``attempts.csv`` and ``attempts.md`` into ``out``.

    Parameters
    ----------
    paths : list of str
        The inputs given to ``grader grade``.
    submissions : list of grader.submissions.Submission
    lab : grader.exercise.Lab
    out : Path

    Returns
    -------
    list of dict
        The rows of :func:`summarise`.
    """
    questions = [q.name for q in lab.questions]
    logs, problems = find_logs(paths, submissions, set(questions))
    for line in problems:
        log.warning("%s", line)
    rows = summarise(logs, questions)
    students = [s.student for s in submissions if not s.problem]
    atomic_write(out / "attempts.csv", attempts_csv(rows))
    atomic_write(out / "attempts.md", attempts_markdown(rows, logs, questions, students))
    return rows
