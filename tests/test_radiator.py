"""Tests for ecool.radiator: effectiveness-NTU, heat rate, outlet temperatures, UA.

Expected values come from Caleb Bell's ``ht`` (an independent implementation),
worked examples of Incropera & DeWitt, Fundamentals of Heat and Mass Transfer
(5th ed., 2002), or hand calculations written out in the test.
"""

import inspect
import math
import re
import sys

import ht
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ecool import nusselt, radiator
from ecool.radiator import (
    capacity_rates,
    effectiveness,
    effectiveness_counterflow,
    effectiveness_crossflow_unmixed,
    effectiveness_from_heat_rate,
    effectiveness_parallel_flow,
    energy_imbalance,
    heat_rate,
    ntu,
    outlet_temperatures,
    overall_ua,
)

EPS_FUNCS = {
    "crossflow_unmixed": effectiveness_crossflow_unmixed,
    "counterflow": effectiveness_counterflow,
    "parallel_flow": effectiveness_parallel_flow,
}
NTU_GRID = [0.01, 0.1, 0.5, 1.0, 2.0, 3.7, 5.0, 10.0, 25.0]
CR_GRID = [0.0, 1e-6, 0.1, 0.25, 0.5, 0.75, 0.9, 0.999, 1.0]

ntus = st.floats(min_value=0.0, max_value=100.0, allow_nan=False)
crs = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)


# --------------------------------------------------------------------------- against ht
@pytest.mark.parametrize("N", NTU_GRID)
@pytest.mark.parametrize("Cr", CR_GRID)
def test_crossflow_matches_ht_approximate_formula(N, Cr):
    # ht has no Cr = 0 branch for this subtype (it divides by Cr); its limit
    # there is the Cr = 0 formula, subtype "boiler".
    subtype = "crossflow approximate" if Cr > 0 else "boiler"
    expected = ht.effectiveness_from_NTU(N, Cr, subtype=subtype)
    # rtol 1e-9: the expm1 form differs from ht's direct form only by
    # rounding, which the 1/Cr factor amplifies at Cr = 1e-6.
    assert effectiveness_crossflow_unmixed(N, Cr) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("N", [0.1, 0.5, 1.0, 2.0, 5.0, 10.0])
@pytest.mark.parametrize("Cr", [0.05, 0.25, 0.5, 0.75, 1.0])
def test_crossflow_approximation_close_to_exact_solution(N, Cr):
    # ht's subtype "crossflow" is the exact (integral) solution for both
    # fluids unmixed; the approximate correlation is known to be good to
    # about 0.02 in effectiveness for NTU <= 10.
    exact = ht.effectiveness_from_NTU(N, Cr, subtype="crossflow")
    assert effectiveness_crossflow_unmixed(N, Cr) == pytest.approx(exact, abs=0.02)


@pytest.mark.parametrize("N", NTU_GRID)
@pytest.mark.parametrize("Cr", CR_GRID)
def test_counterflow_matches_ht(N, Cr):
    expected = ht.effectiveness_from_NTU(N, Cr, subtype="counterflow")
    assert effectiveness_counterflow(N, Cr) == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("N", NTU_GRID)
@pytest.mark.parametrize("Cr", CR_GRID)
def test_parallel_flow_matches_ht(N, Cr):
    expected = ht.effectiveness_from_NTU(N, Cr, subtype="parallel")
    assert effectiveness_parallel_flow(N, Cr) == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------- textbook values
def test_crossflow_reproduces_incropera_example_11_4_chart_reading():
    # Incropera & DeWitt Example 11.4: UA = 100 x 40 W/K, C_min = 1500 W/K
    # (gas), C_max = 4197 W/K (water); the book reads eps = 0.82 off Fig. 11.14
    # (both fluids unmixed). Tolerance 0.03: chart-reading resolution (~0.01)
    # plus the approximate correlation's own error (up to 0.02).
    c = capacity_rates(1.5, 1000.0, 1.0, 4197.0)
    eps = effectiveness_crossflow_unmixed(ntu(4000.0, c.C_min), c.Cr)
    assert eps == pytest.approx(0.82, abs=0.03)


def test_crossflow_reproduces_incropera_example_11_3_chart_reading():
    # Incropera & DeWitt Example 11.3: eps = 0.755 at Cr = 0.45 is read as
    # NTU = 2.1 from Fig. 11.14. Same tolerance reasoning as above.
    assert effectiveness_crossflow_unmixed(2.1, 0.45) == pytest.approx(0.755, abs=0.03)


def test_crossflow_hand_calculation():
    # eq. (2.6) at NTU = 1, Cr = 0.5, written out: 1 - exp[2 (e^-0.5 - 1)].
    expected = 1.0 - math.exp((1 / 0.5) * 1.0**0.22 * (math.exp(-0.5 * 1.0**0.78) - 1.0))
    assert effectiveness_crossflow_unmixed(1.0, 0.5) == pytest.approx(expected, rel=1e-14)


def test_counterflow_reproduces_incropera_example_11_1_outlets():
    # Incropera & DeWitt Example 11.1 (concentric-tube counterflow): oil
    # 0.1 kg/s x 2131 J/(kg K) from 100 C, water 0.2 kg/s x 4178 J/(kg K) from
    # 30 C, U = 38.1 W/(m^2 K), D = 25 mm, L = 65.9 m; the example's oil
    # outlet is 60 C and water outlet 40.2 C. Tolerance 0.1 K: U and L are
    # printed to three significant figures.
    Thi, Tci = 373.15, 303.15
    c = capacity_rates(0.1, 2131.0, 0.2, 4178.0)
    eps = effectiveness_counterflow(ntu(38.1 * math.pi * 0.025 * 65.9, c.C_min), c.Cr)
    q = heat_rate(eps, c.C_min, Thi, Tci)
    T = outlet_temperatures(q, 0.1 * 2131.0, 0.2 * 4178.0, Thi, Tci)
    assert T.T_hot_out == pytest.approx(333.15, abs=0.1)
    assert T.T_cold_out == pytest.approx(313.35, abs=0.1)


def test_incropera_example_11_4_heat_rate_and_outlets():
    # Example 11.4 with the book's eps = 0.82: q = 2.64e5 W, outlets 73.7 C
    # (gas) and 98.0 C (water), printed to three or four figures.
    q = heat_rate(0.82, 1500.0, 523.15, 308.15)
    assert q == pytest.approx(2.64e5, rel=2e-3)
    T = outlet_temperatures(q, 1500.0, 4197.0, 523.15, 308.15)
    assert T.T_hot_out - 273.15 == pytest.approx(73.7, abs=0.05)
    assert T.T_cold_out - 273.15 == pytest.approx(98.0, abs=0.05)


def test_overall_ua_reproduces_incropera_example_11_1():
    # Example 11.1: h_i = 2250, h_o = 38.8 W/(m^2 K), U = 38.1 W/(m^2 K).
    assert overall_ua(38.8, 1.0, 2250.0, 1.0) == pytest.approx(38.1, abs=0.05)


def test_effectiveness_from_heat_rate_incropera_example_11_3():
    # Example 11.3: q = 1 x 4197 x (125 - 35) W, C_h = q / (300 - 100) is
    # C_min, eps = q / (C_min (300 - 35)) = 200 / 265 = 0.755.
    q = 4197.0 * 90.0
    assert effectiveness_from_heat_rate(q, q / 200.0, 573.15, 308.15) == pytest.approx(
        200.0 / 265.0, rel=1e-12
    )


# --------------------------------------------------------------------------- limits
@pytest.mark.parametrize("N", [0.0, 0.01, 1.0, 5.0, 50.0])
def test_crossflow_cr_to_zero_is_continuous(N):
    limit = -math.expm1(-N)  # 1 - exp(-N) without cancellation at small N
    assert effectiveness_crossflow_unmixed(N, 1e-12) == pytest.approx(limit, rel=1e-9, abs=1e-15)
    assert effectiveness_crossflow_unmixed(N, 0.0) == pytest.approx(limit, rel=1e-15, abs=0)


@pytest.mark.parametrize("name", EPS_FUNCS)
@pytest.mark.parametrize("N", [0.0, 0.3, 3.0])
def test_all_arrangements_agree_at_cr_zero(name, N):
    assert EPS_FUNCS[name](N, 0.0) == pytest.approx(-math.expm1(-N), rel=1e-12, abs=0)


@pytest.mark.parametrize("name", EPS_FUNCS)
@pytest.mark.parametrize("Cr", [0.0, 0.5, 1.0])
def test_no_transfer_at_zero_ntu(name, Cr):
    assert EPS_FUNCS[name](0.0, Cr) == 0.0


@pytest.mark.parametrize("N", [0.01, 1.0, 4.0, 100.0])
def test_counterflow_balanced_limit(N):
    assert effectiveness_counterflow(N, 1.0) == pytest.approx(N / (1.0 + N), rel=1e-15)
    # continuity approaching Cr = 1 from below
    assert effectiveness_counterflow(N, 1.0 - 1e-9) == pytest.approx(N / (1 + N), rel=1e-6)


def test_parallel_flow_balanced_limit():
    assert effectiveness_parallel_flow(2.0, 1.0) == pytest.approx(
        (1.0 - math.exp(-4.0)) / 2.0, rel=1e-15
    )


def test_large_ntu_saturates():
    assert effectiveness_crossflow_unmixed(1e6, 0.5) == pytest.approx(1.0, abs=1e-12)
    assert effectiveness_counterflow(1e6, 0.5) == pytest.approx(1.0, abs=1e-12)
    assert effectiveness_parallel_flow(1e6, 0.5) == pytest.approx(1 / 1.5, abs=1e-12)


# --------------------------------------------------------------------------- properties
@settings(max_examples=300, deadline=None)
@given(N=ntus, Cr=crs)
def test_effectiveness_within_bounds_and_finite(N, Cr):
    for func in EPS_FUNCS.values():
        eps = func(N, Cr)
        assert math.isfinite(eps)
        assert 0.0 <= eps <= 1.0
    assert effectiveness_parallel_flow(N, Cr) <= 1.0 / (1.0 + Cr) + 1e-15


@settings(max_examples=300, deadline=None)
@given(N1=ntus, N2=ntus, Cr=crs)
def test_effectiveness_non_decreasing_in_ntu(N1, N2, Cr):
    lo, hi = sorted((N1, N2))
    for func in EPS_FUNCS.values():
        assert func(hi, Cr) >= func(lo, Cr) - 1e-12


@settings(max_examples=300, deadline=None)
@given(N=ntus, C1=crs, C2=crs)
def test_effectiveness_non_increasing_in_cr(N, C1, C2):
    lo, hi = sorted((C1, C2))
    for func in EPS_FUNCS.values():
        assert func(N, hi) <= func(N, lo) + 1e-12


@settings(max_examples=200, deadline=None)
@given(N=ntus, Cr=crs)
def test_crossflow_between_parallel_and_counterflow(N, Cr):
    # Exact solutions order parallel <= cross-flow <= counterflow. The
    # approximate eq. (2.6) dips below parallel flow by up to 0.0057 near
    # NTU = 0.3, Cr = 1 (found on a 2001 x 201 grid); allow 0.006 there.
    cross = effectiveness_crossflow_unmixed(N, Cr)
    assert effectiveness_parallel_flow(N, Cr) - 0.006 <= cross
    assert cross <= effectiveness_counterflow(N, Cr) + 1e-12


@settings(max_examples=200, deadline=None)
@given(
    m_h=st.floats(1e-3, 10.0), cp_h=st.floats(1e3, 5e3),
    m_c=st.floats(1e-3, 10.0), cp_c=st.floats(900.0, 1.1e3),
    UA=st.floats(0.0, 1e5), Thi=st.floats(320.0, 400.0), Tci=st.floats(250.0, 320.0),
)
def test_outlet_temperatures_close_energy_balance(m_h, cp_h, m_c, cp_c, UA, Thi, Tci):
    c = capacity_rates(m_h, cp_h, m_c, cp_c)
    eps = effectiveness_crossflow_unmixed(ntu(UA, c.C_min), c.Cr)
    q = heat_rate(eps, c.C_min, Thi, Tci)
    T = outlet_temperatures(q, m_h * cp_h, m_c * cp_c, Thi, Tci)
    imbalance = energy_imbalance(m_h * cp_h, m_c * cp_c, Thi, T.T_hot_out, Tci, T.T_cold_out)
    # the balance subtracts outlet temperatures from inlets: each carries a rounding of about
    # eps * T, so the imbalance is good to a few ulp of C T (4e-9 W at 5e4 W/K and 400 K),
    # however small q is
    rounding = 8 * sys.float_info.epsilon * (m_h * cp_h + m_c * cp_c) * Thi
    assert abs(imbalance) <= 1e-9 * abs(q) + rounding
    # second law: neither outlet crosses the other stream's inlet
    assert Tci - 1e-9 <= T.T_hot_out <= Thi + 1e-9
    assert Tci - 1e-9 <= T.T_cold_out <= Thi + 1e-9


def test_vectorised_matches_scalar():
    N, Cr = np.meshgrid(NTU_GRID, CR_GRID)
    for func in EPS_FUNCS.values():
        arr = func(N, Cr)
        assert isinstance(arr, np.ndarray) and arr.shape == N.shape
        loop = [[func(n, c) for n, c in zip(rn, rc)] for rn, rc in zip(N, Cr)]
        np.testing.assert_allclose(arr, loop, rtol=0, atol=0)
    assert isinstance(effectiveness_crossflow_unmixed(1.0, 0.5), float)


def test_vectorised_does_not_warn():
    # pytest turns RuntimeWarning from ecool into errors; the Cr = 0 and
    # Cr = 1 branches must not divide by zero even when evaluated in arrays.
    N = np.array([0.0, 1.0, 2.0, 0.0])
    Cr = np.array([0.0, 0.0, 1.0, 1.0])
    for func in EPS_FUNCS.values():
        assert np.all(np.isfinite(func(N, Cr)))
    assert capacity_rates(np.array([0.0, 1.0]), 4000.0, 0.0, 1000.0).Cr.tolist() == [0.0, 0.0]


# --------------------------------------------------------------------------- helpers
def test_capacity_rates_picks_minimum_side_and_is_symmetric():
    a = capacity_rates(0.5, 3500.0, 2.0, 1007.0)  # coolant 1750 W/K, air 2014 W/K
    assert a.C_min == pytest.approx(1750.0) and a.C_max == pytest.approx(2014.0)
    assert a.Cr == pytest.approx(1750.0 / 2014.0)
    assert capacity_rates(2.0, 1007.0, 0.5, 3500.0) == a


def test_capacity_rates_stagnant_streams_give_cr_zero():
    assert capacity_rates(0.0, 3500.0, 0.0, 1007.0) == (0.0, 0.0, 0.0)


def test_dispatcher_matches_named_functions():
    for name, func in EPS_FUNCS.items():
        assert effectiveness(1.7, 0.4, name) == func(1.7, 0.4)
    assert effectiveness(1.7, 0.4) == effectiveness_crossflow_unmixed(1.7, 0.4)


def test_overall_ua_series_resistances():
    # hand calculation: 1/UA = 1/(0.8*50*10) + 1e-3 + 1/(2000*0.5) = 0.0045
    assert overall_ua(50.0, 10.0, 2000.0, 0.5, eta_o=0.8, R_wall=1e-3) == pytest.approx(
        1.0 / 0.0045, rel=1e-12
    )


def test_heat_rate_sign_follows_temperature_difference():
    assert heat_rate(0.5, 100.0, 300.0, 350.0) == pytest.approx(-2500.0)


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: effectiveness_crossflow_unmixed(1.0, 1.5), r"cr must be within \[0, 1\]; got 1\.5"),
        (lambda: effectiveness_counterflow(1.0, -0.1), r"cr must be within \[0, 1\]; got -0\.1"),
        (lambda: effectiveness_parallel_flow(-1.0, 0.5), r"ntu must be >= 0; got -1\.0"),
        (lambda: effectiveness_crossflow_unmixed(float("nan"), 0.5), r"ntu must be not NaN"),
        (lambda: effectiveness_crossflow_unmixed(math.inf, 0.5), r"ntu must be finite"),
        (lambda: effectiveness_crossflow_unmixed(1.0, [0.2, 1.2]), r"cr .* got 1\.2 at index 1"),
        (lambda: effectiveness_counterflow("abc", 0.5), r"ntu must be a real number"),
        (lambda: effectiveness(1.0, 0.5, "shell"), r"arrangement must be one of 'crossflow_unmixed'"),
        (lambda: capacity_rates(-0.1, 4000.0, 1.0, 1007.0), r"m_dot_hot must be >= 0 kg/s; got -0\.1"),
        (lambda: capacity_rates(0.1, 0.0, 1.0, 1007.0), r"cp_hot must be > 0"),
        (lambda: capacity_rates(0.1, 4000.0, 1.0, float("nan")), r"cp_cold must be not NaN"),
        (lambda: ntu(100.0, 0.0), r"C_min must be > 0 W/K; got 0\.0"),
        (lambda: ntu(-1.0, 10.0), r"UA must be >= 0 W/K"),
        (lambda: heat_rate(1.2, 10.0, 360.0, 300.0), r"eps must be within \[0, 1\]; got 1\.2"),
        (lambda: heat_rate(0.5, -10.0, 360.0, 300.0), r"C_min must be >= 0 W/K"),
        (lambda: heat_rate(0.5, 10.0, -5.0, 300.0), r"T_hot_in must be > 0 K"),
        (lambda: outlet_temperatures(100.0, 0.0, 10.0, 360.0, 300.0), r"C_hot must be > 0 W/K"),
        (lambda: effectiveness_from_heat_rate(1.0, 10.0, 300.0, 300.0), r"T_hot_in must differ"),
        (lambda: overall_ua(50.0, 1.0, 100.0, 1.0, eta_o=1.1), r"eta_o must be within \(0, 1\]"),
        (lambda: overall_ua(50.0, 1.0, 100.0, 1.0, R_wall=-1.0), r"R_wall must be >= 0 K/W"),
        (lambda: energy_imbalance(-1.0, 1.0, 360.0, 350.0, 300.0, 310.0), r"C_hot must be >= 0"),
    ],
)
def test_bad_input_names_parameter_range_and_value(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_validation_survives_optimised_mode():
    # raise, not assert: the check is still there under python -O.
    src = inspect.getsource(radiator) + inspect.getsource(nusselt)
    assert not re.search(r"^\s*assert\b", src, flags=re.MULTILINE)


# --------------------------------------------------------------------------- docstrings
@pytest.mark.parametrize(
    "func",
    [getattr(m, n) for m in (radiator, nusselt) for n in m.__all__
     if inspect.isfunction(getattr(m, n))],
    ids=lambda f: f.__name__,
)
def test_every_argument_is_documented_in_order(func):
    doc = inspect.getdoc(func)
    sections = re.findall(r"^(\w[\w ]*)\n-+$", doc, flags=re.MULTILINE)
    assert sections == ["Parameters", "Returns", "Raises", "Notes", "References", "Examples"]
    params = doc.split("Parameters\n----------\n")[1].split("\nReturns\n")[0]
    documented = re.findall(r"^([A-Za-z_][\w, ]*?) :", params, flags=re.MULTILINE)
    names = [n.strip() for entry in documented for n in entry.split(",")]
    assert names == list(inspect.signature(func).parameters)
    assert ".. [1]" in doc and ".. math::" in doc and ">>>" in doc
