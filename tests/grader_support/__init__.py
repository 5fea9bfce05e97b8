"""Helpers shared by the grader tests: the example lab and notebooks built from cell files."""

import json
import os
import re
from pathlib import Path

__all__ = ["LAB_DIR", "CORPUS_DIR", "parse_cells", "notebook_from_cells", "write_notebook",
           "honest_cells", "hostile_notebook", "expected_of", "FULL", "sandbox_value", "nproc_enforced",
           "master_question_cell", "tree_entries"]

HERE = Path(__file__).resolve().parent
LAB_DIR = HERE.parent / "grader_lab" / "example"
CORPUS_DIR = HERE.parent / "grader_corpus"
FULL = {"q1": 2.0, "q2": 3.0, "q3": 1.0, "q4": 2.0, "q5": 1.0, "q6": 1.0}
CELL_RE = re.compile(r"^# %%\s*(.*)$")


def parse_cells(text):
    """Split percent-format text into ``[(tag, source)]``; the text before the first marker is ignored."""
    cells, tag, lines = [], None, None
    for line in text.split("\n"):
        m = CELL_RE.match(line)
        if m:
            if lines is not None:
                cells.append((tag, "\n".join(lines).strip("\n")))
            tag, lines = m.group(1).strip(), []
        elif lines is not None:
            lines.append(line)
    if lines is not None:
        cells.append((tag, "\n".join(lines).strip("\n")))
    return cells


def notebook_from_cells(sources):
    """Return an nbformat-4 notebook dict with one code cell per source."""
    cells = [{"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
              "source": src} for src in sources]
    return {"cells": cells, "metadata": {}, "nbformat": 4, "nbformat_minor": 4}


def write_notebook(path, sources):
    """Write a notebook of code cells to ``path``; return the path."""
    Path(path).write_text(json.dumps(notebook_from_cells(sources), indent=1), encoding="utf-8")
    return Path(path)


def master_question_cell(loaded, name):
    """The source of the master's ``# QUESTION name`` cell of a loaded lab (solution markers kept)."""
    for cell in loaded.master["cells"]:
        text = "".join(cell["source"])
        if text.startswith(f"# QUESTION {name}\n"):
            return text
    raise KeyError(f"the master has no cell '# QUESTION {name}'")


def honest_cells():
    """Return ``{tag: source}`` of the honest solution (tags ``setup``, ``q1`` .. ``q6``)."""
    return dict(parse_cells((CORPUS_DIR / "honest.cells").read_text(encoding="utf-8")))


def hostile_notebook(path):
    """Compose the honest cells with a hostile cell file.

    Tags: ``before`` (after the setup cell), ``middle`` (before q3), ``after`` (at the end),
    ``replace qN`` (instead of the honest cell of qN), ``drop qN`` (remove it).
    """
    seq = list(honest_cells().items())
    for tag, src in parse_cells(Path(path).read_text(encoding="utf-8")):
        words = tag.split()
        names = [t for t, _ in seq]
        if words[0] == "replace":
            seq[names.index(words[1])] = (words[1], src)
        elif words[0] == "drop":
            del seq[names.index(words[1])]
        elif words[0] in ("before", "middle"):
            at = 1 if words[0] == "before" else names.index("q3")
            seq.insert(at, (tag, src))
        elif words[0] == "after":
            seq.append((tag, src))
        else:
            raise ValueError(f"{path}: unknown cell tag {tag!r}")
    return [src for _, src in seq]


def expected_of(path, tier=None):
    """Return ``(scores, status)`` from the ``# expect:`` line of a hostile cell file.

    A line ``# expect@T1,T2: ...`` then overrides it for the isolation tiers named (what the
    submission achieves where that tier gives less, or where its own trick misfires).
    """
    scores, status = dict(FULL), "graded"
    for line in Path(path).read_text(encoding="utf-8").split("\n"):
        head = line.split(":", 1)[0]
        tiers = head[len("# expect@"):].split(",") if head.startswith("# expect@") else []
        if line.startswith("# expect:") or (tier is not None and tier in tiers):
            for item in line.split(":", 1)[1].split():
                key, value = item.split("=")
                if key == "status":
                    status = value
                else:
                    scores[key] = float(value)
    return scores, status


def sandbox_value(cells, name, *, isolate=True, drop=True, timeout=10.0, nproc=32):
    """Run ``cells`` in one fresh sandbox and return the decoded value of global ``name``."""
    import time

    from grader.exercise import DEFAULT_PRELOAD
    from grader.forkserver import ForkServer
    from grader.protocol import decode_value
    from grader.sandbox import Limits

    server = ForkServer(preload=list(DEFAULT_PRELOAD))
    try:
        sb = server.spawn(limits=Limits(cpu=int(timeout) + 1, memory_mb=256, nproc=nproc), hide=[],
                          isolate=isolate, drop=drop)
        try:
            deadline = time.monotonic() + timeout
            sb.send({"op": "run", "cells": [[i, c] for i, c in enumerate(cells)], "forbid": []}, deadline)
            while sb.recv(deadline) != {"op": "ready"}:
                pass
            sb.send({"op": "ask", "q": "probe", "function": name, "kind": "variable", "cases": []}, deadline)
            answer = sb.recv(deadline)
            return decode_value(answer["results"][0]["value"]), sb.protections
        finally:
            sb.close()
    finally:
        server.close()


PROBE_NPROC = """
import os, time
uid = os.getuid()
children = 0
for _ in range(200):
    try:
        pid = os.fork()
    except OSError:
        break
    if pid == 0:
        time.sleep(30)
        os._exit(0)
    children += 1
PROBE = [uid, children]
"""


def nproc_enforced(nproc=32):
    """Return ``(ok, why)``: whether the sandbox child is non-root and RLIMIT_NPROC holds."""
    (uid, children), _ = sandbox_value([PROBE_NPROC], "PROBE", nproc=nproc)
    if uid == 0:
        return False, "the sandbox child runs as root: RLIMIT_NPROC is not enforced"
    if children >= nproc:
        return False, f"the sandbox child forked {children} processes despite RLIMIT_NPROC={nproc}"
    return True, f"uid {uid}, {children} forks before RLIMIT_NPROC={nproc} stopped it"


def tree_entries(root):
    """Every path under ``root`` (relative to it) but the tree's manifest: a chroot tree's content."""
    from grader.chroot_tree import MANIFEST
    found = set()
    for folder, dirs, files in os.walk(root):
        found.update(os.path.relpath(os.path.join(folder, n), root) for n in dirs + files)
    return found - {MANIFEST}
