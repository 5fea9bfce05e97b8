"""The sandboxed side: run the student's cells, then answer the parent's calls.

This module is imported by the fork server before any student code exists, and it
captures every primitive it needs at import time (``float.__float__``, the C JSON
scanner, ``numpy.ndarray.tobytes`` ...), so a submission that monkeypatches ``numpy``,
``json`` or ``builtins`` changes only its own answers. Nothing here is trusted by the
parent: the parent decodes strictly and computes every score itself.
"""

import binascii
import builtins
import inspect
import io
import json
import json.encoder
import linecache
import os
import sys
import types

import numpy as np

from . import tripwire
from .figures import figure_answer, figure_value

__all__ = ["serve", "encode_answer", "cache_stdlib", "SANDBOX_IMPORT_MESSAGE"]

SANDBOX_IMPORT_MESSAGE = ("module {name!r} is not available in the grading sandbox (it does not "
                          "exist, or it was not preloaded); use only the modules of the lab, or "
                          "ask your instructor to add it to the lab's preload list")
MAX_CAPTURE = 65536
MAX_REQUEST = 64 * 1024 * 1024

# --- primitives captured before any student code runs --------------------------------
_type = type
_isinstance = isinstance
_len = len
_str_of = str.__str__
_float_of = float.__float__
_float_hex = float.hex
_int_of = int.__int__
_int_repr = int.__repr__
_type_name = type.__dict__["__name__"].__get__
_list_iter = list.__iter__
_tuple_iter = tuple.__iter__
_dict_items = dict.items
_ndarray = np.ndarray
_generic = np.generic
_view = np.ndarray.view
_astype = np.ndarray.astype
_tobytes = np.ndarray.tobytes
_frombuffer = np.frombuffer
_reshape = np.ndarray.reshape
_copy = np.ndarray.copy
_b64 = binascii.b2a_base64
_unb64 = binascii.a2b_base64
_enc_str = json.encoder.encode_basestring_ascii
_scan = json.JSONDecoder().scan_once
_write = os.write
_read = os.read
_exit = os._exit
_list, _bool, _int, _float, _str, _tuple, _dict = list, bool, int, float, str, tuple, dict
_callable, _any, _compile, _exec = callable, any, compile, exec
_fromhex = float.fromhex
_hits = tripwire.hits
_blocked = tripwire.blocked
_signature = inspect.signature
_VAR = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
_NUMPY_SCALARS = frozenset(t for t in np.sctypeDict.values() if _isinstance(t, type))
_DTYPES = {"<f8": np.float64, "<i8": np.int64, "|b1": np.bool_}
_FORMAT = {"b": ("|b1", np.bool_), "i": ("<i8", "<i8"), "u": ("<i8", "<i8"), "f": ("<f8", "<f8")}
_MAX_ITEMS = 2_000_000
# Elements of lists, tuples and dicts in one whole value: each becomes a Python object on
# the wire, some 1.5 us and 200 bytes to encode, so a value is cut at a hundred thousand
# (0.15 s of CPU per case) rather than at the two million numbers an array may hold.
_MAX_OBJECTS = 100_000


def _unsup(name):
    return {"t": "unsup", "type": name[:200]}


def _encode_array(arr, budget):
    base = _view(arr, _ndarray)
    kind = base.dtype.kind
    if kind not in _FORMAT:
        return _unsup(f"array of dtype {base.dtype}")
    budget[1] -= base.size
    if budget[1] < 0:
        return _unsup("array too large")
    tag, dtype = _FORMAT[kind]
    data = _b64(_tobytes(_astype(base, dtype)), newline=False).decode("ascii")
    return {"t": "array", "dtype": tag, "shape": _list(base.shape), "data": data}


def _encode_seq(items, depth, budget):
    out = []
    for item in items:
        budget[0] -= 1
        budget[1] -= 1
        if budget[0] < 0 or budget[1] < 0:
            return _unsup("sequence too long")
        out.append(encode_answer(item, depth + 1, budget))
    return {"t": "list", "v": out}


def encode_answer(value, depth=0, budget=None):
    """Encode a student's value without calling any of the student's methods.

    The whole value may hold at most ``_MAX_OBJECTS`` elements of lists, tuples and dicts,
    and ``_MAX_ITEMS`` elements in all, arrays' included (as the parent's decoder counts
    them), each counted over every level: a list of a thousand
    references to one list of a thousand rows of a thousand numbers is refused within a
    second, instead of walked (a billion leaves) until the question's time or memory runs
    out, whichever first (a timeout on a loaded machine, a crash on a quiet one).

    Parameters
    ----------
    value : object
        What the student's function returned.
    depth : int
        Current nesting depth.
    budget : list of int, optional
        ``[container elements, elements in all]`` still allowed, shared by the levels of
        one value.

    Returns
    -------
    dict
        Tagged data (see :mod:`grader.protocol`); unknown types become ``unsup``.
    """
    t = _type(value)
    budget = [_MAX_OBJECTS, _MAX_ITEMS] if budget is None else budget
    if depth > 8:
        return _unsup("nesting too deep")
    if value is None:
        return {"t": "none"}
    if t is _bool:
        return {"t": "bool", "v": value is True}
    if _isinstance(value, _bool):
        return _unsup(_type_name(t))
    if _isinstance(value, _int):
        try:
            return {"t": "int", "v": _int_repr(_int_of(value))}
        except ValueError:
            return _unsup("int too large")
    if _isinstance(value, _float):
        return {"t": "float", "v": _float_hex(_float_of(value))}
    if _isinstance(value, _str):
        return {"t": "str", "v": _str_of(value)[:100_000]}
    if _isinstance(value, _ndarray):
        return _encode_array(value, budget)
    if t in _NUMPY_SCALARS:
        kind = value.dtype.kind
        if kind == "b":
            return {"t": "bool", "v": _bool(value)}
        if kind in "iu":
            return {"t": "int", "v": _int_repr(_int(value))}
        if kind == "f":
            return {"t": "float", "v": _float_hex(_float(value))}
        return _unsup(f"numpy {value.dtype}")
    if _isinstance(value, _list):
        return _encode_seq(_list_iter(value), depth, budget)
    if _isinstance(value, _tuple):
        return _encode_seq(_tuple_iter(value), depth, budget)
    if t is _dict:
        pairs = []
        for key, item in _dict_items(value):
            if _type(key) is not _str:
                return _unsup("dict with non-string keys")
            budget[0] -= 1
            budget[1] -= 1
            if budget[0] < 0 or budget[1] < 0:
                return _unsup("dict too large")
            pairs.append([key, encode_answer(item, depth + 1, budget)])
        return {"t": "dict", "v": pairs}
    return _unsup(_type_name(t))


def _dump(obj):
    """Serialise plain message data to JSON with captured primitives only."""
    t = _type(obj)
    if t is _str:
        return _enc_str(obj)
    if obj is None:
        return "null"
    if t is _bool:
        return "true" if obj else "false"
    if t is _int:
        return _int_repr(obj)
    if t is _list:
        return "[" + ",".join([_dump(v) for v in obj]) + "]"
    if t is _dict:
        return "{" + ",".join([_enc_str(k) + ":" + _dump(v) for k, v in _dict_items(obj)]) + "}"
    return _enc_str(_type_name(t))


def _decode_input(obj):
    """Decode a trusted input value sent by the parent."""
    tag = obj["t"]
    if tag == "none":
        return None
    if tag in ("bool", "str"):
        return obj["v"]
    if tag == "int":
        return _int(obj["v"])
    if tag == "float":
        return _fromhex(obj["v"])
    if tag == "array":
        raw = _unb64(obj["data"])
        arr = _frombuffer(raw, dtype=_DTYPES[obj["dtype"]])
        return _copy(_reshape(arr, obj["shape"]))
    if tag == "list":
        return [_decode_input(v) for v in obj["v"]]
    if tag == "dict":
        return {k: _decode_input(v) for k, v in obj["v"]}
    raise ValueError(f"unknown input tag {tag!r}")


class _Channel:
    """Newline-delimited JSON over two raw file descriptors."""

    def __init__(self, rfd, wfd):
        self.rfd, self.wfd, self.buf = rfd, wfd, b""

    def send(self, message):
        data = (_dump(message) + "\n").encode("utf-8")
        while data:
            n = _write(self.wfd, data)
            data = data[n:]

    def recv(self):
        while b"\n" not in self.buf:
            chunk = _read(self.rfd, 1 << 20)
            if not chunk or _len(self.buf) > MAX_REQUEST:
                _exit(0)
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return _scan(line.decode("utf-8"), 0)[0]


class _CappedText(io.TextIOBase):
    """Stand-in for stdout/stderr that keeps the first ``MAX_CAPTURE`` characters."""

    def __init__(self):
        self.parts, self.size = [], 0

    def writable(self):
        return True

    def write(self, text):
        if self.size < MAX_CAPTURE:
            self.parts.append(_str(text)[: MAX_CAPTURE - self.size])
        self.size += _len(text)
        return _len(text)


_STDLIB = {}
_STDLIB_SKIP = {"site-packages", "dist-packages", "test", "tests", "idlelib", "tkinter", "turtledemo",
                "lib2to3", "ensurepip", "venv", "__pycache__", "config-3", "pydoc_data"}


def cache_stdlib(folder=None):
    """Read the pure-Python standard library into memory (before the privilege drop).

    On machines where the interpreter lives in a folder the sandbox user cannot read, a
    lazy ``import`` of a standard module after the drop would fail; the sandbox then
    imports it from this in-memory copy instead.

    Parameters
    ----------
    folder : str, optional
        Standard library folder; the running interpreter's by default.

    Returns
    -------
    int
        Number of modules cached.
    """
    import sysconfig
    root = folder or sysconfig.get_paths()["stdlib"]
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in _STDLIB_SKIP and not d.startswith("config-")]
        rel = os.path.relpath(dirpath, root)
        prefix = "" if rel == "." else rel.replace(os.sep, ".") + "."
        for filename in filenames:
            if not filename.endswith(".py"):
                continue
            path = os.path.join(dirpath, filename)
            stem = filename[:-3]
            package = stem == "__init__"
            name = prefix[:-1] if package else prefix + stem
            if not name:
                continue
            try:
                with open(path, "rb") as fh:
                    _STDLIB[name] = (path, fh.read(), package)
            except OSError:
                pass
    return _len(_STDLIB)


class _MemoryLoader:
    """Loader of a standard module from the in-memory copy."""

    def __init__(self, path, source):
        self.path, self.source = path, source

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        _exec(_compile(self.source, self.path, "exec"), module.__dict__)


def _memory_spec(name):
    import importlib.util
    path, source, package = _STDLIB[name]
    spec = importlib.util.spec_from_loader(name, _MemoryLoader(path, source), origin=path,
                                           is_package=package)
    if package:
        spec.submodule_search_locations = [os.path.dirname(path)]
    spec.has_location = True
    return spec


class _SandboxFinder:
    """Serve lazy standard-library imports from memory; make other failures clear."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name in _STDLIB and not os.access(_STDLIB[name][0], os.R_OK):
            return _memory_spec(name)
        for finder in sys.meta_path:
            if finder is _SandboxFinder or not hasattr(finder, "find_spec"):
                continue
            try:
                spec = finder.find_spec(name, path, target)
            except OSError:
                raise ModuleNotFoundError(SANDBOX_IMPORT_MESSAGE.format(name=name), name=name) from None
            if spec is None:
                continue
            origin = getattr(spec, "origin", None)
            if origin and spec.has_location and not os.access(origin, os.R_OK):
                raise ModuleNotFoundError(SANDBOX_IMPORT_MESSAGE.format(name=name), name=name)
            return spec
        parent = sys.modules.get(name.rpartition(".")[0]) if "." in name else None
        folders = getattr(parent, "__path__", None) or [] if parent is not None else sys.path
        for folder in folders:
            if folder and not os.access(folder, os.R_OK | os.X_OK):
                raise ModuleNotFoundError(SANDBOX_IMPORT_MESSAGE.format(name=name), name=name)
        return None


def _grader_stub():
    stub = types.ModuleType("grader")
    stub.__doc__ = "Stand-in for the grader package inside the grading sandbox."
    stub.check = lambda *args, **kwargs: None
    return stub


def _error(exc):
    try:
        message = _str(exc)[:500]
    except BaseException:  # a student exception whose __str__ fails
        message = "(message unavailable)"
    return {"type": _type_name(_type(exc))[:100], "message": message}


def _run_cells(channel, cells, ns):
    for index, source in cells:
        channel.send({"op": "cell", "i": index, "phase": "start"})
        start, fired = _len(_hits), _len(_blocked)
        error = None
        try:
            _exec(_compile(source, f"<cell {index}>", "exec"), ns)
        except BaseException as exc:  # SystemExit, KeyboardInterrupt too: cost the cell only
            error = _error(exc)
        channel.send({"op": "cell", "i": index, "phase": "end", "error": error,
                      "hits": _list(_hits[start:]), "blocked": _list(_blocked[fired:])})


def _params(func):
    try:
        sig = _signature(func)
    except BaseException:
        return None, False
    names = [p.name for p in sig.parameters.values() if p.kind not in _VAR]
    varargs = _any(p.kind in _VAR for p in sig.parameters.values())
    return names, varargs


def _answer(request, ns):
    name, kind = request["function"], request["kind"]
    start, fired = _len(_hits), _len(_blocked)
    reply = {"op": "answer", "q": request["q"], "found": name in ns, "callable": False,
             "params": None, "varargs": False, "results": [], "hits": [], "blocked": []}
    if not reply["found"]:
        return reply
    target = ns[name]
    figure = request.get("figure") is True   # reduce a figure to plain data here, in the sandbox
    png = request.get("png") is not False    # hidden cases: feedback shows no figure of theirs
    if kind == "variable":
        try:
            reply["results"].append({"value": encode_answer(figure_value(target) if figure else target)})
        except BaseException as exc:
            reply["results"].append({"error": _error(exc)})
        return reply
    reply["callable"] = _callable(target)
    if not reply["callable"]:
        reply["type"] = _type_name(_type(target))[:100]
        return reply
    reply["params"], reply["varargs"] = _params(target)
    for case in request["cases"]:
        try:
            args = [_decode_input(a) for a in case["args"]]
            kwargs = {k: _decode_input(v) for k, v in case["kwargs"]}
            value = figure_answer(target, args, kwargs, png=png) if figure else target(*args, **kwargs)
            reply["results"].append({"value": encode_answer(value)})
        except BaseException as exc:
            reply["results"].append({"error": _error(exc)})
    reply["hits"] = _list(_hits[start:])
    reply["blocked"] = _list(_blocked[fired:])
    return reply


def serve(rfd, wfd):
    """Run the protocol on file descriptors ``rfd``/``wfd`` until told to exit; never returns.

    Parameters
    ----------
    rfd, wfd : int
        Request (read) and response (write) descriptors.
    """
    channel = _Channel(rfd, wfd)
    request = channel.recv()
    report = tripwire.install(request.get("forbid", []))
    linecache.clearcache()
    sys.modules["grader"] = _grader_stub()
    sys.meta_path.insert(0, _SandboxFinder)
    sys.stdout = sys.stderr = _CappedText()
    sys.stdin = io.StringIO("")
    ns = {"__name__": "__main__", "__builtins__": builtins}
    channel.send({"op": "hello", "forbid": report})
    _run_cells(channel, request["cells"], ns)
    channel.send({"op": "ready"})
    while True:
        request = channel.recv()
        if request.get("op") != "ask":
            _exit(0)
        channel.send(_answer(request, ns))
