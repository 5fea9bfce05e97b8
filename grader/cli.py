"""The ``grader`` command: a thin layer over :func:`grader.assign.assign` and :func:`grader.grade.grade`.

Exit codes: 0 done (individual bad submissions are reported, one line each, and graded
as errors); 2 usage error, unknown lab, malformed lab, or nothing to grade.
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
    g.add_argument("--gradescope", action="store_true", help="also write Gradescope results.json")
    g.add_argument("--force", action="store_true", help="regrade submissions already graded")
    _add_cluster_commands(sub, g)
    return parser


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
        if args.command in CLUSTER_COMMANDS:
            return CLUSTER_COMMANDS[args.command](args)
        if args.command == "assign":
            from .assign import assign
            paths = assign(args.lab, out=args.out, labs_dir=args.labs)
            log.info("student notebook: %s", paths["notebook"])
            return 0
        from .grade import grade
        from .shards import parse_shard
        shard = parse_shard(args.shard) if args.shard is not None else None
        report = grade(args.lab, args.submissions, out=args.out, jobs=args.jobs, timeout=args.timeout,
                       memory_mb=args.memory, gradescope=args.gradescope, force=args.force,
                       labs_dir=args.labs, progress=not args.quiet, tier=args.isolation, shard=shard)
    except GraderError as exc:
        log.error("%s", exc)
        return 2
    except ValueError as exc:
        log.error("%s", exc)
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
