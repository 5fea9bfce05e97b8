"""The test cell (ecool.rig): plant truth, each part of the measurement chain, DAQ, clock, historian.

Expected values come from the adaptive reference simulator at a tight tolerance, from the
Appendix E pressure table, and from hand calculations of each chain element (noise statistics,
quantisation step, hold period, the lag of a first-order probe on a ramp, binomial dropouts).
"""

import dataclasses
import math
import time

import numpy as np
import pytest

from ecool import POnly, TABLE_A1_PID, engine_test, simulate
from ecool.rig import CHANNELS, MUX_INPUTS, MeasurementChain, RigError, TestCell, closed_loop
from ecool.units import psi_to_pa, rad_s_to_rpm

IDEAL = MeasurementChain.ideal()


def only(**parts):
    """The ideal chain with some parts switched on."""
    return dataclasses.replace(IDEAL, **parts)


def run_open_loop(cell, volts, t_end, step=1.0):
    cell.V_f = volts
    rows = []
    for t in cell.clock(t_end, step):
        rows.append((t, cell.truth()["T_e"], cell.T_e))
    return np.array(rows).T


def test_open_loop_truth_matches_the_adaptive_reference():
    # a constant 4 V through the P law with zero gain is the same open-loop experiment
    t, truth, _ = run_open_loop(TestCell(engine_test(1), chain=IDEAL), 4.0, 2888.0)
    ref = simulate(engine_test(1), POnly(kp=0.0, bias=4.0), rtol=1e-9)
    assert np.max(np.abs(np.interp(ref.t, t, truth) - ref["T_e_K"])) < 5e-3


def test_ideal_chain_reads_the_plant_exactly():
    cell = TestCell(engine_test(1), chain=IDEAL)
    cell.V_f = 6.0
    cell.advance(1500.0)
    true = cell.truth()
    assert cell.T_e == pytest.approx(true["T_e"], abs=1e-12)
    assert cell.T_LF == cell.T_RR == pytest.approx(true["T_e"], abs=1e-12)
    assert true["phi"] > 0 and cell.T_rin == pytest.approx(true["T_e"], abs=1e-12)
    assert cell.T_rout == pytest.approx(true["T_r"], abs=1e-12)
    assert cell.fan_rpm == pytest.approx(rad_s_to_rpm(true["omega_fan"]), rel=1e-12)
    assert cell.engine_rpm == pytest.approx(883.0, rel=1e-9)        # Table A.2: test 1 idles at 883 rpm
    assert cell.T_amb == cell.plant.params.T_inf


def test_pressures_follow_the_appendix_e_table():
    cell = TestCell(chain=IDEAL)
    cell.V_f = 4.3        # Appendix E row: 370 psi at port A, 255 psi at port B
    cell.advance(0.25)
    assert cell.P_A == pytest.approx(psi_to_pa(370), rel=1e-6)
    assert cell.P_B == pytest.approx(psi_to_pa(255), rel=1e-6)
    assert cell.P_S == pytest.approx(psi_to_pa(1000), rel=1e-12)


def test_same_seed_same_data_and_another_seed_differs():
    def log(seed):
        cell = TestCell(seed=seed)
        run_open_loop(cell, 5.0, 60.0, step=0.5)
        return cell.history

    assert log(7) == log(7)
    assert log(7) != log(8)


def test_noise_has_the_stated_standard_deviation():
    # the engine at rest stays at ambient: every sample is ambient plus noise
    cell = TestCell(chain=only(noise_K=0.5))
    samples = []
    for _ in cell.clock(500.0, 0.25):
        samples.append(cell.T_amb)
    samples = np.array(samples) - cell.plant.params.T_inf
    # 2000 samples: the sample SD is within 5 % of sigma with probability > 0.99
    assert np.std(samples) == pytest.approx(0.5, rel=0.05)
    assert abs(np.mean(samples)) < 4 * 0.5 / math.sqrt(len(samples))


def test_quantisation_rounds_to_the_adc_step():
    span = (273.15, 473.15)
    cell = TestCell(chain=only(adc_bits=8, span_K=span))
    lsb = (span[1] - span[0]) / 256
    reading = cell.T_amb
    assert (reading - span[0]) / lsb == pytest.approx(round((reading - span[0]) / lsb), abs=1e-9)
    assert abs(reading - cell.plant.params.T_inf) <= lsb / 2 + 1e-12


def test_multiplexer_holds_each_temperature_for_one_scan():
    cell = TestCell(chain=only(noise_K=0.1, mux_slot_s=0.5))
    values = []
    for _ in cell.clock(40.0, 0.5):
        values.append(cell.T_rout)
    changes = np.count_nonzero(np.diff(values))
    # one refresh per scan of the eight inputs: every 8 x 0.5 s = 4 s, so 10 in 40 s
    assert changes == pytest.approx(40.0 / (len(MUX_INPUTS) * 0.5), abs=1)


def test_probe_lag_trails_a_ramp_by_its_time_constant():
    # warm-up with the thermostat shut: T_e rises almost linearly; a first-order probe of
    # time constant tau reads the value of tau seconds earlier (ramp response)
    tau = 20.0
    cell = TestCell(engine_test(1), chain=only(lag_s=tau))
    cell.advance(300.0)
    reading = cell.T_LF
    truth_now = cell.truth()["T_e"]
    reference = TestCell(engine_test(1), chain=IDEAL)
    reference.advance(300.0 - tau)
    assert reading == pytest.approx(reference.truth()["T_e"], abs=0.02 * (truth_now - reading))
    assert truth_now - reading > 0.05


def test_speed_dropouts_read_inf_at_the_stated_rate():
    rate = 0.05
    cell = TestCell(chain=only(dropout_rate=rate))
    cell.V_f = 8.0
    reads = []
    for _ in cell.clock(1000.0, 0.25):
        reads.append(cell.fan_rpm)
    reads = np.array(reads)
    n = len(reads)
    dropped = np.count_nonzero(np.isinf(reads))
    assert abs(dropped - rate * n) < 4 * math.sqrt(n * rate * (1 - rate))
    moving = reads[1:]          # the first read comes before the valve's first tick
    assert np.all(moving[np.isfinite(moving)] > 0)


def test_dac_clips_and_quantises():
    cell = TestCell(chain=only(dac_bits=16))
    lsb = 20.0 / 65536          # 16 bit over -10..10 V: 0 V is a level, +10 V one step above the top
    cell.V_f = 12.0
    assert cell.V_f == pytest.approx(10.0 - lsb, abs=1e-12)
    cell.V_f = -3.0
    assert cell.V_f == 0.0
    cell.V_f = 3.3
    steps = (cell.V_f + 10.0) / lsb
    assert steps == pytest.approx(round(steps), abs=1e-6)
    assert cell.V_f == pytest.approx(3.3, abs=lsb / 2)


def test_pid_on_the_ideal_chain_matches_the_continuous_loop():
    cell = TestCell(engine_test(1), chain=IDEAL)
    out = closed_loop(cell, TABLE_A1_PID, t_end=2888.0)
    ref = simulate(engine_test(1), TABLE_A1_PID, rtol=1e-9)
    # a 0.25 s discrete PID against the continuous one: the loop is slow, the difference small
    assert np.max(np.abs(np.interp(ref.t, out["t_s"], out["T_e_K"]) - ref["T_e_K"])) < 0.03


def test_measured_error_of_the_pid_is_the_noise_of_the_probe_average():
    # four independent probes of sigma each: the average has sigma/2, and the mean of
    # |N(0, s)| is s sqrt(2/pi); the plant's own error (0.06 K on test 1) adds little
    sigma = 0.6
    cell = TestCell(engine_test(1), chain=dataclasses.replace(MeasurementChain(), noise_K=sigma),
                    seed=3)
    out = closed_loop(cell, TABLE_A1_PID, t_end=2400.0)
    window = (out["t_s"] >= 2273) & (out["t_s"] <= 2373)
    expected = sigma / 2 * math.sqrt(2 / math.pi)
    assert np.mean(np.abs(out["e_meas_K"][window])) == pytest.approx(expected, rel=0.25)
    assert np.mean(np.abs(out["e_K"][window])) < 0.2


def test_historian_records_reads_and_writes_and_saves(tmp_path):
    cell = TestCell(chain=IDEAL)
    cell.V_f = 2.0
    cell.advance(1.0)
    cell.T_e
    kinds = [(kind, channel) for _, kind, channel, _ in cell.history]
    assert kinds == [("write", "V_f"), ("read", "T_e")]
    path = tmp_path / "log.csv"
    cell.save_csv(path)
    lines = path.read_text().splitlines()
    assert lines[0] == "t_s,kind,channel,value" and lines[1].startswith("0.000,write,V_f,2.0")
    with pytest.raises(FileExistsError, match="log.csv"):
        cell.save_csv(path)


def test_speedup_runs_the_lab_clock_against_the_wall_clock():
    cell = TestCell(chain=IDEAL, speedup=50.0)
    started = time.monotonic()
    cell.advance(1.0)
    cell.advance(1.0)
    assert time.monotonic() - started >= 2.0 / 50.0 * 0.9


def test_context_manager_leaves_the_valve_at_zero():
    with TestCell(chain=IDEAL) as cell:
        cell.V_f = 7.0
    assert cell.V_f == 0.0


def test_every_channel_is_readable_and_has_a_unit():
    cell = TestCell()
    for name, (unit, where) in CHANNELS.items():
        assert unit and where
        assert isinstance(cell.read(name), float)


@pytest.mark.parametrize("kwargs, match", [
    ({"speedup": 0}, "speedup"), ({"speedup": -1.0}, "speedup"), ({"speedup": math.inf}, "speedup"),
    ({"speedup": "fast"}, "speedup"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
])
def test_bad_cell_settings_are_refused(kwargs, match):
    with pytest.raises(RigError, match=match):
        TestCell(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"noise_K": -0.1}, "noise_K"), ({"dropout_rate": 1.0}, "dropout_rate"),
    ({"adc_bits": 12.5}, "adc_bits"), ({"mux_slot_s": math.nan}, "mux_slot_s"),
    ({"span_K": (300.0, 300.0)}, "span_K"),
])
def test_bad_chain_settings_are_refused(kwargs, match):
    with pytest.raises(RigError, match=match):
        MeasurementChain(**kwargs)


def test_bad_channel_time_and_voltage_are_refused():
    cell = TestCell()
    with pytest.raises(RigError, match="unknown channel 'T_x'.*T_e"):
        cell.read("T_x")
    with pytest.raises(RigError, match="dt"):
        cell.advance(-1.0)
    with pytest.raises(RigError, match="V_f"):
        cell.V_f = float("nan")
    with pytest.raises(RigError, match="period"):
        closed_loop(cell, TABLE_A1_PID, t_end=10.0, period=0.0)


# --- ecool simulate --rig -----------------------------------------------------------------
def test_cli_rig_writes_truth_beside_the_readings(tmp_path):
    import csv
    from ecool.cli import RIG_COLUMNS, main

    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "1", "--rig", "--seed", "4", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert tuple(rows[0]) == RIG_COLUMNS
    assert len(rows) == 2889                    # one row a second over test 1's 2888 s
    late = [r for r in rows if 2273 <= float(r["t_s"]) <= 2373]
    gaps = [abs(float(r["T_e_meas_K"]) - float(r["T_e_K"])) for r in late]
    assert 0.0 < np.mean(gaps) < 0.5            # noise of the probe average, not a bias
    again = tmp_path / "again.csv"
    main(["simulate", "--test", "1", "--rig", "--seed", "4", "--out", str(again)])
    assert again.read_text() == out.read_text()


@pytest.mark.parametrize("flags, message", [
    (["--fidelity", "full"], "--fidelity full is not available with --rig"),
    (["--thermal", "five_node"], "--thermal five_node is not available with --rig"),
    (["--controller", "lqr"], "PID or P-only"),
    (["--seed", "-2"], "--seed must be >= 0"),
])
def test_cli_rig_refuses_what_it_cannot_honour(tmp_path, capsys, flags, message):
    from ecool.cli import main

    code = main(["simulate", "--test", "1", "--rig", "--out", str(tmp_path / "x.csv"), *flags])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.slow
def test_table_2_1_pid_error_is_the_reading_noise():
    from ecool.validation import rig_pid_errors

    sigma, rows = rig_pid_errors()
    # Table 2.1's PID mean is (0.25 + 0.32 + 0.44 + 0.28 + 0.30) / 5 = 0.318 K; the probe
    # average of four has sigma/2, its mean magnitude sigma/2 sqrt(2/pi)
    assert sigma == pytest.approx(2 * 0.318 / math.sqrt(2 / math.pi), rel=1e-9)
    for test, thesis, true, stated, matched in rows:
        assert true < 0.1 and stated < thesis            # the plant and the stated chain: below
        assert 0.25 <= matched <= 0.44                    # inside Table 2.1's range
