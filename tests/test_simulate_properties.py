"""Property-based checks of ``simulate`` over random plausible profiles (issue 10, item 1).

A plausible profile: 100-20,000 s; engine speed 600-2600 rpm (Table A.2 runs 870-2500),
changing by steps or ramps; ram air 0-30 m/s; set point 88 or 89 C. On every such profile,
for both fidelities, every controller (PID and P-only of Table A.1, P-only with a manual
reset, LQR where an operating point exists) and every thermal option (two-node, five-node,
transport-delay cells, future configuration), a run must finish, stay finite, keep every
temperature at or above ambient, the opening in [0, 1] and the fan speed at or above zero,
and close its energy account.

Hypothesis runs derandomized (the examples are a fixed function of each test) with no
example database, so a run here is reproducible; each example's work is bounded by the
simulator's own work budget (``max_nfev``), and its time by a deadline.
``make test`` runs a few examples; the ``slow`` sweep runs many more.
"""

from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings, strategies as st

from ecool.controllers import POnly, TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.future import lqr_future_controller
from ecool.linearize import lqr_controller
from ecool.parameters import PlantParameters
from ecool.profiles import Profile
from ecool.simulate import simulate
from ecool.units import celsius_to_kelvin, rpm_to_rad_s

P = PlantParameters()

# Work per example: at most this many right-hand-side calls (the largest of 40 random
# full-fidelity P-only runs needed 227,000), and a deadline that only a stall would reach.
MAX_NFEV = 1_000_000
FAST = settings(max_examples=3, derandomize=True, database=None,
                deadline=timedelta(seconds=120),
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SWEEP = settings(FAST, max_examples=150)

# The solver's tolerances: a temperature may sit this far below ambient (rtol 1e-8 of
# ~300 K, three times over), a fan at rest this far below zero (its atol, 1e-3 rad/s), and
# still be exact to tolerance.
T_TOL = 1e-5          # K
OMEGA_TOL = 1e-2      # rpm (1e-3 rad/s)
# Energy account at the default rtol 1e-8: 1e-6 of the heat in (issue 10), for every option,
# or, on the shortest runs, the solver's own tolerance on the heat the nodes hold,
# rtol * sum C_k T_inf (0.3 J; a 100 s run at 600 rpm takes in only 0.22 MJ).
BALANCE_TOL = 1e-6
RTOL = 1e-8


@st.composite
def profiles(draw):
    """A random plausible profile: steps and ramps of engine speed and ram air."""
    t_end = draw(st.floats(100.0, 20_000.0))
    n = draw(st.integers(0, 6))
    times = sorted(draw(st.lists(st.floats(0.02, 0.98), min_size=n, max_size=n)))
    rpm = st.floats(600.0, 2600.0)
    ram = st.one_of(st.just(0.0), st.floats(0.0, 30.0))
    t, w, v = [0.0], [rpm_to_rad_s(draw(rpm))], [draw(ram)]
    for frac in times:
        t_k = max(frac * t_end, t[-1])
        if draw(st.booleans()):          # a step: hold the last level up to the event
            t.append(t_k); w.append(w[-1]); v.append(v[-1])
        t.append(t_k); w.append(rpm_to_rad_s(draw(rpm))); v.append(draw(ram))
    t_ref = celsius_to_kelvin(draw(st.sampled_from((88.0, 89.0))))
    return Profile(np.array(t), np.array(w), np.array(v), t_ref, t_end, "random")


CONTROLLERS = ("pid", "p_only", "p_reset", "lqr")


def _controller(name, profile, bias):
    if name == "pid":
        return TABLE_A1_PID
    if name == "p_only":
        return TABLE_A1_P_ONLY
    if name == "p_reset":
        return POnly(kp=TABLE_A1_P_ONLY.kp, bias=bias)
    try:      # LQR applies where the top speed has an operating point at the set point
        return lqr_controller(profile)
    except ValueError:
        assume(False)


def check_plausible(run, profile):
    """Every property of a plausible run; the energy account's residual is returned."""
    assert run.t[-1] > profile.t_end - 1.0            # finished (1 s output period)
    for name, values in run.signals.items():
        if name == "T_wax_K" and np.all(np.isnan(values)):
            continue                                  # no wax thermostat (future)
        assert np.all(np.isfinite(values)), name
    for name in run.capacities:                       # every thermal node
        assert run.states[name].min() >= P.T_inf - T_TOL, name
    assert run["phi"].min() >= 0.0 and run["phi"].max() <= 1.0
    assert run["omega_fan_rpm"].min() >= -OMEGA_TOL
    bal = run.energy_balance()
    floor = RTOL * sum(c * P.T_inf for c in run.capacities.values())
    assert abs(bal["residual"]) < BALANCE_TOL * bal["heat_in"] + floor, bal
    return bal["relative"]


def _thesis_case(profile, fidelity, controller, thermal, bias):
    delay = 10 if thermal == "delay_cells" else 0
    network = "five_node" if thermal == "five_node" else "two_node"
    run = simulate(profile, _controller(controller, profile, bias), fidelity=fidelity,
                   thermal=network, delay_cells=delay, max_nfev=MAX_NFEV)
    check_plausible(run, profile)


def _future_case(profile, fidelity, thermal):
    try:
        ctrl = lqr_future_controller(profile)
    except ValueError:
        assume(False)
    run = simulate(profile, ctrl, fidelity=fidelity, thermal=thermal, configuration="future",
                   max_nfev=MAX_NFEV)
    check_plausible(run, profile)


@FAST
@given(profiles(), st.sampled_from(CONTROLLERS), st.sampled_from(("two_node", "delay_cells")),
       st.floats(0.0, 10.0))
def test_reduced_runs_are_plausible(profile, controller, thermal, bias):
    _thesis_case(profile, "reduced", controller, thermal, bias)


@FAST
@given(profiles(), st.sampled_from(("pid", "p_only", "p_reset")), st.floats(0.0, 10.0))
def test_full_fidelity_runs_are_plausible(profile, controller, bias):
    # Most of the LSODA crashes of issue 10 were P-only runs with the fan at rest.
    _thesis_case(profile, "full", controller, "two_node", bias)


@FAST
@given(profiles(), st.sampled_from(("reduced", "full")), st.sampled_from(CONTROLLERS),
       st.floats(0.0, 10.0))
def test_five_node_runs_are_plausible(profile, fidelity, controller, bias):
    _thesis_case(profile, fidelity, controller, "five_node", bias)


@FAST
@given(profiles(), st.sampled_from(("reduced", "full")), st.sampled_from(("two_node", "five_node")))
# Found by an unseeded sweep: 100 s at 600 rpm takes in 0.22 MJ; the residual was 0.32 J.
@example(Profile(np.array([0.0, 50.0, 75.0]), np.full(3, rpm_to_rad_s(600.0)), np.zeros(3),
                 celsius_to_kelvin(88.0), 100.0, "short"), "reduced", "five_node")
def test_future_configuration_runs_are_plausible(profile, fidelity, thermal):
    _future_case(profile, fidelity, thermal)


@pytest.mark.slow
@SWEEP
@given(profiles(), st.sampled_from(("reduced", "full")), st.sampled_from(CONTROLLERS),
       st.sampled_from(("two_node", "five_node", "delay_cells")), st.floats(0.0, 10.0))
def test_sweep_thesis_configuration(profile, fidelity, controller, thermal, bias):
    _thesis_case(profile, fidelity, controller, thermal, bias)


@pytest.mark.slow
@SWEEP
@given(profiles(), st.sampled_from(("reduced", "full")), st.sampled_from(("two_node", "five_node")))
def test_sweep_future_configuration(profile, fidelity, thermal):
    _future_case(profile, fidelity, thermal)
