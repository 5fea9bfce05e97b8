"""Static detection of direct references to forbidden functions (trusted parent side).

The sandbox's tripwires catch every call at run time (see :mod:`grader.tripwire`); this
scan adds a reason that needs no execution: the submission names a forbidden function
directly (``from ecool.thermostat import opening``, ``ecool.thermostat.opening(...)``,
``import ecool.thermostat as t; t.opening``), a re-export of the same object
(``ecool.Plant.opening`` for ``ecool.plant.Plant.opening``), or a function of the same
package that computes the same thesis equation (its ``__equations__`` attribute).

The scan never imports a module or reads an attribute that a notebook names: the
notebook's dotted names are looked up in a table of the names under which the forbidden
objects are reachable, built by walking the modules the grader has already imported
(:func:`name_table`). It is bounded: at most :data:`MAX_SCAN_CHARS` characters of code and
:data:`MAX_SCAN_SECONDS` seconds per notebook; cells beyond are reported as not scanned
(the run-time tripwires still hold there).

Examples
--------
>>> scan_source("import math\\ny = math.sqrt(2)", ["math.sqrt"])
['math.sqrt']
>>> scan_source("from math import sqrt as s", ["math.sqrt"])
['math.sqrt']
>>> scan_source("def sqrt(x):\\n    return x ** 0.5", ["math.sqrt"])
[]
"""

import ast
import functools
import sys
import threading
import time

from .tripwire import package_functions, resolve_imported, same_equation

__all__ = ["scan_source", "scan_cells", "name_table", "Findings", "MAX_SCAN_CHARS", "MAX_SCAN_SECONDS"]

MAX_SCAN_CHARS = 2_000_000
"""Most characters of code scanned per notebook."""
MAX_SCAN_SECONDS = 10.0
"""Longest static scan of one notebook [s]."""
_CHECK_EVERY = 4096     # AST nodes between two looks at the clock
# A batch scans its submissions on --jobs threads. CPython 3.11 keeps the count of the AST
# converter's recursion in the interpreter, not the thread: two parses at once can fail with a
# spurious "SystemError: AST constructor recursion depth mismatch" (python/cpython#106905),
# which cost a submission its grade under load. Parses take turns.
_PARSE_LOCK = threading.Lock()


class Findings(dict):
    """``{forbidden name: [cell indices]}``, with the cells left unscanned in ``skipped``."""

    def __init__(self):
        super().__init__()
        self.skipped = []


class _OutOfTime(Exception):
    pass


def _dotted(node, aliases):
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name) or node.id not in aliases:
        return None
    return ".".join([aliases[node.id]] + parts[::-1])


def _walk(tree, deadline):
    for n, node in enumerate(ast.walk(tree)):
        if n % _CHECK_EVERY == 0 and time.monotonic() > deadline:
            raise _OutOfTime()
        yield node


def _candidates(tree, deadline):
    aliases, found = {}, set()
    for node in _walk(tree, deadline):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.asname:
                    aliases[a.asname] = a.name
                else:
                    top = a.name.split(".")[0]
                    aliases[top] = top
                found.add(a.name)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            for a in node.names:
                full = f"{node.module}.{a.name}"
                aliases[a.asname or a.name] = full
                found.add(full)
    for node in _walk(tree, deadline):
        if isinstance(node, ast.Attribute):
            name = _dotted(node, aliases)
            if name:
                found.add(name)
    return found


def _aliases(target, top):
    """Names ``module.attr`` and ``module.Class.attr`` (MRO included) bound to ``target``."""
    out = []
    for modname, module in list(sys.modules.items()):
        namespace = getattr(module, "__dict__", None)
        if not (modname == top or modname.startswith(top + ".")) or not isinstance(namespace, dict):
            continue
        for key, value in list(namespace.items()):
            if value is target:
                out.append(f"{modname}.{key}")
            elif isinstance(value, type):
                for klass in value.__mro__:
                    for attr, member in vars(klass).items():
                        if getattr(member, "__func__", member) is target:
                            out.append(f"{modname}.{key}.{attr}")
    return out


@functools.lru_cache(maxsize=64)
def name_table(forbidden):
    """Return ``{dotted name: forbidden name}`` for every name a notebook could reach it by.

    Parameters
    ----------
    forbidden : tuple of str
        Forbidden dotted names (their modules are imported by the grader when it loads
        the lab; nothing is imported here).

    Returns
    -------
    dict
    """
    table = {}
    for name in forbidden:
        table[name] = name
        obj = resolve_imported(name)
        if obj is None:
            continue
        top = name.split(".")[0]
        func = getattr(obj, "__func__", obj)
        targets = [obj, func] + [f for _, f in same_equation(func, top)]
        for target in targets:
            for alias in _aliases(target, top):
                table.setdefault(alias, name)
        table.update({d: name for d, f in package_functions(top) if f in targets[2:]})
    return table


def scan_source(source, forbidden, *, deadline=None):
    """Return the forbidden dotted names that ``source`` references directly.

    Parameters
    ----------
    source : str
        Python code (a cell with syntax errors yields no finding).
    forbidden : list of str
    deadline : float, optional
        ``time.monotonic`` value after which the scan gives up (raises ``TimeoutError``).

    Returns
    -------
    list of str
        Sorted.
    """
    if not forbidden:
        return []
    try:
        with _PARSE_LOCK:
            tree = ast.parse(source)
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        return []
    table = name_table(tuple(sorted(forbidden)))
    try:
        found = _candidates(tree, float("inf") if deadline is None else deadline)
    except _OutOfTime:
        raise TimeoutError("static scan out of time") from None
    except RecursionError:
        return []
    return sorted({table[c] for c in found if c in table})


def scan_cells(cells, forbidden, *, max_chars=MAX_SCAN_CHARS, max_seconds=MAX_SCAN_SECONDS):
    """Scan all cells; return :class:`Findings` (``{forbidden name: [cell indices]}``).

    Parameters
    ----------
    cells : list of (int, str)
    forbidden : list of str
    max_chars : int
        Characters of code scanned at most; later cells are listed in ``skipped``.
    max_seconds : float
        Time budget [s]; the cell being scanned when it runs out, and the later ones, are
        listed in ``skipped``.
    """
    out, used = Findings(), 0
    deadline = time.monotonic() + max_seconds
    for k, (index, source) in enumerate(cells):
        used += len(source)
        if used > max_chars:
            out.skipped = [i for i, _ in cells[k:]]
            break
        try:
            names = scan_source(source, forbidden, deadline=deadline)
        except TimeoutError:
            out.skipped = [i for i, _ in cells[k:]]
            break
        for name in names:
            out.setdefault(name, []).append(index)
    return out
