"""Command line: ``assessment report`` and ``assessment check`` (a thin layer over the API).

Bad input prints one line on stderr and exits with status 2, without a traceback.
"""

import argparse
import logging
import os
import sys

# The report's arrays are tall and narrow and its few matrix products tiny: OpenBLAS's worker
# threads (started when numpy is imported, which is after this line) only spin, about a
# second of CPU on 2 M rows and a third of numpy's import. One thread, unless the user chose.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__all__ = ["main", "build_parser"]

EXIT_BAD_INPUT = 2


def build_parser():
    """The argument parser of the ``assessment`` command.

    Returns
    -------
    argparse.ArgumentParser
        With sub-commands ``report`` and ``check``.

    Examples
    --------
    >>> build_parser().parse_args(["check", "t.csv"]).command
    'check'
    """
    parser = argparse.ArgumentParser(
        prog="assessment", description="Pre/post survey learning-gain tables (Patil 2012, "
                                       "Tables 3.1, 3.2) and a checker for published F, p.")
    parser.add_argument("-q", "--quiet", action="store_true", help="only errors on stderr")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("report", help="tables, plots, report.md and report.json from a survey")
    rep.add_argument("survey", nargs="+",
                     help="survey CSV(s): wide or long layout, or Google Forms, Qualtrics or "
                          "Canvas exports (several files are stacked, e.g. pre and post)")
    rep.add_argument("--items", required=True, help="item → goal map CSV (columns item, goal)")
    rep.add_argument("--out", required=True, help="output folder")
    rep.add_argument("--phases", help="phases in time order, comma-separated (e.g. pre,mid,post)")
    rep.add_argument("--scale", default="1,5", help="lowest,highest score (default 1,5)")
    rep.add_argument("--term", help="term of every row, for files without a term column")
    rep.add_argument("--phase", action="append",
                     help="phase of every row of a file without a phase column; once per "
                          "survey file, in the same order")
    rep.add_argument("--labels", help="text answer → score CSV (columns label, value)")
    rep.add_argument("--duplicates", choices=("error", "first", "last"), default="error",
                     help="a repeated student × term × phase: error (default), or keep the "
                          "first or the last row")
    rep.add_argument("--id-column", help="column of the student id (default: student_id, "
                                         "id, Email Address, … see docs)")
    rep.add_argument("--term-column", help="column of the term (default: term, semester)")
    rep.add_argument("--phase-column", help="column of the phase (default: phase, wave)")
    rep.add_argument("--strict-columns", action="store_true",
                     help="refuse columns that are neither keys nor mapped items")
    rep.add_argument("--outcomes", help="ABET outcomes map CSV (columns outcome, evidence, "
                                        "name, max_points, target)")
    rep.add_argument("--gradebook", nargs="+", default=[],
                     help="gradebook.csv file(s) written by grader grade (direct evidence; "
                          "the folder of each names its lab)")
    chk = sub.add_parser("check", help="which df2 reproduce each published (F, p) pair")
    chk.add_argument("table", help="CSV with columns term, goal, F, p and optionally df1, df2")
    chk.add_argument("--max-df2", type=int, default=10_000, help="largest df2 tried")
    chk.add_argument("--f-rounded", action="store_true",
                     help="let F vary within its rounding too (default: F exact)")
    chk.add_argument("--csv", help="also write the result to this CSV file")
    chk.add_argument("--strict", action="store_true",
                     help="exit with status 1 if a pair is impossible or a decision error")
    return parser


def _scale(text):
    """Parse ``"1,5"`` into (1.0, 5.0)."""
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--scale must be two numbers like 1,5; got {text!r}") from None
    if not low < high:
        raise ValueError(f"--scale needs lowest < highest; got {text!r}")
    return low, high


def _report(args):
    """Run ``assessment report``."""
    from .analysis import analyze
    from .report import write_report
    from .survey import load_survey

    phases = [p.strip() for p in args.phases.split(",")] if args.phases else None
    survey = load_survey(args.survey, args.items, scale=_scale(args.scale), phases=phases,
                         term=args.term, phase=args.phase, labels=args.labels,
                         duplicates=args.duplicates, id_column=args.id_column,
                         term_column=args.term_column, phase_column=args.phase_column,
                         strict_columns=args.strict_columns)
    analysis = analyze(survey)
    inputs = [*args.survey, args.items] + ([args.labels] if args.labels else [])
    outcomes = None
    if args.gradebook and not args.outcomes:
        raise ValueError("--gradebook needs --outcomes MAP.csv (which questions measure which "
                         "outcome)")
    if args.outcomes:
        from .abet import evaluate, load_gradebook, load_outcomes
        outcomes = evaluate(load_outcomes(args.outcomes),
                            [load_gradebook(p) for p in args.gradebook], analysis,
                            map_path=args.outcomes)
        inputs += [args.outcomes, *args.gradebook]
    files = write_report(analysis, args.out, inputs=inputs, outcomes=outcomes)
    print(f"wrote {len(files)} files to {args.out} (report: {files[-3]}, {files[-2]})")
    return 0


def _check(args):
    """Run ``assessment check``."""
    from .consistency import check_table
    from .tables import check_table_rows, to_markdown, write_csv

    if args.csv:
        from pathlib import Path
        if Path(args.csv).resolve() == Path(args.table).resolve():
            raise ValueError(f"{args.csv}: is the input file; choose another --csv")
    terms = check_table(args.table, max_df2=args.max_df2, f_rounded=args.f_rounded)
    header, rows = check_table_rows(terms)
    print(to_markdown(header, rows), end="")
    for t in terms:
        print(f"{t.term}: n = {_n_text(t)}")
    if args.csv:
        write_csv(args.csv, header, rows)
    impossible = sum(len(t.flagged) for t in terms)
    decisions = sum(p.decision_error for t in terms for p in t.pairs)
    print(f"{impossible} pair(s) that no df2 can give (or not the reported one)")
    print(f"{decisions} decision error(s): the p of F and the reported p on different sides "
          "of .05")
    return 1 if (args.strict and (impossible or decisions)) else 0


def _n_text(term):
    """The student counts of a checked term, as text.

    Parameters
    ----------
    term : TermCheck
        A checked term.

    Returns
    -------
    str
        e.g. ``"22–23"``, or ``"none"``.
    """
    from .consistency import format_ranges
    return format_ranges(term.n, open_end=term.max_df2 // term.df1 + 1)


def main(argv=None):
    """Entry point of the ``assessment`` command.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 done, 1 inconsistencies found with ``check --strict``, 2 bad input.

    Examples
    --------
    >>> main(["check", "no/such.csv"])
    2
    """
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.ERROR if args.quiet else logging.WARNING,
                        format="%(levelname)s: %(message)s")
    try:
        return _report(args) if args.command == "report" else _check(args)
    except (ValueError, OSError) as exc:
        message = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"assessment: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT
