"""Lab 6 (LQR): the master's solutions agree with independent computations beyond the graded cases.

The graded cases are checked by tests/test_labs.py; here the master's functions are compared
with other routes to the same numbers (the two-node rates of ``ecool.future``, the Riccati
solution of scipy, the fan map's PCHIP derivative, an integrated closed-loop response, a
trapezoid of the sampled fan power), and the tolerances are shown to separate the mistakes the
instructor page lists from correct answers.
"""

import pathlib

import control
import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator
from scipy.linalg import solve_continuous_are, solve_continuous_lyapunov
from scipy.optimize import brentq

from ecool.engine import coolant_flow
from ecool.future import _rates, design_model, lqr_future_controller
from ecool.hydraulics import steady_drive, steady_drive_map
from ecool.linearize import linearize, operating_point
from ecool.parameters import PlantParameters
from ecool.thermostat import opening
from ecool.units import rpm_to_rad_s
from grader.audit import audit, audit_markdown

LAB = pathlib.Path(__file__).resolve().parents[1] / "labs" / "06_lqr"
P = PlantParameters()
T_88 = 361.15
POINTS = [(1200.0, 362.0), (1935.0, T_88), (2200.0, 364.5)]   # [rpm], [K], not graded cases


@pytest.mark.parametrize("rpm, t_ref", POINTS)
def test_hold_point_puts_both_nodes_at_rest(master, rpm, t_ref):
    # ecool.future._rates writes eq. (2.1)-(2.2) a second time (the future plant's design
    # model): with the thermostat's opening and the engine's pump flow as its valve and pump
    # inputs, both heat balances close at the master's point
    t_r, v = master["hold_point"](rpm, t_ref)
    omega = rpm_to_rad_s(rpm)
    rates = _rates((t_ref, t_r), (v, opening(t_ref, P), coolant_flow(omega, P)), omega, P)
    np.testing.assert_allclose(rates * np.array([P.C_e, P.C_r]), 0.0, atol=1e-6)   # W


@pytest.mark.parametrize("rpm, t_ref", POINTS)
def test_analytic_jacobian_matches_central_differences(master, rpm, t_ref):
    sys = linearize(operating_point(rpm_to_rad_s(rpm), t_ref))
    np.testing.assert_allclose(master["jacobian"](rpm, t_ref), np.hstack([sys.A, sys.B]),
                               rtol=1e-6, atol=1e-12)


def test_time_constants_by_hand(master):
    # diag(-0.1, -0.004): 10 s and 250 s; [[-0.02, 0.05], [-0.04, -0.01]]: trace -0.03, so
    # both eigenvalues have real part -0.015 (complex, since 0.0002 + 0.002 > 0.015^2): 66.7 s
    np.testing.assert_allclose(master["time_constants"](np.diag([-0.004, -0.1])), [10.0, 250.0])
    np.testing.assert_allclose(master["time_constants"](np.array([[-0.02, 0.05], [-0.04, -0.01]])),
                               [1 / 0.015, 1 / 0.015])


@pytest.mark.parametrize("q_e, r", [(1.0, 1.0), (3.0, 0.05), (0.2, 40.0)])
def test_lqr_gain_solves_the_riccati_equation(master, q_e, r):
    ab = master["jacobian"](1935.0, T_88)
    a, b = ab[:, :2], ab[:, 2:]
    s = solve_continuous_are(a, b, np.diag([q_e, 0.0]), np.array([[r]]))
    np.testing.assert_allclose(master["lqr_gain"](1935.0, T_88, q_e, r), (b.T @ s / r).ravel(),
                               rtol=1e-8)


def test_fan_price_matches_the_tabulated_fan_map(master):
    # the reduced plant's own fan table (0.025 V grid) and its PCHIP slope: an independent
    # route to dP/dV, within the interpolation's error
    table = steady_drive_map(P)
    power = [steady_drive(float(v), P).power for v in table["v_f"]]
    slope = PchipInterpolator(table["v_f"], power).derivative()
    for v, dp_max in ((4.0, 80.0), (7.1608, 100.0), (9.2, 300.0)):
        assert master["fan_price"](v, dp_max) == pytest.approx((slope(v) / dp_max) ** 2, rel=5e-3)


def test_bryson_price_at_test_1_is_that_of_286_watts_per_volt(master):
    # Part D's number: dP/dV = 286 W/V at V_f* = 7.16 V, so 100 W priced like 1 K gives r = 8.2
    assert master["R_FAN"] == pytest.approx((286.35 / 100.0) ** 2, rel=1e-3)


def test_test1_metrics_energy_is_the_trapezoid_of_the_fan_power(master):
    run = master["simulate"](master["TEST1"], master["lqr_feedback"](1.0, 1.0), t_end=2545.0)
    stage = run.window(2003.0, 2545.0)
    energy_kj = np.trapezoid(run["P_sys_kW"][stage], run.t[stage])
    e_mean, got_kj = master["test1_metrics"](1.0, 1.0)
    assert got_kj == pytest.approx(energy_kj, rel=2e-3)
    # the proportional state feedback keeps an offset the PID's integrator removes: wider
    # than Table 2.1's 0.25 K here, while the model's PID sits well inside it
    pid_e, _ = master["window_metrics"](master["run_pid"])
    assert pid_e < 0.25 < e_mean


def test_q6_passes_a_student_who_keeps_the_adaptive_solver(master, questions):
    # The handout asks for method="compiled" (the master's reference); the default adaptive
    # solver gives the same two numbers well inside q6's tolerance over the drawn q_e and r.
    q6 = questions["q6"]
    for q_e, r in ((1.0, 1.0), (0.5, 8.2), (5.0, 20.0)):
        run = master["simulate"](master["TEST1"], master["lqr_feedback"](q_e, r), t_end=2545.0)
        assert q6.compare.compare(master["test1_metrics"](q_e, r),
                                  master["window_metrics"](run)).passed, (q_e, r)


def test_energy_saved_is_the_difference_of_two_trapezoids(master):
    def stage_kj(run):
        m = run.window(2003.0, 2545.0)
        return np.trapezoid(run["P_sys_kW"][m], run.t[m])

    expected = stage_kj(master["run_pid"]) - stage_kj(master["run_lqr"])
    assert master["ENERGY_SAVED_KJ"] == pytest.approx(expected, abs=0.2)


@pytest.mark.parametrize("r_pump", [0.05, 3.0])
def test_effort_split_adds_up_to_the_riccati_cost(master, r_pump):
    # x0' S x0 = int (x'Qx + u'Ru) dt for the LQR's own S: the Lyapunov integrals, weighted by
    # the prices, must add up to it (Q carries lqr_future_controller's 1e-9 regularisation)
    prices = np.array([1.0, 10.0, r_pump])
    sys, _, _ = design_model(master["TEST1"])
    _, s, _ = control.lqr(sys.A, sys.B, np.diag([1.0, 0.0]) + 1e-9 * np.eye(2), np.diag(prices))
    split = master["effort_split"](r_pump)
    assert split[0] + prices @ split[1:] == pytest.approx(s[0, 0], rel=1e-6)


def test_effort_split_matches_an_integrated_response(master):
    sys, _, _ = design_model(master["TEST1"])
    k = lqr_future_controller(master["TEST1"], r=(1.0, 10.0, 1.0)).gain
    t = np.linspace(0.0, 3000.0, 30001)
    x = control.initial_response(control.ss(sys.A - sys.B @ k, np.zeros((2, 1)), np.eye(2),
                                            np.zeros((2, 1))), t, [1.0, 0.0]).states
    u = k @ x
    expected = [np.trapezoid(x[0] ** 2, t)] + [np.trapezoid(row ** 2, t) for row in u]
    np.testing.assert_allclose(master["effort_split"](1.0), expected, rtol=1e-3)


def test_pricing_the_pump_moves_the_effort_to_the_fan(master):
    cheap, dear = master["effort_split"](0.01), master["effort_split"](1000.0)
    assert dear[1] > 10 * cheap[1] and dear[3] < 1e-3 * cheap[3] and dear[0] > cheap[0]


def _passes(loaded, question, fn):
    """Whether ``fn`` passes every public and hidden case of ``question`` against its reference."""
    reference = loaded.references[question.name]
    for case in question.public + question.hidden:
        if not question.compare.compare(reference(*case.args), fn(*case.args)).passed:
            return False
    return True


def test_tolerances_reject_the_listed_mistakes(loaded, master, questions):
    jacobian, hold = master["jacobian"], master["hold_point"]

    def no_thermostat_slope(rpm, t_ref):              # phi taken as a constant
        ab = jacobian(rpm, t_ref).copy()
        g = P.c_pc * coolant_flow(rpm_to_rad_s(rpm), P) * opening(t_ref, P)
        ab[0, 0], ab[1, 0] = -g / P.C_e, g / P.C_r
        return ab

    def thesis_air_term(rpm, t_ref):                  # eq. (2.2) as printed: T_e - T_inf
        omega = rpm_to_rad_s(rpm)
        t_r = hold(rpm, t_ref)[0]
        g = P.c_pc * coolant_flow(omega, P) * opening(t_ref, P)
        air = P.eps_fan * P.c_pa * P.rho_a * P.A_rad * P.k_fan_air * (t_ref - P.T_inf)
        v = brentq(lambda v: g * (t_ref - t_r) - air * steady_drive(v, P).omega_fan, 0.0, 10.0)
        return np.array([t_r, v])

    def no_minus(a):                                  # 1 / Re(lambda): negative
        return np.sort(1.0 / np.linalg.eigvals(np.asarray(a, dtype=float)).real)

    def price_not_squared(v, dp_max):
        return float(np.sqrt(master["fan_price"](v, dp_max)))

    def priced_radiator(rpm, t_ref, q_e, r):          # Q = q_e I: the radiator priced too
        ab = jacobian(rpm, t_ref)
        k, _, _ = control.lqr(ab[:, :2], ab[:, 2:], q_e * np.eye(2), np.array([[r]]))
        return np.asarray(k).ravel()

    def energy_in_joules(q_e, r):
        return master["test1_metrics"](q_e, r) * np.array([1.0, 1e3])

    def transposed_lyapunov(r_pump):
        sys, _, _ = design_model(master["TEST1"])
        k = lqr_future_controller(master["TEST1"], r=(1.0, 10.0, r_pump)).gain
        a_cl = sys.A - sys.B @ k
        x0 = np.array([1.0, 0.0])
        ms = [np.diag([1.0, 0.0])] + [np.outer(row, row) for row in k]
        return np.array([x0 @ solve_continuous_lyapunov(a_cl, -m) @ x0 for m in ms])

    for name, wrong in (("q1", thesis_air_term), ("q2", no_thermostat_slope), ("q3", no_minus),
                        ("q4", priced_radiator), ("q5", price_not_squared),
                        ("q6", energy_in_joules), ("q8", transposed_lyapunov)):
        q = questions[name]
        assert not _passes(loaded, q, wrong), (name, wrong.__name__)
        assert _passes(loaded, q, master[q.function]), name


def test_q3_and_q7_cases_catch_every_mutant(loaded, master):
    report = audit(loaded, questions=["q3", "q7"], namespace=master)
    assert report.passed, audit_markdown(report)


@pytest.mark.slow
def test_every_mutant_of_the_master_is_caught_or_listed_as_equivalent():
    report = audit(str(LAB), jobs=2)
    assert report.passed, audit_markdown(report)
