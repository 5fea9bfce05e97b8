"""Lab 4 (PID versus P-only): the master's solutions against ecool and against each other.

The master notebook's code cells are executed once (as the grader does for
``reference="master"``); its functions are then checked on inputs beyond the lab's cases, and
the lab's claims (the q5 reset gives 1.91 K at steady state, the stated sensitivities, the
drawn ranges stay cheap and valid) are checked by simulation.
"""

import pathlib
import time

import control
import numpy as np
import pytest

from ecool.controllers import PID, POnly, TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.linearize import linearize, operating_point
from ecool.profiles import Profile, engine_test
from ecool.results import SimulationResult
from ecool.simulate import simulate
from ecool.units import celsius_to_kelvin, rpm_to_rad_s
from grader.audit import audit, audit_markdown, score_function
from grader.labs import load_lab
from grader_support import master_question_cell

LAB = pathlib.Path(__file__).resolve().parents[1] / "labs" / "04_pid"
T_REF = celsius_to_kelvin(88.0)


@pytest.fixture(scope="module")
def run1():
    return simulate(engine_test(1), TABLE_A1_PID)


def test_steady_state_error_matches_the_ecool_method_on_a_simulated_run(master, run1):
    for t0, t1 in ((900.0, 2000.0), (2273.0, 2373.0), (0.0, 2888.0), (2500.5, 2501.5)):
        got = master["steady_state_error"](run1.t, run1["e_K"], t0, t1)
        np.testing.assert_allclose(got, run1.steady_state_error(t0, t1), rtol=1e-12)


def test_steady_state_error_refuses_an_empty_window(master):
    with pytest.raises(ValueError, match="no samples"):
        master["steady_state_error"](np.arange(10.0), np.zeros(10), 20.0, 30.0)


def test_system_power_matches_the_solver_quadrature(master, run1):
    for t0, t1 in ((2003.0, 2545.0), (2203.0, 2545.0), (1000.0, 2888.0)):
        got = master["system_power"](run1.t, 1e3 * run1["P_sys_kW"], t0, t1)
        assert got == pytest.approx(run1.mean_hydraulic_power(t0, t1), rel=1e-4)


def test_system_power_uses_the_sample_times(master):
    # a ramp sampled irregularly: the trapezoid is exact (mean of 2t over [0, 10] s is 10 W)
    t = np.array([0.0, 0.5, 1.0, 4.0, 4.2, 9.0, 10.0])
    assert master["system_power"](t, 2.0 * t, 0.0, 10.0) == pytest.approx(10.0, rel=1e-12)
    assert np.mean(2.0 * t) != pytest.approx(10.0, rel=1e-3)


def test_final_value_theorem_matches_a_long_linear_simulation(master):
    for rpm, kp, bias in ((1935.0, 0.23817, 0.0), (900.0, 1.2, 3.0), (2400.0, 0.1, 6.0)):
        op = operating_point(rpm_to_rad_s(rpm), T_REF)
        closed = control.feedback(linearize(op), kp, sign=+1)
        t = np.linspace(0.0, 20000.0, 4001)
        resp = control.forced_response(closed, t, np.full_like(t, bias - op.v_f))
        e_final = float(np.squeeze(resp.outputs)[-1])
        assert master["p_only_error"](rpm, T_REF, kp, bias) == pytest.approx(e_final, rel=1e-4)


def test_final_value_theorem_vanishes_when_the_bias_is_the_operating_voltage(master):
    v_star = operating_point(rpm_to_rad_s(1500.0), T_REF).v_f
    assert abs(master["p_only_error"](1500.0, T_REF, 0.5, v_star)) < 1e-9


def test_q5_bias_gives_table_2_1_error_on_the_static_plant(master):
    w, kp = rpm_to_rad_s(2348.0), TABLE_A1_P_ONLY.kp
    assert master["BIAS_V"] + kp * 1.91 == pytest.approx(operating_point(w, T_REF + 1.91).v_f)


def test_q5_hysteresis_explains_the_long_hold(master):
    """The master's claims: the static reset settles near 2.4 K in a long hold at 2348 rpm
    (the wax play of 1.5 K), and the heating-branch reset settles at 1.91 K."""
    w = rpm_to_rad_s(2348.0)
    hold = Profile(np.array([0.0]), np.array([w]), np.array([0.0]), T_REF, 6000.0, "hold")
    for bias, expected in ((master["BIAS_V"], 2.39), (master["bias_heating"], 1.91)):
        run = simulate(hold, POnly(TABLE_A1_P_ONLY.kp, bias=bias))
        e_end = run["e_K"][run.window(5000.0, 6000.0)].mean()
        assert e_end == pytest.approx(expected, abs=0.05)


def test_q5_tolerance_is_about_a_tenth_of_a_kelvin():
    """The master states de_ss/db ~ -2.4 K/V near the answer, so 0.05 V ~ 0.1 K."""
    w, kp = rpm_to_rad_s(2348.0), TABLE_A1_P_ONLY.kp

    def e_ss(bias):
        from scipy.optimize import brentq
        return brentq(lambda e: bias + kp * e - operating_point(w, T_REF + e).v_f, 0.5, 30.0)

    slope = (e_ss(7.19) - e_ss(7.09)) / 0.1
    assert -2.6 < slope < -2.2


def test_q4_and_the_validation_report_agree(master):
    assert master["E_TEST6_K"] == pytest.approx(25.37, abs=0.05)   # docs/validation.md


def test_pid_step_agrees_with_the_ecool_pid_law(master):
    rng = np.random.default_rng(4)
    for _ in range(200):
        e, i, z = rng.uniform(-30, 30), rng.uniform(-1500, 1500), rng.uniform(-30, 30)
        kp, ki, kd = rng.uniform(0.1, 1.5), rng.uniform(0.001, 0.02), rng.uniform(0, 1)
        law = PID(kp, ki, kd)
        u, i_new, z_new = master["pid_step"](e, i, z, 0.5, kp, ki, kd, True)
        raw = law.output(e, i, z)
        assert u == pytest.approx(min(max(raw, 0.0), 10.0))
        frozen = (raw > 10.0 and e > 0) or (raw < 0.0 and e < 0)
        assert i_new == pytest.approx(i if frozen else i + 0.5 * e)
        assert z_new == pytest.approx(z + 0.5 * (e - z) / law.t_f)
        _, i_free, _ = master["pid_step"](e, i, z, 0.5, kp, ki, kd, False)
        assert i_free == pytest.approx(i + 0.5 * e)


def test_windup_claims_of_the_text(master):
    run1, run1w = master["run1"], master["run1w"]
    after = run1.t > 900.0
    assert run1["e_K"][after].max() < 5.0
    assert run1w["e_K"][after].max() > 50.0
    assert TABLE_A1_PID.ki * run1w.states["I_e"].min() < -200.0


def test_p_only_claims_of_the_text(master):
    assert 10.0 < master["e_linear"] < 13.0
    assert abs(master["e_static"] - master["e1p_mean"]) < 1.0
    assert master["e1p_mean"] > 20.0


@pytest.mark.parametrize("gains", [(0.3, 0.002, 0.0), (1.5, 0.03, 1.0), (0.3, 0.03, 1.0),
                                   (1.5, 0.002, 0.0), (0.3, 0.002, 1.0), (1.5, 0.03, 0.0)])
def test_q7_draw_corners_simulate_quickly(master, gains):
    started = time.perf_counter()
    e_mean, p_sys = master["tuning_metrics"](*gains)
    assert time.perf_counter() - started < 3.0
    assert 0.0 < e_mean < 10.0 and 300.0 < p_sys < 1500.0


@pytest.mark.parametrize("rpm", [900.0, 2400.0])
@pytest.mark.parametrize("t_ref", [celsius_to_kelvin(88.0), celsius_to_kelvin(89.0)])
def test_q3_draw_corners_have_an_operating_point(master, rpm, t_ref):
    for kp, bias in ((0.1, 0.0), (1.5, 6.0)):
        assert np.isfinite(master["p_only_error"](rpm, t_ref, kp, bias))


def test_the_lab_definition_loads_and_its_public_cases_have_references():
    loaded = load_lab(str(LAB))
    assert loaded.lab.max_points == 1 + 1 + 2 + 1 + 1 + 2 + 2 + 2     # q1-q8, the instructor page
    ref = SimulationResult({"t_s": np.arange(5.0), "e_K": np.array([1.0, -2.0, 0.5, 0.0, 3.0])},
                           {}, {})
    assert ref.steady_state_error(1.0, 3.0) == pytest.approx((2.5 / 3, 2.0))


def test_a_derivative_term_of_the_wrong_sign_earns_nothing(loaded, master):
    # it kept 1.56 of 2 points when 7 of 9 cases saturated; a hidden case inside the limits
    # has a 0.42 V derivative term, and the question is all or nothing
    master_source = None
    for cell in loaded.master["cells"]:
        text = "".join(cell["source"])
        if text.startswith("# QUESTION q6"):
            master_source = text
    wrong = master_source.replace("+ kd * (e - e_filt) / T_F", "- kd * (e - e_filt) / T_F")
    assert wrong != master_source
    assert score_function(loaded, "q6", wrong, namespace=master) == [0.0, 0.0]
    assert score_function(loaded, "q6", master_source, namespace=master) == [2.0, 2.0]


@pytest.mark.slow
def test_every_mutant_of_the_master_is_caught_or_listed_as_equivalent():
    report = audit(str(LAB), jobs=2)
    assert report.passed, audit_markdown(report)


def test_q8_reference_is_test_1_light_load_stage_in_celsius(loaded, run1):
    summary = loaded.references["q8"](TABLE_A1_PID.kp, TABLE_A1_PID.ki, TABLE_A1_PID.kd)
    ax = summary["axes"][0]
    stage = (run1.t >= 2003.0) & (run1.t <= 2545.0)                # Table A.2, light load
    (line,) = ax["lines"]
    assert line["n"] == stage.sum()
    np.testing.assert_allclose(line["x"], run1.t[stage])
    # the handout's compiled loop exactly, and the adaptive path within the loop's 3 mK
    # (docs/validation.md), far inside the question's 1e-3 of the line's range
    fast = simulate(engine_test(1), TABLE_A1_PID, method="compiled")
    np.testing.assert_allclose(line["y"], fast["T_e_K"][stage] - 273.15, rtol=0, atol=1e-9)
    np.testing.assert_allclose(line["y"], run1["T_e_K"][stage] - 273.15, rtol=0, atol=3e-3)
    assert ax["xlim"] == [2003.0, 2545.0]
    assert (ax["xlabel"], ax["ylabel"]) == ("time [s]", "engine temperature $T_e$ [°C]")


def test_q8_the_whole_test_under_the_stage_limits_earns_nothing(loaded, master):
    # the line passes (it covers the stage), but the y limits autoscale on the warm-up
    source = master_question_cell(loaded, "q8")
    whole = source.replace("stage = run.window(*T1_STAGE)", "stage = slice(None)")
    assert whole != source
    assert score_function(loaded, "q8", whole, namespace=master) == [0.0, 0.0]
    assert score_function(loaded, "q8", source, namespace=master) == [2.0, 2.0]
