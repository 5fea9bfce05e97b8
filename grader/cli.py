"""The ``grader`` command: a thin layer over :func:`grader.assign.assign`, :func:`grader.grade.grade` and :func:`grader.audit.audit`.

Exit codes: 0 done (individual bad submissions are reported, one line each, and graded
as errors); 1 the audit found surviving mutants; 2 usage error, unknown lab, malformed lab,
or nothing to grade.
"""

import argparse
import logging
import sys

from .errors import GraderError

__all__ = ["main", "build_parser"]

log = logging.getLogger("grader")


def build_parser():
    """Return the argument parser of the ``grader`` command."""
    parser = argparse.ArgumentParser(prog="grader", description=__doc__.split("\n")[0])
    parser.add_argument("--labs", default=None, help="folder holding the labs (default: ./labs)")
    parser.add_argument("-q", "--quiet", action="store_true", help="warnings only, no progress bar")
    sub = parser.add_subparsers(dest="command", required=True)
    a = sub.add_parser("assign", help="write the student notebook and self-check file")
    a.add_argument("lab", help="lab name or folder")
    a.add_argument("--out", required=True, help="output folder")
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
    return parser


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


def _setup_logging(quiet):
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("grader: %(message)s"))
    root = logging.getLogger("grader")
    root.handlers[:] = [handler]
    root.setLevel(logging.WARNING if quiet else logging.INFO)
    root.propagate = False


def main(argv=None):
    """Run the command line; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    _setup_logging(args.quiet)
    try:
        if args.command == "assign":
            from .assign import assign
            paths = assign(args.lab, out=args.out, labs_dir=args.labs)
            log.info("student notebook: %s", paths["notebook"])
            return 0
        if args.command == "audit":
            return _audit(args)
        from .grade import grade
        report = grade(args.lab, args.submissions, out=args.out, jobs=args.jobs, timeout=args.timeout,
                       memory_mb=args.memory, budget=args.budget, gradescope=args.gradescope,
                       force=args.force,
                       labs_dir=args.labs, progress=not args.quiet)
    except GraderError as exc:
        log.error("%s", exc)
        return 2
    except ValueError as exc:
        log.error("%s", exc)
        return 2
    if not report.results:
        log.error("nothing to grade")
        return 2
    log.info("graded %d, reused %d; gradebook: %s", report.graded, report.reused,
             report.out / "gradebook.csv")
    return 0


if __name__ == "__main__":
    sys.exit(main())
