"""The compiled full-fidelity loop against the adaptive reference, the plant and itself.

Tolerance against the reference (rtol 1e-9): ``ecool.validation.COMPILED_TOLERANCE_K``
(3 mK) on T_e for every Table A.2 test, the bar of the reduced compiled loop; measured at
most 1.1 mK (test 5), 0.2 mK elsewhere. Full and reduced fidelity differ by 8-58 mK
(docs/model-reference.md), so the loop stays well inside what the drive's dynamics change.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from ecool import fastloop_full
from ecool.controllers import PID, TABLE_A1_P_ONLY, TABLE_A1_PID, controller_for_test
from ecool.engine import heat_input
from ecool.faults import Fault
from ecool.hydraulics import flow_force_coefficients, steady_drive
from ecool.linearize import lqr_controller
from ecool.parameters import PlantParameters
from ecool.plant import Plant
from ecool.profiles import TABLE_A2, engine_test
from ecool.simulate import simulate
from ecool.units import rpm_to_rad_s
from ecool.validation import COMPILED_TOLERANCE_K

P = PlantParameters()
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FAN_TOLERANCE_RPM = 2.0      # 3 mK through the PID's 0.7 V/K and some 300 rpm/V of the map
OPENING_TOLERANCE = 1e-3     # 3 mK of the play's output on the 0.09 /K of eq. (2.3)
DRIVE = fastloop_full._drive_tuple(P)
TABLES = fastloop_full._flow_force_tables(P)


def _check_against_reference(test):
    prof, ctrl = engine_test(test), controller_for_test(test)
    ref = simulate(prof, ctrl, fidelity="full", rtol=1e-9)
    run = simulate(prof, ctrl, fidelity="full", method="compiled")
    np.testing.assert_array_equal(run.t, ref.t)
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < COMPILED_TOLERANCE_K
    assert np.max(np.abs(run["T_r_K"] - ref["T_r_K"])) < COMPILED_TOLERANCE_K
    assert np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"])) < FAN_TOLERANCE_RPM
    assert np.max(np.abs(run["phi"] - ref["phi"])) < OPENING_TOLERANCE
    # eq. (2.19)'s quadrature: the hydraulic energy of the run within 1e-4
    assert run.states["E_hyd"][-1] == pytest.approx(ref.states["E_hyd"][-1], rel=1e-4)


def test_compiled_full_matches_the_adaptive_reference_on_test_1():
    _check_against_reference(1)


@pytest.mark.slow
@pytest.mark.parametrize("test", sorted(set(TABLE_A2) - {1}))
def test_compiled_full_matches_the_adaptive_reference_on_every_table_a2_test(test):
    _check_against_reference(test)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_full_matches_the_reference_on_random_profiles(seed):
    # tests/test_fastloop.py's seeded profiles (speed steps and ramps, ram air to 30 m/s),
    # under P-only, the Table A.1 PID and a PID of about twice its gains; measured 0.81, 0.38
    # and 0.19 mK. (Seed 9 is ill-conditioned: the reference's own rtol moves it 0.16 K.)
    from test_fastloop import _random_profile

    prof = _random_profile(seed)
    ctrl = (TABLE_A1_PID, TABLE_A1_P_ONLY, PID(2.0, 0.03, 0.5))[seed % 3]
    ref = simulate(prof, ctrl, fidelity="full", rtol=1e-9)
    run = simulate(prof, ctrl, fidelity="full", method="compiled")
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < COMPILED_TOLERANCE_K
    assert np.all(np.isfinite(run["omega_fan_rpm"]))


def _plant_drive_rates(z, u):
    """The reference plant's drive derivatives (ecool.plant) at drive state z."""
    plant = Plant(fidelity="full")
    y = plant.initial_state()
    d = plant._drive0
    y[d:d + 5] = z
    dy = np.empty(plant.n_states)
    plant._drive_derivatives(y, u, dy)
    return dy[d:d + 5]


DRIVE_STATES = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.1, 2.1e-4, 1e-4, 1.6e6, 600.0),
                (2.0, 3.0e-4, -2e-4, 3.0e6, 2400.0), (0.5, -1e-5, 0.0, 5e5, 0.3)]


@pytest.mark.parametrize("z", DRIVE_STATES)
@pytest.mark.parametrize("u", [0.0, 0.7, 4.3, 9.9])
def test_drive_equations_are_the_plants(z, u):
    kff, bff = fastloop_full._fan(u, *TABLES)
    rates, q_l = fastloop_full._drive_rhs(z, u, DRIVE, kff, bff)
    np.testing.assert_allclose(rates, _plant_drive_rates(np.array(z), u), rtol=1e-9,
                               atol=1e-9)
    # the tabulated flow-force coefficients are those of eq. (2.12)-(2.13) on the grid
    if u in (0.0, 9.9):
        assert (kff, bff) == pytest.approx(flow_force_coefficients(u, P), rel=1e-6)


@pytest.mark.parametrize("z", DRIVE_STATES[1:])
def test_stage_solve_inverts_i_minus_a_j_with_the_finite_difference_jacobian(z):
    u, a = 4.3, 0.05
    kff, bff = fastloop_full._fan(u, *TABLES)
    jac = np.empty((5, 5))
    for col in range(5):         # central differences, steps relative to each state
        step = 1e-6 * max(abs(z[col]), 1e-3)
        up, down = list(z), list(z)
        up[col] += step
        down[col] -= step
        jac[:, col] = (np.array(fastloop_full._drive_rhs(tuple(up), u, DRIVE, kff, bff)[0])
                       - fastloop_full._drive_rhs(tuple(down), u, DRIVE, kff, bff)[0]) / (2 * step)
    r = np.array([0.3, 1e-4, -2e-3, 5e5, 40.0])
    s = np.array(fastloop_full._drive_solve(z, a, tuple(r), DRIVE, kff, bff))
    np.testing.assert_allclose((np.eye(5) - a * jac) @ s, r, rtol=1e-5, atol=1e-9 * abs(r).max())


@pytest.mark.parametrize("u", [1.0, 4.3, 8.0])
def test_drive_settles_on_the_steady_state_of_the_equations(u):
    # A held voltage: ROS2 must come to rest where every derivative is zero, the state that
    # hydraulics.steady_drive finds by root-finding (i = V/R, spring balance, continuity).
    buf = np.zeros((201, 8))
    z = fastloop_full._drive_over((0.0,) * 5, 0.0, 20.0, 200, u, 0.0, 0.0, 10.0, DRIVE,
                                  *TABLES, buf)
    steady = steady_drive(u, P)
    assert z[0] == pytest.approx(steady.current, rel=1e-9)
    assert z[1] == pytest.approx(steady.spool, rel=1e-4)
    assert z[3] == pytest.approx(steady.load_pressure, rel=1e-4)
    assert z[4] == pytest.approx(steady.omega_fan, rel=1e-4)
    assert buf[-1, 7] == pytest.approx(steady.power, rel=1e-3)


def test_warm_up_is_the_hand_calculation():
    # Valve shut, output at 0 V: dT_e/dt = Q_in / C_e (eq. 2.1 with phi = 0), T_r at T_inf,
    # and the drive at rest (no current without voltage, eq. 2.10).
    t, y, _ = fastloop_full.integrate(engine_test(1), TABLE_A1_PID, t_end=400.0)
    q_in = heat_input(rpm_to_rad_s(883), P)
    np.testing.assert_allclose(y[:, 0], P.T_inf + q_in * t / P.C_e, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[:, 1], P.T_inf, rtol=0, atol=1e-12)
    assert np.all(y[:, 9:14] == 0.0)


@pytest.fixture(scope="module")
def run1():
    return simulate(engine_test(1), TABLE_A1_PID, fidelity="full", method="compiled")


def test_results_close_the_energy_account_on_their_samples(run1):
    # Trapezoid rule on the 1 s samples (as for the reduced compiled loop); the same rule
    # on the reference's own samples leaves 1.3e-7 of the heat in on test 1.
    bal = run1.energy_balance()
    assert bal["relative"] < 1e-6
    assert bal["q_fan"] > 0.1 * bal["heat_in"]


def test_the_account_fails_when_the_fan_heat_is_wrong(run1, monkeypatch):
    right = Plant.heat_flows

    def wrong(self, y, u, m_c, v):
        g, q_fan, q_ram, omega, p_hyd = right(self, y, u, m_c, v)
        return g, 0.95 * q_fan, q_ram, omega, p_hyd

    q_fan = run1.energy_balance()["q_fan"]
    monkeypatch.setattr(Plant, "heat_flows", wrong)
    assert run1.energy_balance()["residual"] == pytest.approx(0.05 * q_fan, rel=1e-2)


def test_signals_from_arrays_are_those_of_the_plant_sample_by_sample(run1):
    plant = Plant(fidelity="full")
    names = list(plant.names) + list(TABLE_A1_PID.state_names)
    for k in (0, 1100, 2100, 2888):
        y = np.array([run1.states[n][k] for n in names])
        omega, power = plant.fan_state(y, run1["V_f_V"][k])
        assert run1["omega_fan_rpm"][k] == pytest.approx(omega * 30 / np.pi, rel=1e-12)
        assert run1["P_sys_kW"][k] == pytest.approx(power / 1e3, rel=1e-12, abs=1e-15)


def test_numpy_fallback_gives_the_compiled_results(tmp_path):
    # Numba made unimportable in a fresh interpreter; 2100 s take the fan from rest through
    # its start (about 1085 s) and the PID out of saturation.
    script = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from ecool import fastloop_full, engine_test, TABLE_A1_PID\n"
        "assert not fastloop_full.COMPILED\n"
        "y = fastloop_full.integrate(engine_test(1), TABLE_A1_PID, t_end=2100.0)[1]\n"
        f"np.save({str(tmp_path / 'fallback.npy')!r}, y)\n")
    subprocess.run([sys.executable, "-c", script], check=True, cwd=ROOT, timeout=300)
    assert fastloop_full.COMPILED
    y = fastloop_full.integrate(engine_test(1), TABLE_A1_PID, t_end=2100.0)[1]
    assert y[-1, 13] > 100.0         # rad/s: the fan runs
    np.testing.assert_allclose(np.load(tmp_path / "fallback.npy"), y, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("options, message", [
    ({"thermal": "five_node"}, "thermal='five_node'"),
    ({"delay_cells": 4}, "delay_cells=4"),
    ({"configuration": "future"}, "configuration='thesis'"),
    ({"fault": Fault("thermostat_stuck", 50.0, opening=0.5)},
     "method='compiled' runs faults at reduced fidelity only"),
    ({"max_step": 0.0}, "max_step must be"),
])
def test_unsupported_options_are_refused_naming_them(options, message):
    with pytest.raises(ValueError, match=message) as err:
        simulate(engine_test(1), fidelity="full", method="compiled", t_end=100.0, **options)
    assert "\n" not in str(err.value)


def test_state_feedback_is_refused():
    with pytest.raises(ValueError, match="PID and POnly"):
        simulate(engine_test(1), lqr_controller(engine_test(1)), fidelity="full",
                 method="compiled", t_end=100.0)
