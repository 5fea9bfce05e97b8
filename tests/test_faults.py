"""Failure modes (ecool.faults) in the simulator, the test cell and the CLI.

Expected values are hand calculations from the two-node model: with the thermostat stuck
closed eq. (2.1) is C_e dT_e/dt = Q_in (Table 2.2: C_e = 54 kJ/K); with the fan stopped and no
ram air the sum of eq. (2.1) and (2.2) is C_e dT_e + C_r dT_r = Q_in dt (C_r = 44 kJ/K);
with the valve stuck open and the fan at rest eq. (2.1)-(2.2) at rest balance Q_in against the
ram air. Q_in comes from the engine fit (ecool.engine, tested on its own).
"""

import math

import numpy as np
import pytest

from ecool import POnly, PlantParameters, Profile, TABLE_A1_PID, engine_test, simulate
from ecool.cli import main
from ecool.controllers import controller_for_test
from ecool.engine import coolant_flow, heat_input
from ecool.faults import Fault, FaultError, FaultyPlant, with_breakpoint
from ecool.rig import MeasurementChain, TestCell
from ecool.units import rpm_to_rad_s
from ecool.validation import COMPILED_FAULTS, COMPILED_TOLERANCE_K

C_E, C_R = 54e3, 44e3            # J/K, Table 2.2
P = PlantParameters()
Q_IDLE = heat_input(rpm_to_rad_s(883.0), P)          # W, test 1's idle


def hold(rpm, v_vehicle=0.0, t_end=3000.0):
    """A profile holding ``rpm`` and a ram-air speed [m/s]."""
    return Profile(np.array([0.0]), np.array([rpm_to_rad_s(rpm)]), np.array([float(v_vehicle)]),
                   engine_test(1).t_ref, t_end, f"hold {rpm} rpm")


@pytest.fixture(scope="module")
def healthy():
    return simulate(engine_test(1), TABLE_A1_PID, t_end=2400.0)


def test_stuck_closed_warms_the_engine_at_q_in_over_c_e(healthy):
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=2000.0,
                   fault=Fault("thermostat_stuck", 1300.0, opening=0.0))
    after = run.window(1300.0, 1990.0)
    assert np.all(run["phi"][after] == 0.0)
    slope = np.polyfit(run.t[after], run["T_e_K"][after], 1)[0]
    assert slope == pytest.approx(Q_IDLE / C_E, rel=1e-6)          # 0.0760 K/s at 883 rpm
    before = run.t < 1300.0     # the split at the onset changes the steps: rtol 1e-8 is < 0.4 mK
    np.testing.assert_allclose(run["T_e_K"][before], healthy["T_e_K"][:1300], atol=1e-3)


def test_fan_stopped_keeps_the_heat_and_pins_the_pid(healthy):
    onset = 2100.0
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=2400.0, fault=Fault("fan_stopped", onset))
    after = run.window(onset + 1.0, 2400.0)
    assert np.all(run["omega_fan_rpm"][after] == 0.0) and np.all(run["P_sys_kW"][after] == 0.0)
    assert np.all(run["V_f_V"][run.window(2200.0, 2400.0)] == 10.0)     # output on its limit
    # no air leaves (test 1 has no ram air): every joule of Q_in stays in the two nodes
    k0, k1 = int(onset), 2400
    stored = C_E * (run["T_e_K"][k1] - run["T_e_K"][k0]) + C_R * (run["T_r_K"][k1] - run["T_r_K"][k0])
    q_high = heat_input(rpm_to_rad_s(1935.0), P)
    assert stored == pytest.approx(q_high * (k1 - k0), rel=1e-6)
    late = run.window(2340.0, 2400.0)
    slope = np.polyfit(run.t[late], run["T_e_K"][late], 1)[0]
    assert slope == pytest.approx(q_high / (C_E + C_R), rel=1e-3)
    # the trapezoid rule on the 1 s samples: 1.8e-6 of the heat in after the fan stops on
    # test 5, 1.1e-7 on 0.25 s samples (its error, as dt squared; results.energy_balance)
    assert run.energy_balance()["relative"] < 2e-6


def test_stuck_open_settles_where_the_ram_air_alone_balances_q_in():
    p = P
    rpm, v = 1935.0, 11.67
    run = simulate(hold(rpm, v, 20000.0), TABLE_A1_PID, dt_out=10.0,
                   fault=Fault("thermostat_stuck", 0.0, opening=0.9))
    q = heat_input(rpm_to_rad_s(rpm), p)
    t_r = p.T_inf + q / (p.eps_fan * p.c_pa * p.rho_a * p.A_rad * v)
    t_e = t_r + q / (p.c_pc * coolant_flow(rpm_to_rad_s(rpm), p) * 0.9)
    assert run["V_f_V"][-1] == 0.0                  # over-cooled: the PID shuts the fan
    assert run["T_e_K"][-1] == pytest.approx(t_e, abs=2e-3)
    assert t_e < run.meta["T_ref_K"] - 40.0


def test_a_breakpoint_leaves_the_inputs_unchanged():
    prof = engine_test(4)
    split = with_breakpoint(prof, 2200.5)
    t = np.linspace(0.0, prof.t_end, 997)
    for a, b in zip(prof.at(t), split.at(t)):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    assert 2200.5 in split.t and with_breakpoint(prof, 2165.0) is prof


def test_faulty_plant_clock_and_layout():
    plant = FaultyPlant(Fault("fan_stopped", 5.0), 2.0)
    y = plant.initial_state()
    assert plant.names[-1] == "t_clock" and y[plant.index["t_clock"]] == 2.0
    assert plant.derivatives(y, 3.0, 4e3, 0.6, 0.0)[-1] == 1.0
    closed_loop_state = np.concatenate([y, [0.0, 1e9]])     # controller states after it
    assert plant.fan_state(closed_loop_state, 10.0)[0] > 0.0
    closed_loop_state[plant.index["t_clock"]] = 5.0
    assert plant.fan_state(closed_loop_state, 10.0) == (0.0, 0.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"kind": "leak", "onset": 1.0}, "fault kind must be one of"),
    ({"kind": "fan_stopped", "onset": -1.0}, "onset must be a finite time >= 0"),
    ({"kind": "fan_stopped", "onset": math.nan}, "onset must be a finite time"),
    ({"kind": "fan_stopped", "onset": "10"}, "onset must be a finite time"),
    ({"kind": "thermostat_stuck", "onset": 1.0}, "needs an opening within"),
    ({"kind": "thermostat_stuck", "onset": 1.0, "opening": 1.2}, r"within \[0, 1\]; got 1.2"),
    ({"kind": "thermostat_stuck", "onset": 1.0, "opening": -0.1}, r"within \[0, 1\]"),
    ({"kind": "fan_stopped", "onset": 1.0, "opening": 0.5}, "opening applies to thermostat_stuck"),
    ({"kind": "sensor_stuck", "onset": 1.0, "channel": "fan_rpm"}, "channel must be one of T_e"),
    ({"kind": "sensor_dropout", "onset": 1.0, "channel": "P_A"}, "channel must be one of"),
    ({"kind": "sensor_dropout", "onset": 1.0, "channel": "fan_rpm", "rate": 0.0}, r"\(0, 1\]"),
    ({"kind": "sensor_dropout", "onset": 1.0, "rate": 0.5}, "rate applies to sensor_dropout of fan_rpm"),
])
def test_a_fault_that_makes_no_sense_is_refused_in_one_line(kwargs, message):
    with pytest.raises(FaultError, match=message) as err:
        Fault(**kwargs)
    assert "\n" not in str(err.value) and isinstance(err.value, ValueError)


@pytest.mark.parametrize("text, message", [
    ("fan_stopped", "must read KIND@ONSET"),
    ("fan_stopped@soon", "onset must be a number"),
    ("thermostat_stuck@5,opening=half", "opening must be a number"),
    ("thermostat_stuck@5,angle=3", r"takes parameters \(opening\); got 'angle=3'"),
    ("pump@5", "fault kind must be one of"),
])
def test_parse_refuses_malformed_text(text, message):
    with pytest.raises(FaultError, match=message):
        Fault.parse(text)


def test_parse_reads_every_parameter():
    f = Fault.parse("sensor_dropout@300,channel=fan_rpm,rate=0.3")
    assert (f.kind, f.onset, f.channel, f.rate) == ("sensor_dropout", 300.0, "fan_rpm", 0.3)


@pytest.mark.parametrize("fault, kwargs, message", [
    (Fault("fan_stopped", 3000.0), {}, r"outside the run \[0, 2888\) s"),
    (Fault("fan_stopped", 100.0), {"t_end": 100.0}, "outside the run"),
    (Fault("sensor_stuck", 100.0), {"method": "compiled"}, "measurement chain"),
    (Fault("thermostat_stuck", 100.0, opening=0.5), {"method": "compiled", "fidelity": "full"},
     "method='compiled' runs faults at reduced fidelity only"),
    (Fault("fan_stopped", 100.0), {"method": "compiled", "thermal": "five_node"},
     "got thermal='five_node'"),
    (Fault("fan_stopped", 100.0), {"fidelity": "full"}, "reduced fidelity only"),
    (Fault("sensor_stuck", 100.0), {}, "measurement chain"),
    (Fault("fan_stopped", 100.0), {"configuration": "future"}, "thesis configuration"),
    ("fan_stopped@100", {}, "must be an ecool.faults.Fault"),
])
def test_simulate_refuses_a_fault_it_cannot_run(fault, kwargs, message):
    with pytest.raises(ValueError, match=message) as err:
        simulate(engine_test(1), TABLE_A1_PID, fault=fault, **kwargs)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("test, text", COMPILED_FAULTS)
def test_compiled_fault_runs_follow_the_adaptive_path(test, text):
    prof, ctrl, fault = engine_test(test), controller_for_test(test), Fault.parse(text)
    ref = simulate(prof, ctrl, rtol=1e-9, fault=fault)
    run = simulate(prof, ctrl, method="compiled", fault=fault)
    np.testing.assert_array_equal(run.t, ref.t)
    assert np.max(np.abs(run["T_e_K"] - ref["T_e_K"])) < COMPILED_TOLERANCE_K
    # T_r as the healthy loop is held to (tests/test_fastloop.py): 4 mK on test 5, faulty or not
    assert np.max(np.abs(run["T_r_K"] - ref["T_r_K"])) < 0.010
    # the controller's states carry on across the onset: their difference from the
    # reference changes there by no more than the T_e tolerance (the integral term through
    # the output, ki I_e against kp e). Not its size: where the output saturates, the time
    # the integrator freezes moves I_e by up to 1 K s in the healthy runs too (the clamp is
    # a kink), before some onsets.
    k = int(np.searchsorted(run.t, fault.onset))       # the first sample from the onset on
    for name, scale in (("I_e", ctrl.ki / ctrl.kp), ("e_filt", 1.0)):
        d = run.states[name] - ref.states[name]
        assert scale * np.max(np.abs(d[k:k + 5] - d[k - 1])) < COMPILED_TOLERANCE_K, name
    # the fault shows in the result's signals as on the adaptive path
    for name in ("phi", "omega_fan_rpm", "P_sys_kW"):
        on = run.t >= fault.onset
        np.testing.assert_array_equal(run[name][on] == 0.0, ref[name][on] == 0.0)
    # the layout of the adaptive faulty run, which is the healthy compiled one's and the clock
    assert list(run.states) == list(ref.states)
    assert set(run.states) == set(simulate(prof, ctrl, method="compiled", t_end=60.0).states) \
        | {"t_clock"}
    # the trapezoid rule on the 1 s samples: 1.8e-6 of the heat in after the fan stops on
    # test 5, 1.1e-7 on 0.25 s samples (its error, as dt squared; results.energy_balance)
    assert run.energy_balance()["relative"] < 2e-6


def test_compiled_cuts_its_step_at_the_onset():
    # Stuck closed at an onset between the 1 s steps of the idle stage: from there eq. (2.1)
    # is C_e dT_e/dt = Q_in, a ramp through T_e at the onset, which RK4 and the samples'
    # Hermite interpolants follow to rounding only if a step ends on the onset and the next
    # starts from the faulty plant's derivatives; a straddling step mixes in the open valve.
    onset = 1300.37
    fault = Fault("thermostat_stuck", onset, opening=0.0)
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=2000.0, method="compiled", fault=fault)
    ref = simulate(engine_test(1), TABLE_A1_PID, t_end=2000.0, rtol=1e-9, fault=fault)
    after = run.t > onset

    def at_onset(r):
        return r["T_e_K"][after] - Q_IDLE / C_E * (r.t[after] - onset)
    assert np.ptp(at_onset(run)) < 1e-9
    assert at_onset(run)[0] == pytest.approx(np.mean(at_onset(ref)), abs=COMPILED_TOLERANCE_K)
    assert np.all(run["phi"][after] == 0.0) and run["phi"][run.t < onset][-1] > 0.0


def test_cli_fault_errors_exit_2_with_one_line(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "1", "--fault", "thermostat_stuck@600,opening=2",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "opening within [0, 1]; got 2.0" in err
    assert not out.exists()


def test_cli_writes_a_faulted_run(tmp_path):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "1", "--fault", "thermostat_stuck@1300,opening=0",
                 "--out", str(out)]) == 0
    rows = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(rows["phi"][rows["t_s"] >= 1300] == 0.0)


def test_cli_passes_a_sensor_fault_to_the_test_cell(tmp_path):
    profile = tmp_path / "idle.csv"
    profile.write_text("t_s,omega_e_rpm\n0,883\n60,883\n")
    out = tmp_path / "rig.csv"
    assert main(["simulate", "--profile", str(profile), "--rig", "--fault", "sensor_stuck@30",
                 "--out", str(out)]) == 0
    rows = np.genfromtxt(out, delimiter=",", names=True)
    late = rows["t_s"] >= 30
    assert len(set(rows["T_e_meas_K"][late])) == 1                 # frozen at the onset
    assert rows["T_e_K"][-1] > rows["T_e_meas_K"][-1] + 1.0        # while the engine warms


def speeds(fault, seed=3, t_end=60.0):
    cell = TestCell(seed=seed, fault=fault)
    cell.V_f = 6.0
    return np.array([cell.fan_rpm for _ in cell.clock(t_end, 1.0)])


def test_speed_dropout_leaves_the_data_before_the_onset_unchanged():
    healthy = speeds(None)
    failed = speeds(Fault("sensor_dropout", 30.0, channel="fan_rpm"))
    np.testing.assert_array_equal(failed[:30], healthy[:30])       # same seed, same data
    assert np.all(np.isinf(failed[30:]))                           # rate 1: never reads again


def test_intermittent_dropout_rate_is_binomial():
    cell = TestCell(seed=9, chain=MeasurementChain.ideal(),
                    fault=Fault("sensor_dropout", 0.0, channel="fan_rpm", rate=0.3))
    lost = sum(math.isinf(cell.fan_rpm) for _ in cell.clock(500.0, 0.25))
    n = 2001
    assert abs(lost - 0.3 * n) < 4 * math.sqrt(n * 0.3 * 0.7)     # within 4 standard deviations


def test_temperature_sensor_faults_on_the_test_cell():
    chain = MeasurementChain()
    open_tc = TestCell(seed=1, fault=Fault("sensor_dropout", 20.0))
    stuck = TestCell(seed=1, fault=Fault("sensor_stuck", 20.0))
    reads_open, reads_stuck = [], []
    for cell, reads in ((open_tc, reads_open), (stuck, reads_stuck)):
        cell.V_f = 0.0
        reads.extend(cell.T_e for _ in cell.clock(120.0, 1.0))
    assert reads_open[:20] == reads_stuck[:20]
    assert set(reads_open[20:]) == {chain.span_K[1]}               # up-scale: 200 C
    assert set(reads_stuck[20:]) == {reads_stuck[20]}
    assert stuck.truth()["T_e"] > reads_stuck[20] + 5.0   # 100 s at 0.076 K/s: 7.6 K warmer


def test_plant_fault_on_the_test_cell_matches_the_simulator():
    fault = Fault("thermostat_stuck", 200.0, opening=0.9)
    cell = TestCell(chain=MeasurementChain.ideal(), fault=fault)
    cell.V_f = 4.0
    truth = [cell.truth()["T_e"] for _ in cell.clock(400.0, 1.0)]
    ref = simulate(engine_test(1), POnly(kp=0.0, bias=4.0), t_end=400.0, rtol=1e-9, fault=fault)
    assert cell.truth()["phi"] == 0.9
    error = np.abs(np.array(truth) - ref["T_e_K"])
    assert np.max(error[:200]) < 5e-3                   # the cell's accuracy (tests/test_rig.py)
    # the cell's steps are cut at the onset: a step that ended there would see the open valve
    # in its last stage, h/6 of the jump in dT_e/dt (about 0.4 K/s here) over h = 0.25 s, some
    # 15 mK; cut, what is left after the onset is RK4's own error (a few uK)
    assert np.max(error) < 1e-4 and error[-1] < 1e-5


def test_test_cell_refuses_an_onset_outside_its_profile():
    with pytest.raises(FaultError, match="outside the run"):
        TestCell(fault=Fault("fan_stopped", 5000.0))
