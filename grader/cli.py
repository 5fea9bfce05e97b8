"""The ``grader`` command: a thin layer over :func:`grader.assign.assign`, :func:`grader.grade.grade`,
:func:`grader.audit.audit` and :func:`grader.similarity.similarity`.

Exit codes: 0 done (individual bad submissions are reported, one line each, and graded
as errors); 1 the audit found surviving mutants; 2 usage error, unknown lab, malformed lab,
nothing to grade, a marks file refused (``--marks``, one line naming the row or column), or
fewer than two readable submissions to compare.
"""

import argparse
import gc
import logging
import sys

from .errors import GraderError
from .exports import TerminalFormatter

__all__ = ["main", "command", "build_parser"]

log = logging.getLogger("grader")


def build_parser():
    """Return the argument parser of the ``grader`` command."""
    parser = argparse.ArgumentParser(
        prog="grader", description="Write student handouts of a lab and grade submissions in "
        "sandboxes.")
    parser.add_argument("--labs", default=None, help="folder holding the labs (default: ./labs)")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings only, no progress bar")
    sub = parser.add_subparsers(dest="command", required=True)
    a = sub.add_parser("assign", help="write the student notebook and self-check file")
    a.add_argument("lab", help="lab name or folder")
    a.add_argument("--out", required=True, help="output folder")
    a.add_argument("--install-from", metavar="SOURCE",
                   help="where the handout's install cell gets ecool-labs (a git URL, a wheel "
                        "URL or path; default: where this installation came from)")
    g = sub.add_parser("grade", help="grade submissions in sandboxes")
    g.add_argument("lab", help="lab name or folder")
    g.add_argument("submissions", nargs="+", help="notebooks, folders or zip archives")
    g.add_argument("--out", required=True, help="output folder")
    g.add_argument("--jobs", type=int, default=1, help="submissions graded at once (default 1)")
    g.add_argument("--timeout", type=float, default=20.0,
                   help="seconds per notebook cell and per question (default 20)")
    g.add_argument("--memory", type=int, default=512,
                   help="MiB per submission beyond the preloaded modules (default 512)")
    g.add_argument("--budget", type=float, default=300.0,
                   help="seconds one whole submission may take, restarts included (default 300)")
    g.add_argument("--gradescope", action="store_true", help="also write Gradescope results.json")
    g.add_argument("--force", action="store_true", help="regrade submissions already graded")
    g.add_argument("--canvas-assignment-id", type=int, default=None, metavar="ID",
                   help="Canvas id of the assignment, for the header of canvas_import.csv")
    g.add_argument("--lms-points", type=float, default=None, metavar="P",
                   help="points of the LMS assignment: totals in the LMS files are rescaled to it")
    g.add_argument("--marks", action="append", default=[], metavar="CSV",
                   help="marks of the questions marked by hand (OUT/manual/<q>_marks.csv filled "
                        "in); repeatable")
    _add_similarity(sub)
    _add_cluster_commands(sub, g)
    _add_audit(sub)
    return parser


def _add_similarity(sub):
    s = sub.add_parser("similarity", help="pairwise code similarity, handout code removed")
    s.add_argument("lab", help="lab name or folder")
    s.add_argument("submissions", nargs="+", help="notebooks, folders or zip archives")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--base", action="append", default=[], metavar="FILE",
                   help="extra code everyone had (.py or .ipynb); repeatable")
    s.add_argument("--k", type=int, default=15, help="tokens per k-gram (default 15)")
    s.add_argument("--window", type=int, default=8, help="winnowing window in k-grams (default 8)")
    s.add_argument("--common", type=int, default=10,
                   help="ignore code found in more than this many submissions (default 10)")
    s.add_argument("--top", type=int, default=25, help="pairs shown in the HTML page (default 25)")
    s.add_argument("--jobs", type=int, default=1, help="processes reading submissions (default 1)")


def _similarity(args):
    from .similarity import Settings, similarity
    from .similarity_report import write_report
    report = similarity(args.lab, args.submissions, base_files=args.base, labs_dir=args.labs,
                        jobs=args.jobs, settings=Settings(k=args.k, window=args.window, common=args.common))
    paths = write_report(report, args.out, top=args.top)
    log.info("%d submissions, %d pairs sharing code; report: %s", len(report.documents),
             len(report.pairs), paths["html"])
    return 0


def _add_cluster_commands(sub, grade_parser):
    """Isolation tiers, shards, merge and the Gradescope bundle (see :mod:`grader.isolation`)."""
    grade_parser.add_argument("--isolation", default=None,
                              help="force an isolation tier: auto, full, container, userns, landlock, "
                                   "rlimits (default: $GRADER_ISOLATION, else the strongest available)")
    grade_parser.add_argument("--shard", default=None, metavar="I/N",
                              help="grade only the I-th of N deterministic slices (1 <= I <= N)")
    sub.add_parser("doctor", help="print each protection and whether this machine gives it")
    m = sub.add_parser("merge", help="join the outputs of sharded runs into one")
    m.add_argument("shards", nargs="+", help="output folders of grader grade --shard I/N")
    m.add_argument("--out", required=True, help="output folder of the merged run")
    b = sub.add_parser("bundle", help="write a Gradescope autograder zip for a lab")
    b.add_argument("lab", help="lab name or folder")
    b.add_argument("--out", required=True, help="zip file to write (autograder.zip)")


def _add_audit(sub):
    u = sub.add_parser("audit", help="mutation-test the lab's cases: which wrong solutions keep "
                                     "more than half of the points")
    u.add_argument("lab", help="lab name or folder")
    u.add_argument("--out", default=None, help="folder for audit.md and audit.json")
    u.add_argument("--question", action="append", default=None,
                   help="audit only this question (repeatable)")
    u.add_argument("--draws", type=int, default=2,
                   help="pseudo-submissions whose drawn cases each mutant meets (default 2)")
    u.add_argument("--jobs", type=int, default=1, help="mutants run at once (default 1)")
    u.add_argument("--timeout", type=float, default=None,
                   help="seconds per mutant (default: max(5, 10 x the solution's time))")


def _audit(args):
    from .audit import audit
    report = audit(args.lab, out=args.out, labs_dir=args.labs, draws=args.draws, jobs=args.jobs,
                   questions=args.question, timeout=args.timeout)
    for q in report.questions:
        for s in q.unexplained:
            log.warning("%s: %s keeps %g/%g", q.name, s["label"], s["score"], q.points)
        for label in q.stale:
            log.warning("%s: %s is listed as equivalent but does not survive", q.name, label)
    if args.out:
        log.info("report: %s", f"{args.out}/audit.md")
    return 0 if report.passed else 1


class _StderrHandler(logging.StreamHandler):
    """A handler on whatever ``sys.stderr`` is when it writes, not the one it was made with
    (an earlier call's captured or closed stream must not swallow later messages)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def _setup_logging(quiet):
    handler = _StderrHandler()
    handler.setFormatter(TerminalFormatter("grader: %(message)s"))
    root = logging.getLogger("grader")
    root.handlers[:] = [handler]
    root.setLevel(logging.WARNING if quiet else logging.INFO)
    root.propagate = False


def command(program=None):
    """The ``grader`` program: run ``program`` (default :func:`main`); return its exit code.

    Before the interpreter exits, ``gc.freeze()`` moves every object into the permanent
    generation, which the interpreter's last garbage collection does not walk: after a
    batch, the lab's, numba's and matplotlib's objects made that walk 0.4-0.6 s of
    nothing, every run. The objects are still freed with their modules; only cycles are
    left to the end of the process, as they may be at any exit.

    Parameters
    ----------
    program : callable, optional
        A ``main()`` without arguments returning the exit code (``python -m
        grader.autograder`` passes its own).

    Returns
    -------
    int
        The exit code.
    """
    code = (program or main)()
    gc.freeze()
    return code


def main(argv=None):
    """Run the command line; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    _setup_logging(args.quiet)
    try:
        if args.command in CLUSTER_COMMANDS:
            return CLUSTER_COMMANDS[args.command](args)
        if args.command == "assign":
            from .assign import assign
            paths = assign(args.lab, out=args.out, labs_dir=args.labs,
                           install_from=args.install_from)
            log.info("student notebook: %s", paths["notebook"])
            return 0
        if args.command == "similarity":
            return _similarity(args)
        if args.command == "audit":
            return _audit(args)
        from .grade import grade
        from .lms import LmsOptions
        from .shards import parse_shard
        lms = LmsOptions(canvas_assignment=args.canvas_assignment_id, points=args.lms_points)
        shard = parse_shard(args.shard) if args.shard is not None else None
        report = grade(args.lab, args.submissions, out=args.out, jobs=args.jobs, timeout=args.timeout,
                       memory_mb=args.memory, budget=args.budget, gradescope=args.gradescope,
                       force=args.force, labs_dir=args.labs, progress=not args.quiet, lms=lms,
                       tier=args.isolation, shard=shard, marks=args.marks)
    except GraderError as exc:
        log.error("%s", exc)
        return 2
    except ValueError as exc:
        log.error("%s", exc)
        return 2
    except OSError as exc:  # the output folder filled up or vanished during the run
        log.error("%s: %s", exc.filename or "output", exc.strerror or exc)
        return 2
    if not report.results and shard is not None:
        log.info("shard %s holds no submission; %s written", args.shard, report.out / "grades.json")
        return 0
    if not report.results:
        log.error("nothing to grade")
        return 2
    log.info("graded %d, reused %d; gradebook: %s", report.graded, report.reused,
             report.out / "gradebook.csv")
    return 0


def _doctor(args):
    from .isolation import doctor_report
    for line in doctor_report():
        print(line)
    return 0


def _merge(args):
    from .shards import merge
    results = merge(args.shards, args.out)
    log.info("merged %d shards, %d submissions; gradebook: %s", len(args.shards), len(results),
             f"{args.out}/gradebook.csv")
    return 0


def _bundle(args):
    from .bundle import bundle
    path = bundle(args.lab, out=args.out, labs_dir=args.labs)
    log.info("Gradescope autograder: %s", path)
    return 0


CLUSTER_COMMANDS = {"doctor": _doctor, "merge": _merge, "bundle": _bundle}


if __name__ == "__main__":
    sys.exit(main())
