"""The energy account of a run is an independent check (issue 10, item 1).

``energy_balance`` sets the heat stored in the temperatures against the integrals of the
heat flows recomputed from the model's flow functions. These tests show that it closes for
every thermal option, that RUN.csv alone is enough to redo it, and that it fails when the
integration used a wrong flow or the trajectory is wrong.
"""

import csv
import importlib

import numpy as np
import pytest

from ecool.controllers import TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.future import lqr_future_controller
from ecool.parameters import PlantParameters
from ecool.plant import Plant
from ecool.profiles import engine_test
from ecool.simulate import simulate

P = PlantParameters()
OPTIONS = {"two_node": {}, "full": {"fidelity": "full"}, "five_node": {"thermal": "five_node"},
           "delay_cells": {"delay_cells": 40}}
T_END = 1500.0     # warm-up, first opening and the controller's first action on test 1


@pytest.fixture(scope="module", params=sorted(OPTIONS))
def run(request):
    return simulate(engine_test(1), TABLE_A1_PID, t_end=T_END, **OPTIONS[request.param])


def test_balance_closes_for_every_option(run):
    # 1e-6 of the heat in at the default rtol (measured: 1e-7 to 2e-6 over Table A.2).
    bal = run.energy_balance()
    assert bal["relative"] < 1e-6
    assert bal["heat_in"] > 5e6 and bal["stored"] > 0.5 * bal["heat_in"]


def test_balance_closes_in_the_future_configuration():
    prof = engine_test(1)
    run = simulate(prof, lqr_future_controller(prof), configuration="future", t_end=T_END)
    assert run.energy_balance()["relative"] < 1e-6


def test_heat_in_is_the_integral_of_the_published_line():
    # Test 1 holds 883 rpm to 1500 s: heat in = (q0 + q1 omega) * 1500 s, by hand.
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END)
    omega = 883 * 2 * np.pi / 60
    assert run.energy_balance()["heat_in"] == pytest.approx((P.q_in_0 + P.q_in_1 * omega) * T_END,
                                                           rel=1e-9)


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_run_csv_is_enough_to_redo_the_account(run, tmp_path):
    # What a user would do: trapezoid rule on the 1 s samples of RUN.csv. Before issue 10 the
    # five-node run missed 25 % (no block-loss column) and the delay cells 1.2 % (their stored
    # heat was nowhere). 1e-4: the trapezoid across the profile's steps and the 6 digits.
    run.to_csv(tmp_path / "run.csv")
    c = _read(tmp_path / "run.csv")
    net = c["Q_in_kW"] - c["Q_fan_kW"] - c["Q_ram_kW"] - c["Q_block_kW"]
    stored = c["E_stored_kJ"][-1] - c["E_stored_kJ"][0]
    assert abs(np.trapezoid(net, c["t_s"]) - stored) < 1e-4 * np.trapezoid(c["Q_in_kW"], c["t_s"])
    assert np.allclose(c["Q_air_kW"], c["Q_fan_kW"] + c["Q_ram_kW"], atol=2e-6)


def test_stored_energy_column_by_hand():
    # Two-node without delay: E = C_e (T_e - T_inf) + C_r (T_r - T_inf), Table 2.2 capacities.
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END)
    by_hand = (P.C_e * (run["T_e_K"] - P.T_inf) + P.C_r * (run["T_r_K"] - P.T_inf)) / 1e3
    assert np.allclose(run["E_stored_kJ"], by_hand, rtol=1e-12)


def test_five_node_block_loss_is_a_column():
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END, thermal="five_node")
    assert run["Q_block_kW"][-1] > 0.5      # convection + radiation of a block near 88 C
    assert np.all(run["Q_block_kW"] >= -1e-9)


def test_fails_when_the_integration_used_a_wrong_heat_input(monkeypatch):
    # Q_in 5 % high inside the right-hand side only: the bookkeeping of the solver would
    # still close; the independent account must not (5 % of the heat in went unaccounted).
    # The engine took 1.05 Q_in, the account counts Q_in: residual = -0.05 heat_in.
    sim = importlib.import_module("ecool.simulate")
    right = sim.heat_input
    monkeypatch.setattr(sim, "heat_input", lambda w, p, load=0.0: 1.05 * right(w, p, load))
    bal = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END).energy_balance()
    assert bal["residual"] == pytest.approx(-0.05 * bal["heat_in"], rel=1e-3)


def test_fails_when_a_heat_flow_in_the_derivatives_is_wrong(monkeypatch):
    # The fan's heat 5 % low while integrating (a derivative that loses track of a flow).
    right = Plant.heat_flows

    def wrong(self, y, u, m_c, v):
        g, q_fan, q_ram, omega, p_hyd = right(self, y, u, m_c, v)
        return g, 0.95 * q_fan, q_ram, omega, p_hyd

    with monkeypatch.context() as m:
        m.setattr(Plant, "heat_flows", wrong)
        run = simulate(engine_test(1), TABLE_A1_PID)
    # The radiator lost 0.95 Q_fan, the account counts Q_fan: residual = -0.05 of its integral.
    bal = run.energy_balance()
    assert bal["q_fan"] > 0.1 * bal["heat_in"]
    assert bal["residual"] == pytest.approx(-0.05 * bal["q_fan"], rel=1e-3)


def test_fails_when_the_temperatures_are_wrong():
    # T_e 2.5 K off at the end of the saved trajectory: 135 kJ against 9 MJ of heat.
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END)
    # The flows are integrated along the dense solution, so the residual is the C_e 2.5 K the
    # perturbed temperatures claim to store.
    run.states["T_e"] = run.states["T_e"] + np.where(run.t > 1000.0, 2.5, 0.0)
    assert run.energy_balance()["residual"] == pytest.approx(-2.5 * P.C_e, rel=1e-3)


def test_p_only_closes_too():
    run = simulate(engine_test(6), TABLE_A1_P_ONLY, t_end=2500.0)
    assert run.energy_balance()["relative"] < 5e-6


@pytest.mark.parametrize("thermal", ["two_node", "five_node"])
def test_run_csv_closes_the_engine_node_alone(thermal, tmp_path):
    # The engine node's own account from RUN.csv: C dT_e = int (Q_in - Q_coolant - Q_block),
    # with C = C_e of Table 2.2 in the two-node model and its metal share in the network.
    # 1e-4 of the heat in: the trapezoid on 1 s samples and the file's 6 digits.
    run = simulate(engine_test(1), TABLE_A1_PID, t_end=T_END, thermal=thermal)
    run.to_csv(tmp_path / "run.csv")
    c = _read(tmp_path / "run.csv")
    cap = P.C_e if thermal == "two_node" else run.capacities["T_e"]
    stored = cap * (c["T_e_K"][-1] - c["T_e_K"][0]) / 1e3
    flows = np.trapezoid(c["Q_in_kW"] - c["Q_coolant_kW"] - c["Q_block_kW"], c["t_s"])
    assert abs(flows - stored) < 1e-4 * np.trapezoid(c["Q_in_kW"], c["t_s"])
    assert c["Q_coolant_kW"].max() > 1.0        # the thermostat opened
