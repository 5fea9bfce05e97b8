"""Writing a similarity report: a CSV ranked by score and a self-contained HTML page.

The page has no script, loads nothing (a Content-Security-Policy forbids every source but
its own inline style) and escapes every piece of student text: code, identities and file
names are hostile input, and a ``</pre><script>`` in a cell is shown as text. The CSV's text
cells are made formula-safe (:func:`grader.spreadsheet.safe_cell`).
"""

import csv
import html
import io
from pathlib import Path

from .exports import atomic_write
from .spreadsheet import safe_cell

__all__ = ["similarity_csv", "similarity_html", "write_report", "CSV_FIELDS"]

CSV_FIELDS = ("rank", "score", "student_a", "student_b", "shared", "fingerprints_a",
              "fingerprints_b", "longest_tokens", "source_a", "source_b")
STYLE = """body{font-family:sans-serif;margin:1.5em;max-width:110em}
table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em;vertical-align:top}
pre{margin:0;font-size:85%;white-space:pre-wrap}.side{width:50%}.meta{color:#555}"""
MAX_FRAGMENTS = 10


def similarity_csv(report):
    """Return the pairs as CSV text, highest score first.

    Parameters
    ----------
    report : grader.similarity.SimilarityReport

    Returns
    -------
    str
        Columns ``CSV_FIELDS``; ``score`` in [0, 1] with four decimals.
    """
    docs, buf = report.documents, io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_FIELDS)
    for rank, p in enumerate(report.pairs, start=1):
        a, b = docs[p.a], docs[p.b]
        writer.writerow([rank, f"{p.score:.4f}", safe_cell(a.student), safe_cell(b.student), p.shared,
                         report.sizes[p.a], report.sizes[p.b], p.longest,
                         safe_cell(a.source), safe_cell(b.source)])
    return buf.getvalue()


def _e(text):
    return html.escape(str(text), quote=True)


def _code(doc, spot):
    cell, first, last = spot
    source = dict(doc.cells)[cell].split("\n")
    width = len(str(last))
    last = min(last, len(source))
    while last > first and not source[last - 1].strip():
        last -= 1  # a region ends with the dedent token at the start of the next line
    lines = [f"{n:>{width}}  {source[n - 1]}" for n in range(first, last + 1)]
    return f'<p class="meta">cell {cell}, lines {first}-{last}</p><pre>{_e(chr(10).join(lines))}</pre>'


def _pair_section(rank, pair, report):
    a, b = report.documents[pair.a], report.documents[pair.b]
    rows = []
    for f in pair.fragments[:MAX_FRAGMENTS]:
        rows.append(f'<tr><td colspan="2" class="meta">{f.tokens} tokens</td></tr>'
                    f'<tr><td class="side">{_code(a, f.a)}</td><td class="side">{_code(b, f.b)}</td></tr>')
    more = len(pair.fragments) - MAX_FRAGMENTS
    tail = f'<p class="meta">{more} shorter regions not shown</p>' if more > 0 else ""
    return (f'<h2 id="pair-{rank}">{rank}. {_e(a.student)} and {_e(b.student)}: score {pair.score:.2f}</h2>'
            f'<p class="meta">{pair.shared} shared fingerprints of {report.sizes[pair.a]} and '
            f'{report.sizes[pair.b]}; longest region {pair.longest} tokens; files {_e(a.source)} and '
            f'{_e(b.source)}</p><table><tr><th>{_e(a.student)}</th><th>{_e(b.student)}</th></tr>'
            + "".join(rows) + "</table>" + tail)


def similarity_html(report, top=25):
    """Return the self-contained HTML page of the ``top`` pairs.

    Parameters
    ----------
    report : grader.similarity.SimilarityReport
    top : int
        Pairs shown with their matching regions (all pairs are in the CSV).

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If ``top`` is not an integer >= 1.
    """
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise ValueError(f"top must be an integer >= 1; got {top!r}")
    s, docs = report.settings, report.documents
    shown = report.pairs[:top]
    index = "".join(f'<tr><td><a href="#pair-{r}">{r}</a></td><td>{p.score:.2f}</td>'
                    f'<td>{_e(docs[p.a].student)}</td><td>{_e(docs[p.b].student)}</td>'
                    f'<td>{p.shared}</td><td>{p.longest}</td></tr>'
                    for r, p in enumerate(shown, start=1))
    problems = "".join(f"<li>{_e(line)}</li>" for line in report.problems)
    base = report.base
    forbidden = ", ".join(Path(f).name for f in base["forbidden"]) or "none"
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
        "style-src 'unsafe-inline'\">",
        f"<title>Similarity: {_e(report.lab)}</title><style>{STYLE}</style></head><body>",
        f"<h1>Code similarity, lab {_e(report.lab)}</h1>",
        f'<p>{len(docs)} submissions, {len(report.pairs)} pairs sharing code; the {len(shown)} '
        "highest are shown. Score: the share of fingerprints two submissions have in common "
        "(1 = the same code up to names, literals, comments and layout).</p>",
        f'<p class="meta">Removed first: the handout ({base["handout"]} code cells), the forbidden '
        f'functions\' modules ({_e(forbidden)}), {len(base["files"])} extra base files; ignored: '
        f"{report.ignored_common} fingerprints found in more than {s.common} submissions. "
        f"k = {s.k} tokens, window {s.window}: every match of {s.k + s.window - 1} tokens or more "
        "is found. A high score is a reason to read both notebooks, not a verdict.</p>",
        "<table><tr><th>#</th><th>score</th><th>student A</th><th>student B</th>"
        f"<th>shared</th><th>longest [tokens]</th></tr>{index}</table>",
    ]
    if problems:
        parts.append(f"<h2>Left out</h2><ul>{problems}</ul>")
    parts.extend(_pair_section(r, p, report) for r, p in enumerate(shown, start=1))
    parts.append("</body></html>\n")
    return "\n".join(parts)


def write_report(report, out, top=25):
    """Write ``similarity.csv`` and ``similarity.html`` into ``out``.

    Parameters
    ----------
    report : grader.similarity.SimilarityReport
    out : str or Path
        Output folder (created).
    top : int
        Pairs shown in the HTML page.

    Returns
    -------
    dict
        ``csv`` and ``html`` paths.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"csv": out / "similarity.csv", "html": out / "similarity.html"}
    atomic_write(paths["csv"], similarity_csv(report))
    atomic_write(paths["html"], similarity_html(report, top=top))
    return paths
