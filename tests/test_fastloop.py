"""The compiled closed loop against the adaptive reference, hand calculations and itself.

Tolerance against the reference: 10 mK on T_e for every Table A.2 test, with the reference
at rtol 1e-9. A step of 1 s that crosses a kink (the clamp, the play's dead zone, the
thermostat's corners) is redone in 8 substeps; the largest error measured is 1.5 mK (test 5).
The adaptive path at its default rtol 1e-6 differs from its own rtol-1e-9 run by up to
22 mK, so the compiled loop is the more accurate of the two defaults. On random profiles
(speed steps and ramps, ram air up to 30 m/s) a P-only loop oscillates through the play, and
there the reference at rtol 1e-9 and at 1e-11 can differ by more than the compiled loop
and the reference at 1e-11 (seed 9: 0.16 K against 63 mK): 20 mK against rtol 1e-11, or,
on such an ill-conditioned profile, no farther than the adaptive path at rtol 1e-9 is.
"""

import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ecool import fastloop
from ecool.controllers import PID, POnly, TABLE_A1_P_ONLY, TABLE_A1_PID, controller_for_test
from ecool.engine import heat_input
from ecool.future import lqr_future_controller
from ecool.hydraulics import steady_drive_map
from ecool.linearize import StateFeedback, lqr_controller
from ecool.parameters import PlantParameters
from ecool.plant import Plant
from ecool.profiles import Profile, TABLE_A2, engine_test
from ecool.simulate import simulate
from ecool.units import rpm_to_rad_s
from ecool.validation import COMPILED_FEEDBACK, COMPILED_TOLERANCE_K

P = PlantParameters()
TOLERANCE_K = 0.010
RANDOM_TOLERANCE_K = 0.020
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize("test", sorted(TABLE_A2))
def test_compiled_matches_the_adaptive_reference_on_every_table_a2_test(test):
    prof, ctrl = engine_test(test), controller_for_test(test)
    ref = simulate(prof, ctrl, rtol=1e-9)
    run = simulate(prof, ctrl, method="compiled")
    np.testing.assert_array_equal(run.t, ref.t)
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < TOLERANCE_K
    assert np.max(np.abs(run["T_r_K"] - ref["T_r_K"])) < TOLERANCE_K
    # the fan: 10 mK on T_e through the PID's 0.7 V/K and the map's slope, some 200 rpm/V
    assert np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"])) < 2.0


def _random_profile(seed):
    """Seeded plausible profile: 600-2600 rpm steps and ramps, ram air 0-30 m/s, 1000-8000 s."""
    rng = np.random.default_rng(seed)
    duration = rng.uniform(1000.0, 8000.0)
    times = np.r_[0.0, np.sort(rng.uniform(0.0, duration, rng.integers(1, 7)))]
    t, w, v = [], [], []
    for k, t_k in enumerate(times):
        if k and rng.random() < 0.6:        # hold the previous level: a step
            t.append(t_k); w.append(w[-1]); v.append(v[-1])
        t.append(t_k)
        w.append(rpm_to_rad_s(rng.uniform(600.0, 2600.0)))
        v.append(rng.uniform(0.0, 30.0) if rng.random() < 0.5 else 0.0)
    return Profile(np.array(t), np.array(w), np.array(v), 361.15, duration, f"random {seed}")


@pytest.mark.parametrize("seed", [s if s in (1, 2) else pytest.param(s, marks=pytest.mark.slow)
                                  for s in range(24)])
def test_compiled_matches_the_reference_on_random_profiles(seed):
    prof = _random_profile(seed)
    ctrl = (TABLE_A1_PID, TABLE_A1_P_ONLY, PID(2.0, 0.03, 0.5))[seed % 3]
    # rtol 1e-11: on seed 9 the adaptive path at rtol 1e-9 is 0.16 K off its own 1e-11 run
    ref = simulate(prof, ctrl, rtol=1e-11, atol=1e-10)
    run = simulate(prof, ctrl, method="compiled")
    err = np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))
    if err >= RANDOM_TOLERANCE_K:
        # An ill-conditioned profile (seed 9: the play switching near its thresholds turns a
        # tiny difference into another switching time): the compiled loop must then be no
        # farther from the converged run than the adaptive path at a tight rtol is.
        tight = simulate(prof, ctrl, rtol=1e-9)
        assert err <= np.max(np.abs(tight["T_e_K"] - ref["T_e_K"])), err


def test_error_shrinks_with_the_step_and_steps_align_with_odd_breakpoints():
    # Steps at times that are not on the output grid: the loop must split its steps there
    # (the samples between are the steps' interpolants). At 1 s the error (3e-5 K) is near
    # the reference's own at rtol 1e-9, hence the tighter reference and steps of 2 s and 1 s.
    prof = Profile(np.array([0.0, 1500.37, 1500.37, 2210.81, 2210.81]),
                   rpm_to_rad_s(np.array([900.0, 900.0, 2200.0, 2200.0, 1000.0])),
                   np.array([0.0, 0.0, 5.0, 5.0, 0.0]), 361.15, 2600.0, "odd steps")
    ref = simulate(prof, TABLE_A1_PID, rtol=1e-11, atol=1e-10)
    errs = []
    for step in (2.0, 1.0):
        t, y = fastloop.integrate(prof, TABLE_A1_PID, max_step=step)
        errs.append(np.max(np.abs(y[:, 0] - ref["T_e_K"])))
    assert errs[0] < TOLERANCE_K and errs[1] < errs[0] / 4


def test_warm_up_is_the_hand_calculation():
    # Valve shut (T_p below T_low): dT_e/dt = Q_in / C_e and T_r stays at T_inf, eq. (2.1)-(2.2)
    # with phi = 0. RK4 is exact on a linear ramp.
    t, y = fastloop.integrate(engine_test(1), TABLE_A1_PID, t_end=400.0)
    q_in = heat_input(rpm_to_rad_s(883), P)
    np.testing.assert_allclose(y[:, 0], P.T_inf + q_in * t / P.C_e, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y[:, 1], P.T_inf, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y[:, 4], q_in * t, rtol=1e-12)      # E_in


def test_fan_map_is_the_reference_plants():
    plant = Plant()
    x0, dx, c_omega, c_power = fastloop.fan_tables()
    y = plant.initial_state()
    for u in np.r_[np.linspace(-1.0, 11.0, 97), 0.0, 10.0, 3.7125]:
        omega, power = plant.fan_state(y, u)
        assert fastloop._fan(u, x0, dx, c_omega, c_power) == pytest.approx((omega, power),
                                                                            rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("name", fastloop._NOT_IN_FAN_MAP)
def test_fields_left_out_of_the_fan_map_key_do_not_change_the_map(name):
    base = steady_drive_map(P)
    value = getattr(P, name)
    changed = steady_drive_map(P.replace(**{name: value * 1.01 if value else 1.0}))
    for key in base:
        np.testing.assert_array_equal(changed[key], base[key])


def test_numpy_fallback_gives_the_compiled_results(tmp_path):
    # Numba made unimportable in a fresh interpreter: the same functions run as Python.
    script = (
        "import sys; sys.modules['numba'] = None\n"
        "import numpy as np\n"
        "from ecool import fastloop, engine_test, TABLE_A1_PID, TABLE_A1_P_ONLY\n"
        "assert not fastloop.COMPILED\n"
        "y1 = fastloop.integrate(engine_test(1), TABLE_A1_PID)[1]\n"
        "m = fastloop.run_metrics(engine_test(1), "
        "fastloop.controller_vector(TABLE_A1_P_ONLY)[None, :], (2003.0, 2545.0))\n"
        f"np.savez({str(tmp_path / 'fallback.npz')!r}, y1=y1, m=m)\n")
    subprocess.run([sys.executable, "-c", script], check=True, cwd=ROOT, timeout=300)
    got = np.load(tmp_path / "fallback.npz")
    assert fastloop.COMPILED
    np.testing.assert_allclose(got["y1"], fastloop.integrate(engine_test(1), TABLE_A1_PID)[1],
                               rtol=1e-12, atol=1e-9)
    ks = fastloop.controller_vector(TABLE_A1_P_ONLY)[None, :]
    np.testing.assert_allclose(got["m"], fastloop.run_metrics(engine_test(1), ks,
                                                              (2003.0, 2545.0)), rtol=1e-12)


def test_unclamped_pid_and_manual_reset_follow_the_reference():
    prof = engine_test(1)
    for ctrl in (PID(0.7, 0.008, 0.28, anti_windup=False), POnly(0.5, bias=6.0)):
        ref = simulate(prof, ctrl, rtol=1e-9)
        run = simulate(prof, ctrl, method="compiled")
        assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < TOLERANCE_K


# LQR designs of ecool.linearize (q on T_e and T_r deviations, r on the voltage): lab 6's
# gentle design priced by the fan's power (r = 8.2, never saturated), the default and a stiff
# one that saturates at both limits; docs/validation.md reports the same designs.
LQR_DESIGNS = COMPILED_FEEDBACK


@pytest.mark.parametrize("test", [1, 5])
@pytest.mark.parametrize("q, r", LQR_DESIGNS)
def test_state_feedback_matches_the_adaptive_reference(test, q, r):
    prof = engine_test(test)
    ctrl = lqr_controller(prof, q=q, r=r)
    ref = simulate(prof, ctrl, rtol=1e-9)
    run = simulate(prof, ctrl, method="compiled")
    np.testing.assert_array_equal(run.t, ref.t)
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < COMPILED_TOLERANCE_K
    assert np.max(np.abs(run["T_r_K"] - ref["T_r_K"])) < COMPILED_TOLERANCE_K


def test_state_feedback_output_is_the_adaptive_law_at_every_sample():
    # The kernel's valve voltage at each sample is StateFeedback.saturate(output(...)) of the
    # adaptive path at the same T_e and T_r; the stiff design with a 6 V ceiling spends time
    # at both limits (the fan needs some 7 V at the light load).
    ctrl = dataclasses.replace(lqr_controller(engine_test(1), q=(10.0, 1.0), r=0.1), u_max=6.0)
    t, y = fastloop.integrate(engine_test(1), ctrl)
    law = [ctrl.saturate(ctrl.output(row[:2], engine_test(1).t_ref)) for row in y]
    np.testing.assert_array_equal(y[:, 9], law)
    assert (y[:, 9] == 0.0).any() and (y[:, 9] == 6.0).any()
    # simulate's result takes the same law on all samples at once
    run = simulate(engine_test(1), ctrl, method="compiled")
    np.testing.assert_array_equal(run["V_f_V"], law)


def test_a_state_feedback_result_is_built_on_arrays(monkeypatch):
    # One call of the law for all samples: per sample, building the result of test 1 took
    # 0.12 s, some forty times the compiled run itself.
    calls = []
    output = StateFeedback.output
    monkeypatch.setattr(StateFeedback, "output",
                        lambda self, y, t_ref: calls.append(np.shape(y)) or output(self, y, t_ref))
    run = simulate(engine_test(1), lqr_controller(engine_test(1)), method="compiled")
    assert len(calls) == 1 and calls[0][-1] == len(run.t)


def test_metrics_of_a_mixed_batch_follow_each_compiled_run():
    # One parallel call runs PID and LQR rows side by side, each as its own compiled run.
    prof, window = engine_test(1), (2273.0, 2373.0)
    ctrls = [TABLE_A1_PID, lqr_controller(prof, q=(1.0, 0.0), r=8.2), TABLE_A1_P_ONLY]
    m = fastloop.run_metrics(prof, np.array([fastloop.controller_vector(c) for c in ctrls]),
                             window)
    for row, ctrl in zip(m, ctrls):
        run = simulate(prof, ctrl, method="compiled")
        assert row[:2] == pytest.approx(run.steady_state_error(*window), rel=1e-12)
        assert row[2] / (row[4] - row[3]) == pytest.approx(run.mean_hydraulic_power(*window),
                                                           rel=1e-12)


class _Tuned(StateFeedback):
    """A subclass may change the law, which the kernel could not follow."""


_LQR = lqr_controller(engine_test(1))


@pytest.mark.parametrize("ctrl, match", [
    (dataclasses.replace(_LQR, gain=(1.0,)), "StateFeedback gain must be two finite"),
    (dataclasses.replace(_LQR, gain=(1.0, float("nan"))), "StateFeedback gain must be two"),
    (dataclasses.replace(_LQR, gain="k"), "StateFeedback gain must be two finite"),
    (dataclasses.replace(_LQR, op=dataclasses.replace(_LQR.op, T_r=float("inf"))),
     "StateFeedback op must hold finite"),
    (dataclasses.replace(_LQR, op=None), "StateFeedback op must hold finite"),
    (_Tuned(_LQR.gain, _LQR.op), "got _Tuned"),
    (lqr_future_controller(engine_test(1)), "got MultiFeedback")])
def test_compiled_state_feedback_refuses_what_it_cannot_follow(ctrl, match):
    with pytest.raises(ValueError, match=match) as err:
        fastloop.integrate(engine_test(1), ctrl, t_end=100.0)
    assert "\n" not in str(err.value)


def test_simulate_compiled_refuses_what_it_does_not_integrate():
    prof = engine_test(1)
    with pytest.raises(ValueError, match="got delay_cells=4"):
        simulate(prof, method="compiled", delay_cells=4)
    with pytest.raises(ValueError, match="got thermal='five_node'"):
        simulate(prof, method="compiled", thermal="five_node")
    with pytest.raises(ValueError, match="PID, POnly and StateFeedback"):
        fastloop.controller_vector("pid")
    with pytest.raises(ValueError, match="max_step applies to method='compiled' only"):
        simulate(prof, max_step=2.0)
    with pytest.raises(ValueError, match="max_step must be a number of seconds in"):
        simulate(prof, method="compiled", max_step=-1.0)


def test_simulate_passes_the_step_to_the_compiled_loop():
    # Every output sample of simulate(max_step=2) is the loop's own at 2 s steps.
    prof = engine_test(1)
    run = simulate(prof, method="compiled", max_step=2.0, t_end=1200.0)
    t, y = fastloop.integrate(prof, TABLE_A1_PID, max_step=2.0, t_end=1200.0)
    np.testing.assert_array_equal(run["T_e_K"], y[:, 0])
    assert run.stats["steps"] < 0.6 * 1200


@pytest.mark.parametrize("kwargs, match", [
    ({"max_step": 0.0}, "max_step"), ({"max_step": float("nan")}, "max_step"),
    ({"max_step": "1"}, "max_step"), ({"max_step": 20.0}, "max_step"),
    ({"dt_out": -1.0}, "dt_out"), ({"t_end": -5.0}, "t_end")])
def test_integrate_refuses_nonsense(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fastloop.integrate(engine_test(1), TABLE_A1_PID, **kwargs)


def test_fan_map_is_cached_across_thermal_parameters():
    a = fastloop.fan_tables(P.replace(hysteresis=0.5, T_inf=290.0))
    assert a is fastloop.fan_tables(P)
    assert fastloop.fan_tables(P.replace(R_coil=5.0)) is not a


def test_metrics_follow_the_result_methods():
    prof = engine_test(1)
    run = simulate(prof, TABLE_A1_PID, method="compiled")
    m = fastloop.run_metrics(prof, fastloop.controller_vector(TABLE_A1_PID)[None, :],
                             (2203.0, 2545.0))[0]
    mean_e, peak_e = run.steady_state_error(2203.0, 2545.0)
    assert m[0] == pytest.approx(mean_e, rel=1e-12) and m[1] == pytest.approx(peak_e, rel=1e-12)
    assert m[2] / (m[4] - m[3]) == pytest.approx(run.mean_hydraulic_power(2203.0, 2545.0),
                                                 rel=1e-12)


def test_an_engine_map_that_is_not_affine_is_refused(monkeypatch):
    # The loop interpolates Q_in linearly between breakpoints; a curved map must not drift.
    monkeypatch.setattr(fastloop, "heat_input", lambda w, p, load=0.0: 10.0 * w ** 2)
    with pytest.raises(ValueError, match="heat_input affine"):
        fastloop.integrate(Profile(np.array([0.0, 100.0]), np.array([100.0, 200.0]),
                                   np.zeros(2), 361.15, 100.0), TABLE_A1_PID)
