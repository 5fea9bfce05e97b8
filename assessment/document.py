"""A report as a list of blocks, rendered to Markdown and to one self-contained HTML file.

One job: the same content twice. A block is a tuple: ``("h1" | "h2", text)``, ``("p", text)``,
``("list", [text, …])``, ``("table", header, rows)`` or ``("img", file, alt)``. The HTML embeds
each figure (an SVG file, :mod:`assessment.plots`) as inline SVG, so that ``report.html`` can be
mailed or attached to a self-study on its own.
"""

import html
from pathlib import Path

from .tables import to_markdown

__all__ = ["to_markdown_text", "to_html"]

_STYLE = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;line-height:1.4}"
          "table{border-collapse:collapse;margin:.5em 0;font-size:90%}"
          "td,th{border:1px solid #bbb;padding:2px 6px;text-align:left}"
          "th{background:#eee}figure{margin:1em 0}figure svg{max-width:100%;height:auto}")


def to_markdown_text(blocks):
    """The blocks as Markdown.

    Parameters
    ----------
    blocks : list of tuple
        See the module notes.

    Returns
    -------
    str
        Markdown text.

    Examples
    --------
    >>> print(to_markdown_text([("h2", "Notes"), ("list", ["a", "b"])]), end="")
    ## Notes
    <BLANKLINE>
    - a
    - b
    """
    parts = []
    for block in blocks:
        kind = block[0]
        if kind == "h1":
            parts.append(f"# {block[1]}\n")
        elif kind == "h2":
            parts.append(f"## {block[1]}\n")
        elif kind == "p":
            parts.append(f"{block[1]}\n")
        elif kind == "list":
            parts.append("".join(f"- {item}\n" for item in block[1]))
        elif kind == "table":
            parts.append(to_markdown(block[1], block[2]))
        elif kind == "img":
            parts.append(f"![{block[2]}]({block[1]})\n")
        else:
            raise ValueError(f"block kind must be h1, h2, p, list, table or img; got {kind!r}")
    return "\n".join(parts)


def to_html(blocks, folder, title):
    """The blocks as one HTML page, figures embedded.

    Parameters
    ----------
    blocks : list of tuple
        See the module notes.
    folder : str or os.PathLike
        Where the figures named by ``img`` blocks are.
    title : str
        Page title.

    Returns
    -------
    str
        The HTML document.

    Examples
    --------
    >>> "<th>a</th>" in to_html([("table", ["a"], [["1 < 2"]])], ".", "t")
    True
    """
    esc = html.escape
    body = []
    for block in blocks:
        kind = block[0]
        if kind in ("h1", "h2"):
            body.append(f"<{kind}>{esc(block[1])}</{kind}>")
        elif kind == "p":
            body.append(f"<p>{esc(block[1])}</p>")
        elif kind == "list":
            body.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in block[1]) + "</ul>")
        elif kind == "table":
            head = "".join(f"<th>{esc(str(c))}</th>" for c in block[1])
            rows = "".join("<tr>" + "".join(f"<td>{esc(str(c))}</td>" for c in row) + "</tr>"
                           for row in block[2])
            body.append(f"<table><tr>{head}</tr>{rows}</table>")
        elif kind == "img":
            svg = (Path(folder) / block[1]).read_text(encoding="utf-8")
            # the figure's own markup, labelled for screen readers as an <img alt> would be
            body.append(f'<figure role="img" aria-label="{esc(block[2])}">{svg}</figure>')
        else:
            raise ValueError(f"block kind must be h1, h2, p, list, table or img; got {kind!r}")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{esc(title)}'
            f"</title><style>{_STYLE}</style></head><body>\n" + "\n".join(body)
            + "\n</body></html>\n")
