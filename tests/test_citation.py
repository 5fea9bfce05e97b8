"""One citation of the thesis, the same in every notebook, document and docstring.

The reference is the thesis's title page: Rajwardhan Bhaskarrao Patil, "Mechatronic System
Design - A Hydraulic-Based Engine Cooling System Design and Refinement of a Technical Elective
Mechatronics Course", a thesis for the degree of Master of Science (Mechanical Engineering),
Clemson University, May 2012. The checker below is tested on wrong forms first, so a pass on
the repository means something.
"""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TITLE = ("Mechatronic System Design - A Hydraulic-Based Engine Cooling System Design and "
         "Refinement of a Technical Elective Mechatronics Course")
CITATION = f"Patil, R. B. (2012). {TITLE}. MS thesis, Clemson University"
SUFFIXES = {".py", ".md", ".ipynb", ".toml", ".txt", ".cfg"}
SKIP_DIRS = {"out", "_build", "_generated", "_api", "build", "node_modules", "__pycache__"}
# Files that must carry the full reference (a reader meets the thesis there first).
HOLDERS = ["README.md", "docs/index.md", "docs/model-reference.md", "docs/assessment.md",
           *sorted(str(p.relative_to(ROOT)) for p in ROOT.glob("labs/*/master.ipynb"))]

_FULL = re.compile(r"Patil,\s*[A-Z]\.")
_INITIALS = re.compile(r"\b((?:[A-Z]\.\s*)+)Patil\b")
_DEGREE = re.compile(r"\b(PhD|Ph\.\s?D\.?|doctoral|dissertation)\b", re.I)


def _normalise(text):
    """Whitespace collapsed (wrapped lines, indents, quote marks) and Markdown emphasis dropped."""
    text = re.sub(r"^[ \t]*>[ \t]?", "", text, flags=re.M)
    return re.sub(r"\s+", " ", text.replace("*", ""))


def _text(path):
    raw = path.read_text(encoding="utf-8")
    if path.suffix != ".ipynb":
        return raw
    cells = json.loads(raw)["cells"]
    return "\n".join("".join(c["source"]) if isinstance(c["source"], list) else c["source"]
                     for c in cells)


def citation_errors(text, where):
    """Every departure from the one citation in ``text``, as messages naming ``where``."""
    text = _normalise(text)
    errors = []
    for m in _FULL.finditer(text):
        if not text.startswith(CITATION, m.start()):
            errors.append(f"{where}: '{text[m.start():m.start() + 90]}...' is not '{CITATION}'")
    for m in _INITIALS.finditer(text):
        if m.group(1).split() != ["R.", "B."]:
            errors.append(f"{where}: '{m.group(0)}' should be 'R. B. Patil'")
    if "Patil" in text:
        errors.extend(f"{where}: '{m.group(0)}': the thesis is an MS thesis"
                      for m in _DEGREE.finditer(text))
    return errors


def _repository_files():
    for path in sorted(ROOT.rglob("*")):
        rel = path.relative_to(ROOT)
        if (path.suffix in SUFFIXES and path.is_file() and path != Path(__file__).resolve()
                and not any(part.startswith(".") or part in SKIP_DIRS for part in rel.parts)):
            yield path


@pytest.mark.parametrize("wrong", [
    "Patil, S. (2012). Mechatronic system design and assessment (thesis), Clemson University.",
    "Patil, R. (2012). MS thesis, Clemson University.",
    "Patil, R. B. (2012). *Engine thermal management with a hydraulic fan drive*. MS thesis.",
    "Data. Patil, R. B. (2012). " + TITLE + ". PhD thesis, Clemson University.",
    "built on R. Patil's thesis",
])
def test_checker_rejects_wrong_forms(wrong):
    assert citation_errors(wrong, "x.md")


def test_checker_accepts_the_citation_wrapped_and_emphasised():
    wrapped = ("1. Patil, R. B. (2012). *Mechatronic System Design - A Hydraulic-Based Engine\n"
               "   Cooling System Design and Refinement of a Technical Elective Mechatronics\n"
               "   Course*. MS thesis, Clemson University. Eq. (2.4)-(2.9); R. B. Patil's model.")
    assert citation_errors(wrapped, "x.md") == []


def test_every_file_cites_the_thesis_one_way():
    errors = [e for path in _repository_files()
              for e in citation_errors(_text(path), str(path.relative_to(ROOT)))]
    assert errors == []


@pytest.mark.parametrize("holder", HOLDERS)
def test_first_pages_carry_the_full_citation(holder):
    assert CITATION in _normalise(_text(ROOT / holder)), holder
