"""Batch grading: collect, resume, grade in parallel, write every output.

Output folder layout::

    OUT/results/<student>.json     one result per submission, written atomically when done
    OUT/feedback/<student>.md      that student's feedback only (reveal policy)
    OUT/gradebook.csv              student, points per question, total, max, status, message
    OUT/grades.json                everything: lab, settings, every result (instructor only)
    OUT/gradescope/<student>/results.json   with gradescope=True
    OUT/results.json               with gradescope=True and exactly one submission
    OUT/canvas_import.csv          Canvas gradebook import, for submissions from a Canvas download
    OUT/moodle_grades.csv          Moodle grading worksheet, for submissions from a Moodle download
    OUT/attempts.csv, attempts.md  self-check attempts per student and question (from the logs)
    OUT/manual/<q>.html, <q>_marks.csv   answers and marks template of a hand-marked question

A rerun reuses a stored result when its submission hash, lab version and settings
match and it is no grading fault (``ungradable``), unless ``force``; so a run killed at any moment and rerun yields the same
gradebook as an uninterrupted run.
"""

import json
import logging
import queue
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from . import isolation, marking, shards
from .attempts import write_attempts
from .cases import FixedCaseReference
from .errors import AuthoringError, GraderError, LabNotFoundError
from .exports import atomic_write, dumps, gradebook_csv, gradescope_results, safe_name
from .feedback import student_markdown
from .forkserver import ForkServer
from .labs import declared_needs, load_lab
from .lms import write_lms_files
from .runner import Settings, judge_submission, run_submission
from .submissions import collect

__all__ = ["grade", "GradeReport", "start_server"]

log = logging.getLogger(__name__)
MAX_TIMEOUT = 86400.0
"""Longest per-cell and per-question timeout accepted [s] (a day; ``inf`` is refused)."""


class GradeReport:
    """Summary of a grading run.

    Attributes
    ----------
    results : list of dict
        Sorted by student.
    problems : list of str
        Inputs that yielded no submission.
    graded, reused : int
        Submissions graded in this run / taken from a previous run.
    out : Path
    combined : list of dict
        The results as the output files hold them: with the hand-marked questions and the
        totals (:mod:`grader.manual_results`) when the lab has some, else ``results``.
    """

    def __init__(self, results, problems, graded, reused, out, combined=None):
        self.results, self.problems, self.graded, self.reused, self.out = \
            results, problems, graded, reused, out
        self.combined = results if combined is None else combined


def _reusable(path, sub, loaded, settings):
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    same = (old.get("sha256") == sub.sha256 and old.get("lab_version") == loaded.version
            and old.get("settings") == settings.record()
            and old.get("student") == sub.student)
    # a grading fault (a sandbox that could not start, a run interrupted) is no verdict: regraded
    return old if same and old.get("status") != "ungradable" else None


def _progress(total, enabled):
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, desc="grading", unit="nb", disable=not enabled or None, leave=False)


def grade(lab, submissions, *, out, jobs=1, timeout=20.0, memory_mb=512, budget=300.0,
          gradescope=False, force=False, labs_dir=None, progress=True, isolate=True, drop=True,
          lms=None, tier=None, shard=None, marks=()):
    """Grade submissions of a lab into ``out``.

    Parameters
    ----------
    lab : str
        Lab folder or name.
    submissions : list of str
        Notebooks, folders, zips.
    out : str or Path
        Output folder (created).
    jobs : int
        Submissions graded at once.
    timeout : float
        Wall-clock budget per notebook cell and per question [s].
    memory_mb : int
        Memory per submission beyond the preloaded modules [MiB].
    budget : float
        Wall-clock budget of a whole submission, restarts included [s]; what is not done
        by then is scored as timed out.
    gradescope : bool
        Also write Gradescope ``results.json`` files.
    force : bool
        Regrade even when a stored result matches.
    labs_dir : str, optional
        Labs root for lab names.
    progress : bool
        Show a progress bar on a terminal.
    isolate, drop : bool
        Namespaces / privilege drop when root (turn off only to test the fallback).
    lms : grader.lms.LmsOptions, optional
        Canvas assignment id and LMS points for the Canvas and Moodle import files.
    tier : str, optional
        Isolation tier (``grader.isolation.TIERS`` or ``"auto"``); by default
        ``$GRADER_ISOLATION``, else the strongest this machine gives. Ignored when
        ``isolate`` or ``drop`` is off.
    shard : tuple of int, optional
        ``(I, N)``: grade only the I-th of N deterministic slices (:mod:`grader.shards`).
    marks : sequence of str
        Marks CSVs of the hand-marked questions (:mod:`grader.marks`), checked before anything
        is graded and merged into every output.

    Returns
    -------
    GradeReport

    Raises
    ------
    LabNotFoundError, AuthoringError, grader.marks.MarksError
        Before anything is graded.
    """
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1; got {jobs!r}")
    if not (isinstance(timeout, (int, float)) and 0 < timeout <= MAX_TIMEOUT):
        raise ValueError(f"timeout must be a number of seconds in (0, {MAX_TIMEOUT:g}]; got {timeout!r}")
    if not budget > 0:
        raise ValueError(f"budget must be > 0 seconds; got {budget!r}")
    if not (isinstance(memory_mb, int) and memory_mb >= 16):
        raise ValueError(f"memory must be an integer >= 16 MiB; got {memory_mb!r}")
    chosen = isolation.choose(tier) if isolate and drop else None
    if shard is not None:
        shard = shards.check_shard(shard)
    early = _early_server(lab, labs_dir, Path(out), force, chosen)
    server = None
    try:
        try:
            # the master beside the first sandboxes only where they cannot write what it reads
            loaded = load_lab(lab, labs_dir=labs_dir, background=isolation.confines_writes(chosen))
        except OSError as exc:
            raise LabNotFoundError(f"{exc.filename or lab}: the lab cannot be read ({exc.strerror})") from None
        loaded.references = {q.name: FixedCaseReference(q, loaded.references[q.name]) for q in loaded.lab.questions}
        out = _prepare_out(Path(out).resolve())
        subs, problems = collect(submissions)
        subs = shards.select(subs, shard)
        for line in problems:
            log.warning("%s", line)
        for s in subs:
            if s.problem:
                log.warning("%s", s.problem)
        if marks and not loaded.lab.manual:
            raise GraderError(f"lab {loaded.lab.name!r} has no question marked by hand: --marks does not apply")
        answers = marking.collect_answers(loaded, subs) if loaded.lab.manual else {}
        new_marks = marking.read_all_marks(marks, loaded.lab.name, [m.describe() for m in loaded.lab.manual],
                                           answers) if marks else {}
        hide = [str(out), str(Path(__file__).resolve().parent)] + sorted({str(Path(p).resolve().parent if Path(p).is_file() else Path(p).resolve())
                                    for p in submissions if Path(p).exists()})
        settings = Settings(timeout=float(timeout), memory_mb=memory_mb, budget=float(budget),
                            isolate=isolate, drop=drop, hide=hide)
        done, todo = {}, []
        for s in subs:
            path = out / "results" / f"{safe_name(s.student)}.json"
            old = None if force else _reusable(path, s, loaded, settings)
            if old is not None:
                done[s.student] = old
            else:
                todo.append((s, path))
        if todo:
            server = start_server(loaded, chosen, list(loaded.hide) + list(settings.hide), early)
            _run(todo, done, loaded, settings, jobs, progress, server)
        loaded.wait_master()      # its failure stops the batch even when every result was stored
        results = [done[s.student] for s in subs]
        combined = marking.apply_marks(loaded.lab, results, answers, new_marks, out, marks) \
            if loaded.lab.manual else results
        _write_outputs(combined, loaded, out, gradescope, settings, shard)
        write_lms_files(combined, loaded.lab, out, lms)
        write_attempts(submissions, subs, loaded.lab, out)
        return GradeReport(results, problems, len(todo), len(subs) - len(todo), out, combined)
    finally:
        for used in (server, early):    # early: stopped if unused; closing one twice is harmless
            if used is not None:
                used.close()


def _early_server(lab, labs_dir, out, force, tier):
    """A fork server started before the lab is loaded, from its declared needs, or None.

    It preloads on one core while this process imports the definition and runs the master
    on the other. Not started when a rerun may find every result stored (the output folder
    holds results and ``force`` is off): it would preload for nothing.
    """
    needs = declared_needs(lab, labs_dir=labs_dir)
    if needs is None or (not force and any((out / "results").glob("*.json"))):
        return None
    return ForkServer(preload=needs["preload"], python_path=needs["python_path"], tier=tier,
                      hide=None, warm=needs["warm"])


def _prepare_out(out):
    """Create the output folders and prove they are writable, or raise one clear error."""
    try:
        for sub in ("results", "feedback"):
            (out / sub).mkdir(parents=True, exist_ok=True)
        for stale in (out / "results").glob(".tmp-*.part"):
            stale.unlink()  # left by a run that was killed while writing
        atomic_write(out / "results" / ".write-probe", "")
        (out / "results" / ".write-probe").unlink()
    except OSError as exc:
        what = "is not a folder" if isinstance(exc, (FileExistsError, NotADirectoryError)) else \
            f"cannot be written ({exc.strerror})"
        raise GraderError(f"output folder {out}: {what}") from None
    return out


def start_server(loaded, tier, hide, early=None):
    """Start the fork server of ``loaded`` (or finish ``early``'s start): preloads and warm statements, checked.

    Parameters
    ----------
    loaded : grader.labs.LoadedLab
    tier : str or None
        Isolation tier of its sandboxes.
    hide : list of str
        Paths hidden from the sandboxes (the container tier's tree leaves them out).
    early : ForkServer, optional
        A server started with ``hide=None`` before the lab was loaded: used when it was
        started with the loaded lab's needs, else stopped.

    Returns
    -------
    ForkServer

    Raises
    ------
    AuthoringError
        When a module of ``Lab(preload=...)`` does not import in the server, or the lab's
        warm statements raise there (the server is stopped).
    """
    if early is not None and early.needs == dict(loaded.server_needs(), tier=tier):
        server = early.ready(hide)
    else:
        if early is not None:
            early.close()
        server = ForkServer(preload=loaded.preload, python_path=loaded.python_path, tier=tier,
                            hide=hide, warm=loaded.warm)
    failed = {m: why for m, why in server.preload_failed.items() if m in loaded.lab.preload}
    problem = None
    if failed:
        name, why = next(iter(failed.items()))
        problem = (f"preload module {name!r} does not import in the sandbox ({str(why)[:200]}): "
                   "fix it in Lab(preload=...)")
    elif server.warm_failed:
        problem = (f"its warm statements raise in the fork server ({server.warm_failed[:200]}): "
                   "fix Lab(warm=...)")
    if problem:
        server.close()
        raise AuthoringError(f"lab {loaded.lab.name!r}: {problem} before grading")
    return server


def _run(todo, done, loaded, settings, jobs, progress, server):
    """Grade ``todo`` into ``done``: ``jobs`` threads drive sandboxes, one more judges.

    The judging thread computes the expected outputs (the master's first, when it runs in
    the background) and judges each submission whose sandboxes have finished, while the
    sandboxes of the next ones run: the references' work is off the sandboxes' way.
    It ends by shutting ``server`` down (:meth:`grader.forkserver.ForkServer.shutdown`):
    the caller closes it once the outputs are written, which its tree's removal overlaps.
    """
    bar = _progress(len(todo), progress)
    finished = queue.Queue()       # futures of judged submissions, and of runs that raised
    judges = ThreadPoolExecutor(max_workers=1, thread_name_prefix="grader-judge")
    pool = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="grader-run")

    stopping = threading.Event()

    def judge(ran, path):
        result = judge_submission(ran)
        if not stopping.is_set():      # a stopped batch's last runs were cut short: not stored
            atomic_write(path, dumps(result))
        return ran.submission.student, result

    def work(item):
        sub, path = item
        judges.submit(judge, run_submission(sub, loaded, server, settings), path).add_done_callback(finished.put)

    def failed(fut):        # a future that raised goes to the loop, which raises it
        if not fut.cancelled() and fut.exception() is not None:
            finished.put(fut)

    try:
        # the judging thread's first task: a master that fails stops the batch at once, not
        # after the first sandboxes have run (the queued submissions are then never started)
        judges.submit(loaded.wait_master).add_done_callback(failed)
        for item in todo:
            pool.submit(work, item).add_done_callback(failed)
        for _ in todo:
            student, result = finished.get().result()
            done[student] = result
            if result["status"] in ("error", "wrong_lab"):  # ungradable: logged by the runner
                log.warning("%s: %s", student, result["message"])
            if bar is not None:
                bar.update(1)
    except BaseException:           # a master failure, Ctrl-C, a full disk: the batch stops now
        stopping.set()              # first, so no row cut short by the next line is stored
        server.stop()
        raise
    finally:
        pool.shutdown(cancel_futures=True)      # after a failure: nothing new starts, and
        judges.shutdown(cancel_futures=True)    # the queued judgements are dropped
        if bar is not None:
            bar.close()
        server.shutdown()


def _write_outputs(results, loaded, out, gradescope, settings, shard=None):
    lab = loaded.lab
    for r in results:
        atomic_write(out / "feedback" / f"{safe_name(r['student'])}.md", student_markdown(r, lab))
    atomic_write(out / "gradebook.csv", gradebook_csv(results, lab))
    everything = {"lab": lab.name, "lab_version": loaded.version, "max_score": lab.max_points,
                  "questions": [{"name": q.name, "function": q.function, "points": q.points,
                                 "compare": q.compare.describe(), "forbid": list(loaded.forbid[q.name])}
                                for q in lab.questions],
                  "settings": settings.record(),
                  "results": [{k: v for k, v in r.items() if k != "elapsed_s"} for r in results]}
    if lab.manual:
        everything.update(manual=[m.describe() for m in lab.manual], autograded_max=lab.max_points,
                          max_score=lab.total_points)
    if shard is not None:
        everything[shards.SHARD_KEY] = list(shard)
    atomic_write(out / "grades.json", dumps(everything))
    if gradescope:
        for r in results:
            folder = out / "gradescope" / safe_name(r["student"])
            folder.mkdir(parents=True, exist_ok=True)
            atomic_write(folder / "results.json", dumps(gradescope_results(r, lab)))
        if len(results) == 1:
            atomic_write(out / "results.json", dumps(gradescope_results(results[0], lab)))
