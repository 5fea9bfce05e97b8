"""Feedback a student may see: their own results, under a fixed reveal policy.

Reveal policy (the same for per-student files, Gradescope output and the self-check):

- public cases: inputs, expected and obtained values, and the comparison message;
- hidden cases: only *passed* or *failed* and the kind of failure (wrong value, wrong
  shape, wrong type, not finite, error type name, timeout); never their inputs, expected
  values, obtained values or exception messages (which could echo the inputs), and an
  exception's type name only when it is a builtin one (a class the student defines
  could be named after the inputs);
- the question's hint when any case fails;
- the reason of a question-level failure (missing function, wrong signature, forbidden
  reference, timeout, crash).

Examples
--------
>>> q = {"name": "q1", "function": "f", "points": 1.0, "score": 0.0, "status": "failed",
...      "reason": "0 of 1 cases correct", "cases": [{"name": "hidden 1", "group": "hidden",
...      "passed": False, "kind": "wrong_value", "message": "expected 2; obtained 3"}]}
>>> print(question_text(q, hint="double it"))
q1 (f): 0/1 - 0 of 1 cases correct
  hidden 1: failed (wrong value)
  hint: double it
"""

import builtins
import math

import numpy as np

from .compare import describe_type
from .figure_check import FIGURE_KINDS, figure_brief, figure_markdown
from .manual_results import manual_feedback, score_line

__all__ = ["question_text", "student_markdown", "plain", "KIND_TEXT", "MAX_STORED", "INPUT_STORED"]

MAX_STORED = 100_000
"""Most numbers of one value kept in a results file; a larger value is described instead."""
INPUT_STORED = 1_000
"""Most numbers of one input of a case kept in a results file. The inputs are the lab's
(its version and the student's seed give them again), the same in every student's file:
a lab whose cases take long signals stored them 300 times over in a batch of 300."""

KIND_TEXT = {
    "ok": "passed", "wrong_value": "wrong value", "wrong_type": "wrong type",
    "wrong_shape": "wrong shape", "not_finite": "NaN or infinite value", "error": "raised an error",
    "signature": "wrong signature", "protocol": "answer rejected", "forbidden": "forbidden reference",
    "memory": "used too much memory", **FIGURE_KINDS,
}


def _size(value, limit):
    """Number of scalars in ``value``, counting stops once past ``limit``."""
    if isinstance(value, np.ndarray):
        return value.size
    if isinstance(value, (list, dict)):
        total = len(value)
        for item in (value.values() if isinstance(value, dict) else value):
            if total > limit:
                break
            total += _size(item, limit)
        return total
    return 1


def plain(value, limit=MAX_STORED):
    """Return a JSON-friendly rendering of a decoded value (for results files).

    Parameters
    ----------
    value : object
        A decoded value.
    limit : int
        A value of more numbers than this is kept as its description only
        (:data:`MAX_STORED`; :data:`INPUT_STORED` for a case's inputs).

    Returns
    -------
    object
    """
    if _size(value, limit) > limit:
        return f"{describe_type(value)}: not stored (more than {limit} values)"
    return _plain(value)


def _plain(value):
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    return describe_type(value)


def _num(x):
    return f"{x:g}" if isinstance(x, float) else str(x)


def _short(value, limit=120):
    text = repr(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _builtin_error(message):
    """``raised ZeroDivisionError`` for a builtin exception type, else ``raised an error``."""
    name = message.split(":", 1)[0].removeprefix("raised ").strip()
    cls = getattr(builtins, name, None)
    if isinstance(cls, type) and issubclass(cls, BaseException):
        return f"raised {name}"
    return "raised an error"


def _case_lines(case):
    if case["group"] != "public":
        if case["passed"]:
            return [f"  {case['name']}: passed"]
        kind = KIND_TEXT.get(case["kind"], case["kind"])
        if case["kind"] == "error":
            kind = _builtin_error(case["message"])
        return [f"  {case['name']}: failed ({kind})"]
    label = f" [{case['label']}]" if case.get("label") else ""
    args = ", ".join([_short(a, 60) for a in case.get("args", [])]
                     + [f"{k}={_short(v, 60)}" for k, v in (case.get("kwargs") or {}).items()])
    if case["passed"]:
        return [f"  {case['name']}{label}: passed   inputs ({args})"]
    lines = [f"  {case['name']}{label}: FAILED   inputs ({args})", f"      {case['message']}"]
    if case["kind"] not in ("error", "signature"):
        lines.append(f"      expected: {_short(figure_brief(case.get('expected')))}")
        lines.append(f"      obtained: {_short(figure_brief(case.get('obtained')))}")
        if case.get("tolerance"):
            lines.append(f"      tolerance: {case['tolerance']}")
    return lines


def question_text(q, *, hint=""):
    """Return the feedback of one question result as plain text.

    Parameters
    ----------
    q : dict
        A question result (see :func:`grader.runner.grade_submission`).
    hint : str
        The question's hint, shown when it is not fully correct.

    Returns
    -------
    str
    """
    if q.get("status") == "unchecked":
        return f"{q['name']} ({q['function']}): {q['reason']}"
    head = f"{q['name']} ({q['function']}): {_num(q['score'])}/{_num(q['points'])}"
    if q.get("reason"):
        head += f" - {q['reason']}"
    lines = [head]
    for case in q.get("cases", []):
        lines.extend(_case_lines(case))
    if hint and q["score"] < q["points"]:
        lines.append(f"  hint: {hint}")
    return "\n".join(lines)


def student_markdown(result, lab):
    """Return one student's feedback file (markdown) under the reveal policy.

    Parameters
    ----------
    result : dict
        The student's result.
    lab : grader.exercise.Lab

    Returns
    -------
    str
    """
    title = lab.title or lab.name
    lines = [f"# Feedback: {title}", "", f"Student: {result['student']}"]
    if result["status"] == "ungradable":
        lines += ["", f"Not graded yet: {result['message']}."]
        return "\n".join(lines) + "\n"
    manual = "manual" in result  # hand-marked questions: the two parts and what is pending
    lines.append(score_line(result) if manual else f"Score: {_num(result['score'])} / {_num(result['max_score'])}")
    if result["status"] == "error":
        lines += ["", f"This submission could not be graded: {result['message']}"]
        return "\n".join(lines) + "\n"
    if result["status"] == "wrong_lab":
        lines += ["", f"This submission was not graded: {result['message']}"]
        return "\n".join(lines) + "\n"
    if result.get("message"):
        lines += ["", f"Notes: {result['message']}"]
    hints = {q.name: q.hint for q in lab.questions}
    for q in result["questions"]:
        lines += ["", "```text", question_text(q, hint=hints.get(q["name"], "")), "```"]
        lines += figure_markdown(q)
    if manual:
        lines += manual_feedback(result, [m.describe() for m in lab.manual])
    if result.get("cells"):
        lines += ["", "Cells that raised an error while your notebook ran:"]
        lines += [f"- cell {i}: {msg}" for i, msg in result["cells"].items()]
    return "\n".join(lines) + "\n"
