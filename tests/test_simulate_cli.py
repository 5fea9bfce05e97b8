"""``ecool simulate``: the solver options and its failures (one line on stderr, no traceback)."""

import functools
import importlib

import pytest

from ecool.cli import main


@pytest.mark.parametrize("args, message", [
    (["--method", "Euler"], "method must be one of ('LSODA', 'BDF', 'Radau', 'compiled'); got 'Euler'"),
    (["--rtol", "abc"], "--rtol must be a number; got 'abc'"),
    (["--rtol", "0"], "rtol must be a number within [1e-12, 0.01]; got 0.0"),
    (["--rtol", "nan"], "rtol must be a number within"),
])
def test_bad_solver_options_exit_2_with_one_line(tmp_path, capsys, args, message):
    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "1", "--out", str(out)] + args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_speed_below_the_q_in_fit_exits_2(tmp_path, capsys):
    prof = tmp_path / "slow.csv"
    prof.write_text("t_s,omega_e_rpm\n0,100\n2000,100\n")
    assert main(["simulate", "--profile", str(prof), "--out", str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert "engine speed 100 rpm at t = 0 s is below 500 rpm" in err and err.count("\n") == 1


def test_method_and_rtol_reach_the_solver(tmp_path, monkeypatch):
    sim = importlib.import_module("ecool.simulate")
    seen = {}

    def spy(*args, **kwargs):
        seen.update(kwargs)
        return real(*args, **kwargs)

    real = sim.simulate
    monkeypatch.setattr(sim, "simulate", spy)
    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "3", "--method", "Radau", "--rtol", "1e-5",
                 "--out", str(out)]) == 0
    assert seen["method"] == "Radau" and seen["rtol"] == 1e-5
    assert out.read_text().count("\n") == 2762    # header + samples at 0, 1, ..., 2760 s


def test_solver_failure_exits_1_naming_time_and_state(tmp_path, capsys, monkeypatch):
    # A run that exhausts its work budget: one line with the time and the state, no file.
    sim = importlib.import_module("ecool.simulate")
    monkeypatch.setattr(sim, "simulate", functools.partial(sim.simulate, max_nfev=300))
    out = tmp_path / "run.csv"
    assert main(["simulate", "--test", "1", "--fidelity", "full", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("ecool simulate: simulation failed: work budget of 300")
    assert "at t = " in err and "T_e = " in err and err.count("\n") == 1
    assert "Traceback" not in err and not out.exists()
