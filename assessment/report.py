"""Write the coordinator's report to a folder: tables, plots, a one-page summary, JSON.

Files written in ``out``:

=======================  ======================================================================
``means.md``, ``.csv``   Table 3.1 layout: mean (SD) per term, phase and goal
``f_tests.md``, ``.csv`` Table 3.2 layout: F (p) per term and goal, with n
``statistics.csv``       every statistic, one row per term × goal, full precision
``means.png``            means with 95 % CIs per goal and term
``differences.png``      paired differences per goal and term
``excluded.csv``         every student left out (``student_id, term, reason``)
``report.md``            one page: what was analysed, both tables, effect sizes, notes and
                         the excluded students
``report.json``          the machine-readable result (keys in ``docs/assessment.md``)
=======================  ======================================================================

Input files are never overwritten: asking to write over one is an error.
"""

import json
import logging
import os
from pathlib import Path

from .analysis import to_json_dict
from .errors import InputError, where
from .plots import plot_differences, plot_means
from .tables import f_table, fmt, fmt_p, means_table, statistics_table, to_markdown, write_csv

__all__ = ["write_report", "OUTPUT_FILES", "render_summary"]

log = logging.getLogger(__name__)

OUTPUT_FILES = ("means.md", "means.csv", "f_tests.md", "f_tests.csv", "statistics.csv",
                "excluded.csv", "means.png", "differences.png", "report.md", "report.json")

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


def render_summary(analysis, source="the survey"):
    """The one-page Markdown report.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    source : str, optional
        How to name the input in the text.

    Returns
    -------
    str
        Markdown.
    """
    k = len(analysis.phases)
    first, last = analysis.phases[0], analysis.phases[-1]
    test = (f"F(1, n − 1) of the repeated-measures ANOVA (= t² of the paired t test)" if k == 2
            else f"F({k - 1}, {k - 1}(n − 1)) of the repeated-measures ANOVA over "
                 f"{', '.join(analysis.phases)}; the Greenhouse–Geisser p is in statistics.csv")
    pooled = [r for r in analysis.rows if r["pooled"] and "improvement_pct" in r]
    gains = ", ".join(f"{r['goal']} {r['improvement_pct']:.1f} %" for r in pooled)
    parts = [
        "# Learning-gain report\n",
        f"Source: {source}. Terms: {', '.join(analysis.terms)}. Phases: "
        f"{', '.join(analysis.phases)}. Goals: {', '.join(analysis.goals)}.\n",
        f"Each student's goal score is the mean of the goal's items; students are paired across "
        f"phases and those with a missing phase or answer are left out (see Notes). Tests: "
        f"{test}; effect sizes and Wilcoxon compare {first} with {last}; Holm's correction is "
        f"over the goals of each term.\n",
    ]
    if gains:
        parts.append(f"Improvement ({last} − {first} mean as a share of the {analysis.scale_max:g}"
                     f"-point scale, averaged over the terms): {gains}.\n")
    parts += ["## Mean (SD)\n", to_markdown(*means_table(analysis)),
              "\n## F (p)\n", to_markdown(*f_table(analysis)),
              "\n## Effect sizes and other tests\n", to_markdown(*_effects_table(analysis)),
              "\n![means](means.png)\n\n![differences](differences.png)\n", "\n## Notes\n"]
    parts += [f"- {note}\n" for note in analysis.notes] or ["- none\n"]
    parts.append("\n## Excluded students\n")
    shown = analysis.excluded[:EXCLUDED_SHOWN]
    if shown:
        parts.append(to_markdown(["student_id", "term", "reason"], [list(e) for e in shown]))
        rest = len(analysis.excluded) - len(shown)
        parts.append(f"\n… and {rest} more: every one is in excluded.csv.\n" if rest else
                     "\nThe same list is in excluded.csv.\n")
    else:
        parts.append("None: every student has answers in every phase to every item.\n")
    return "\n".join(parts)


def _guard(out, inputs):
    """Raise if an output file would replace one of the inputs."""
    protected = {Path(p).resolve() for p in inputs}
    for name in OUTPUT_FILES:
        target = (out / name).resolve()
        if target in protected:
            raise InputError(where(target) + "is an input file; choose another --out folder")


def write_report(analysis, out, *, inputs=(), source=None):
    """Write every report file into ``out``.

    Parameters
    ----------
    analysis : Analysis
        From :func:`assessment.analysis.analyze`.
    out : str or os.PathLike
        Folder (created if missing); the files of :data:`OUTPUT_FILES` in it are replaced.
    inputs : sequence of path, optional
        Input files that must not be overwritten.
    source : str, optional
        How the report names its input; default the first of ``inputs``.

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
    plot_means(analysis, out / "means.png")
    plot_differences(analysis, out / "differences.png")
    source = source or (os.fspath(inputs[0]) if inputs else "the survey")
    (out / "report.md").write_text(render_summary(analysis, source), encoding="utf-8")
    with open(out / "report.json", "w", encoding="utf-8") as handle:
        json.dump(to_json_dict(analysis), handle, indent=1, allow_nan=False)
        handle.write("\n")
    written += [out / name for name in ("statistics.csv", "excluded.csv", "means.png",
                                        "differences.png",
                                        "report.md", "report.json")]
    log.info("wrote %d files to %s", len(written), out)
    return written
