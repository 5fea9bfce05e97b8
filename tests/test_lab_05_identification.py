"""Lab 5 (system identification): the master's solutions agree with ecool beyond the graded cases.

The graded cases are checked by tests/test_labs.py; here the master's functions are compared
with the ``ecool.identification`` functions they re-write on other inputs, the analysis number
against Table 2.2, and the tolerances are shown to separate the mistakes the instructor page
lists from correct answers.
"""

import math
import pathlib

import numpy as np
import pytest

from ecool import identification
from grader_support.lab_cases import passes

LAB = pathlib.Path(__file__).resolve().parents[1] / "labs" / "05_identification"
RNG = np.random.default_rng(5)


def test_fill_dropouts_matches_ecool_on_random_gaps(master):
    t = np.cumsum(RNG.uniform(0.2, 2.0, 300))
    x = 1000 + 50 * np.sin(t / 20)
    x[RNG.random(300) < 0.2] = math.inf
    x[0] = math.inf
    np.testing.assert_allclose(master["fill_dropouts"](t, x), identification.fill_dropouts(t, x),
                               rtol=1e-12)


def test_refresh_times_match_ecool(master):
    t = np.arange(200.0)
    x = np.repeat(RNG.normal(360, 0.3, 25), 8)
    np.testing.assert_array_equal(master["refresh_times"](t, x),
                                  identification.refresh_samples(t, x)[0])


@pytest.mark.parametrize("gain, tau, theta", [(-0.5, 80.0, 0.0), (2.0, 500.0, 300.0)])
def test_fopdt_and_its_fit_match_ecool(master, gain, tau, theta):
    t = np.arange(-5.0, 10 * tau + theta, 0.5)
    y = master["fopdt_step"](t, gain, tau, theta, 3.0, 340.0)
    np.testing.assert_allclose(y, identification.fopdt_step(t, gain, tau, theta, du=3.0, y0=340.0),
                               rtol=1e-12)
    np.testing.assert_allclose(master["fit_two_point"](t, y, 3.0),
                               identification.fit_fopdt_two_point(t, y, 3.0), rtol=1e-10)


@pytest.mark.parametrize("order", range(1, 7))
def test_pade_den_matches_ecool(master, order):
    np.testing.assert_allclose(master["pade_den"](37.0, order), identification.pade(37.0, order)[1],
                               rtol=1e-12)


def test_capacity_from_the_rig_log_is_table_2_2(master):
    # the two-node plant was built with C_e = 54 kJ/K (Table 2.2); noise and lag move the
    # least-squares slope by well under 1 %
    assert master["C_E_RIG"] == pytest.approx(54e3, rel=0.01)


def test_q8_reference_rebuilds_the_masters_log(master, loaded):
    # exercises.py rebuilds Part E's log so that loading the lab does not run the master: the
    # same seed and reads give the same log, and ecool's fit the master's own value
    assert loaded.references["q8"]() == pytest.approx(master["C_E_RIG"], rel=1e-12)


def test_the_rig_delay_is_the_order_of_section_2_5(master):
    assert 120.0 < master["delay"] < 260.0


def test_tolerances_reject_the_listed_mistakes(master, questions):
    def zeros(t, rpm):                                   # Appendix E: dropouts as 0
        rpm = np.asarray(rpm, dtype=float)
        return np.where(np.isfinite(rpm), rpm, 0.0)

    def index_fill(t, rpm):                              # interpolates by index, not time
        rpm = np.asarray(rpm, dtype=float)
        k = np.arange(len(rpm))
        good = np.isfinite(rpm)
        return np.interp(k, k[good], rpm[good])

    def no_factor(t, y, du):                             # tau = t63 - t28
        g, tau, theta = identification.fit_fopdt_two_point(t, y, du)
        return np.array([g, tau / 1.5, theta + tau - tau / 1.5])

    def first_order_only(theta, order):                 # always the first-order Padé
        return identification.pade(theta, 1)[1]

    def outlet_only(t, t_in, t_out):                     # the outlet's rise time, not the delay
        t, x = np.asarray(t, dtype=float), np.asarray(t_out, dtype=float)
        level = x[0] + 1.0
        k = int(np.argmax(x >= level))
        return float(t[k - 1] + (level - x[k - 1]) / (x[k] - x[k - 1]) * (t[k] - t[k - 1]))

    def mean_slope(t, t_e, q_in):                        # end points instead of least squares
        return q_in * (t[-1] - t[0]) / (t_e[-1] - t_e[0])

    for name, wrong in (("q1", zeros), ("q1", index_fill), ("q4", no_factor),
                        ("q5", first_order_only), ("q6", outlet_only), ("q7", mean_slope)):
        assert not passes(questions[name], wrong), (name, wrong.__name__)
    for name in ("q1", "q2", "q3", "q4", "q5", "q6", "q7"):
        assert passes(questions[name], master[questions[name].function]), name
