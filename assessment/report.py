"""Write the coordinator's report to a folder: tables, plots, a one-page summary, JSON.

Files written in ``out``:

========================  =====================================================================
``means.md``, ``.csv``    Table 3.1 layout: mean (SD) per term, phase and goal
``f_tests.md``, ``.csv``  Table 3.2 layout: F (p) per term and goal, with n
``statistics.csv``        every statistic, one row per term × goal, full precision
``means.svg``             means with 95 % CIs per goal and term
``differences.svg``       paired differences per goal and term
``excluded.csv``          every student left out (``student_id, term, reason``)
``report.md``             what was analysed, results in APA-style sentences, both tables,
                          gains and effect sizes with CIs, per-item table, notes, excluded
``report.html``           the same, one self-contained page (figures embedded)
``report.json``           the machine-readable result (keys in ``docs/assessment.md``)
========================  =====================================================================

Input files are never overwritten: asking to write over one is an error.
"""

import json
import logging
import os
from pathlib import Path

from .analysis import to_json_dict
from .apa import apa_sentence
from .document import to_html, to_markdown_text
from .errors import InputError, where
from .plots import plot_differences, plot_means
from .tables import f_table, fmt, fmt_p, means_table, statistics_table, to_markdown, write_csv

__all__ = ["write_report", "OUTPUT_FILES", "report_blocks"]

log = logging.getLogger(__name__)

OUTPUT_FILES = ("means.md", "means.csv", "f_tests.md", "f_tests.csv", "statistics.csv",
                "excluded.csv", "means.svg", "differences.svg", "report.md", "report.html",
                "report.json")

EXCLUDED_SHOWN = 200
"""Excluded students listed in ``report.md`` itself; all of them are in ``excluded.csv``."""
"""Names of the files :func:`write_report` writes."""


def _effects_table(analysis):
    """Effect sizes, Holm p and Wilcoxon per term × goal (for the one-page report)."""
    header = ["Term", "Goal", "n", "gain [95 % CI]", "d_z", "d_av", "g_av", "p Holm",
              "Wilcoxon W (p)", "α pre / post", "improvement %"]
    rows = []
    for r in analysis.rows:
        if "p" not in r:
            rows.append([r["term"], r["goal"], str(r["n"])] + ["–"] * 8)
            continue
        rows.append([
            r["term"], r["goal"], str(r["n"]),
            f"{r['mean_diff']:+.2f} [{r['ci_low']:.2f}, {r['ci_high']:.2f}]",
            fmt(r["d_z"]), fmt(r["d_av"]), fmt(r["g_av"]), fmt_p(r["p_holm"]),
            f"{fmt(r['wilcoxon_W'], 1)} ({fmt_p(r['wilcoxon_p'])})",
            f"{fmt(r['alpha_pre'])} / {fmt(r['alpha_post'])}", fmt(r["improvement_pct"], 1),
        ])
    return header, rows


def _gains_table(analysis):
    """Normalised gains and effect-size intervals per term × goal."""
    header = ["Term", "Goal", "n", "Hake g", "mean g (n at max)", "Marx–Cummings c",
              "d_z [95 % CI]", "d_av [95 % CI]", "d_av (Lakens)", "α pre [CI]", "α post [CI]"]

    def ci(value, limits):
        return f"{fmt(value)} [{fmt(limits[0])}, {fmt(limits[1])}]"

    rows = []
    for r in analysis.rows:
        if "p" not in r:
            continue
        rows.append([r["term"], r["goal"], str(r["n"]), fmt(r["g_hake"]),
                     f"{fmt(r['g_mean'])} ({r['n_at_max']})", fmt(r["c_marx"]),
                     ci(r["d_z"], r["d_z_ci"]), ci(r["d_av"], r["d_av_ci"]),
                     fmt(r["d_av_lakens"]), ci(r["alpha_pre"], r["alpha_pre_ci"]),
                     ci(r["alpha_post"], r["alpha_post_ci"])])
    return header, rows


def _pairwise_table(analysis):
    """Holm-corrected pairwise comparisons of the phases (k > 2)."""
    header = ["Term", "Goal", "pair", "mean difference", "t", "p", "p Holm", "d_z"]
    rows = [[r["term"], r["goal"], f"{c['a']} → {c['b']}", fmt(c["mean_diff"]), fmt(c["t"]),
             fmt_p(c["p"]), fmt_p(c["p_holm"]), fmt(c["d_z"])]
            for r in analysis.rows if r.get("pairwise") for c in r["pairwise"]]
    return header, rows


def report_blocks(analysis, source="the survey", *, outcomes=None):
    """The report's content as document blocks (see :mod:`assessment.document`).

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    source : str, optional
        How to name the input in the text.
    outcomes : list of tuple, optional
        Blocks of the ABET section (:func:`assessment.abet.evaluate`), placed before the
        notes.

    Returns
    -------
    list of tuple
        Headings, paragraphs, tables, figures.
    """
    k = len(analysis.phases)
    first, last = analysis.phases[0], analysis.phases[-1]
    test = ("F(1, n − 1) of the repeated-measures ANOVA (= t² of the paired t test)" if k == 2
            else f"F({k - 1}, {k - 1}(n − 1)) of the repeated-measures ANOVA over "
                 f"{', '.join(analysis.phases)}, with the Greenhouse–Geisser p, and paired t "
                 "tests between every two phases, Holm-corrected")
    pooled = [r for r in analysis.rows if r["pooled"] and "improvement_pct" in r]
    gains = ", ".join(f"{r['goal']} {r['improvement_pct']:.1f} %" for r in pooled)
    blocks = [
        ("h1", "Learning-gain report"),
        ("p", f"Source: {source}. Terms: {', '.join(analysis.terms)}. Phases: "
              f"{', '.join(analysis.phases)}. Goals: {', '.join(analysis.goals)}."),
        ("p", f"Each student's goal score is the mean of the goal's items; students are paired "
              f"across phases and those with a missing phase or answer are left out (named "
              f"below). Tests: {test}; effect sizes, normalised gains and Wilcoxon compare "
              f"{first} with {last}; Holm's correction is over the goals of each term."),
    ]
    if gains:
        blocks.append(("p", f"Improvement ({last} − {first} mean as a share of the "
                            f"{analysis.scale_max:g}-point scale, averaged over the terms): "
                            f"{gains}."))
    blocks += [("h2", "Results in words"),
               ("list", [apa_sentence(r) for r in analysis.rows if "p" in r]),
               ("h2", "Mean (SD)"), ("table", *means_table(analysis)),
               ("h2", "F (p)"), ("table", *f_table(analysis)),
               ("h2", "Normalised gains, effect sizes and reliability"),
               ("table", *_gains_table(analysis)),
               ("h2", "Other tests"), ("table", *_effects_table(analysis))]
    if k > 2:
        blocks += [("h2", "Pairwise comparisons (Holm)"), ("table", *_pairwise_table(analysis))]
    blocks += [("img", "means.svg", "mean goal score per phase"),
               ("img", "differences.svg", "paired differences")]
    if analysis.item_table:
        blocks += [("h2", "Items"),
                   ("p", "Every answer of each phase (not only the paired students)."),
                   ("table", *analysis.item_table)]
    blocks += outcomes or []
    blocks += [("h2", "Notes"), ("list", list(analysis.notes) or ["none"]),
               ("h2", "Excluded students")]
    shown = analysis.excluded[:EXCLUDED_SHOWN]
    if shown:
        rest = len(analysis.excluded) - len(shown)
        blocks += [("table", ["student_id", "term", "reason"], [list(e) for e in shown]),
                   ("p", f"… and {rest} more: every one is in excluded.csv." if rest else
                         "The same list is in excluded.csv.")]
    else:
        blocks.append(("p", "None: every student has answers in every phase to every item."))
    return blocks


def _guard(out, inputs):
    """Raise if an output file would replace one of the inputs."""
    protected = {Path(p).resolve() for p in inputs}
    for name in OUTPUT_FILES:
        target = (out / name).resolve()
        if target in protected:
            raise InputError(where(target) + "is an input file; choose another --out folder")


def write_report(analysis, out, *, inputs=(), source=None, outcomes=None):
    """Write every report file into ``out``.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    out : str or os.PathLike
        Folder (created if missing); the files of ``OUTPUT_FILES`` in it are replaced.
    inputs : sequence of path, optional
        Input files that must not be overwritten.
    source : str, optional
        How the report names its input; default the first of ``inputs``.
    outcomes : tuple, optional
        ``(blocks, json)`` of the ABET section (:func:`assessment.abet.evaluate`): the blocks
        go into report.md/html, the JSON into report.json under ``"outcomes"``.

    Returns
    -------
    list of pathlib.Path
        The files written.

    Raises
    ------
    InputError
        If an output file would replace an input file, or ``out`` is a file.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(where(out) + "--out must be a folder, and this is a file")
    _guard(out, inputs)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for stem, table in (("means", means_table(analysis)), ("f_tests", f_table(analysis))):
        (out / f"{stem}.md").write_text(to_markdown(*table), encoding="utf-8")
        write_csv(out / f"{stem}.csv", *table)
        written += [out / f"{stem}.md", out / f"{stem}.csv"]
    write_csv(out / "statistics.csv", *statistics_table(analysis))
    write_csv(out / "excluded.csv", ["student_id", "term", "reason"],
              [list(e) for e in analysis.excluded])
    plot_means(analysis, out / "means.svg")
    plot_differences(analysis, out / "differences.svg")
    source = source or (os.fspath(inputs[0]) if inputs else "the survey")
    blocks = report_blocks(analysis, source, outcomes=outcomes[0] if outcomes else None)
    (out / "report.md").write_text(to_markdown_text(blocks), encoding="utf-8")
    (out / "report.html").write_text(to_html(blocks, out, "Learning-gain report"),
                                     encoding="utf-8")
    data = to_json_dict(analysis)
    if outcomes:
        data["outcomes"] = outcomes[1]
    with open(out / "report.json", "w", encoding="utf-8") as handle:
        json.dump(data, handle, indent=1, allow_nan=False)
        handle.write("\n")
    written += [out / name for name in ("statistics.csv", "excluded.csv", "means.svg",
                                        "differences.svg",
                                        "report.md", "report.html", "report.json")]
    log.info("wrote %d files to %s", len(written), out)
    return written
