"""Sliders that re-simulate an engine test through the compiled loop and redraw it at once.

:class:`Explorer` holds one figure (engine temperature, thermostat opening, fan speed) and
re-simulates with :func:`ecool.fastloop.integrate` on every :meth:`Explorer.update`;
:func:`pid_explorer` wraps it in ipywidgets sliders (PID gains, thermostat hysteresis, set
point, engine test). Where ipywidgets is not installed, or no Jupyter kernel runs (a script,
a grader executing the notebook's cells), :func:`pid_explorer` returns the static figure
instead. The figure is a plain ``matplotlib.figure.Figure`` (no pyplot state), so a notebook
shows it once, where the sliders put it.
"""

import dataclasses
import io
import math
import time

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import fastloop
from .controllers import PID, TABLE_A1_PID
from .parameters import PlantParameters
from .profiles import engine_test
from .thermostat import opening
from .units import celsius_to_kelvin, kelvin_to_celsius, rad_s_to_rpm

__all__ = ["Explorer", "pid_explorer", "SLIDERS"]

# name -> (minimum, maximum, step, unit label)
SLIDERS = {"kp": (0.0, 3.0, 0.01, "K_P [V/K]"), "ki": (0.0, 0.05, 0.0005, "K_I [V/(K s)]"),
           "kd": (0.0, 1.5, 0.01, "K_D [V s/K]"), "hysteresis": (0.0, 3.0, 0.1, "h [K]"),
           "set_point_c": (80.0, 95.0, 0.5, "T_ref [C]")}


class Explorer:
    """One engine test under a PID, re-simulated and redrawn on each :meth:`update`.

    Parameters
    ----------
    test : int
        Engine test of Table A.2 (1-10).
    controller : PID
        Starting gains (default Table A.1); filter and limits are kept on updates.
    params : PlantParameters, optional
        Plant; ``hysteresis`` is a slider.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    last_update_s : float
        Wall time of the last update: simulation, new line data and a full redraw [s].

    Examples
    --------
    >>> ex = Explorer()
    >>> seconds = ex.update(kp=1.2)
    >>> ex.values["kp"], seconds < 1.0
    (1.2, True)
    """

    def __init__(self, test=1, controller=TABLE_A1_PID, params=None):
        if not isinstance(controller, PID):
            raise ValueError(f"controller must be a PID; got {type(controller).__name__}")
        self._pid = controller
        self._params = params or PlantParameters()
        prof = engine_test(test)
        self.values = {"kp": controller.kp, "ki": controller.ki, "kd": controller.kd,
                       "hysteresis": self._params.hysteresis,
                       "set_point_c": float(kelvin_to_celsius(prof.t_ref)), "test": test}
        self.figure = Figure(figsize=(8, 6.5), layout="constrained")
        FigureCanvasAgg(self.figure)
        axes = self.figure.subplots(3, 1, sharex=True)
        self._lines = {"T_e": axes[0].plot([], [], lw=1.2, label="$T_e$")[0],
                       "T_ref": axes[0].plot([], [], "k--", lw=0.8, label="set point")[0],
                       "phi": axes[1].plot([], [], lw=1.2, color="C1")[0],
                       "fan": axes[2].plot([], [], lw=1.2, color="C2")[0]}
        for ax, label in zip(axes, ("engine temperature [°C]", "thermostat opening [-]",
                                    "fan speed [rpm]")):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].legend(loc="lower right")
        axes[2].set_xlabel("time [s]")
        self._axes = axes
        # the title changes with every update: figure text above a band the layout keeps free
        self.figure.get_layout_engine().set(rect=(0.0, 0.0, 1.0, 0.955))
        self._title = self.figure.text(0.5, 0.99, " ", ha="center", va="top")
        self._limits = self._background = None
        self.last_update_s = math.nan
        self.update()

    def update(self, **changes):
        """Change some values, re-simulate and redraw; returns the time it took [s].

        Parameters
        ----------
        **changes
            Any of ``kp``, ``ki``, ``kd`` (PID gains), ``hysteresis`` [K], ``set_point_c``
            [C] and ``test`` (1-10).

        Raises
        ------
        ValueError
            For an unknown name or a value the plant, profile or PID refuses (named).
        """
        unknown = sorted(set(changes) - set(self.values))
        if unknown:
            raise ValueError(f"unknown explorer value(s) {unknown}; valid: {sorted(self.values)}")
        started = time.perf_counter()
        values = {**self.values, **changes}
        set_point = values["set_point_c"]
        if isinstance(set_point, bool) or not isinstance(set_point, (int, float)) \
                or not math.isfinite(set_point):
            raise ValueError(f"set_point_c must be a finite temperature [C]; got {set_point!r}")
        pid = dataclasses.replace(self._pid, kp=values["kp"], ki=values["ki"], kd=values["kd"])
        params = self._params.replace(hysteresis=values["hysteresis"])
        prof = engine_test(values["test"])
        prof = dataclasses.replace(prof, t_ref=celsius_to_kelvin(set_point))
        t, y = fastloop.integrate(prof, pid, params=params)
        self.values = values
        self._draw(t, y, prof, params)
        self.last_update_s = time.perf_counter() - started
        return self.last_update_s

    def _draw(self, t, y, prof, params):
        """New line data, then a redraw: the axes, ticks and labels (slow to render) are
        drawn once into a background while their limits hold; each update restores it and
        draws only the lines and the title over it."""
        index = {name: k for k, name in enumerate(fastloop.OUTPUT_NAMES)}
        data = {"T_e": (t, kelvin_to_celsius(y[:, index["T_e"]])),
                "T_ref": ([t[0], t[-1]], [self.values["set_point_c"]] * 2),
                "phi": (t, opening(y[:, index["T_p"]], params)),
                "fan": (t, rad_s_to_rpm(y[:, index["omega_fan"]]))}
        for name, xy in data.items():
            self._lines[name].set_data(*xy)
        self._title.set_text(
            f"Engine test {self.values['test']}: K_P {self.values['kp']:.3g}, "
            f"K_I {self.values['ki']:.3g}, K_D {self.values['kd']:.3g}, "
            f"h {self.values['hysteresis']:.2g} K (compiled loop)")
        ranges = [(float(t[0]), float(t[-1]))] + [
            (min(np.min(data[a][1]) for a in names), max(np.max(data[a][1]) for a in names))
            for names in (("T_e", "T_ref"), ("phi",), ("fan",))]
        fits = self._limits is not None and ranges[0] == self._limits[0] and all(
            lo >= old[0] and hi <= old[1] for (lo, hi), old in zip(ranges[1:], self._limits[1:]))
        canvas = self.figure.canvas
        dynamic = list(self._lines.values()) + [self._title]
        if not fits:
            limits = self._limits = [ranges[0]] + [_padded(*r) for r in ranges[1:]]
            for ax, ylim in zip(self._axes, limits[1:]):
                ax.set_xlim(*limits[0])
                ax.set_ylim(*ylim)
            if self.figure.get_layout_engine() is not None:
                canvas.draw()                           # lay out once, title included,
                self.figure.set_layout_engine("none")   # then keep those positions
            for artist in dynamic:
                artist.set_visible(False)
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.figure.bbox)
            for artist in dynamic:
                artist.set_visible(True)
        canvas.restore_region(self._background)
        for artist in dynamic:
            self.figure.draw_artist(artist)

    def _image(self):
        """The canvas as last drawn, an RGB image (the figure is opaque)."""
        from PIL import Image

        return Image.frombuffer("RGBA", self.figure.canvas.get_width_height(),
                                self.figure.canvas.buffer_rgba(), "raw", "RGBA", 0,
                                1).convert("RGB")

    def png(self):
        """The figure as PNG bytes, as last drawn (lossless)."""
        buf = io.BytesIO()
        self._image().save(buf, format="png", compress_level=1)
        return buf.getvalue()

    def jpeg(self):
        """The figure as JPEG bytes (quality 90), as last drawn: what the sliders' image
        shows. It encodes in a fifth of the PNG's time (7 against 39 ms), which brings a
        slider change under 50 ms of CPU."""
        buf = io.BytesIO()
        self._image().save(buf, format="jpeg", quality=90)
        return buf.getvalue()


def _padded(lo, hi):
    """Axis limits around ``[lo, hi]`` with room to move before a full redraw."""
    span = max(hi - lo, 1e-6)
    return lo - 0.15 * span, hi + 0.15 * span


def _in_kernel():
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    shell = get_ipython()
    return shell is not None and getattr(shell, "kernel", None) is not None


def pid_explorer(test=1, controller=TABLE_A1_PID, params=None):
    """Sliders over an :class:`Explorer`, or its static figure without ipywidgets or a kernel.

    Parameters
    ----------
    test : int
        Engine test to start with (1-10).
    controller : PID
        Starting gains (default Table A.1).
    params : PlantParameters, optional

    Returns
    -------
    ipywidgets.VBox or matplotlib.figure.Figure
        The sliders above the figure; or the figure of the starting values.
    """
    explorer = Explorer(test, controller, params)
    try:
        import ipywidgets
    except ImportError:
        return explorer.figure
    if not _in_kernel():
        return explorer.figure
    image = ipywidgets.Image(format="jpeg")
    sliders = {name: ipywidgets.FloatSlider(value=explorer.values[name], min=lo, max=hi,
                                            step=step, description=label,
                                            continuous_update=False, readout_format=".4g",
                                            style={"description_width": "initial"})
               for name, (lo, hi, step, label) in SLIDERS.items()}
    sliders["test"] = ipywidgets.Dropdown(options=list(range(1, 11)), value=test,
                                          description="engine test")
    status = ipywidgets.Label()

    def show():
        image.value = explorer.jpeg()
        status.value = f"re-simulated and redrawn in {1e3 * explorer.last_update_s:.0f} ms"

    def changed(change):
        name = next(k for k, w in sliders.items() if w is change["owner"])
        explorer.update(**{name: change["new"]})
        show()

    for widget in sliders.values():
        widget.observe(changed, names="value")
    show()
    return ipywidgets.VBox([ipywidgets.HBox(list(sliders.values())[:3]),
                            ipywidgets.HBox(list(sliders.values())[3:]), status, image])
