"""``grader assign``: the student handout and the grading manifest from a master.

Writes::

    OUT/student/<lab>.ipynb         solutions stubbed, removed cells dropped, outputs cleared,
                                    a self-check cell after each question
    OUT/student/<lab>.checks.json   public cases with expected outputs, tolerances, hints
    OUT/autograder/manifest.json    lab name, version, questions and points, forbidden names
                                    (for the instructor; grading reads the lab folder itself)

Nothing hidden is written to ``OUT/student``: no solution line, no hidden case.
"""

import copy
import logging
from pathlib import Path

from .cases import build_cases
from .exports import atomic_write, dumps
from .labs import check_draws, load_lab
from .notebook import code_cell, student_cells, question_of_cell, cell_source, markdown_cell
from .protocol import encode_value

__all__ = ["assign", "public_checks", "lab_identity", "CHECKS_SUFFIX", "IDENTITY_KEY"]

log = logging.getLogger(__name__)
CHECKS_SUFFIX = ".checks.json"
IDENTITY_KEY = "grader"
SETUP = ('# Self-check: run your functions on the public cases (grading also uses hidden ones).\n'
         'GRADER_LAB = "{name}"\n'
         "from grader import check")


def lab_identity(loaded):
    """Return ``{"lab": name, "version": version}`` of ``loaded`` (a LoadedLab) for the metadata.

    The handout keeps it under :data:`IDENTITY_KEY`; ``grader grade`` refuses a notebook
    whose lab name is another's (status ``wrong_lab``).
    """
    return {"lab": loaded.lab.name, "version": loaded.version}


def public_checks(loaded):
    """Return the self-check data: public cases and expected outputs, per question.

    Parameters
    ----------
    loaded : grader.labs.LoadedLab

    Returns
    -------
    dict
    """
    lab = loaded.lab
    questions = []
    for i, q in enumerate(lab.questions):
        specs = build_cases(q, loaded.references[q.name], seed=0, position=i, public_only=True)
        questions.append({
            "name": q.name, "function": q.function, "kind": q.kind, "points": q.points,
            "params": list(q.params), "hint": q.hint, "credit": q.credit,
            "no_public": q.no_public,
            "compare": {"kind": q.compare.kind, "rtol": q.compare.rtol, "atol": q.compare.atol},
            "forbid": list(loaded.forbid[q.name]),
            "cases": [{"args": [encode_value(a) for a in s.args],
                       "kwargs": [[k, encode_value(v)] for k, v in s.kwargs.items()],
                       "label": s.label, "expected": encode_value(s.expected)} for s in specs],
        })
    return {"lab": lab.name, "version": loaded.version, "questions": questions}


def _student_notebook(loaded):
    lab, master = loaded.lab, loaded.master
    stubs = {q.name: q.stub or f"define {q.function}" for q in lab.questions}
    cells = student_cells(master, stubs=stubs, where=lab.master)
    out = [code_cell(SETUP.format(name=lab.name))]
    for cell in cells:
        out.append(cell)
        if cell["cell_type"] == "code":
            q = question_of_cell(cell_source(cell))
            if q is not None:
                out.append(code_cell(f'check("{q}")'))
    out.append(markdown_cell("Run `check()` to check every question at once."))
    out.append(code_cell("check()"))
    nb = copy.deepcopy({k: v for k, v in master.items() if k != "cells"})
    nb["cells"] = out
    meta = nb.setdefault("metadata", {})
    meta.pop("grader_private", None)
    meta[IDENTITY_KEY] = lab_identity(loaded)
    if nb.get("nbformat_minor", 0) >= 5:
        for i, cell in enumerate(nb["cells"]):
            cell.setdefault("id", f"grader-{i}")
    return nb


def assign(lab, *, out, labs_dir=None):
    """Build the student handout of ``lab`` into ``out``.

    Parameters
    ----------
    lab : str
        Lab folder or name.
    out : str or Path
        Output folder (created).
    labs_dir : str, optional
        Labs root for lab names.

    Returns
    -------
    dict
        Paths written: ``notebook``, ``checks``, ``manifest``.

    Raises
    ------
    LabNotFoundError, AuthoringError
    """
    loaded = load_lab(lab, labs_dir=labs_dir)
    check_draws(loaded)
    out = Path(out)
    student, autograder = out / "student", out / "autograder"
    student.mkdir(parents=True, exist_ok=True)
    autograder.mkdir(parents=True, exist_ok=True)
    name = loaded.lab.name
    paths = {"notebook": student / f"{name}.ipynb", "checks": student / f"{name}{CHECKS_SUFFIX}",
             "manifest": autograder / "manifest.json"}
    import json
    atomic_write(paths["notebook"], json.dumps(_student_notebook(loaded), indent=1, ensure_ascii=False) + "\n")
    atomic_write(paths["checks"], dumps(public_checks(loaded)))
    manifest = {"lab": name, "version": loaded.version, "lab_folder": loaded.folder.name,
                "max_score": loaded.lab.max_points,
                "questions": [{"name": q.name, "function": q.function, "points": q.points,
                               "public_cases": len(q.public), "hidden_cases": len(q.hidden),
                               "drawn_cases": q.draw.n if q.draw else 0,
                               "forbid": list(loaded.forbid[q.name])} for q in loaded.lab.questions],
                "preload": list(loaded.preload)}
    atomic_write(paths["manifest"], dumps(manifest))
    log.info("wrote %s", ", ".join(str(p) for p in paths.values()))
    return paths
