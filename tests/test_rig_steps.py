"""How the test cell (ecool.rig) steps its plant: the compiled step against the reference, the
cuts at a fault's onset and at a profile's steps, and the random stream of the readings.

References are independent of the path under test: the cell's ``method='python'`` path runs
``Plant.derivatives`` (the plant's own right-hand side, not the compiled kernel's); the adaptive
simulator (``ecool.simulate``) splits its integration at every breakpoint and at a fault's onset;
the random stream is redrawn here from a generator seeded as the cell's, in the order the class
documents.
"""

import dataclasses
import gc
import math
import time

import numpy as np
import pytest

from ecool import POnly, Profile, TABLE_A1_PID, engine_test, simulate
from ecool.faults import Fault
from ecool.rig import CHANNELS, MeasurementChain, RigError, TestCell, closed_loop
from ecool.units import rpm_to_rad_s

IDEAL = MeasurementChain.ideal()
SET_POINT = engine_test(1).t_ref
# A step of the engine speed off the DAQ's 0.25 s grid, inside a tick, after a warm-up at
# 2500 rpm, fast enough that the thermostat opens (at 275 s) and the fan runs in a short run.
OFF_GRID = Profile(np.array([0.0, 330.1, 330.1]),
                   np.array([rpm_to_rad_s(2500.0), rpm_to_rad_s(2500.0), rpm_to_rad_s(1200.0)]),
                   np.zeros(3), SET_POINT, 480.0, "2500 rpm, 1200 rpm from 330.1 s")

FAULTS = [None, Fault("thermostat_stuck", 300.05, opening=0.9), Fault("fan_stopped", 360.1),
          Fault("thermostat_stuck", 280.0, opening=0.0)]


def open_loop(cell, volts, t_end, step=1.0):
    """The truth ``T_e`` [K] every ``step`` s at a held voltage, with every channel read."""
    cell.V_f = volts
    truth = []
    for _ in cell.clock(t_end, step):
        truth.append(cell.truth()["T_e"])
        for name in CHANNELS:
            cell.read(name)
    return np.array(truth)


def run_both(**options):
    """A compiled and a reference cell with ``options``, after the PID ran on them to 480 s."""
    cells = {m: TestCell(OFF_GRID, method=m, **options) for m in ("compiled", "python")}
    for cell in cells.values():
        log = closed_loop(cell, TABLE_A1_PID, t_end=480.0)
        assert np.max(log["phi"]) > 0 and np.max(log["V_f_V"]) > 1.0   # valve and fan moved
    return cells


def assert_same_readings(cells, rtol=1e-11):
    """The compiled cell's historian against the reference's: the same rows and dropouts, the
    values to round-off (``rtol``; the truth to ``rtol / 10``, at least 1e-12)."""
    compiled, python = (cells[m].history for m in ("compiled", "python"))
    assert [row[:3] for row in compiled] == [row[:3] for row in python]
    a, b = (np.array([row[3] for row in h]) for h in (compiled, python))
    assert np.array_equal(np.isinf(a), np.isinf(b))                # the same dropouts
    finite = np.isfinite(a)
    # round-off of the plant's own arithmetic: readings up to MPa (pressures) and 1e4 rpm
    np.testing.assert_allclose(a[finite], b[finite], rtol=rtol, atol=1e-9)
    for name in ("T_e", "T_r", "phi"):
        assert cells["compiled"].truth()[name] == pytest.approx(
            cells["python"].truth()[name], rel=max(rtol / 10, 1e-12), abs=max(rtol / 10, 1e-12))


@pytest.mark.parametrize("fault", FAULTS, ids=lambda f: f.kind if f else "healthy")
def test_compiled_step_reads_what_the_reference_path_reads(fault):
    assert_same_readings(run_both(seed=4, fault=fault))


# the 20-cell runs take 4-8 s each through the reference: two of the three are slow checks
SLOW = pytest.mark.slow


@pytest.mark.parametrize("n_cells, seed, chain, fault", [
    (1, 3, None, None), (5, 5, IDEAL, None), pytest.param(20, 7, None, None, marks=SLOW),
    pytest.param(20, 11, IDEAL, None, marks=SLOW), (5, 6, None, FAULTS[1]),
    (20, 8, IDEAL, FAULTS[2]), (1, 9, None, FAULTS[3])],
    ids=["1-chain", "5-ideal", "20-chain", "20-ideal", "5-stuck-open", "20-fan-stopped",
         "1-stuck-shut"])
def test_compiled_step_with_transport_cells_reads_what_the_reference_path_reads(
        n_cells, seed, chain, fault):
    # the reference is Plant.derivatives' upwind cells; a compiled cell with transport cells
    # was refused before the compiled step had them
    cells = run_both(seed=seed, chain=chain, fault=fault, delay_cells=n_cells)
    assert_same_readings(cells)
    # no channel reads the cells or E_hyd: the whole state, to the same round-off (the cells
    # and T_r near 370 K, E_hyd some 1e5 J)
    a, b = (cells[m]._y for m in ("compiled", "python"))
    assert len(a) == len(b) == 5 + n_cells + (fault is not None)
    np.testing.assert_allclose(a, b, rtol=1e-11, atol=0.0)


@pytest.mark.parametrize("onset", [200.0, 200.1])
def test_the_step_ending_at_a_fault_onset_does_not_see_the_fault(onset):
    # the adaptive path splits at the onset (tests/test_faults.py); a step of the cell that
    # saw the open valve in its last stage was 15-20 mK off after the onset
    fault = Fault("thermostat_stuck", onset, opening=0.9)
    ref = simulate(engine_test(1), POnly(kp=0.0, bias=4.0), t_end=300.0, rtol=1e-10, fault=fault)
    cell = TestCell(chain=IDEAL, fault=fault)
    error = np.abs(open_loop(cell, 4.0, 300.0) - ref["T_e_K"])
    assert cell.truth()["phi"] == 0.9
    # RK4 at 0.25 s on this plant: a few microkelvin once the valve is open (1.4 uK measured)
    assert np.max(error) < 2e-5


def test_an_engine_step_inside_a_tick_is_a_step_boundary():
    ref = simulate(OFF_GRID, POnly(kp=0.0, bias=3.0), t_end=480.0, rtol=1e-10)
    error = np.abs(open_loop(TestCell(OFF_GRID, chain=IDEAL), 3.0, 480.0) - ref["T_e_K"])
    # the error RK4 makes where the thermostat opens (its corner, 275 s: 0.35 mK measured)
    # carries on; the step at 330.1 s adds none in the next 15 s (one straddling it: 9 mK)
    assert np.max(error) < 1e-3
    assert np.max(error[331:346]) < error[330] + 1e-6


def test_method_is_checked_and_transport_cells_take_the_compiled_step_by_default():
    with pytest.raises(RigError, match="method must be None, 'compiled' or 'python'"):
        TestCell(method="fast")
    runs = {}
    for method in (None, "compiled", "compiled", "compiled", "python"):
        cell = TestCell(seed=2, delay_cells=20, method=method)
        gc.collect()
        gc.disable()        # a full collection of this big test process inside a 20 ms run
        try:
            started = time.process_time()
            truth = open_loop(cell, 5.0, 120.0)
            spent = time.process_time() - started
        finally:
            gc.enable()
        old = runs.get(method, (None, None, math.inf))
        runs[method] = (truth.tolist(), cell.history, min(spent, old[2]))
    assert runs[None][:2] == runs["compiled"][:2]           # the default is the compiled step
    # ... which is the fast one: measured 13-17 times faster than the reference with the
    # channels read every second (the compile is paid above, in the run with method=None);
    # the best of three compiled runs, as a scheduler's hiccup lasts longer than one
    assert runs["compiled"][2] < runs["python"][2] / 5


def test_readings_draw_the_generator_in_the_documented_order():
    # no probe noise: the draws are the dropouts (fan, engine) and the four pressures' noise,
    # one of each per DAQ tick, the first tick at the cell's start
    chain = dataclasses.replace(IDEAL, dropout_rate=0.3, pressure_noise_Pa=1e4)
    cell = TestCell(chain=chain, seed=12)
    cell.V_f = 2.0
    rows = [(cell.fan_rpm, cell.engine_rpm, cell.P_S, cell.P_T) for _ in cell.clock(10.0, 0.25)]
    rng = np.random.default_rng(12)
    p = cell.plant.params
    for fan, engine, p_s, p_t in rows:
        lost = [rng.random() < 0.3 for _ in range(2)]
        noise = [1e4 * rng.standard_normal() for _ in range(4)]
        assert [math.isinf(fan), math.isinf(engine)] == lost
        assert (p_s, p_t) == (p.P_s + noise[2], p.P_t + noise[3])
    assert len(rows) == 41


def test_the_cell_step_refuses_a_plant_without_transport_cells():
    from ecool import fastloop
    from ecool.plant import Plant
    with pytest.raises(ValueError, match="held_cells needs a plant with transport cells"):
        fastloop.held_cells(Plant())


# --- the compiled DAQ loop (ecool.rigloop) against the reference's ticks ---------------------

DEFAULT = MeasurementChain()
CHAINS = {"default": DEFAULT, "no-mux": dataclasses.replace(DEFAULT, mux_slot_s=0.0),
          "no-lag-12-bit": dataclasses.replace(DEFAULT, lag_s=0.0, adc_bits=12),
          "fast-mux": dataclasses.replace(DEFAULT, mux_slot_s=0.1), "ideal": IDEAL}
SENSOR_FAULTS = [Fault("sensor_dropout", 300.0), Fault("sensor_stuck", 350.05),
                 Fault("sensor_dropout", 320.0, channel="fan_rpm", rate=0.3)]


def assert_same_logs(logs):
    """Two closed_loop results: the same dropouts, the values to round-off, amplified: the
    controller feeds the plant's round-off (states within 1e-11 relative, some 4e-9 K) back
    into V_f, and eq. (2.3)'s slope and the fan map's turn it into the opening's and the fan
    speed's (5e-12 and 2e-8 rpm measured); a wrong tick or draw moves them by 1e-4 and more."""
    for key in logs["python"]:
        a, b = logs["compiled"][key], logs["python"][key]
        assert np.array_equal(np.isinf(a), np.isinf(b)), key
        finite = np.isfinite(a)
        scale = np.max(np.abs(b[finite]), initial=0.0)
        np.testing.assert_allclose(a[finite], b[finite], rtol=1e-9, atol=1e-9 * scale,
                                   err_msg=key)


@pytest.mark.parametrize("controller, period, chain, fault", [
    (TABLE_A1_PID, 1.0, "no-mux", None),
    (POnly(kp=0.8), 0.3, "default", None), (TABLE_A1_PID, 0.25, "no-lag-12-bit", None),
    (TABLE_A1_PID, 0.5, "fast-mux", FAULTS[1]), (POnly(kp=0.5), 0.25, "ideal", FAULTS[2]),
    (TABLE_A1_PID, 0.25, "default", SENSOR_FAULTS[0]),
    (TABLE_A1_PID, 0.25, "default", SENSOR_FAULTS[1]),
    (TABLE_A1_PID, 0.75, "default", SENSOR_FAULTS[2])],
    ids=["pid-1s-no-mux", "p-0.3s", "no-lag-12-bit", "fast-mux-stuck-open",
         "ideal-fan-stopped", "te-dropout", "te-stuck", "fan-misses"])
def test_compiled_loop_takes_the_reference_ticks(controller, period, chain, fault):
    # the reference: every tick in Python (Plant.derivatives, the chain's own methods) and
    # closed_loop's controller through the cell's reads and writes; 0.3 and 0.75 s periods
    # end between ticks, the fast multiplexer ticks every 0.1 s
    cells = {m: TestCell(OFF_GRID, method=m, seed=21, chain=CHAINS[chain], fault=fault)
             for m in ("compiled", "python")}
    logs = {m: closed_loop(cell, controller, t_end=480.0, period=period)
            for m, cell in cells.items()}
    assert np.max(logs["python"]["phi"]) > 0 and np.max(logs["python"]["V_f_V"]) > 1.0
    assert_same_logs(logs)
    assert_same_readings(cells, rtol=1e-9)      # the loop's amplified round-off (above)
    # the generator where the reference leaves it, and the cell carries on alike: a write,
    # an advance that ends inside a tick, every channel read
    for cell in cells.values():
        cell.V_f = 6.5
        cell.advance(12.6)
        for name in CHANNELS:
            cell.read(name)
    assert_same_readings(cells, rtol=1e-9)
    assert cells["compiled"]._rng.random() == cells["python"]._rng.random()


def test_a_long_advance_samples_every_tick_of_the_reference():
    # one kernel call for 1300 s: the multiplexer's scan, the lags, the dropouts and a
    # sensor fault's misses carry across the ticks as the reference's tick loop carries them
    fault = Fault("sensor_dropout", 100.0, channel="fan_rpm", rate=0.5)
    cells = {m: TestCell(method=m, seed=3, fault=fault, delay_cells=5)
             for m in ("compiled", "python")}
    for cell in cells.values():
        cell.V_f = 4.0
        cell.advance(1300.0)
        cell.advance(0.1)
        for _ in cell.clock(1330.0, 2.0):
            for name in CHANNELS:
                cell.read(name)
    assert_same_readings(cells)
    np.testing.assert_allclose(cells["compiled"]._y, cells["python"]._y, rtol=1e-11)
    # 1300 s of 0.25 s ticks, then 14 advances of 2 s to 1328.1 s: 5200 + 14 * 8 slots
    assert cells["compiled"]._scan == cells["python"]._scan == 5312
    assert (cells["compiled"]._sensor_faults._rng.random()
            == cells["python"]._sensor_faults._rng.random())


def test_the_compiled_loop_is_the_fast_one():
    # lab 5's first run, the PID on test 1 at 0.25 s: about 11,500 ticks; measured 1.4 s
    # through Python per tick, 0.16 s in one kernel call (compile paid by the warm-up)
    runs = {}
    for method in ("compiled", "compiled", "python"):
        cell = TestCell(engine_test(1), seed=5, method=method)
        started = time.process_time()
        closed_loop(cell, TABLE_A1_PID, t_end=600.0)
        runs[method] = time.process_time() - started
    assert runs["compiled"] < runs["python"] / 4
