"""A matplotlib figure as bounded plain data: what a figure question sends to the parent.

A figure question's answer is never the figure object: the sandbox reduces it here, by
:func:`figure_answer` (a function's call) or :func:`figure_value` (a variable), to a dict
of strings, numbers and short arrays, and that is what crosses the wire
(:mod:`grader.protocol`) to be judged by :class:`grader.figure_check.FigureCheck` in the
trusted parent. The reference's figure is reduced by the same functions, so both sides are
read alike. The summary of a figure that was drawn::

    {"figure": True, "png": "<base64 PNG, at most MAX_PNG bytes, or ''>",
     "axes": [{"xlabel": str, "ylabel": str, "title": str,
               "xscale": str, "yscale": str, "xlim": [lo, hi], "ylim": [lo, hi],
               "n_lines": int,
               "lines": [{"label": str, "n": int, "x": array, "y": array}, ...]}, ...]}

and of nothing drawn ``{"figure": False, "returned": "<type name>"}``. Everything is
bounded whatever the figure holds: at most :data:`MAX_AXES` axes, :data:`MAX_LINES` lines
each, :data:`MAX_POINTS` points a line (evenly spaced samples of a longer line, its ends
kept; ``n`` is its full length), :data:`MAX_TEXT` characters a label. A line whose data are
not real numbers (dates, categories, objects) has empty ``x`` and ``y``. Reading a student's
figure calls the student's objects, so it runs in the sandbox only, and every read falls
back to a neutral value (``""``, no data) rather than raise.

Which figure a call "draws": the Figure (or the Figure of the Axes) the function returns,
the first one in a returned tuple or list (``return fig, ax``), else the last pyplot figure
opened during the call. Pyplot's figures are closed before and after each call, so one
call cannot draw onto another's (or a notebook cell's) figure.

Examples
--------
>>> import matplotlib
>>> matplotlib.use("Agg")
>>> import matplotlib.pyplot as plt
>>> def draw(k):
...     fig, ax = plt.subplots()
...     ax.plot([0.0, 1.0, 2.0], [0.0, k, 2 * k], label="line")
...     ax.set_xlabel("time [s]")
...     return fig
>>> s = figure_answer(draw, (3.0,), {})
>>> s["figure"], s["axes"][0]["xlabel"], s["axes"][0]["lines"][0]["y"].tolist()
(True, 'time [s]', [0.0, 3.0, 6.0])
>>> figure_answer(lambda: None, (), {})
{'figure': False, 'returned': 'NoneType'}
"""

import base64
import functools
import io
import sys
import threading

import numpy as np

from .errors import AuthoringError

__all__ = ["figure_answer", "figure_value", "figure_reference", "summarise", "MAX_AXES",
           "MAX_LINES", "MAX_POINTS", "MAX_TEXT", "MAX_PNG", "PNG_PIXELS"]

MAX_AXES = 4
"""Axes of one figure summarised at most (further ones are not read)."""
MAX_LINES = 10
"""Lines of one axes summarised at most (``n_lines`` counts them all)."""
MAX_POINTS = 1000
"""Points of one line kept at most."""
MAX_TEXT = 200
"""Characters of a label or title kept at most."""
MAX_PNG = 60_000
"""Largest PNG kept for feedback [bytes]; a larger rendering is dropped (``png`` empty)."""
PNG_PIXELS = 360
"""Longest side of the feedback PNG [pixels]."""


def _pyplot():
    """The pyplot module if the process has imported it (never imported here)."""
    return sys.modules.get("matplotlib.pyplot")


def _close_all():
    pyplot = _pyplot()
    if pyplot is not None:
        try:
            pyplot.close("all")
        except Exception:  # a student's replacement of pyplot: their own answer only
            pass


def _find_figure(value):
    """The Figure ``value`` is or holds (Axes, first of a tuple or list), or None."""
    figure_mod, axes_mod = sys.modules.get("matplotlib.figure"), sys.modules.get("matplotlib.axes")
    if figure_mod is None:
        return None
    items = list(value[:8]) if type(value) in (tuple, list) else [value]
    for item in items:
        if isinstance(item, figure_mod.Figure):
            return item
        if axes_mod is not None and isinstance(item, axes_mod.Axes):
            try:
                fig = item.figure
            except Exception:  # an Axes subclass of the student's
                return None
            return fig if isinstance(fig, figure_mod.Figure) else None
    return None


def _drawn(value, opened):
    """The figure of a call: the one it returned, else the last pyplot figure it opened."""
    fig = _find_figure(value)
    if fig is None and opened:
        pyplot = _pyplot()
        try:
            nums = pyplot.get_fignums() if pyplot is not None else []
            fig = pyplot.figure(nums[-1]) if nums else None
        except Exception:
            fig = None
    return fig


def figure_answer(func, args, kwargs, png=True):
    """Call ``func`` and return the summary of the figure it returns or draws.

    Parameters
    ----------
    func : callable
        The student's (or the reference's) function.
    args : sequence
        Positional inputs.
    kwargs : dict
        Keyword inputs.
    png : bool
        Whether to render the PNG (``""`` otherwise): feedback shows the figures of public
        cases only, and rendering is most of a summary's cost (a few tenths of a second).

    Returns
    -------
    dict
        The summary (module docstring); ``{"figure": False, ...}`` when it drew nothing.

    Raises
    ------
    Exception
        Whatever ``func`` raises (the caller reports it as the case's error).
    """
    _close_all()
    try:
        value = func(*args, **kwargs)
        return summarise(_drawn(value, True), returned=value, png=png)
    finally:
        _close_all()


def figure_value(value):
    """Return the summary of the figure a variable holds (a Figure, an Axes, ``(fig, ax)``).

    Parameters
    ----------
    value : object
        The variable's value.

    Returns
    -------
    dict
    """
    return summarise(_drawn(value, False), returned=value)


PYPLOT_LOCK = threading.Lock()
"""Held while this process draws with pyplot (a global state): references, the master."""


def figure_reference(reference, *, question, variable=False):
    """Wrap a trusted reference so it returns its figure's summary (what cases compare).

    Pyplot is one state per process and ``grader grade`` computes expected outputs in
    several threads, so the wrapped calls run one at a time.

    Parameters
    ----------
    reference : callable
        The reference function (for a variable: a function of no argument returning it).
    question : str
        The question's name, for the message of a reference that draws nothing.
    variable : bool
        Summarise the value ``reference()`` returns once, as the variable's figure.

    Returns
    -------
    callable
        Same signature as ``reference``.

    Raises
    ------
    AuthoringError
        When the reference draws no figure (from the wrapped call; at once for a variable).
    """
    def summary_of(args, kwargs):
        with PYPLOT_LOCK:
            out = figure_value(reference()) if variable else figure_answer(reference, args, kwargs)
        if not out["figure"]:
            raise AuthoringError(f"question {question!r}: the reference drew no figure (it returned "
                             f"{out['returned']}): return the Figure or draw it with pyplot")
        return out

    if variable:
        fixed = summary_of((), {})
        return lambda: fixed

    @functools.wraps(reference)
    def summarised(*args, **kwargs):
        return summary_of(args, kwargs)
    return summarised


def summarise(fig, returned=None, png=True):
    """Reduce ``fig`` to bounded plain data (module docstring), never raising for its content.

    Parameters
    ----------
    fig : matplotlib.figure.Figure or None
        The figure; None for nothing drawn.
    returned : object
        What the call returned, named in the summary of nothing drawn.
    png : bool
        Whether to render the PNG; ``""`` in its place otherwise.

    Returns
    -------
    dict
    """
    if fig is None:
        return {"figure": False, "returned": _type_name(returned)}
    try:
        axes = list(fig.get_axes())[:MAX_AXES]
    except Exception:
        axes = []
    return {"figure": True, "axes": [_axes(ax) for ax in axes], "png": _png(fig) if png else ""}


def _type_name(value):
    return type(value).__name__[:MAX_TEXT]


def _text(read):
    """A label read by ``read()``: a string, cut to MAX_TEXT; ``""`` for anything else."""
    try:
        value = read()
    except Exception:
        return ""
    return str.__str__(value)[:MAX_TEXT] if isinstance(value, str) else ""


def _pair(read):
    """Two finite floats read by ``read()`` (axis limits), else ``[nan, nan]``."""
    try:
        lo, hi = (float(v) for v in read())
    except Exception:
        return [float("nan"), float("nan")]
    return [lo, hi]


def _axes(ax):
    try:
        lines = list(ax.get_lines())
    except Exception:
        lines = []
    return {"xlabel": _text(ax.get_xlabel), "ylabel": _text(ax.get_ylabel),
            "title": _text(ax.get_title), "xscale": _text(ax.get_xscale),
            "yscale": _text(ax.get_yscale), "xlim": _pair(ax.get_xlim), "ylim": _pair(ax.get_ylim),
            "n_lines": len(lines), "lines": [_line(line) for line in lines[:MAX_LINES]]}


def _numbers(read):
    """Real data read by ``read()`` as a 1-d float array, or None when they are not numbers."""
    try:
        arr = np.asarray(read())
        if arr.dtype.kind not in "iuf" or arr.ndim > 1:
            return None
        return arr.astype(float).reshape(-1)
    except Exception:
        return None


def _length(read):
    try:
        return int(np.size(read()))
    except Exception:
        return 0


def _line(line):
    x, y = _numbers(line.get_xdata), _numbers(line.get_ydata)
    n = len(x) if x is not None else _length(line.get_xdata)
    if x is None or y is None or len(y) != n:
        return {"label": _text(line.get_label), "n": n, "x": np.zeros(0), "y": np.zeros(0)}
    if n > MAX_POINTS:
        keep = np.linspace(0, n - 1, MAX_POINTS).round().astype(int)
        x, y = x[keep], y[keep]
    return {"label": _text(line.get_label), "n": n, "x": x, "y": y}


def _png(fig):
    """The figure as a small base64 PNG for feedback; ``""`` when it cannot be rendered small."""
    try:
        width, height = (float(v) for v in fig.get_size_inches())
        dpi = PNG_PIXELS / max(width, height, 1e-3)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=min(dpi, 100.0))
        data = buf.getvalue()
    except Exception:
        return ""
    if not (isinstance(data, bytes) and len(data) <= MAX_PNG):
        return ""
    return base64.b64encode(data).decode("ascii")
