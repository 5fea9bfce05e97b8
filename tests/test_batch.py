"""Batch sweeps against single runs, and the refusals of ``ecool.sweep`` and ``ecool sweep``."""

import csv

import numpy as np
import pytest

import ecool
from ecool import fastloop
from ecool.batch import METRIC_COLUMNS, sweep, write_csv
from ecool.cli import main
from ecool.controllers import PID, POnly, TABLE_A1_PID
from ecool.profiles import engine_test
from ecool.simulate import simulate

WINDOW = (2203.0, 2545.0)     # test 1 light load, 200 s after the step (Table 2.3)


def test_sweep_metrics_are_those_of_single_runs():
    # Each run's metrics from its own full trajectory (simulate, compiled) and the
    # SimulationResult methods, against the batch kernel that keeps no trajectory.
    prof = engine_test(1)
    ctrls = [TABLE_A1_PID, PID(1.5, 0.02, 0.5), PID(0.3, 0.001, 0.0, anti_windup=False),
             POnly(0.5, bias=6.0)]
    m = sweep(prof, ctrls, window=WINDOW, workers=2)
    for k, ctrl in enumerate(ctrls):
        run = simulate(prof, ctrl, method="compiled")
        mean_e, peak_e = run.steady_state_error(*WINDOW)
        assert m["mean_abs_e_K"][k] == pytest.approx(mean_e, rel=1e-12)
        assert m["peak_abs_e_K"][k] == pytest.approx(peak_e, rel=1e-12)
        assert m["P_sys_W"][k] == pytest.approx(run.mean_hydraulic_power(*WINDOW), rel=1e-12)
        assert m["fan_energy_J"][k] == pytest.approx(
            run.mean_hydraulic_power(*WINDOW) * (WINDOW[1] - WINDOW[0]), rel=1e-12)
    assert list(m["kind"]) == ["pid", "pid", "pid", "p"]
    assert m["bias"][3] == 6.0


def test_gain_rows_are_pid_with_the_defaults_and_the_thread_count_is_restored():
    before = fastloop.threads()
    rows = sweep(engine_test(1), np.array([[0.7, 0.008, 0.28]]), window=WINDOW, workers=1)
    objs = ecool.sweep(engine_test(1), [PID(0.7, 0.008, 0.28)], window=WINDOW)
    for key in ("mean_abs_e_K", "P_sys_W"):
        assert rows[key][0] == objs[key][0]
    assert fastloop.threads() == before


def test_more_gain_reduces_error_and_costs_fan_energy():
    # The trade-off lab 4 tunes: four times kp and ki tighten the loop; the engine is then
    # held cooler, so the radiator is cooler and needs more air: the fan works harder.
    m = sweep(engine_test(1), [[0.7, 0.008, 0.28], [2.8, 0.032, 0.28]], window=WINDOW)
    assert m["mean_abs_e_K"][1] < m["mean_abs_e_K"][0] / 2
    assert m["P_sys_W"][1] > 1.1 * m["P_sys_W"][0]


@pytest.mark.parametrize("controllers, match", [
    ([], "shape"), (TABLE_A1_PID, "single controller"), ([[0.7, 0.008]], "shape"),
    ([[0.7, -0.1, 0.2]], "row 0: ki must be >= 0"), ([[1, 1, 1], [np.nan, 0, 0]], "row 1"),
    ("pid", "PID/POnly objects"), ([TABLE_A1_PID, "pid"], "PID/POnly objects")])
def test_sweep_refuses_bad_controllers(controllers, match):
    with pytest.raises(ValueError, match=match):
        sweep(engine_test(1), controllers)


@pytest.mark.parametrize("kwargs, match", [
    ({"window": (2500.0, 2000.0)}, "window"), ({"window": (0.0, 5000.0)}, "window"),
    ({"window": (np.nan, 10.0)}, "window"), ({"window": 5.0}, "window"),
    ({"window": (100.0, 100.5)}, "window"), ({"workers": 0}, "workers"),
    ({"workers": 2.5}, "workers"), ({"max_step": -1.0}, "max_step"),
    ({"t_end": 0.0}, "t_end"), ({"dt_out": 0}, "dt_out")])
def test_sweep_refuses_bad_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        sweep(engine_test(1), [[0.7, 0.008, 0.28]], **kwargs)


def test_cli_writes_one_row_per_gain_combination(tmp_path):
    out = tmp_path / "m.csv"
    assert main(["sweep", "--test", "1", "--kp", "0.5,1.0", "--ki", "0.004:0.012:3",
                 "--window", "2203", "2545", "--out", str(out)]) == 0
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(METRIC_COLUMNS) and len(rows) == 6
    assert [float(r["ki"]) for r in rows[:3]] == [0.004, 0.008, 0.012]
    assert {float(r["kd"]) for r in rows} == {TABLE_A1_PID.kd}
    single = sweep(engine_test(1), [[1.0, 0.012, TABLE_A1_PID.kd]], window=WINDOW)
    assert float(rows[5]["P_sys_W"]) == pytest.approx(single["P_sys_W"][0], rel=1e-8)


@pytest.mark.parametrize("args, message", [
    (["--kp", "-1"], "--kp gains must be finite and >= 0"),
    (["--ki", "1:2"], "--ki must be 'a,b,c' or 'start:stop:count'"),
    (["--kd", "0:1:0"], "--kd must be"), (["--kp", "x"], "--kp must be"),
    (["--window", "2500", "2000"], "window must satisfy"),
    (["--workers", "0"], "workers must be an integer"),
    (["--test", "11"], "unknown engine test 11"),
    (["--out", "missing/m.csv"], "does not exist")])
def test_cli_bad_input_exits_2_with_one_line(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    argv = ["sweep", "--test", "1", "--out", "m.csv"] + args     # a repeated flag: last wins
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_does_not_overwrite(tmp_path, capsys):
    out = tmp_path / "m.csv"
    out.write_text("precious")
    assert main(["sweep", "--test", "1", "--out", str(out)]) == 2
    assert out.read_text() == "precious"
    with pytest.raises(FileExistsError):
        write_csv(sweep(engine_test(1), [[0.7, 0.008, 0.28]]), out)
