"""The integrator on the hard cases of issue 10: crash, stall, work budget, bad options."""

import numpy as np
import pytest

from ecool.controllers import TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.profiles import Profile, engine_test
from ecool.simulate import SimulationError, simulate
from ecool.units import rpm_to_rad_s


def _profile(times, rpms, t_end, ram=None):
    ram = np.zeros(len(times)) if ram is None else np.asarray(ram, dtype=float)
    return Profile(np.array(times, dtype=float), rpm_to_rad_s(np.array(rpms, dtype=float)), ram,
                   361.15, t_end, "case")


def test_p_only_full_fidelity_with_the_fan_at_rest_finishes():
    # 1600 rpm, then 800 rpm from 700 s: the P-only output sits at 0 V and the fan at rest
    # when the second piece starts. LSODA's own first step (about a second) against the
    # drive's 0.4 us standstill time scale ended in "Unexpected istate in LSODA" before the
    # first step was bounded (found by random profiles, issue 10).
    run = simulate(_profile([0.0, 700.0, 700.0], [1600.0, 1600.0, 800.0], 3000.0),
                   TABLE_A1_P_ONLY, fidelity="full")
    assert run.t[-1] == 3000.0 and run.stats["bdf_redone"] == 0
    reduced = simulate(_profile([0.0, 700.0, 700.0], [1600.0, 1600.0, 800.0], 3000.0),
                       TABLE_A1_P_ONLY)
    assert np.max(np.abs(run["T_e_K"] - reduced["T_e_K"])) < 0.02


def test_tight_tolerance_no_longer_stalls():
    # rtol 1e-10 on test 1 (full) stalled near t = 927 s at 3e-7 s per step: 1.6 million
    # calls for half a second. Bounded, the whole run takes some 15,000 calls.
    run = simulate(engine_test(1), TABLE_A1_PID, fidelity="full", rtol=1e-10, max_nfev=200_000)
    assert run.t[-1] == 2888.0 and run.stats["nfev"] < 100_000


def test_work_budget_stops_the_run_naming_time_and_state():
    with pytest.raises(SimulationError, match=r"work budget of 500 right-hand-side calls "
                                              r"exhausted.*at t = [0-9.e+]+ s in mode \w+: "
                                              r"T_e = [0-9.]+, T_r = [0-9.]+"):
        simulate(engine_test(1), TABLE_A1_PID, fidelity="full", max_nfev=500)


def test_the_work_budget_error_is_caught_from_the_package():
    import ecool
    with pytest.raises(ecool.SimulationError):
        ecool.simulate(engine_test(1), max_nfev=50)


@pytest.mark.slow
def test_a_stalled_lsoda_piece_is_redone_with_bdf():
    # Test 5 (full) at rtol 1e-7: the piece from the breakpoint at 3003 s starts with the fan
    # at rest and LSODA stays on stability-limited Adams steps (20,000 calls for 4 ms); the
    # piece is redone with BDF and the run agrees with the 1e-10 reference.
    run = simulate(engine_test(5), TABLE_A1_PID, fidelity="full", rtol=1e-7)
    ref = simulate(engine_test(5), TABLE_A1_PID, fidelity="full", rtol=1e-10)
    assert run.stats["bdf_redone"] >= 1
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < 2e-3


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "Euler"}, r"method must be one of \('LSODA', 'BDF', 'Radau', 'compiled'\); got 'Euler'"),
    ({"rtol": 0.0}, r"rtol must be a number within \[1e-12, 0.01\]; got 0.0"),
    ({"rtol": 0.5}, "rtol must be a number within"),
    ({"rtol": "1e-6"}, "rtol must be a number within"),
    ({"max_nfev": 0}, "max_nfev must be an integer >= 1"),
])
def test_bad_solver_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(engine_test(1), **kwargs)


def test_speeds_below_the_q_in_fit_are_refused_naming_the_time():
    # 100 rpm cooled the engine to -37.6 C before (a negative heat input, issue 10).
    with pytest.raises(ValueError, match=r"engine speed 100 rpm at t = 0 s is below 500 rpm"):
        simulate(_profile([0.0], [100.0], 1000.0))
    with pytest.raises(ValueError, match=r"engine speed 400 rpm at t = 1500 s"):
        simulate(_profile([0.0, 1500.0], [900.0, 400.0], 3000.0))


def test_other_methods_agree_with_lsoda():
    # Same equations, same events: BDF and Radau land within 1 mK of LSODA on 1500 s of test 1.
    ref = simulate(engine_test(1), TABLE_A1_PID, t_end=1500.0)
    for method in ("BDF", "Radau"):
        run = simulate(engine_test(1), TABLE_A1_PID, t_end=1500.0, method=method)
        assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < 1e-3, method


def test_bdf_brackets_events_that_start_at_rounding_noise():
    # Test 5, full, BDF: a frozen phase starts with the output 3e-14 V below its floor after
    # a sliding phase; noise flipped the sign over BDF's first step and the root bracketing
    # failed ("f(a) and f(b) must have different signs") before events fired past a margin.
    bdf = simulate(engine_test(5), TABLE_A1_PID, fidelity="full", method="BDF")
    lsoda = simulate(engine_test(5), TABLE_A1_PID, fidelity="full")
    assert np.max(np.abs(bdf["T_e_K"] - lsoda["T_e_K"])) < 1e-3
