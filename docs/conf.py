"""Sphinx configuration of the documentation site (``make docs``).

The source folder is the repository root, so that each lab master is executed where it lives
(its set-up cell finds ``exercises.py`` beside it); only ``docs/`` and the masters are read.
Every lab page gets a first cell with the student handout to download (written here by
``grader assign``) and a way to open it in Google Colab.
"""

import json
import os
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "ecool-labs"
author = "the ecool-labs authors"
copyright = "2012-2026, " + author   # noqa: A001 - the name Sphinx reads
root_doc = "docs/index"

extensions = ["myst_nb", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "sphinx.ext.mathjax"]
include_patterns = ["docs/**", "labs/*/master.ipynb"]
exclude_patterns = ["docs/_build/**", "docs/_generated/**", "**/.ipynb_checkpoints"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}

# A broken cross-reference or a cell error fails the build (run with -W).
nitpicky = True
nb_execution_mode = "cache"
nb_execution_raise_on_error = True
nb_execution_timeout = 600
nb_execution_show_tb = True
nb_merge_streams = True
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3
# Heading levels inside executed cell outputs are the libraries' business, not the site's.
suppress_warnings = ["myst.header"]
# Names outside the project: no inventory of numpy's or Python's documentation is fetched.
nitpick_ignore_regex = [("py:class", r"(numpy|pathlib|matplotlib|control)\..*|Path|module"),
                        ("py:func", r"json\..*"), ("py:meth", r"float\..*")]

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True}
# Parameter and return types are written for readers ("float, optional", "array_like"): shown
# as text, not looked up as classes.
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_param = False
napoleon_use_rtype = False
# Attributes read like parameters (types as text); the class annotations are not repeated.
napoleon_custom_sections = [("Attributes", "params_style")]
autodoc_typehints = "none"

html_theme = "alabaster"
html_title = "ecool-labs"
html_static_path = []

# Where the instructor publishes the handouts on GitHub ("owner/repo/branch/folder"), for the
# Colab links; without it the lab pages say how to upload the downloaded handout to Colab.
HANDOUTS_GITHUB = os.environ.get("ECOOL_LABS_HANDOUTS_GITHUB", "").strip("/")
GENERATED = ROOT / "docs" / "_generated" / "handouts"
API = ROOT / "docs" / "_api"
PACKAGES = {"ecool": "the plant library", "grader": "handouts, self-check and sandboxed grading",
            "assessment": "survey statistics"}


def _api_pages():
    """One page per package with every module in it, so a new module is documented at once."""
    import pkgutil

    API.mkdir(parents=True, exist_ok=True)
    for package, what in PACKAGES.items():
        modules = sorted(m.name for m in pkgutil.iter_modules([str(ROOT / package)])
                         if not m.name.startswith("_"))
        lines = [f"# `{package}`: {what}", "",
                 f"```{{eval-rst}}\n.. automodule:: {package}\n   :no-members:\n```", ""]
        for module in modules:
            lines += [f"## `{package}.{module}`", "",
                      f"```{{eval-rst}}\n.. automodule:: {package}.{module}\n```", ""]
        text = "\n".join(lines)
        page = API / f"{package}.md"
        if not page.is_file() or page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")


def _handouts():
    """Write each lab's student handout (``grader assign``) for the download links."""
    from grader.assign import assign

    out = {}
    for folder in sorted(p.parent for p in ROOT.glob("labs/*/master.ipynb")):
        paths = assign(str(folder), out=GENERATED / folder.name,
                       install_from=os.environ.get("ECOOL_LABS_INSTALL_FROM"))
        out[folder.name] = (paths["notebook"].stem, paths)
    return out


def _links_cell(docname, handouts):
    folder = docname.split("/")[1]
    name, paths = handouts[folder]
    rel = Path(os.path.relpath(paths["notebook"].parent, ROOT / "labs" / folder)).as_posix()
    if HANDOUTS_GITHUB:
        parts = HANDOUTS_GITHUB.split("/")
        if len(parts) < 3:
            raise ValueError("ECOOL_LABS_HANDOUTS_GITHUB must be owner/repo/branch[/folder]; "
                             f"got {HANDOUTS_GITHUB!r}")
        owner, repo, branch, *path = parts
        where = "/".join(path + [f"{name}.ipynb"])
        colab = (f"[open the handout in Google Colab](https://colab.research.google.com/github/"
                 f"{owner}/{repo}/blob/{branch}/{where}) and upload the checks file in its "
                 "*Files* pane")
    else:
        colab = ("use [Google Colab](https://colab.research.google.com/): *File → Upload "
                 "notebook*, choose the handout, then upload the checks file in the *Files* pane")
    text = (f"```{{note}}\nThis page is the lab's master, executed: it holds the solutions. "
            f"Students work on the handout: {{download}}`{name}.ipynb <{rel}/{name}.ipynb>` with "
            f"its self-check cases {{download}}`{name}.checks.json <{rel}/{name}.checks.json>` "
            f"(keep both in one folder), or {colab}. The handout's first cell installs "
            "ecool-labs where it is missing; see the student guide.\n```")
    return {"cell_type": "markdown", "id": "ecool-labs-links", "metadata": {}, "source": text}


_CITATION = re.compile(r"^(\s*)\.\. \[(\d+)\] ")


def _numbered_references(app, what, name, obj, options, lines):
    """numpydoc's ``.. [1]`` labels repeat from function to function on one page: make them
    a numbered list, and their ``[1]_`` marks plain ``[1]``."""
    for i, line in enumerate(lines):
        line = _CITATION.sub(r"\1\2. ", line)
        lines[i] = re.sub(r"\[(\d+)\]_", r"[\1]", line)


def _add_links(app, docname, source):
    if docname.startswith("labs/") and docname.endswith("/master"):
        nb = json.loads(source[0])
        nb["cells"].insert(1, _links_cell(docname, _HANDOUTS))
        source[0] = json.dumps(nb)


_HANDOUTS = {}


def _root_index(app, exception):
    """``index.html`` at the top of the site, forwarding to the start page."""
    if exception is None and app.builder.format == "html":
        Path(app.outdir, "index.html").write_text(
            '<!doctype html><meta http-equiv="refresh" content="0; url=docs/index.html">'
            '<a href="docs/index.html">ecool-labs documentation</a>\n', encoding="utf-8")


def setup(app):
    _api_pages()
    _HANDOUTS.update(_handouts())
    app.connect("source-read", _add_links)
    app.connect("autodoc-process-docstring", _numbered_references)
    app.connect("build-finished", _root_index)
