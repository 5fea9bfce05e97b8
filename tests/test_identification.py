"""ecool.identification against hand calculations, python-control and the plant's own C_e."""

import math

import control
import numpy as np
import pytest

from ecool import engine_test, simulate, TABLE_A1_PID
from ecool.engine import heat_input
from ecool.identification import (capacity_from_warmup, fill_dropouts, fit_fopdt_two_point,
                                  fopdt_step, pade, refresh_samples, transport_delay)
from ecool.parameters import PlantParameters
from ecool.rig import MeasurementChain, TestCell
from ecool.units import rpm_to_rad_s

P = PlantParameters()


def test_fill_dropouts_interpolates_in_time_not_in_index():
    t = [0.0, 1.0, 4.0, 5.0]
    got = fill_dropouts(t, [10.0, math.inf, math.nan, 60.0])
    # the line from (0, 10) to (5, 60): 20 at t = 1 and 50 at t = 4
    assert got.tolist() == pytest.approx([10.0, 20.0, 50.0, 60.0])


def test_fill_dropouts_refuses_a_channel_with_no_reading():
    with pytest.raises(ValueError, match="no finite sample"):
        fill_dropouts([0, 1], [math.inf, math.inf])


def test_refresh_samples_recovers_the_multiplexer_scan():
    cell = TestCell(chain=MeasurementChain(noise_K=0.1, mux_slot_s=0.25, lag_s=0.0))
    t, x = [], []
    for now in cell.clock(60.0, 0.25):
        t.append(now)
        x.append(cell.T_rout)
    t_k, _ = refresh_samples(t, x)
    # eight inputs at 0.25 s: a refresh every 2 s
    assert np.median(np.diff(t_k)) == pytest.approx(2.0)


def test_fopdt_step_is_63_percent_one_time_constant_after_the_dead_time():
    y = fopdt_step([0.0, 30.0, 130.0], gain=3.0, tau=100.0, dead_time=30.0, du=2.0, y0=1.0,
                   t_step=0.0)
    assert y.tolist() == pytest.approx([1.0, 1.0, 1.0 + 6.0 * (1 - math.exp(-1))])


@pytest.mark.parametrize("gain, tau, theta, du", [(-0.8, 200.0, 40.0, 2.0), (1.5, 30.0, 0.0, -1.0),
                                                  (0.3, 500.0, 165.0, 5.0)])
def test_two_point_fit_recovers_an_exact_fopdt(gain, tau, theta, du):
    t = np.linspace(-100.0, 12.0 * tau + theta, 40001)
    y = fopdt_step(t, gain, tau, theta, du=du, y0=360.0, t_step=0.0)
    g, ta, th = fit_fopdt_two_point(t, y, du)
    # 28.3 % and 63.2 % are three-digit roundings of 1 - exp(-1/3) and 1 - exp(-1)
    assert g == pytest.approx(gain, rel=1e-5)
    assert ta == pytest.approx(tau, rel=2e-3)
    assert th == pytest.approx(theta, abs=2e-3 * tau + 1e-9)


def test_two_point_fit_refuses_a_flat_response_and_a_zero_step():
    t = np.arange(30.0)
    with pytest.raises(ValueError, match="does not change"):
        fit_fopdt_two_point(t, np.ones(30), 1.0)
    with pytest.raises(ValueError, match="du"):
        fit_fopdt_two_point(t, t, 0.0)


@pytest.mark.parametrize("theta, order", [(165.0, 1), (165.0, 2), (40.0, 3), (2.0, 5)])
def test_pade_matches_python_control(theta, order):
    num, den = pade(theta, order)
    ref_num, ref_den = control.pade(theta, order)
    np.testing.assert_allclose(num, ref_num, rtol=1e-12)
    np.testing.assert_allclose(den, ref_den, rtol=1e-12)


def test_pade_has_unit_gain_and_the_delay_phase_at_low_frequency():
    num, den = pade(165.0, 2)
    w = 1e-4                                   # rad/s, w * theta << 1
    h = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    assert abs(h) == pytest.approx(1.0, abs=1e-12)          # all-pass
    assert np.angle(h) == pytest.approx(-w * 165.0, rel=1e-6)


def test_transport_delay_on_the_rig_is_the_delay_models_number():
    # the adaptive delay model: from the first opening to the outlet's 1 K rise
    run = simulate(engine_test(1), TABLE_A1_PID, delay_cells=40)
    expected = run.first_time("T_r_K", run["T_r_K"][0] + 1.0) - run.first_time("phi", 0.0)
    cell = TestCell(engine_test(1), chain=MeasurementChain.ideal(), delay_cells=40)
    t, t_in, t_out = [], [], []
    for now in cell.clock(1600.0, 1.0):
        t.append(now)
        t_in.append(cell.T_rin)
        t_out.append(cell.T_rout)
    # both sampled once a second, each crossing interpolated: within two samples
    assert transport_delay(t, t_in, t_out) == pytest.approx(expected, abs=2.0)
    assert 100.0 < expected < 260.0          # Section 2.5: about 165 s


def test_capacity_from_warmup_recovers_c_e_of_table_2_2():
    cell = TestCell(engine_test(1), chain=MeasurementChain.ideal())
    t, t_e = [], []
    for now in cell.clock(700.0, 5.0):          # the thermostat stays shut until about 900 s
        t.append(now)
        t_e.append(cell.T_e)
    assert cell.truth()["phi"] == 0.0
    q_in = heat_input(rpm_to_rad_s(883.0), P)   # Table A.2: test 1 idles at 883 rpm
    assert capacity_from_warmup(t, t_e, q_in) == pytest.approx(54e3, rel=1e-3)   # Table 2.2


def test_capacity_from_noisy_readings_is_close():
    cell = TestCell(engine_test(1), seed=5)
    t, t_e = [], []
    for now in cell.clock(700.0, 1.0):
        t.append(now)
        t_e.append(cell.T_e)
    q_in = heat_input(rpm_to_rad_s(883.0), P)
    assert capacity_from_warmup(t[10:], t_e[10:], q_in) == pytest.approx(54e3, rel=0.01)
