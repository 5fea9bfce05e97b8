"""A small SVG canvas for the report's figures: panels with linear axes, points, error bars.

One job: write vector figures as text, without a plotting library (importing matplotlib costs
more than a whole report of 2,000,000 rows). A :class:`Figure` is a grid of :class:`Panel`;
each panel maps data coordinates to the page with its own x and y limits, draws points, error
bars, horizontal lines, tick labels and a title, and the figure is serialised by
:meth:`Figure.to_svg` into one self-contained ``<svg>`` element (embeddable in HTML as is).
"""

import html

import numpy as np

__all__ = ["Figure", "Panel", "COLORS"]

COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
"""Series colours, one per phase (the usual categorical palette)."""

_PANEL_W, _PANEL_H = 520, 330          # [px] one panel, margins included
_LEFT, _RIGHT, _TOP, _BOTTOM = 62, 12, 30, 58   # [px] room for ticks, title, rotated labels
_TITLE = 30                             # [px] above the panels for the figure title


def _num(value, decimals=2):
    """A coordinate as short text, ``decimals`` after the point at most (two are finer than a
    pixel)."""
    return f"{value:.{decimals}f}".rstrip("0").rstrip(".")


def _quoted_nums(element, values, decimals=2):
    """``element`` (with ``%f`` in quotes for each number) written with ``decimals`` (2 or
    1) decimals, filled with ``values`` and repeated: the text ``_num`` gives each value,
    made by one formatting and the replacements of the trailing zeros before a quote
    (``.00"``, then ``.10"`` to ``.90"``; none makes another; one decimal: ``.0"`` only)
    instead of a call per value (thousands of points per figure), or a pattern's
    substitution per value."""
    template = element.replace("%f", f"%.{decimals}f")
    per = element.count("%f")
    text = (template * (len(values) // per)) % tuple(values)
    text = text.replace("." + "0" * decimals + '"', '"')
    for digit in "123456789" if decimals == 2 else "":
        text = text.replace(f'.{digit}0"', f'.{digit}"')
    return text


class Panel:
    """One set of axes: a plot area in page pixels and the data limits it shows.

    Parameters
    ----------
    x0, y0 : float
        Top-left corner of the panel on the page ``[px]``.
    xlim, ylim : tuple of float
        Data range shown on each axis.
    """

    def __init__(self, x0, y0, xlim, ylim):
        self.left, self.top = x0 + _LEFT, y0 + _TOP
        self.width = _PANEL_W - _LEFT - _RIGHT
        self.height = _PANEL_H - _TOP - _BOTTOM
        self.xlim, self.ylim = xlim, ylim
        self.parts = []

    def px(self, x):
        """Page x of data x.

        Parameters
        ----------
        x : float or array_like
            Data coordinates.

        Returns
        -------
        numpy.ndarray
            Page coordinates ``[px]``.
        """
        lo, hi = self.xlim
        return self.left + (np.asarray(x, dtype=float) - lo) / (hi - lo) * self.width

    def py(self, y):
        """Page y of data y (up is up).

        Parameters
        ----------
        y : float or array_like
            Data coordinates.

        Returns
        -------
        numpy.ndarray
            Page coordinates ``[px]``, growing downwards as SVG's do.
        """
        lo, hi = self.ylim
        return self.top + (hi - np.asarray(y, dtype=float)) / (hi - lo) * self.height

    def points(self, x, y, *, color, radius=3.5, opacity=1.0):
        """Draw a marker at each ``(x, y)`` (non-finite points are left out).

        Parameters
        ----------
        x, y : array_like
            Data coordinates (broadcast together).
        color : str
            Fill colour (SVG colour text).
        radius : float, optional
            Marker radius ``[px]``; default 3.5.
        opacity : float, optional
            Fill opacity in [0, 1]; default 1.
        """
        x, y = np.broadcast_arrays(np.asarray(x, float), np.asarray(y, float))
        ok = np.isfinite(x) & np.isfinite(y)
        cx, cy = self.px(x[ok]), self.py(y[ok])
        style = f' fill-opacity="{opacity:g}"' if opacity < 1 else ""
        xy = np.empty(2 * cx.size)
        xy[0::2], xy[1::2] = cx, cy
        # a tenth of a pixel: finer than a marker's edge, and one replacement of the text
        # instead of ten (22,000 points in the report's figure of differences)
        circles = _quoted_nums(f'<circle cx="%f" cy="%f" r="{radius:g}"/>', xy.tolist(),
                               decimals=1)
        self.parts.append(f'<g fill="{color}"{style}>' + circles + "</g>")

    def errorbars(self, x, y, half, *, color, cap=4.0):
        """Draw ``y ± half`` as vertical bars with caps, and a marker at ``y``.

        Parameters
        ----------
        x, y : array_like
            Data coordinates of the centres.
        half : array_like
            Half length of each bar, in data units of y.
        color : str
            Colour of bars and markers.
        cap : float, optional
            Half width of the caps ``[px]``; default 4.
        """
        segments = []
        for a, b, h in zip(np.atleast_1d(x), np.atleast_1d(y), np.atleast_1d(half)):
            if not (np.isfinite(b) and np.isfinite(h)):
                continue
            cx, lo, hi = float(self.px(a)), float(self.py(b - h)), float(self.py(b + h))
            segments.append(f"M{_num(cx)},{_num(lo)}V{_num(hi)}"
                            f"M{_num(cx - cap)},{_num(lo)}H{_num(cx + cap)}"
                            f"M{_num(cx - cap)},{_num(hi)}H{_num(cx + cap)}")
        if segments:
            self.parts.append(f'<path d="{"".join(segments)}" stroke="{color}" fill="none" '
                              'stroke-width="1.3"/>')
        self.points(x, y, color=color)

    def hline(self, y, *, color="#000", width=0.8):
        """Draw a horizontal line across the plot area.

        Parameters
        ----------
        y : float
            Data y of the line.
        color : str, optional
            Line colour; default black.
        width : float, optional
            Line width ``[px]``; default 0.8.
        """
        yy = _num(float(self.py(y)))
        self.parts.append(f'<path d="M{_num(self.left)},{yy}H{_num(self.left + self.width)}" '
                          f'stroke="{color}" stroke-width="{width:g}"/>')

    def axes(self, *, xticks, xlabels, yticks, ylabel, title):
        """Draw the frame, the ticks with their labels (x labels rotated), the y label and the
        title.

        Parameters
        ----------
        xticks : sequence of float
            Data x of the x ticks.
        xlabels : sequence of str
            Their labels.
        yticks : sequence of float
            Data y of the y ticks, labelled with their values.
        ylabel : str
            Label of the y axis.
        title : str
            Title of the panel.
        """
        esc = html.escape
        b = self.top + self.height
        out = [f'<rect x="{_num(self.left)}" y="{_num(self.top)}" width="{_num(self.width)}" '
               f'height="{_num(self.height)}" fill="none" stroke="#000" stroke-width="0.8"/>']
        for t in yticks:
            y = _num(float(self.py(t)))
            out.append(f'<path d="M{_num(self.left - 4)},{y}H{_num(self.left)}" stroke="#000"/>'
                       f'<text x="{_num(self.left - 6)}" y="{y}" text-anchor="end" '
                       f'dominant-baseline="middle">{t:g}</text>')
        for t, label in zip(xticks, xlabels):
            x = _num(float(self.px(t)))
            out.append(f'<path d="M{x},{_num(b)}V{_num(b + 4)}" stroke="#000"/>'
                       f'<text transform="translate({x},{_num(b + 16)}) rotate(20)" '
                       f'text-anchor="middle" font-size="10">{esc(str(label))}</text>')
        middle = self.top + self.height / 2
        out.append(f'<text transform="translate({_num(self.left - 44)},{_num(middle)}) '
                   f'rotate(-90)" text-anchor="middle">{esc(ylabel)}</text>'
                   f'<text x="{_num(self.left + self.width / 2)}" y="{_num(self.top - 8)}" '
                   f'text-anchor="middle" font-size="13">{esc(title)}</text>')
        self.parts[:0] = out

    def legend(self, labels, colors):
        """Draw a legend in the lower right corner of the plot area.

        Parameters
        ----------
        labels : sequence of str
            One entry per series.
        colors : sequence of str
            The series' colours, in the same order.
        """
        esc = html.escape
        x = self.left + self.width - 70
        y = self.top + self.height - 8 - 16 * len(labels)
        for i, (label, color) in enumerate(zip(labels, colors)):
            yy = y + 16 * i + 8
            self.parts.append(f'<circle cx="{_num(x)}" cy="{_num(yy)}" r="3.5" fill="{color}"/>'
                              f'<text x="{_num(x + 8)}" y="{_num(yy)}" '
                              f'dominant-baseline="middle" font-size="11">{esc(label)}</text>')


class Figure:
    """A grid of panels and a title, serialised as one ``<svg>`` element.

    Parameters
    ----------
    n : int
        Number of panels, laid out two per row.
    title : str
        Title above the panels.

    Examples
    --------
    >>> fig = Figure(1, "Means")
    >>> p = fig.panel(0, (-0.5, 0.5), (1, 5))
    >>> p.axes(xticks=[0], xlabels=["F08"], yticks=[1, 3, 5], ylabel="score", title="Goal")
    >>> p.points([0], [3.0], color=COLORS[0])
    >>> svg = fig.to_svg()
    >>> svg.startswith("<svg") and svg.count("<circle") == 1
    True
    """

    def __init__(self, n, title):
        self.cols = min(max(n, 1), 2)
        self.rows = -(-max(n, 1) // self.cols)
        self.title = title
        self.panels = []

    def panel(self, i, xlim, ylim):
        """Add panel ``i`` (row-major in the grid) with its data limits and return it.

        Parameters
        ----------
        i : int
            Position in the grid.
        xlim, ylim : tuple of float
            Data range of each axis.

        Returns
        -------
        Panel
            To draw in.
        """
        row, col = divmod(i, self.cols)
        p = Panel(col * _PANEL_W, _TITLE + row * _PANEL_H, xlim, ylim)
        self.panels.append(p)
        return p

    def to_svg(self):
        """The figure as SVG text.

        Returns
        -------
        str
            One ``<svg>`` element with its size, viewBox and fonts set.
        """
        w, h = self.cols * _PANEL_W, _TITLE + self.rows * _PANEL_H
        body = "".join("".join(p.parts) for p in self.panels)
        return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
                f'viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">'
                f'<rect width="{w}" height="{h}" fill="#fff"/>'
                f'<text x="{w / 2:g}" y="20" text-anchor="middle" font-size="14">'
                f"{html.escape(self.title)}</text>{body}</svg>\n")
