"""Finding and loading a lab folder (``exercises.py`` + master notebook).

A lab is named on the command line either by its folder path or by its name under the
labs root (``--labs DIR``, else ``$GRADER_LABS``, else ``./labs``). ``01`` or
``thermostat`` finds ``labs/01_thermostat``.
"""

import ast
import contextlib
import hashlib
import importlib
import importlib.util
import inspect
import io
import itertools
import logging
import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

from .answers import check_master
from .cases import build_cases, submission_seed
from .errors import AuthoringError, LabNotFoundError, MasterError, SubmissionError
from .exercise import DEFAULT_PRELOAD, Lab, check_draw_names
from .figure_check import FigureCheck
from .figures import PYPLOT_LOCK, figure_reference
from .notebook import cell_source, code_cells, question_of_cell, read_notebook

__all__ = ["LoadedLab", "find_lab", "load_lab", "declared_needs", "source_files", "resolve_dotted", "signature_params",
           "check_draws", "DEFINITION_FILE"]

log = logging.getLogger(__name__)
DEFINITION_FILE = "exercises.py"
VCS_DIRS = (".git", ".hg", ".svn")
_counter = itertools.count()


@dataclass
class LoadedLab:
    """A lab definition with everything resolved.

    Attributes
    ----------
    lab : Lab
    folder : Path
    master : dict
        Master notebook.
    version : str
        SHA-256 of ``exercises.py`` and the master (first 16 hex digits).
    salt : str
        Secret salt of per-submission seeds.
    references : dict
        Question name -> trusted callable.
    forbid : dict
        Question name -> sorted tuple of forbidden dotted names.
    preload : tuple of str
    warm : str
        The lab's statements run once by the fork server after its preloads (``Lab.warm``).
    python_path : tuple of str
        Absolute folders.
    hide : tuple of str
        Absolute paths hidden from the sandbox.
    definition : module
        The imported ``exercises.py`` (its helpers and constants, for the lab's own tests).
    master_job : object or None
        The master running in the background (``load_lab(..., background=True)``), else None.
    """

    lab: Lab
    folder: Path
    master: dict
    version: str
    salt: str
    references: dict = field(default_factory=dict)
    forbid: dict = field(default_factory=dict)
    preload: tuple = ()
    warm: str = ""
    python_path: tuple = ()
    hide: tuple = ()
    definition: object = None
    master_job: object = None

    def wait_master(self):
        """Wait for a master running in the background; nothing to wait for otherwise.

        Raises
        ------
        grader.errors.MasterError
            What the master raised (naming its cell), or a check of its references.
        """
        if self.master_job is not None:
            self.master_job.resolved()

    def server_needs(self):
        """What its fork server starts with: ``preload``, ``python_path`` and ``warm`` (a dict)."""
        return {"preload": tuple(self.preload), "python_path": tuple(self.python_path), "warm": self.warm}

    def master_namespace(self):
        """Run the master's code cells (trusted, in this process) and return their namespace."""
        return _master_namespace(self.master, self.lab.master)


def declared_needs(name, *, labs_dir=None):
    """Read a lab's fork-server needs from its ``exercises.py`` without running it.

    ``Lab(preload=..., python_path=..., warm=...)`` written as literals (as every lab writes
    them) are enough to start the fork server while the grader imports the definition and
    executes the master, the two processes each on a core; :func:`load_lab` gives the
    authoritative values, and a server started on different ones is not used.

    Parameters
    ----------
    name : str
        The lab, named as for :func:`load_lab`.
    labs_dir : str or Path, optional
        Labs root.

    Returns
    -------
    dict or None
        ``preload`` (:data:`~grader.exercise.DEFAULT_PRELOAD` and the lab's modules),
        ``python_path`` (absolute folders), ``warm``, as :meth:`LoadedLab.server_needs`;
        None when the lab is not found, does not parse, or states them otherwise.
    """
    try:
        folder = find_lab(name, labs_dir=labs_dir)
        tree = ast.parse((folder / DEFINITION_FILE).read_bytes())
    except (LabNotFoundError, OSError, SyntaxError, ValueError):
        return None
    calls = [node for node in ast.walk(tree) if isinstance(node, ast.Call)
             and isinstance(node.func, ast.Name) and node.func.id == "Lab"]
    if len(calls) != 1:
        return None
    given = {}
    for kw in calls[0].keywords:
        if kw.arg is None:           # Lab(**options): not read here
            return None
        if kw.arg in ("preload", "python_path", "warm"):
            try:
                given[kw.arg] = ast.literal_eval(kw.value)
            except ValueError:
                return None
    preload, paths, warm = given.get("preload", []), given.get("python_path", []), given.get("warm", "")
    if not (isinstance(preload, list) and isinstance(paths, list) and isinstance(warm, str)
            and all(isinstance(v, str) for v in preload + paths)):
        return None
    return {"preload": tuple(dict.fromkeys(list(DEFAULT_PRELOAD) + preload)),
            "python_path": tuple(str((folder / p).resolve()) for p in paths), "warm": warm}


def _labs_root(labs_dir):
    return Path(labs_dir or os.environ.get("GRADER_LABS") or "labs")


def find_lab(name, *, labs_dir=None):
    """Return the folder of lab ``name``.

    Parameters
    ----------
    name : str
        A folder path holding ``exercises.py``, or a lab name under the labs root.
    labs_dir : str or Path, optional
        Labs root.

    Returns
    -------
    Path

    Raises
    ------
    LabNotFoundError
        Listing the labs that exist.
    """
    path = Path(name)
    if (path / DEFINITION_FILE).is_file():
        return path.resolve()
    root = _labs_root(labs_dir)
    labs = sorted(p for p in root.glob("*") if (p / DEFINITION_FILE).is_file()) if root.is_dir() else []
    matches = [p for p in labs if p.name == name or p.name.split("_", 1)[0] == name
               or (p.name.split("_", 1) + [""])[1] == name]
    if len(matches) == 1:
        return matches[0].resolve()
    known = ", ".join(p.name for p in labs) or "none"
    if len(matches) > 1:
        raise LabNotFoundError(f"lab {name!r} is ambiguous: {', '.join(p.name for p in matches)}")
    raise LabNotFoundError(f"no lab {name!r} (no {DEFINITION_FILE} there; labs in {root}: {known})")


def _import_definition(path, python_path):
    for folder in python_path:
        if folder not in sys.path:
            sys.path.insert(0, folder)
    mod_name = f"_grader_lab_{next(_counter)}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except AuthoringError as exc:
        raise AuthoringError(f"{path}: {exc}") from None
    except Exception as exc:  # the definition is trusted code, but report its bug clearly
        raise AuthoringError(f"{path}: importing failed: {type(exc).__name__}: {exc}") from exc
    if not isinstance(getattr(module, "LAB", None), Lab):
        raise AuthoringError(f"{path}: must define LAB = Lab(...)")
    return module


def _qualified(func):
    mod = getattr(func, "__module__", None)
    qual = getattr(func, "__qualname__", None)
    return f"{mod}.{qual}" if mod and qual and "<" not in qual else None


def _master_namespace(master, where):
    """Execute the (trusted) master notebook's code and return its namespace.

    What the master prints is the handout's narrative, not the grader's: it is captured, and
    the figures its cells open are closed afterwards.
    """
    ns = {"__name__": "__grader_master__", "check": lambda *a, **k: None}
    with contextlib.redirect_stdout(io.StringIO()):
        for i, src in code_cells(master):
            try:
                exec(compile(src, f"{where} cell {i}", "exec"), ns)
            except (Exception, SystemExit) as exc:     # exit() in a cell is the master's bug too
                raise AuthoringError(f"{where}, cell {i}: the master solution raised "
                                     f"{type(exc).__name__}: {exc}") from exc
    pyplot = sys.modules.get("matplotlib.pyplot")
    if pyplot is not None:
        pyplot.close("all")
    return ns


def _check_master_questions(lab, master, where):
    found = {}
    for i, cell in enumerate(master["cells"]):
        if cell["cell_type"] == "code":
            q = question_of_cell(cell_source(cell))
            if q is not None:
                if q in found:
                    raise AuthoringError(f"{where}, cell {i}: question {q!r} already declared in cell {found[q]}")
                found[q] = i
    names = {q.name for q in lab.questions}
    for q, i in found.items():
        if q not in names:
            raise AuthoringError(f"{where}, cell {i}: question {q!r} is not defined in {DEFINITION_FILE}")
    for q in lab.questions:
        if q.name not in found:
            raise AuthoringError(f"{where}: no cell starts with '# QUESTION {q.name}'")


def load_lab(name, *, labs_dir=None, background=False):
    """Find, import and check a lab.

    Parameters
    ----------
    name : str
        Lab folder or name (see :func:`find_lab`).
    labs_dir : str or Path, optional
    background : bool
        Run the master (for the references of questions whose reference is ``"master"``) in
        a thread of its own and return at once: a batch's first sandboxes run beside it, and
        its references wait for it (:class:`~grader.errors.MasterError` if it fails; see
        :meth:`LoadedLab.wait_master`). Off: the master runs here and its failure raises.

    Returns
    -------
    LoadedLab

    Raises
    ------
    LabNotFoundError
        If there is no such lab.
    AuthoringError
        If the definition or master is malformed (naming file, cell or question).
    """
    folder = find_lab(name, labs_dir=labs_dir)
    def_path = folder / DEFINITION_FILE
    definition = _import_definition(def_path, [])
    lab = definition.LAB
    python_path = tuple(str((folder / p).resolve()) for p in lab.python_path)
    for p in python_path:
        if p not in sys.path:
            sys.path.insert(0, p)
    master_path = folder / lab.master
    if not master_path.is_file():
        raise AuthoringError(f"{def_path}: master notebook {lab.master!r} not found in {folder}")
    try:
        master = read_notebook(master_path.read_bytes(), where=str(master_path))
    except SubmissionError as exc:
        raise AuthoringError(str(exc)) from None
    _check_master_questions(lab, master, master_path.name)
    check_master(lab, master, master_path.name)
    _check_preload(lab, def_path.name)
    digest = hashlib.sha256(def_path.read_bytes() + b"\0" + master_path.read_bytes()).hexdigest()
    salt = str(lab.seed) if lab.seed is not None else digest
    preload = tuple(dict.fromkeys(list(DEFAULT_PRELOAD) + list(lab.preload)))
    loaded = LoadedLab(lab=lab, folder=folder, master=master, version=digest[:16], salt=salt,
                       preload=preload, warm=lab.warm, python_path=python_path,
                       definition=definition)
    hide = {str(folder)}
    for q in lab.questions:
        _check_forbid(q, def_path.name)
        forbid = set(q.forbid)
        if q.reference != "master":
            ref = q.reference
            if isinstance(ref, str):
                ref = resolve_dotted(ref)
                if not callable(ref):
                    raise AuthoringError(f"{def_path}: question {q.name!r}: reference {q.reference!r} "
                                         "cannot be imported")
            _check_draw(q, ref, def_path.name)
            qual = _qualified(ref)
            if qual and any(qual == m or qual.startswith(m + ".") for m in preload):
                forbid.add(qual)
            loaded.references[q.name] = _figure_wrapped(q, ref)
        loaded.forbid[q.name] = tuple(sorted(forbid))
        for dotted in forbid:
            hide.update(source_files(dotted))
    from_master = [q for q in lab.questions if q.reference == "master"]
    if from_master:
        job = _MasterJob(loaded, from_master, master_path.name, def_path.name)
        if background:
            loaded.master_job = job.start()
            loaded.references.update({q.name: _MasterReference(job, q.name) for q in from_master})
        else:
            job.run()
            loaded.references.update(job.wait())
    hide.update(str((folder / p).resolve()) for p in lab.hide)
    hide.update(_sibling_labs(folder))
    hide.update(_repositories(hide))
    loaded.hide = tuple(sorted(hide))
    return loaded


def _check_preload(lab, where):
    """Every module the lab adds to the preload list must exist (the sandbox imports them).

    A lab with a figure question must preload pyplot: the sandbox draws and renders the
    student's figure after its privileges are dropped, where a first import may fail.
    """
    figures = [q.name for q in lab.questions if isinstance(q.compare, FigureCheck)]
    if figures and "matplotlib.pyplot" not in lab.preload:
        raise AuthoringError(f"{where}: question {figures[0]!r} checks a figure: add "
                             "'matplotlib.pyplot' to Lab(preload=...)")
    for name in lab.preload:
        try:
            found = importlib.util.find_spec(name) is not None
            why = "no such module"
        except (ImportError, ValueError) as exc:
            found, why = False, f"{type(exc).__name__}: {exc}"
        if not found:
            raise AuthoringError(f"{where}: preload module {name!r} cannot be imported ({why}): "
                                 "install it, or fix or remove it in Lab(preload=...)")


def _check_forbid(q, where):
    """A question's forbidden names resolve (a misspelt one would forbid nothing)."""
    for dotted in q.forbid:
        if resolve_dotted(dotted) is None:
            raise AuthoringError(f"{where}: question {q.name!r}: forbid entry {dotted!r} does not "
                                 "resolve to a module attribute: fix its spelling (nothing would "
                                 "be forbidden)")


def _check_draw(q, ref, where):
    """A question's Draw names are its reference's parameters."""
    if q.draw is not None and not q.params and not _variadic(ref):
        params = signature_params(ref)
        if params:
            check_draw_names(f"{where}: question {q.name!r}", q.draw, params)


def _figure_wrapped(q, ref):
    return figure_reference(ref, question=q.name, variable=q.kind == "variable") \
        if isinstance(q.compare, FigureCheck) else ref


class _MasterJob:
    """The references that come from the master: its code run once, here or in a thread."""

    def __init__(self, loaded, questions, master_name, def_name):
        self._loaded, self._questions = loaded, questions
        self._names = master_name, def_name
        self._done = threading.Event()
        self._references, self._error = {}, None

    def start(self):
        threading.Thread(target=self.run, name="grader-master", daemon=True).start()
        return self

    def run(self):
        """Run the master and resolve its questions' references (errors kept for :meth:`wait`)."""
        master_name, def_name = self._names
        try:
            with PYPLOT_LOCK:       # the master may draw; pyplot is one state per process
                ns = self._loaded.master_namespace()
            for q in self._questions:
                ref = ns.get(q.function)
                if not callable(ref) and q.kind == "function":
                    raise AuthoringError(f"{master_name}: question {q.name!r}: the master defines "
                                         f"no function {q.function!r}")
                if q.kind == "variable":
                    if q.function not in ns:
                        raise AuthoringError(f"{master_name}: question {q.name!r}: the master "
                                             f"defines no variable {q.function!r}")
                    value = ns[q.function]
                    ref = lambda value=value: value  # noqa: E731 - a constant reference
                _check_draw(q, ref, def_name)
                self._references[q.name] = _figure_wrapped(q, ref)
        except AuthoringError as exc:
            self._error = exc
        except BaseException as exc:    # whatever else ends it, a reference never goes missing unnoticed
            self._error = AuthoringError(f"{master_name}: the master stopped: {type(exc).__name__}: {exc}")
            raise
        finally:
            self._done.set()

    def wait(self):
        """Return the references (question name -> callable) once resolved.

        Raises
        ------
        AuthoringError
            What the master or a reference check raised.
        """
        self._done.wait()
        if self._error is not None:
            raise self._error
        return self._references

    def resolved(self):
        """:meth:`wait` for a master run beside the sandboxes: its failure stops the batch.

        Raises
        ------
        MasterError
            What :meth:`wait` raises, as the batch's one line.
        """
        try:
            return self.wait()
        except AuthoringError as exc:
            raise MasterError(str(exc)) from None


class _MasterReference:
    """A reference from a master that runs in the background: each call waits for it."""

    def __init__(self, job, name):
        self._job, self._name = job, name

    def __call__(self, *args, **kwargs):
        return self._job.resolved()[self._name](*args, **kwargs)


def _variadic(func):
    try:
        kinds = [p.kind for p in inspect.signature(func).parameters.values()]
    except (TypeError, ValueError):
        return True
    return inspect.Parameter.VAR_POSITIONAL in kinds or inspect.Parameter.VAR_KEYWORD in kinds


def check_draws(loaded, submissions=3):
    """Compute the expected outputs of a few test submissions' cases, drawn ones included.

    ``grader assign`` calls it, so a reference that raises on a drawn case stops the
    handout instead of a grading run after it is out.

    Parameters
    ----------
    loaded : LoadedLab
    submissions : int
        Test submissions whose drawn cases are tried.

    Raises
    ------
    AuthoringError
        Naming the question and the case, with the fix.
    """
    for k in range(submissions):
        seed = submission_seed(loaded.salt, f"assign check {k}", "")
        for position, q in enumerate(loaded.lab.questions):
            if q.draw is None and k:
                continue
            try:
                build_cases(q, loaded.references[q.name], seed=seed, position=position)
            except AuthoringError as exc:
                raise AuthoringError(f"{exc} (on test submission {k + 1} at assign: narrow the "
                                     "Draw ranges or fix the reference)") from None


def _sibling_labs(folder):
    """Other lab folders next to ``folder`` (their masters and submissions stay hidden too)."""
    try:
        return {str(p.resolve()) for p in folder.parent.iterdir()
                if p.is_dir() and p.resolve() != folder and (p / DEFINITION_FILE).is_file()}
    except OSError:
        return set()


def _repositories(paths):
    """Version-control folders above ``paths``: their history holds the same files.

    A ``.git`` file (worktree or submodule) names its real folder, which is hidden too.
    """
    out = set()
    for path in paths:
        for parent in Path(path).parents:
            for name in VCS_DIRS:
                vcs = parent / name
                if vcs.is_dir():
                    out.add(str(vcs.resolve()))
                elif vcs.is_file():
                    out.add(str(vcs.resolve()))
                    out.update(_gitdir_of(vcs))
    return out


def _gitdir_of(dotgit):
    try:
        line = dotgit.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return set()
    if not line.startswith("gitdir:"):
        return set()
    gitdir = (dotgit.parent / line[len("gitdir:"):].strip()).resolve()
    out = {str(gitdir)} if gitdir.is_dir() else set()
    try:
        common = (gitdir / (gitdir / "commondir").read_text().strip()).resolve()
        if common.is_dir():
            out.add(str(common))
    except OSError:
        pass
    return out


def resolve_dotted(dotted):
    """Import the longest module prefix of ``dotted`` and return the named object, or None."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def source_files(dotted):
    """Return the source and bytecode files defining ``dotted`` (to hide from the sandbox).

    Parameters
    ----------
    dotted : str
        For example ``"ecool.thermostat.opening"``.

    Returns
    -------
    list of str
        Existing files only; empty when the object cannot be found.
    """
    obj = resolve_dotted(dotted)
    if obj is None:
        return []
    try:
        path = inspect.getsourcefile(obj) or inspect.getfile(obj)
    except TypeError:
        module = sys.modules.get(getattr(obj, "__module__", "") or "")
        path = getattr(module, "__file__", None)
    if not path:
        return []
    files = [path]
    if path.endswith(".py"):
        files.append(path + "c")  # a legacy bytecode file next to the source
    for level in ("", "1", "2"):
        try:
            files.append(importlib.util.cache_from_source(path, optimization=level))
        except (NotImplementedError, ValueError):
            pass
    return [str(Path(f).resolve()) for f in files if os.path.isfile(f)]


def signature_params(func):
    """Return the parameter names of ``func`` (empty tuple when not introspectable)."""
    try:
        return tuple(inspect.signature(func).parameters)
    except (TypeError, ValueError):
        return ()
