"""The slider explorer: what it draws, how fast it redraws, and how it degrades."""

import time

import numpy as np
import pytest
from matplotlib.figure import Figure

from ecool import fastloop, widgets
from ecool.controllers import PID, POnly, TABLE_A1_PID
from ecool.parameters import ParameterError
from ecool.profiles import ProfileError, engine_test
from ecool.units import kelvin_to_celsius
from ecool.widgets import Explorer, pid_explorer

BOUND_S = 0.100    # per slider change: re-simulate, redraw, encode the JPEG the widget shows.
# The goal is 50 ms; the benchmark records the number itself (some 30 ms of drawing and 7 ms of
# encoding on a quiet machine); the test guards interactivity at twice the goal.


@pytest.fixture(scope="module")
def explorer():
    return Explorer()


def test_a_change_redraws_in_well_under_a_tenth_of_a_second_of_cpu(explorer):
    # CPU time of this process (the machine is shared: wall time counts other users' work)
    explorer.update(kp=0.9)
    explorer.jpeg()
    spent = []
    for kp in (0.8, 0.75, 0.72, 0.7):
        start = time.process_time()
        explorer.update(kp=kp)
        explorer.jpeg()
        spent.append(time.process_time() - start)
    assert np.median(spent) < BOUND_S


def test_lines_are_the_compiled_run_of_the_slider_values(explorer):
    explorer.update(kp=1.1, ki=0.01, kd=0.3, hysteresis=0.8, set_point_c=86.0, test=2)
    prof = engine_test(2)
    prof = type(prof)(prof.t, prof.omega_e, prof.v_vehicle, 273.15 + 86.0, prof.t_end)
    t, y = fastloop.integrate(prof, PID(1.1, 0.01, 0.3),
                              params=explorer._params.replace(hysteresis=0.8))
    np.testing.assert_array_equal(explorer._lines["T_e"].get_xdata(), t)
    np.testing.assert_allclose(explorer._lines["T_e"].get_ydata(), kelvin_to_celsius(y[:, 0]))
    assert explorer._lines["T_ref"].get_ydata()[0] == 86.0
    assert explorer.values["test"] == 2


def test_partial_redraw_leaves_no_trace_of_earlier_lines():
    ex = Explorer()
    before = ex.png()
    ex.update(kp=0.72)                  # small changes: the axes keep their limits
    assert ex.png() != before
    ex.update(kp=TABLE_A1_PID.kp)
    assert ex.png() == before


def test_the_jpeg_the_sliders_show_is_the_lossless_figure(explorer):
    import io

    from PIL import Image

    explorer.update(kp=0.7)
    jpeg, png = (np.asarray(Image.open(io.BytesIO(b)).convert("RGB"), dtype=float)
                 for b in (explorer.jpeg(), explorer.png()))
    assert explorer.jpeg()[:3] == b"\xff\xd8\xff"          # JPEG start-of-image marker
    assert jpeg.shape == png.shape
    # quality 90: a few grey levels of ringing at the lines' edges, none away from them
    assert np.mean(np.abs(jpeg - png)) < 2.0
    assert np.percentile(np.abs(jpeg - png), 99) < 40.0


@pytest.mark.parametrize("changes, error, match", [
    ({"gain": 1.0}, ValueError, "unknown explorer value"), ({"kp": -1.0}, ValueError, "kp"),
    ({"hysteresis": -1.0}, ParameterError, "hysteresis"),
    ({"set_point_c": float("nan")}, ValueError, "set_point_c"),
    ({"test": 11}, ProfileError, "unknown engine test 11")])
def test_bad_values_are_refused_and_change_nothing(explorer, changes, error, match):
    values = dict(explorer.values)
    with pytest.raises(error, match=match):
        explorer.update(**changes)
    assert explorer.values == values


def test_explorer_needs_a_pid():
    with pytest.raises(ValueError, match="controller must be a PID"):
        Explorer(controller=POnly(0.5))


def test_without_a_kernel_or_ipywidgets_it_is_a_static_figure(monkeypatch):
    assert isinstance(pid_explorer(), Figure)           # no kernel in pytest
    monkeypatch.setattr(widgets, "_in_kernel", lambda: True)
    monkeypatch.setitem(__import__("sys").modules, "ipywidgets", None)
    assert isinstance(pid_explorer(), Figure)


def test_sliders_re_simulate_on_change(monkeypatch):
    ipywidgets = pytest.importorskip("ipywidgets")
    monkeypatch.setattr(widgets, "_in_kernel", lambda: True)
    box = pid_explorer()
    assert isinstance(box, ipywidgets.VBox)
    sliders = [w for row in box.children[:2] for w in row.children]
    status, image = box.children[2], box.children[3]
    first = image.value
    next(s for s in sliders if s.description.startswith("K_P")).value = 1.5
    assert image.value != first and status.value.startswith("re-simulated and redrawn in")
    assert next(s for s in sliders if s.description == "engine test").options[-1] == 10
