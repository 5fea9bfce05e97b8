import math

import numpy as np
import pytest

from ecool import five_node as fn
from ecool.controllers import TABLE_A1_PID
from ecool.parameters import PlantParameters
from ecool.profiles import engine_test
from ecool.simulate import simulate

P = PlantParameters()
F = fn.FiveNodeParameters()


def test_radiation_conductance_by_hand():
    # R4: h A + A sigma eps (T^4 - T_inf^4)/(T - T_inf), at T_e = 360 K
    t = 360.0
    g = fn.resistances(t, 0.5, 0.3, 1.0, 0.0, P, F)["G4"]
    rad = F.A_block * 5.670374419e-8 * F.emissivity_block * (t**4 - P.T_inf**4) / (t - P.T_inf)
    assert g == pytest.approx(F.hA_inf_block + rad)


def test_closed_thermostat_cuts_the_radiator_loop():
    g = fn.resistances(350.0, 0.5, 0.0, 1.0, 0.0, P, F)
    assert g["G2"] == g["G3"] == g["G5"] == g["G6"] == g["G7"] == 0.0
    # all of the pump flow stays in the block: G1 is advection (1 - phi) in series with the film
    assert g["G1"] == pytest.approx(1 / (1 / (P.c_pc * 0.5) + 1 / F.hA_ein))
    assert g["G9"] == 0.0


def test_capacities_keep_table_2_2_totals():
    c = fn.capacities(P, F)
    assert c["T_e"] + c["T_C"] == pytest.approx(P.C_e)
    assert c["T_r"] + c["T_rin"] + c["T_rout"] == pytest.approx(P.C_r)


def test_internal_exchanges_conserve_energy():
    caps = fn.capacities(P, F)
    temps = (365.0, 360.0, 355.0, 340.0, 330.0)
    g = fn.resistances(temps[0], 0.6, 0.4, 2.0, 1.0, P, F)
    rates, q_out = fn.five_node_rates(temps, 9000.0, g, P, caps)
    stored = sum(caps[n] * r for n, r in zip(("T_e", "T_C", "T_rin", "T_rout", "T_r"), rates))
    assert stored == pytest.approx(9000.0 - q_out)


@pytest.fixture(scope="module")
def run():
    return simulate(engine_test(1), TABLE_A1_PID, thermal="five_node")


def test_five_node_test1_closes_energy_and_holds_near_set_point(run):
    assert run.energy_balance()["relative"] < 1e-6
    assert np.all(np.isfinite(run["T_e_K"]))
    # After the light-load transient the PID holds T_e within the 1.5 K of Section 2.6.
    assert run.steady_state_error(2400, 2545)[0] < 1.5


def test_five_node_warms_slower_than_two_node(run):
    # The block now loses heat by convection and radiation (R4), so it opens later.
    two = simulate(engine_test(1), TABLE_A1_PID, t_end=1500.0)
    assert run.first_time("phi", 0.0) > two.first_time("phi", 0.0)


def test_delay_cells_and_five_node_exclusive():
    with pytest.raises(ValueError, match="delay_cells applies to the two-node model"):
        simulate(engine_test(1), thermal="five_node", delay_cells=5)
    with pytest.raises(ValueError, match="thermal must be one of"):
        simulate(engine_test(1), thermal="three_node")


def test_a_subnormal_air_flow_is_no_flow_not_an_overflow():
    # hypothesis found a ram-air speed of 2.2e-313 m/s: its capacity rate's inverse overflows
    import warnings

    from ecool.five_node import FiveNodeParameters, resistances
    from ecool.parameters import PlantParameters

    p, f = PlantParameters(), FiveNodeParameters()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tiny = resistances(360.0, 0.5, 0.5, 0.0, 2.2e-313, p, f)
    none = resistances(360.0, 0.5, 0.5, 0.0, 0.0, p, f)
    assert tiny["G9"] == none["G9"] == 0.0
