"""Reading notebooks strictly and the master-notebook conventions.

Conventions of a master notebook (otter-like):

- A code cell whose first non-blank line is ``# QUESTION q1`` is the cell of question
  ``q1``; the student version gets a self-check cell ``check("q1")`` after it.
- Lines between ``# BEGIN SOLUTION`` and ``# END SOLUTION`` (any indentation) are the
  solution; the student version gets a stub in their place that says what to write and
  raises :class:`NotImplementedError`.
- A line ending in ``# SOLUTION`` is replaced by its left-hand side ``= ...``.
- A cell tagged ``solution`` (cell metadata ``tags``) is replaced by a stub as a whole; a
  cell tagged ``remove`` or ``hidden`` is dropped from the student version (instructor
  notes, extra hidden checks).
- In markdown cells, text between ``<!-- BEGIN SOLUTION -->`` and ``<!-- END SOLUTION -->``
  is removed.

Examples
--------
>>> nb = new_notebook([code_cell("# QUESTION q1\\ndef f(x):\\n    # BEGIN SOLUTION\\n"
...                              "    return 2 * x\\n    # END SOLUTION\\n")])
>>> cells = student_cells(nb, stubs={"q1": "return twice x"}, where="master.ipynb")
>>> print(cells[0]["source"])
# QUESTION q1
def f(x):
    # YOUR CODE HERE (q1): return twice x
    raise NotImplementedError("q1: write this part")
>>> strip_magics("%matplotlib inline\\nx = 1")
'pass  # %matplotlib inline\\nx = 1'
"""

import copy
import json
import re

from .errors import AuthoringError, SubmissionError

__all__ = [
    "read_notebook",
    "cell_source",
    "code_cells",
    "strip_magics",
    "question_of_cell",
    "student_cells",
    "solution_text",
    "new_notebook",
    "code_cell",
    "markdown_cell",
    "MAX_NOTEBOOK_BYTES",
]

MAX_NOTEBOOK_BYTES = 20_000_000
QUESTION_RE = re.compile(r"^\s*#\s*QUESTION\s+([A-Za-z_][A-Za-z0-9_]*)\s*$")
BEGIN_RE = re.compile(r"^(\s*)#\s*BEGIN SOLUTION\b")
END_RE = re.compile(r"^\s*#\s*END SOLUTION\b")
LINE_RE = re.compile(r"^(\s*)(.*?)\s*#\s*SOLUTION\s*$")
MD_SOLUTION_RE = re.compile(r"<!--\s*BEGIN SOLUTION\s*-->.*?<!--\s*END SOLUTION\s*-->", re.S)


def read_notebook(data, *, where):
    """Parse notebook bytes strictly.

    Parameters
    ----------
    data : bytes
        File content.
    where : str
        File name for messages.

    Returns
    -------
    dict
        The notebook (nbformat 4 structure).

    Raises
    ------
    SubmissionError
        Naming ``where``: too large, not UTF-8, not JSON, not nbformat 4, malformed cells,
        or no code cell.
    """
    if len(data) > MAX_NOTEBOOK_BYTES:
        raise SubmissionError(f"{where}: larger than {MAX_NOTEBOOK_BYTES} bytes")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SubmissionError(f"{where}: not UTF-8 text (byte {exc.start})") from None
    try:
        nb = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SubmissionError(f"{where}: invalid JSON at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise SubmissionError(f"{where}: invalid JSON (nested too deeply)") from None
    except ValueError:  # an integer literal beyond the interpreter's digit limit
        raise SubmissionError(f"{where}: invalid JSON (a number too long to read)") from None
    if not isinstance(nb, dict) or "cells" not in nb:
        raise SubmissionError(f"{where}: not a Jupyter notebook (no 'cells')")
    if nb.get("nbformat") != 4:
        raise SubmissionError(f"{where}: nbformat must be 4; got {nb.get('nbformat')!r}")
    cells = nb["cells"]
    if not isinstance(cells, list):
        raise SubmissionError(f"{where}: 'cells' must be a list")
    for i, cell in enumerate(cells):
        if not isinstance(cell, dict) or not isinstance(cell.get("cell_type"), str):
            raise SubmissionError(f"{where}: cell {i} is malformed")
        src = cell.get("source", "")
        if not (isinstance(src, str) or (isinstance(src, list) and all(isinstance(s, str) for s in src))):
            raise SubmissionError(f"{where}: cell {i} has a malformed source")
    if not any(c["cell_type"] == "code" and cell_source(c).strip() for c in cells):
        raise SubmissionError(f"{where}: the notebook has no code")
    return nb


def cell_source(cell):
    """Return a cell's source as one string."""
    src = cell.get("source", "")
    return "".join(src) if isinstance(src, list) else src


def code_cells(nb):
    """Return ``[(index, source), ...]`` of the non-empty code cells, magics stripped.

    Parameters
    ----------
    nb : dict

    Returns
    -------
    list of tuple
    """
    out = []
    for i, cell in enumerate(nb["cells"]):
        if cell["cell_type"] == "code":
            src = strip_magics(cell_source(cell))
            if src.strip():
                out.append((i, src))
    return out


def strip_magics(source):
    """Make IPython-only syntax inert: ``%line`` and ``!shell`` lines become ``pass``.

    A leading ``%%cell`` magic line is dropped and the body kept as Python.

    Parameters
    ----------
    source : str

    Returns
    -------
    str
    """
    lines = source.split("\n")
    if lines and lines[0].lstrip().startswith("%%"):
        lines = lines[1:]
    out = []
    for line in lines:
        stripped = line.lstrip()
        if stripped.startswith(("%", "!")):
            indent = line[: len(line) - len(stripped)]
            out.append(f"{indent}pass  # {stripped}")
        else:
            out.append(line)
    return "\n".join(out)


def question_of_cell(source):
    """Return the question name declared by a ``# QUESTION name`` first line, or None."""
    for line in source.split("\n"):
        if line.strip():
            m = QUESTION_RE.match(line)
            return m.group(1) if m else None
    return None


def _tags(cell):
    tags = cell.get("metadata", {}).get("tags", [])
    return set(tags) if isinstance(tags, list) else set()


def _stub(indent, question, stubs):
    what = stubs.get(question) or "write this part"
    label = question or "exercise"
    return [f"{indent}# YOUR CODE HERE ({label}): {what}",
            f'{indent}raise NotImplementedError("{label}: write this part")']


def _strip_code(source, question, stubs, where):
    out, inside, begin_line = [], False, 0
    for n, line in enumerate(source.split("\n"), start=1):
        if BEGIN_RE.match(line):
            if inside:
                raise AuthoringError(f"{where}, line {n}: # BEGIN SOLUTION inside another solution")
            inside, begin_line = True, n
            out.extend(_stub(BEGIN_RE.match(line).group(1), question, stubs))
        elif END_RE.match(line):
            if not inside:
                raise AuthoringError(f"{where}, line {n}: # END SOLUTION without # BEGIN SOLUTION")
            inside = False
        elif not inside:
            m = LINE_RE.match(line)
            if m and "=" in m.group(2):
                lhs = m.group(2).split("=", 1)[0].rstrip()
                out.append(f"{m.group(1)}{lhs} = ...  # YOUR CODE HERE")
            elif m:
                out.append(f"{m.group(1)}...  # YOUR CODE HERE")
            else:
                out.append(line)
    if inside:
        raise AuthoringError(f"{where}, line {begin_line}: # BEGIN SOLUTION is never closed")
    return "\n".join(out)


def student_cells(nb, *, stubs, where):
    """Return the cells of the student version of a master notebook.

    Parameters
    ----------
    nb : dict
        Master notebook.
    stubs : dict
        Question name -> what the stub asks for.
    where : str
        Master file name, for messages.

    Returns
    -------
    list of dict
        Cells with solutions stubbed, removed cells dropped, outputs cleared.

    Raises
    ------
    AuthoringError
        For unbalanced solution markers (naming the cell and line).
    """
    out, current = [], None
    for i, cell in enumerate(nb["cells"]):
        tags = _tags(cell)
        if tags & {"remove", "hidden"}:
            continue
        new = copy.deepcopy(cell)
        src = cell_source(cell)
        meta = new.setdefault("metadata", {})
        if isinstance(meta.get("tags"), list):
            meta["tags"] = [t for t in meta["tags"] if t != "solution"]
        if cell["cell_type"] == "code":
            current = question_of_cell(src) or current
            if "solution" in tags:
                src = "\n".join(_stub("", current, stubs)) + "\n"
            else:
                src = _strip_code(src, current, stubs, f"{where}, cell {i}")
            new["outputs"], new["execution_count"] = [], None
        elif cell["cell_type"] == "markdown":
            src = MD_SOLUTION_RE.sub("", src)
        new["source"] = src
        out.append(new)
    return out


def solution_text(nb):
    """Return the solution lines of a master notebook (for proving they were removed).

    Returns
    -------
    list of str
        Non-blank, stripped lines inside solution regions, ``# SOLUTION`` lines and
        ``solution``-tagged cells.
    """
    lines = []
    for cell in nb["cells"]:
        if cell["cell_type"] != "code":
            continue
        src = cell_source(cell)
        if "solution" in _tags(cell):
            lines.extend(src.split("\n"))
            continue
        inside = False
        for line in src.split("\n"):
            if BEGIN_RE.match(line):
                inside = True
            elif END_RE.match(line):
                inside = False
            elif inside or LINE_RE.match(line):
                lines.append(line)
    return [ln.strip() for ln in lines if ln.strip() and not ln.strip().startswith("#")]


def new_notebook(cells, metadata=None):
    """Return an nbformat-4 notebook dict holding ``cells``."""
    return {"cells": list(cells), "metadata": dict(metadata or {}), "nbformat": 4, "nbformat_minor": 4}


def code_cell(source, **metadata):
    """Return a code cell dict."""
    return {"cell_type": "code", "execution_count": None, "metadata": dict(metadata),
            "outputs": [], "source": source}


def markdown_cell(source):
    """Return a markdown cell dict."""
    return {"cell_type": "markdown", "metadata": {}, "source": source}
