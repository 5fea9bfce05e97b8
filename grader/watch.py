"""Forbidden functions in the student's own kernel: what the self-check tells in advance.

Grading gives a question 0 when the notebook names a function that question forbids (a
static scan of every cell) or calls it (tripwires in the sandbox). The self-check runs in
the student's kernel, where nothing may be disabled, so it *watches* instead: a profile
hook records every call of a forbidden function's code while the student's function runs
on the public cases (every route to the function runs the same code object), and the cells
the kernel has run are scanned like grading scans the notebook.

Examples
--------
>>> import json
>>> with CallWatch(["json.dumps"]) as watch:
...     _ = json.dumps([1])
>>> watch.called
['json.dumps']
"""

import sys

from .forbidden import scan_source
from .labs import resolve_dotted

__all__ = ["CallWatch", "named_in_cells"]


def _codes(names):
    """Map each forbidden function's code object (or builtin object) to its dotted name."""
    out = {}
    for dotted in names:
        obj = resolve_dotted(dotted)
        func = getattr(obj, "__func__", obj)
        code = getattr(func, "__code__", None)
        if code is not None:
            out[code] = dotted
        elif obj is not None:
            out[id(obj)] = dotted
    return out


class CallWatch:
    """Context manager recording calls of forbidden functions (``sys.setprofile``).

    Parameters
    ----------
    names : list of str
        Dotted names such as ``"ecool.thermostat.opening"``; names that do not resolve
        are ignored (the lab's authoring checks refuse them).

    Attributes
    ----------
    called : list of str
        The dotted names called while the context was active, sorted, each once.
    """

    def __init__(self, names):
        self._codes = _codes(names)
        self._seen = set()
        self._previous = None

    def _hook(self, frame, event, arg):
        if event == "call":
            name = self._codes.get(frame.f_code)
        elif event == "c_call":
            name = self._codes.get(id(arg))
        else:
            name = None
        if name is not None:
            self._seen.add(name)

    def __enter__(self):
        self._previous = sys.getprofile()
        if self._codes:
            sys.setprofile(self._hook)
        return self

    def __exit__(self, *exc):
        sys.setprofile(self._previous)
        return False

    @property
    def called(self):
        """Sorted forbidden names seen so far."""
        return sorted(self._seen)


def named_in_cells(namespace, names):
    """Forbidden names the cells run in this kernel refer to, as grading's scan finds them.

    Parameters
    ----------
    namespace : dict
        The notebook's globals; IPython keeps the cells it ran in ``In``.
    names : list of str

    Returns
    -------
    list of str
        Sorted; empty outside IPython (no record of the cells).
    """
    cells = namespace.get("In")
    if not isinstance(cells, list):
        return []
    found = set()
    for source in cells:
        if isinstance(source, str):
            found.update(scan_source(source, names))
    return sorted(found)
