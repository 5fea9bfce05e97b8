"""Grading one submission: drive its sandboxes, judge every answer in the parent.

The parent sends the notebook's code cells, then one question at a time with the
inputs of its cases; it never sends an expected value. A sandbox first answers the
public cases of all its questions and only then receives any hidden input, so no
answer the student sees in feedback (public cases show what was obtained) can carry a
hidden input. One sandbox is armed with the forbidden functions of every question, and a
question whose answer may have depended on a tripwire it does not need is asked again in a
sandbox armed with fewer (see ``_drive``): an honest notebook runs once or twice. A cell that
hangs or kills its process is skipped and the notebook rerun in a fresh sandbox; a
question that hangs or crashes costs that question only.
"""

import hashlib
import logging
import signal
import time
from dataclasses import dataclass, field

from .assign import IDENTITY_KEY
from .cases import case_inputs, fill_expected, submission_seed
from .compare import Verdict, judge
from .errors import AuthoringError, MasterError, ProtocolError, SandboxError, SubmissionError
from .feedback import INPUT_STORED, plain
from .figure_check import NO_FIGURE, FigureCheck, stored
from .forbidden import scan_cells
from .forkserver import SandboxCrash, SandboxTimeout
from .notebook import code_cells, read_notebook
from .protocol import decode_value, encode_value, short_text
from .sandbox import Limits
from .tripwire import MARKER

__all__ = ["Settings", "Ran", "grade_submission", "run_submission", "judge_submission"]

log = logging.getLogger(__name__)
MAX_RESTARTS = 6


@dataclass
class Settings:
    """How submissions are run.

    Parameters
    ----------
    timeout : float
        Wall-clock budget of each notebook cell and of each question [s].
    memory_mb : int
        Memory a submission may use beyond the preloaded modules [MiB].
    budget : float
        Wall-clock budget of the whole submission, every sandbox and restart included [s]:
        one slow or hanging notebook cannot stall a batch for longer.
    isolate, drop : bool
        Use namespaces / drop to ``nobody`` when the grader is root.
    hide : list of str
        Extra paths hidden from the sandbox (output folder, submission folders).
    """

    timeout: float = 20.0
    memory_mb: int = 512
    budget: float = 300.0
    isolate: bool = True
    drop: bool = True
    hide: list = field(default_factory=list)

    def record(self):
        """The settings a stored result must match to be reused (and that it records)."""
        return {"timeout": self.timeout, "memory_mb": self.memory_mb, "budget": self.budget}


class _Run:
    """State of one submission across its sandboxes."""

    def __init__(self, loaded, server, settings, cells):
        self.loaded, self.server, self.settings, self.cells = loaded, server, settings, cells
        self.skip = {}            # cell index -> "timeout" / "crash" / "protocol"
        self.cell_errors = {}     # cell index -> "Type: message"
        self.cell_hits = {}       # forbidden name -> cell indices (run time)
        self.cell_events = set()  # forbidden names whose tripwire fired in this round's cells
        self.events = {}          # question name -> names whose tripwire fired in its cases
        self.answers = {}         # question name -> answer dict or ("timeout"|"crash"|..., text)
        self.protections = None
        self.deadline = time.monotonic() + settings.budget
        self.crashed = []         # questions and cells that crashed in the current sandbox
        self.exits = {}           # cell index or question name -> how its process ended
        self.limits = Limits(cpu=int(settings.timeout * (len(cells) + len(loaded.lab.questions) + 2)) + 1,
                             memory_mb=settings.memory_mb)

    def spawn(self):
        hide = list(self.loaded.hide) + list(self.settings.hide)
        sb = self.server.spawn(limits=self.limits, hide=hide, isolate=self.settings.isolate,
                               drop=self.settings.drop)
        self.protections = sb.protections
        return sb

    def until(self):
        """Deadline of the next step: the per-step timeout, within the submission's budget."""
        return min(time.monotonic() + self.settings.timeout, self.deadline)

    def over_budget(self):
        """True once the submission's whole budget is spent."""
        return time.monotonic() >= self.deadline - 1e-3

    def kind(self, exc):
        """``timeout``, ``budget``, ``crash`` or ``protocol`` for a sandbox exception."""
        kind = _kind(exc)
        return "budget" if kind == "timeout" and self.over_budget() else kind

    def closed(self, sb):
        """Record how the sandbox's process ended for what crashed in it."""
        how = _exit_text(sb.exit_code, self.limits)
        for what in self.crashed:
            self.exits[what] = how
        self.crashed = []

    def may_stand(self, question, arming):
        """Whether ``question``'s outcome of a round armed with ``arming`` can still be its own:
        its own set is the arming, or the cells fired no tripwire outside it (see ``_drive``)."""
        own = frozenset(self.loaded.forbid[question.name])
        return own == arming or self.cell_events <= own

    def stands(self, question, arming):
        """Whether ``question``'s outcome of a round armed with ``arming`` is its own (see ``_drive``)."""
        own = frozenset(self.loaded.forbid[question.name])
        if own == arming:
            return True
        if not self.may_stand(question, arming):
            return False
        answer = self.answers.get(question.name)
        # a question that hung or crashed took its own tripwire record with it: its failure
        # stands (asking it again would cost its timeout twice); see _drive for the limit
        return not isinstance(answer, dict) or self.events.get(question.name, set()) <= own

    def run_cells(self, sb, forbid):
        """Run the notebook; return None when ready, else the kind of failure."""
        cells = [[i, src] for i, src in self.cells if i not in self.skip]
        sb.send({"op": "run", "cells": cells, "forbid": sorted(forbid)}, self.until())
        hello = sb.recv(self.until())
        if hello.get("op") != "hello":
            raise ProtocolError("expected hello")
        current = None
        for index, _ in cells:
            current = index
            try:
                msg = sb.recv(self.until())
                if msg != {"op": "cell", "i": index, "phase": "start"}:
                    raise ProtocolError(f"unexpected message while running cell {index}")
                msg = sb.recv(self.until())
                if msg.get("op") != "cell" or msg.get("i") != index or msg.get("phase") != "end":
                    raise ProtocolError(f"unexpected message after cell {index}")
            except (SandboxTimeout, SandboxCrash, ProtocolError) as exc:
                return current, self.kind(exc)
            self._note_cell(index, msg)
        msg = sb.recv(self.until())
        if msg != {"op": "ready"}:
            raise ProtocolError("expected ready")
        return None

    def _note_cell(self, index, msg):
        error, hits, fired = msg.get("error"), msg.get("hits"), msg.get("blocked")
        if _short_strings(fired):
            self.cell_events.update(fired)
        if isinstance(error, dict) and isinstance(error.get("type"), str):
            self.cell_errors[index] = (f"{short_text(error['type'], 100)}: "
                                       f"{short_text(error.get('message'), 300)}")
        if isinstance(hits, list):
            for name in hits:
                if isinstance(name, str):
                    self.cell_hits.setdefault(name, []).append(index)

    def ask(self, sb, question, specs):
        kw = [[[k, encode_value(v)] for k, v in s.kwargs.items()] for s in specs]
        cases = [{"args": [encode_value(a) for a in s.args], "kwargs": k} for s, k in zip(specs, kw)]
        deadline = self.until()
        sb.send({"op": "ask", "q": question.name, "function": question.function,
                 "kind": question.kind, "cases": cases,
                 "figure": isinstance(question.compare, FigureCheck),
                 "png": any(s.group == "public" for s in specs)}, deadline)
        msg = sb.recv(deadline)
        _check_answer(msg, question, len(specs))
        self.events.setdefault(question.name, set()).update(msg.get("blocked", []))
        return msg


def _check_answer(msg, question, n):
    keys = {"op", "q", "found", "callable", "params", "varargs", "results", "hits"}
    if not keys <= set(msg) or msg["op"] != "answer" or msg["q"] != question.name \
            or type(msg["found"]) is not bool or type(msg["callable"]) is not bool:
        raise ProtocolError(f"malformed answer for {question.name}")
    if question.kind == "variable":
        want = 1 if msg["found"] else 0
    else:
        want = n if msg["found"] and msg["callable"] else 0
    if not isinstance(msg["results"], list) or len(msg["results"]) != want \
            or not _short_strings(msg["hits"]) or not _short_strings(msg.get("blocked", [])) \
            or not (msg["params"] is None or _short_strings(msg["params"])):
        raise ProtocolError(f"malformed results for {question.name}")
    for r in msg["results"]:
        if not isinstance(r, dict) or len(r) != 1 or not ({"value"} == set(r) or {"error"} == set(r)):
            raise ProtocolError(f"malformed result for {question.name}")


def _short_strings(value, most=1000, longest=200):
    """Whether ``value`` is a list of at most ``most`` strings of at most ``longest`` characters."""
    return isinstance(value, list) and len(value) <= most and all(
        isinstance(v, str) and len(v) <= longest for v in value)


def _group(questions, forbid):
    groups = {}
    for q in questions:
        groups.setdefault(frozenset(forbid[q.name]), []).append(q)
    return list(groups.items())


def _drive(run, specs):
    """Answer every question in as few runs of the notebook as the forbidden sets allow.

    A round arms one sandbox with the union of the pending questions' forbidden sets and
    asks them all. A question's outcome stands when its own set is the whole arming, or
    when no tripwire outside its own set fired, neither in the cells nor in its cases:
    nothing it may use was blocked, so its own sandbox would have run the same code, and
    everything it may not use was blocked too (a stricter sandbox never gives more). The
    others go to a next round armed with their sets only; a round that settles nothing
    falls back to one sandbox per forbidden set (each always stands). An honest notebook
    that never reaches a forbidden function is run once; one whose narrative simulation
    needs a function that some questions forbid, twice; a question that the cells' tripwires
    already rule out of a round is not asked in it.

    A question that times out or crashes loses its own tripwire record: its failure stands
    when the cells blocked nothing it may use. Only code that hangs *because* a function it
    may use was blocked (a retry loop around a call another question forbids) would fare
    differently in its own sandbox: here it scores 0 for that question, there it might pass.
    """
    forbid = run.loaded.forbid
    pending, arming = list(run.loaded.lab.questions), None
    while pending:
        union = frozenset().union(*(forbid[q.name] for q in pending))
        if union == arming:                   # the same tripwires again would settle nothing
            for own, questions in _group(pending, forbid):
                _round(run, own, questions, specs)
            return
        arming = union
        _round(run, arming, pending, specs)
        pending = [q for q in pending if not run.stands(q, arming)]


def _round(run, arming, questions, specs):
    """Ask ``questions`` in sandboxes armed with ``arming``, restarting around hangs and crashes."""
    for q in questions:                       # a previous round's outcome does not stand
        run.answers.pop(q.name, None)
        run.events.pop(q.name, None)
    run.cell_events = set()
    pending, restarts = list(questions), 0
    while pending:
        if run.over_budget():
            for q in pending:             # not answered, or its public cases only
                run.answers[q.name] = ("budget", "")
            break
        if restarts > MAX_RESTARTS + len(questions):
            for q in pending:
                run.answers[q.name] = ("crash", "the sandbox failed repeatedly")
            break
        restarts += 1
        sb = run.spawn()
        try:
            try:
                failed = run.run_cells(sb, arming)
            except (SandboxTimeout, SandboxCrash, ProtocolError) as exc:
                failed = (None, run.kind(exc))
            if failed is not None:
                cell, kind = failed
                if kind == "budget":
                    continue                  # the check at the top of the loop ends it
                if cell is None:
                    for q in pending:
                        run.answers[q.name] = (kind, "the notebook could not be run")
                    broken = [q.name for q in pending]
                    pending = []
                else:
                    run.skip[cell] = kind
                    broken = [cell]
                if kind == "crash":
                    run.crashed.extend(broken)
                continue
            # what the cells blocked rules some questions out of this round: asking them would
            # cost their cases for an outcome the next round replaces
            pending = [q for q in pending if run.may_stand(q, arming)]
            _ask_all(run, sb, pending, specs)
        finally:
            sb.close()
            run.closed(sb)


def _ask_all(run, sb, pending, specs):
    """Ask the public cases of every pending question, then their hidden cases.

    Removes each question from ``pending`` once it is answered or has failed; returns at
    the first failure (the sandbox is then replaced). A question whose public cases were
    answered in an earlier sandbox only gets its hidden cases here.
    """
    for hidden in (False, True):
        for q in list(pending):
            cases = [s for s in specs[q.name] if (s.group != "public") == hidden]
            answer = run.answers.get(q.name)
            if not hidden and isinstance(answer, dict):
                continue  # public cases answered in an earlier sandbox
            if hidden and not (cases and answer["found"] and answer["callable"] and q.kind == "function"):
                pending.remove(q)
                continue
            try:
                msg = run.ask(sb, q, cases)
                if hidden and not (msg["found"] and msg["callable"]):
                    raise ProtocolError(f"{q.function} disappeared between its public and hidden cases")
            except (SandboxTimeout, SandboxCrash, ProtocolError) as exc:
                kind = run.kind(exc)
                if kind == "budget":
                    return                        # _drive marks every pending question
                run.answers[q.name] = (kind, str(exc) if isinstance(exc, ProtocolError) else "")
                if kind == "crash":
                    run.crashed.append(q.name)
                pending.remove(q)
                return
            if hidden:
                answer["results"] = answer["results"] + msg["results"]
                answer["hits"] = answer["hits"] + msg["hits"]
                pending.remove(q)
            else:
                run.answers[q.name] = msg


def _kind(exc):
    return {SandboxTimeout: "timeout", SandboxCrash: "crash"}.get(type(exc), "protocol")


def _failure_text(kind, settings):
    """What happened, in the words a student understands."""
    return {
        "timeout": f"ran longer than {settings.timeout:g} s, the time limit of each cell and "
                   "each question",
        "budget": f"was not reached: the notebook used up the {settings.budget:g} s that one "
                  "submission may take in all",
        "crash": "the process running it crashed",
        "protocol": "sent an answer the grader could not accept",
    }[kind]


def _exit_text(code, limits):
    """How a crashed sandbox process ended (``None`` when the supervisor did not say)."""
    if not isinstance(code, int):
        return ""
    if code >= 0:
        return f"it exited with code {code}"
    try:
        name = signal.Signals(-code).name
    except ValueError:
        name = "an unknown signal"
    if -code == signal.SIGXCPU:
        return f"it used more than its {limits.cpu} s of CPU time (signal {-code}, {name})"
    return f"signal {-code}, {name}"


def _signature_problem(question, answer, spec):
    params, varargs = answer.get("params"), answer.get("varargs")
    if not isinstance(params, list) or varargs is True:
        return None
    n = len(spec.args) + len(spec.kwargs)
    if len(params) == n:
        return None
    want = ", ".join(question.params) if question.params else f"{n} argument{'s' * (n != 1)}"
    return (f"wrong signature: {question.function}({', '.join(map(str, params))}) takes "
            f"{len(params)} parameter{'s' * (len(params) != 1)}, but it is called with {want}")


def _judge_case(question, spec, result, settings):
    if "error" in result:
        err = result["error"] if isinstance(result["error"], dict) else {}
        etype, emsg = short_text(err.get("type"), 100) or "Error", short_text(err.get("message"), 300)
        if emsg.startswith(MARKER):
            return Verdict(False, "forbidden", emsg[len(MARKER):]), None
        if etype == "MemoryError":
            return Verdict(False, "memory", f"used more than the {settings.memory_mb} MB memory "
                                            "limit (MemoryError)"), None
        return Verdict(False, "error", f"raised {etype}: {emsg}" if emsg else f"raised {etype}"), None
    try:
        obtained = decode_value(result["value"])
    except ProtocolError as exc:
        return Verdict(False, "protocol", f"answer rejected: {exc}"), None
    return judge(question.compare, spec.expected, obtained), obtained


def _judge_question(question, answer, specs, forbidden_hits, settings, exit_text=""):
    """Return the result dict of one question (score computed here, in the parent)."""
    out = {"name": question.name, "function": question.function, "points": question.points,
           "score": 0.0, "status": "failed", "reason": "", "cases": []}
    if forbidden_hits:
        names = ", ".join(sorted(forbidden_hits))
        out.update(status="forbidden", reason=f"uses {names}, which this question forbids: no credit")
        return out
    if isinstance(answer, tuple):
        kind, detail = answer
        detail = "; ".join(d for d in (detail, exit_text) if d)
        out.update(status="timeout" if kind == "budget" else kind,
                   reason=f"{question.function}: {_failure_text(kind, settings)}"
                   + (f" ({detail})" if detail else ""))
        return out
    if not answer["found"]:
        what = "variable" if question.kind == "variable" else "function"
        out.update(status="missing", reason=f"no {what} named {question.function!r} is defined "
                   "(check the spelling, and that its cell runs without error)")
        return out
    if question.kind == "function" and not answer["callable"]:
        out.update(status="missing", reason=f"{question.function!r} is a "
                   f"{short_text(answer.get('type'), 100) or 'value'}, not a function")
        return out
    passed = 0
    for spec, result in zip(specs, answer["results"]):
        verdict, obtained = _judge_case(question, spec, result, settings)
        if verdict.kind == "error" and "TypeError" in verdict.message:
            sig = _signature_problem(question, answer, spec)
            if sig:
                verdict = Verdict(False, "signature", sig)
        if verdict.kind == "forbidden":
            out.update(status="forbidden", reason=f"{verdict.message}: no credit", cases=[])
            return out
        passed += verdict.passed
        out["cases"].append({"name": spec.name, "group": spec.group, "label": spec.label,
                             "passed": verdict.passed, "kind": verdict.kind, "message": verdict.message,
                             "args": [plain(a, INPUT_STORED) for a in spec.args],
                             "kwargs": {k: plain(v, INPUT_STORED) for k, v in spec.kwargs.items()},
                             "expected": plain(stored(spec.expected, spec.group == "public")),
                             "obtained": plain(stored(obtained, spec.group == "public")),
                             "tolerance": question.compare.describe() if spec.group == "public" else None})
    n = len(specs)
    out["score"] = question.score(passed, n)
    out["status"] = "passed" if passed == n else ("partial" if passed else "failed")
    if passed < n:
        out["reason"] = f"{passed} of {n} cases correct" + (
            " (this question gives its points only when every case is correct)"
            if question.credit == "all" else "")
    if out["cases"] and all(c["kind"] == NO_FIGURE for c in out["cases"]):
        out["reason"] = f"{question.name}: {question.function} draws no figure"
    return out


def _summary(run, questions):
    notes = [f"cell {i} {_failure_text(k, run.settings)}"
             + (f" ({run.exits[i]})" if run.exits.get(i) else "") + " and was skipped"
             for i, k in sorted(run.skip.items())]
    for q in questions:
        if q["status"] in ("timeout", "crash", "protocol", "forbidden"):
            notes.append(f"{q['name']}: {q['status']}")
    if run.over_budget():
        notes.append(f"the submission used up the {run.settings.budget:g} s it may take in all")
    timed_out = any(k == "timeout" for k in run.skip.values()) or any(
        q["status"] == "timeout" for q in questions)
    return ("timeout" if timed_out else "graded"), "; ".join(notes)


def _ungradable(result, why):
    """A fault of the grading run, not of the student's code: no score, a rerun needed."""
    result.update(status="ungradable", score=None,
                  message=f"a grading fault, not your code ({why}): the instructor reruns it")
    log.error("%s: %s", result["student"], result["message"])
    return result


def _identity(nb, loaded):
    """Return (refusal, note) from the lab identity ``grader assign`` wrote in the metadata.

    A notebook of another lab is refused (its functions would be judged against the wrong
    questions); one without the identity (an older handout) is graded, with a note. The
    version is not compared: it changes with every edit of the lab's files.
    """
    meta = nb.get("metadata")
    ident = meta.get(IDENTITY_KEY) if isinstance(meta, dict) else None
    name = loaded.lab.name
    if not (isinstance(ident, dict) and isinstance(ident.get("lab"), str)):
        return None, f"the notebook does not say which lab it is for (an older handout?): graded as lab {name!r}"
    if ident["lab"] != name:
        return (f"this notebook is the handout of lab {ident['lab'][:80]!r}, not of lab {name!r}: "
                f"grade it with lab {ident['lab'][:80]!r} (nothing was run)"), None
    return None, None


def grade_submission(submission, loaded, server, settings):
    """Grade one submission; return its result dict (never raises for bad submissions).

    The same as :func:`judge_submission` of :func:`run_submission`, one after the other.

    Parameters
    ----------
    submission, loaded, server, settings
        As for :func:`run_submission`.

    Returns
    -------
    dict
        ``student``, ``status`` (graded/error/timeout/wrong_lab), ``message``, ``score``, ``max_score``,
        ``seed``, ``questions`` (per case detail, hidden ones included: instructor only),
        ``cells`` (errors per cell), ``protections``.

    Raises
    ------
    grader.errors.MasterError
        When the master run in the background (``load_lab(..., background=True)``) failed.
    """
    return judge_submission(run_submission(submission, loaded, server, settings))


@dataclass
class Ran:
    """A submission whose sandboxes have run, its answers not yet judged (:func:`run_submission`).

    Attributes
    ----------
    submission : grader.submissions.Submission
    loaded : grader.labs.LoadedLab
    settings : Settings
    result : dict
        The result so far; final when ``specs`` is None (refused, unreadable, ungradable).
    specs : dict or None
        Question name -> its cases, expected outputs not yet computed.
    run : _Run or None
    static : grader.forbidden.ScanResult or None
        Forbidden names found in the cells' source.
    note : str or None
        Message to prepend (an older handout).
    elapsed : float
        Seconds spent on it so far (waiting for its turn not counted).
    """

    submission: object
    loaded: object
    settings: Settings
    result: dict
    specs: dict = None
    run: object = None
    static: object = None
    note: str = None
    elapsed: float = 0.0


def run_submission(submission, loaded, server, settings):
    """First half of grading: the submission's cases drawn, its notebook and questions run in sandboxes.

    Nothing here needs an expected output: the grader runs the sandboxes of the next
    submissions while a thread of its own computes them (:func:`judge_submission`).

    Parameters
    ----------
    submission : grader.submissions.Submission
    loaded : grader.labs.LoadedLab
    server : grader.forkserver.ForkServer
    settings : Settings

    Returns
    -------
    Ran
    """
    started = time.monotonic()
    try:
        ran = _run_submission(submission, loaded, server, settings)
    except Exception as exc:  # a grader bug must cost this row only, never the batch
        ran = Ran(submission, loaded, settings, _internal_error(submission, loaded, settings, exc))
    ran.elapsed = time.monotonic() - started
    return ran


def judge_submission(ran):
    """Second half of grading: expected outputs from the references, every answer judged.

    Parameters
    ----------
    ran : Ran
        From :func:`run_submission`.

    Returns
    -------
    dict
        The result, as :func:`grade_submission` returns it.

    Raises
    ------
    grader.errors.MasterError
        When the master run in the background failed: no submission can be judged.
    """
    # first, even for a row that needs no reference (an unreadable notebook): once the
    # master has failed, the batch stores nothing
    ran.loaded.wait_master()
    started = time.monotonic()
    try:
        result = _judge(ran) if ran.specs is not None else ran.result
    except MasterError:
        raise
    except Exception as exc:  # a grader bug must cost this row only, never the batch
        result = _internal_error(ran.submission, ran.loaded, ran.settings, exc)
    result["elapsed_s"] = round(ran.elapsed + time.monotonic() - started, 4)
    return result


def _internal_error(submission, loaded, settings, exc):
    log.error("%s: internal grader error (%s: %s)", submission.source, type(exc).__name__, exc)
    result = _blank_result(submission, loaded, settings)
    result["message"] = f"internal grader error: {type(exc).__name__}"
    return result


def _blank_result(submission, loaded, settings):
    return {"student": submission.student, "source": submission.source,
            "sha256": submission.sha256, "lab": loaded.lab.name, "lab_version": loaded.version,
            "settings": settings.record(),
            "status": "error", "message": "", "score": 0.0, "max_score": loaded.lab.max_points,
            "seed": None, "questions": [], "cells": {}, "protections": None}


def _run_submission(submission, loaded, server, settings):
    lab = loaded.lab
    result = _blank_result(submission, loaded, settings)
    done = Ran(submission, loaded, settings, result)
    if submission.problem:
        result["message"] = submission.problem
        return done
    try:
        nb = read_notebook(submission.data, where=submission.source)
    except SubmissionError as exc:
        result["message"] = str(exc)
        return done
    identity, note = _identity(nb, loaded)
    if identity is not None:
        result.update(status="wrong_lab", message=identity)
        return done
    cells = code_cells(nb)
    seed = submission_seed(loaded.salt, submission.student, submission.sha256)
    result["seed"] = seed
    try:
        specs = {q.name: case_inputs(q, seed=seed, position=i) for i, q in enumerate(lab.questions)}
    except AuthoringError as exc:
        _ungradable(result, str(exc))
        return done
    static = scan_cells(cells, sorted({f for fs in loaded.forbid.values() for f in fs}))
    run = _Run(loaded, server, settings, cells)
    try:
        _drive(run, specs)
    except SandboxError as exc:
        if not server.stopped:     # else the batch stops, and drops this row unsaid
            _ungradable(result, f"the sandbox failed: {exc}")
        return done
    return Ran(submission, loaded, settings, result, specs, run, static, note)


def _judge(ran):
    lab, loaded, result, run, static = ran.loaded.lab, ran.loaded, ran.result, ran.run, ran.static
    try:
        for q in lab.questions:
            fill_expected(q, loaded.references[q.name], ran.specs[q.name])
    except MasterError:
        raise
    except AuthoringError as exc:
        return _ungradable(result, str(exc))
    questions = []
    for q in lab.questions:
        answer = run.answers.get(q.name, ("crash", "not run"))
        hits = set(loaded.forbid[q.name]) & (set(static) | set(run.cell_hits)
                                            | set(answer.get("hits", []) if isinstance(answer, dict) else []))
        questions.append(_judge_question(q, answer, ran.specs[q.name], hits, ran.settings,
                                         run.exits.get(q.name, "")))
    result["questions"] = questions
    result["score"] = round(sum(q["score"] for q in questions), 4)
    result["status"], result["message"] = _summary(run, questions)
    if ran.note:
        result["message"] = "; ".join(m for m in (ran.note, result["message"]) if m)
    if static.skipped:
        skipped = f"cells {static.skipped[0]}-{static.skipped[-1]} not scanned for forbidden names (too long)"
        result["message"] = "; ".join(m for m in (result["message"], skipped) if m)
    result["cells"] = {str(i): e for i, e in sorted(run.cell_errors.items())}
    result["skipped_cells"] = {str(i): k for i, k in sorted(run.skip.items())}
    result["protections"] = run.protections
    return result


def sha256(data):
    """Return the hex SHA-256 of bytes."""
    return hashlib.sha256(data).hexdigest()
