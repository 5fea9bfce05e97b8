"""Closed-loop simulation against the validation targets of Patil (2012).

Tolerances are stated where they are used, with their reasons.
"""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from ecool.controllers import PID, POnly, TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.hydraulics import steady_drive
from ecool.parameters import PlantParameters
from ecool.profiles import Profile, engine_test
from ecool.simulate import simulate
from ecool.units import rpm_to_rad_s

P = PlantParameters()


@pytest.fixture(scope="module")
def test1():
    return simulate(engine_test(1), TABLE_A1_PID)


@pytest.fixture(scope="module")
def test1_full():
    return simulate(engine_test(1), TABLE_A1_PID, fidelity="full")


def test_warm_up_opens_thermostat_near_800_s(test1):
    # Section 2.5: "after approximately 800 seconds the thermostat starts to open at average
    # engine temperature of 88 C". 15 %: the engine's initial temperature is not published
    # and C_e is 54 or 60 kJ/K in the thesis (11 % apart).
    t_open = test1.first_time("phi", 0.0)
    assert 680 <= t_open <= 920
    # Hand check of the warm-up slope before opening: dT/dt = Q_in / C_e (no heat leaves).
    k = slice(100, 500)
    slope = np.polyfit(test1.t[k], test1["T_e_K"][k], 1)[0]
    assert slope == pytest.approx(test1["Q_in_kW"][200] * 1e3 / P.C_e, rel=1e-3)


def test_pid_steady_state_error_as_table_2_1(test1):
    # Table 2.1, test 1: |e| = 0.25 K at 2323 s; "well under 0.5 K".
    mean_e, max_e = test1.steady_state_error(2273, 2373)
    assert mean_e < 0.5 and max_e < 0.5


def test_p_only_error_matches_the_static_balance():
    # Pure P: at steady state K_P e must equal the voltage that holds T_ref + e, computed
    # independently by the static heat balance (linearize.operating_point, no play): solve
    # K_P e = V*(T_ref + e) and compare with the simulated plateau of test 1's light load.
    # 1 K: the simulated thermostat's play (1.5 K) shifts the opening. Table 2.1's
    # 1.45-1.91 K cannot come from this law (docs/validation.md).
    from scipy.optimize import brentq

    from ecool.linearize import operating_point
    kp, w, t_ref = TABLE_A1_P_ONLY.kp, rpm_to_rad_s(1935), engine_test(1).t_ref
    e_static = brentq(lambda e: kp * e - operating_point(w, t_ref + e).v_f, 1.0, 40.0)
    run = simulate(engine_test(1), TABLE_A1_P_ONLY)
    e_sim = run["e_K"][run.window(2400, 2545)].mean()
    assert e_sim == pytest.approx(e_static, abs=1.0)
    assert e_sim > 10.0


def test_p_only_with_manual_reset_reduces_error():
    plain = simulate(engine_test(6), TABLE_A1_P_ONLY, t_end=2330.0)
    reset = simulate(engine_test(6), POnly(kp=TABLE_A1_P_ONLY.kp, bias=7.0), t_end=2330.0)
    assert reset.steady_state_error(2250, 2320)[0] < plain.steady_state_error(2250, 2320)[0] / 3


def test_hydraulic_power_as_table_2_3(test1):
    # Table 2.3, test 1: P_sys = 0.553 kW at steady light load. 15 %: the thermostat's play
    # state (and so the coolant split) depends on the warm-up history.
    assert test1.mean_hydraulic_power(2203, 2545) == pytest.approx(553.0, rel=0.15)


def test_reduced_and_full_agree_on_test_1(test1, test1_full):
    # Same equations, drive quasi-steady or dynamic: the drive settles in well under a second
    # against thermal time constants of minutes, so the temperatures agree within 0.05 K.
    assert np.max(np.abs(test1_full["T_e_K"] - test1["T_e_K"])) < 0.05
    late = test1.t > 1500
    assert np.max(np.abs(test1_full["omega_fan_rpm"] - test1["omega_fan_rpm"])[late]) < 50.0


@pytest.mark.parametrize("fixture", ["test1", "test1_full"])
def test_energy_closes(fixture, request):
    bal = request.getfixturevalue(fixture).energy_balance()
    assert bal["relative"] < 1e-6
    assert bal["heat_in"] > 1e7


def test_delay_model_delays_radiator_outlet(test1):
    # Section 2.5: the outlet first rises about 165 s after the inlet. 40 %: the pump flow
    # is not published and the thesis reads the delay off a plot. Without the delay model
    # the outlet rises at once.
    run = simulate(engine_test(1), TABLE_A1_PID, delay_cells=40)
    opened = run.first_time("phi", 0.0)
    delay = run.first_time("T_r_K", run["T_r_K"][0] + 1.0) - opened
    assert 99 <= delay <= 231
    no_delay = test1.first_time("T_r_K", test1["T_r_K"][0] + 1.0) - test1.first_time("phi", 0.0)
    assert no_delay < 30
    assert run.energy_balance()["relative"] < 1e-6


def test_delay_cells_converge():
    d = []
    for n in (20, 40):
        run = simulate(engine_test(1), TABLE_A1_PID, delay_cells=n, t_end=1400.0)
        d.append(run.first_time("T_r_K", run["T_r_K"][0] + 1.0))
    assert abs(d[1] - d[0]) < 0.1 * d[1]


def _constant_profile(rpm, t_end=4000.0):
    return Profile(np.array([0.0]), np.array([rpm_to_rad_s(rpm)]), np.array([0.0]),
                   361.15, t_end, "constant")


@settings(max_examples=6, deadline=None, derandomize=True, database=None)
@given(st.floats(2.0, 9.0), st.floats(0.3, 2.0))
def test_more_fan_speed_lower_engine_temperature(v_low, dv):
    # Open loop: a higher constant valve voltage turns the fan faster and must leave the
    # engine cooler at the same heat input. Without hysteresis: with it, the steady state
    # depends on the path (the play may rest anywhere within +-h), as a wax thermostat does.
    temps = []
    p = P.replace(hysteresis=0.0)
    for v in (v_low, min(v_low + dv, 10.0)):
        run = simulate(_constant_profile(1900), POnly(kp=0.0, bias=v), params=p, t_end=4000.0)
        temps.append(run["T_e_K"][-1])
    assert steady_drive(v_low + dv, P).omega_fan > steady_drive(v_low, P).omega_fan
    assert temps[1] < temps[0]


def test_no_nan_over_all_tests():
    for n in range(1, 11):
        run = simulate(engine_test(n), TABLE_A1_PID if n <= 5 else TABLE_A1_P_ONLY)
        for name, values in run.signals.items():
            assert np.all(np.isfinite(values)), (n, name)


def test_sliding_mode_is_handled_as_mode():
    # A PID whose integrator alone holds the floor: the run must not chatter (few pieces).
    pid = PID(kp=0.7, ki=0.05, kd=0.0)
    run = simulate(engine_test(1), pid)
    assert run.stats["pieces"] < 200
    assert run.energy_balance()["relative"] < 1e-6


def test_bad_arguments():
    with pytest.raises(ValueError, match="fidelity must be one of"):
        simulate(engine_test(1), fidelity="medium")
    with pytest.raises(ValueError, match="delay_cells must be an integer"):
        simulate(engine_test(1), delay_cells=-1)
    with pytest.raises(ValueError, match="dt_out must be > 0"):
        simulate(engine_test(1), dt_out=0.0)


def test_windup_without_anti_windup_overshoots_more():
    # During warm-up e is about -68 K for 900 s: an unclamped integrator stores some
    # -3e4 K s and holds the fan off long after the set point is passed.
    clamped = simulate(engine_test(1), TABLE_A1_PID, t_end=2000.0)
    wound = simulate(engine_test(1), PID(0.706571, 0.007939, 0.277865, anti_windup=False),
                     t_end=2000.0)
    assert wound["T_e_K"].max() > clamped["T_e_K"].max() + 2.0
    assert wound.states["I_e"].min() < -2e4


def test_validation_compares_power_at_table_2_3_speeds():
    # Table 2.3 quotes test 4 at 1930 rpm; Table A.2's longest light-load stage of test 4
    # runs at 2000 rpm from 2276 s to 2689 s: that stage is rerun at 1930 rpm.
    from ecool.validation import _at_table_speed
    prof, (t0, t1) = _at_table_speed(engine_test(4), 1930)
    assert (t0, t1) == (2476.0, 2689.0)
    w, _ = prof.at(np.array([2200.0, 2500.0, 2700.0]))
    assert np.allclose(w, rpm_to_rad_s(np.array([1935.0, 1930.0, 885.0])))


def test_p_only_reset_hypothesis_reaches_table_2_1_order():
    # A reset set once at test 1's light-load voltage (a hypothesis documented in
    # docs/validation.md) takes the P-only error from above 20 K to the kelvin order of
    # Table 2.1 (1.45-1.91 K) in every P-only test.
    from ecool.validation import p_only_with_reset
    bias, rows = p_only_with_reset()
    assert 6.0 < bias < 8.0
    assert [r[0] for r in rows] == [6, 7, 8, 9, 10]
    assert all(0.1 < mean_e < 2.5 for _, _, mean_e, _ in rows)
