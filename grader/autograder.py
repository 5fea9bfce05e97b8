"""The Gradescope side of a bundle: grade the one notebook of ``submission/``.

``python -m grader.autograder --root ROOT`` (what ``run_autograder`` runs) reads the lab
from ``ROOT/source/lab`` and the settings from ``ROOT/source/bundle.json``, finds the one
notebook under ``ROOT/submission`` (any name), grades it in the strongest isolation tier
the container gives (``container`` on Gradescope: root without CAP_SYS_ADMIN), and writes
``ROOT/results/results.json`` in Gradescope's schema. No notebook, several notebooks, a
broken bundle or any failure of the grader still write a results file (score 0, with the
reason), and the command exits 0. Before any student code runs, the bundle's folder and
the submission folder are made unreadable to everyone but root: the student process runs
under a user id of its own and cannot open them, even outside its chroot tree.

``--prepare`` (run by ``setup.sh`` when the image is built) builds the chroot tree once in
``ROOT/sandbox-tree``, so that no submission pays for it.
"""

import argparse
import json
import logging
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

from .exports import atomic_write, dumps

__all__ = ["run", "prepare", "find_notebook", "main"]

log = logging.getLogger(__name__)
TREE_FOLDER = "sandbox-tree"
SKIP_PARTS = {".ipynb_checkpoints", "__MACOSX"}


def find_notebook(folder):
    """Return ``(path, problem)``: the one notebook under ``folder``, or why there is none.

    Parameters
    ----------
    folder : Path

    Returns
    -------
    tuple
        ``(Path, "")`` or ``(None, message for the student)``.
    """
    found = sorted(p for p in Path(folder).rglob("*") if p.suffix.lower() == ".ipynb" and p.is_file()
                   and not any(part in SKIP_PARTS or part.startswith("._") for part in p.parts))
    if not found:
        return None, ("No notebook (.ipynb file) was found in your submission: upload the lab "
                      "notebook itself.")
    if len(found) > 1:
        names = ", ".join(str(p.relative_to(folder)) for p in found)
        return None, (f"Your submission holds {len(found)} notebooks ({names}); upload only the "
                      "lab notebook.")
    return found[0], ""


def _failure(root, message, started):
    atomic_write(Path(root) / "results" / "results.json",
                 dumps({"score": 0.0, "output": message, "tests": [], "visibility": "visible",
                        "execution_time": round(time.monotonic() - started, 3)}))


def _settings(source):
    return json.loads((source / "bundle.json").read_text(encoding="utf-8"))


def _lock(*folders):
    """Make the bundle and the submission unreadable to any user but root."""
    if os.geteuid() != 0:
        return
    for folder in folders:
        if folder.is_dir():
            os.chmod(folder, 0o700)


def run(root):
    """Grade ``ROOT/submission`` into ``ROOT/results/results.json``; return 0.

    Parameters
    ----------
    root : str or Path
        The autograder root (``/autograder`` on Gradescope).

    Returns
    -------
    int
        Always 0: every outcome, failures included, is reported in results.json.
    """
    started = time.monotonic()
    root = Path(root)
    (root / "results").mkdir(parents=True, exist_ok=True)
    try:
        notebook, problem = find_notebook(root / "submission")
        if notebook is None:
            _failure(root, problem, started)
            return 0
        source = root / "source"
        settings = _settings(source)
        _lock(source, root / "submission")
        os.environ.setdefault("GRADER_TREE", str(root / TREE_FOLDER))
        from .grade import grade
        with tempfile.TemporaryDirectory(prefix="grader-autograder-") as work:
            report = grade(str(source / "lab"), [str(notebook)], out=work, timeout=settings["timeout"],
                           memory_mb=settings["memory_mb"], gradescope=True, progress=False)
            data = json.loads((Path(work) / "results.json").read_text(encoding="utf-8"))
        data["execution_time"] = round(time.monotonic() - started, 3)
        result = report.results[0]
        data["output"] = (f"{data['output']}\nscore {result['score']:g} of {result['max_score']:g} "
                          f"(isolation: {(result.get('protections') or {}).get('tier', 'none')})")
        atomic_write(root / "results" / "results.json", dumps(data))
    except Exception as exc:  # never leave Gradescope without a results file
        log.error("%s", traceback.format_exc())
        _failure(root, f"The autograder failed ({type(exc).__name__}: {exc}); please tell your "
                       "instructor. Your submission was not graded.", started)
    return 0


def prepare(root):
    """Build the container tier's chroot tree in ``ROOT/sandbox-tree`` (image build time).

    Returns
    -------
    dict or None
        The tree's description, or None when this machine does not need one.
    """
    from . import isolation
    from .chroot_tree import RACY_NS, settled
    from .grade import start_server
    from .labs import load_lab
    if "container" not in isolation.available_tiers():
        return None
    root = Path(root)
    loaded = load_lab(str(root / "source" / "lab"))
    before = os.environ.get("GRADER_TREE")
    os.environ["GRADER_TREE"] = str(root / TREE_FOLDER)      # read by the fork server it starts
    hide = list(loaded.hide) + [str(Path(__file__).resolve().parent)]
    try:
        # the warm statements run too: numba's disk cache is written here, once, by setup.sh
        start_server(loaded, "container", hide).close()
        if not settled(str(root / TREE_FOLDER)):
            # packages installed just before: their folders' stamps are not trusted yet, and
            # every submission's container would build the tree anew
            time.sleep(RACY_NS / 1e9)
            start_server(loaded, "container", hide).close()
    finally:
        if before is None:
            del os.environ["GRADER_TREE"]
        else:
            os.environ["GRADER_TREE"] = before
    return {"root": str(root / TREE_FOLDER)}


def main(argv=None):
    """``python -m grader.autograder --root ROOT [--prepare]``."""
    parser = argparse.ArgumentParser(prog="python -m grader.autograder", description=__doc__.split("\n")[0])
    parser.add_argument("--root", default=os.environ.get("AUTOGRADER_ROOT", "/autograder"),
                        help="autograder root (default: $AUTOGRADER_ROOT, else /autograder)")
    parser.add_argument("--prepare", action="store_true", help="build the chroot tree (setup.sh)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="grader: %(message)s")
    if args.prepare:
        prepare(args.root)
        return 0
    return run(args.root)


if __name__ == "__main__":
    from .cli import command
    sys.exit(command(main))
