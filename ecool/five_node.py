"""Five-node thermal network of Appendix G: engine block, block coolant, radiator inlet and
outlet coolant, radiator block.

.. math::
    C_e \\dot T_e &= Q_{in} - (T_e - T_C)/R_1 - (T_e - T_\\infty)/R_4 \\\\
    C_C \\dot T_C &= -(T_C - T_e)/R_1 - (T_C - T_{rin})/R_2 - (T_C - T_{rou})/R_3 \\\\
    C_{rin} \\dot T_{rin} &= -(T_{rin} - T_C)/R_2 - (T_{rin} - T_r)/R_6 - (T_{rin} - T_{rou})/R_5 \\\\
    C_{rou} \\dot T_{rou} &= -(T_{rou} - T_{rin})/R_5 - (T_{rou} - T_C)/R_3 - (T_{rou} - T_r)/R_7 \\\\
    C_r \\dot T_r &= -Q_o - (T_r - T_{rin})/R_6 - (T_r - T_{rou})/R_7 - (T_r - T_\\infty)/R_8

with the resistances of Appendix G: advection ``1/(c_pc m_c phi)`` (``(1 - phi)`` for the
block loop R1) in series with a wall or film term; R4 natural convection in parallel with
radiation from the block; R8 and R9 the fan and ram air in series with the fin film; and
``Q_o = (T_r - T_inf)/R9``.

The thesis gives none of the areas, film coefficients or conductivities. The values of
:class:`FiveNodeParameters` are chosen here (each says why), with the two capacities of
Table 2.2 split so that the network holds the same heat as the two-node model. Its
``L/(k A)`` terms along the hoses and tubes would put a conduction resistance along the
fluid column in series with the advection (about 1000 K/W for a coolant column of 0.5 m),
which would stop all heat from reaching the radiator: they are kept as parameters with
default 0 (the advection carries the heat), a choice listed in the model reference.

References
----------
1. Patil (2012), Appendix G and Table G.1; Paradis (2001); Frick et al. (2006).
2. Incropera and DeWitt (2002): radiation exchange, natural convection film coefficients.
"""

import math
import sys
from dataclasses import dataclass, field

__all__ = ["FiveNodeParameters", "resistances", "ambient_flows", "five_node_rates",
           "FIVE_NODE_STATES"]

SIGMA = 5.670374419e-8  # W/(m^2 K^4), Stefan-Boltzmann constant (CODATA 2018)
FIVE_NODE_STATES = ("T_C", "T_rin", "T_rout")


def _c(value, unit, source):
    return field(default=value, metadata={"unit": unit, "source": source})


@dataclass(frozen=True)
class FiveNodeParameters:
    """Values of the Appendix G network that the thesis does not give (all chosen here)."""

    V_block_coolant: float = _c(6.6e-3, "m^3", "chosen: a 4.6 L V8 circuit holds about 13.4 L; "
                                               "the 6.8 L radiator (Section 2.3) holds the rest")
    hA_ein: float = _c(3000.0, "W/K", "chosen: coolant-side film ~3000 W/(m^2 K) on ~1 m^2 of "
                                      "water jacket")
    hA_inf_block: float = _c(15.0, "W/K", "chosen: natural convection 10 W/(m^2 K) on 1.5 m^2 of "
                                          "block surface (Incropera Table 1.1 range)")
    A_block: float = _c(1.5, "m^2", "chosen: outer surface of the block, for radiation in R4")
    emissivity_block: float = _c(0.8, "-", "chosen: oxidised cast iron (Incropera Table A.11)")
    hA_fin: float = _c(5000.0, "W/K", "chosen large: the thesis's effectiveness eps = 0.1 "
                                      "already lumps the air-side film into eps c_pa m_a; a "
                                      "physical fin film (~50 W/(m^2 K) on ~10 m^2, 500 W/K) in "
                                      "series would count it twice and cap the fan below Q_in")
    R_hose_in: float = _c(0.0, "K/W", "thesis L_hose,inlet/(k_C A): dropped (see module notes)")
    R_hose_out: float = _c(0.0, "K/W", "thesis L_hose,outlet/(k_C A): dropped")
    R_tube: float = _c(0.0, "K/W", "thesis L_tube/(k_C A_tube): dropped")
    R_wall: float = _c(1e-6, "K/W", "thesis t_tube/(k_al A): 0.3 mm aluminium (200 W/(m K)) over "
                                    "~1.5 m^2 of tube")


def _series(*resistances):
    """Conductance [W/K] of resistances in series; an infinite one (no flow) gives 0."""
    total = 0.0
    for r in resistances:
        if r == math.inf:
            return 0.0
        total += r
    return 1.0 / total if total > 0 else math.inf


_SMALLEST_INVERTIBLE = 1.0 / sys.float_info.max    # below it, 1/x overflows


def _advection(c_p, m_dot):
    """Resistance [K/W] of a flow's heat-capacity rate; none (infinite) for no flow.

    A rate too small for its inverse to be a finite float (a subnormal flow) is no flow too:
    its conductance would be below 1e-308 W/K either way.
    """
    rate = c_p * m_dot
    return 1.0 / rate if rate > _SMALLEST_INVERTIBLE else math.inf


def resistances(t_e, m_c, phi, m_air_fan, m_air_ram, p, f):
    """Conductances ``G1..G9`` [W/K] (the inverses of R1..R9 of Appendix G).

    Parameters
    ----------
    t_e : float
        Engine block temperature [K] (radiation in R4).
    m_c : float
        Coolant pump flow [kg/s].
    phi : float
        Thermostat opening [-].
    m_air_fan, m_air_ram : float
        Air mass flows through the radiator by the fan and by ram air [kg/s].
    p : PlantParameters
    f : FiveNodeParameters

    Returns
    -------
    dict
        ``G1`` ... ``G9``.
    """
    to_rad = _advection(p.c_pc, m_c * phi)
    dt = t_e - p.T_inf
    if abs(dt) > 1e-9:
        h_rad = f.A_block * SIGMA * f.emissivity_block * (t_e**4 - p.T_inf**4) / dt
    else:
        h_rad = 4.0 * f.A_block * SIGMA * f.emissivity_block * p.T_inf**3
    return {
        "G1": _series(_advection(p.c_pc, m_c * (1.0 - phi)), 1.0 / f.hA_ein),
        "G2": _series(to_rad, f.R_hose_in),
        "G3": _series(to_rad, f.R_hose_out),
        "G4": f.hA_inf_block + h_rad,
        "G5": _series(to_rad, f.R_tube),
        "G6": _series(to_rad, f.R_wall),
        "G7": _series(to_rad, f.R_wall),
        "G8": _series(_advection(p.eps_fan * p.c_pa, m_air_fan), 1.0 / f.hA_fin),
        "G9": _series(_advection(p.eps_fan * p.c_pa, m_air_ram), 1.0 / f.hA_fin),
    }


def capacities(p, f):
    """Node heat capacities [J/K]: Table 2.2's C_e and C_r split into metal and coolant."""
    c_block_coolant = p.rho_c * f.V_block_coolant * p.c_pc
    c_rad_coolant = p.rho_c * p.V_rad * p.c_pc
    return {"T_e": p.C_e - c_block_coolant, "T_C": c_block_coolant,
            "T_rin": c_rad_coolant / 2, "T_rout": c_rad_coolant / 2, "T_r": p.C_r - c_rad_coolant}


def ambient_flows(t_e, t_r, g, p):
    """Heat leaving the network to the ambient [W]: block R4, fan air R8, ram air R9.

    Parameters
    ----------
    t_e, t_r : float
        Engine block and radiator block temperatures [K].
    g : dict
        Conductances from :func:`resistances`.
    p : PlantParameters
        Uses ``T_inf`` [K].

    Returns
    -------
    q_block, q_fan, q_ram : float
        ``G4 (T_e - T_inf)``, ``G8 (T_r - T_inf)`` and ``G9 (T_r - T_inf)`` [W].
    """
    return g["G4"] * (t_e - p.T_inf), g["G8"] * (t_r - p.T_inf), g["G9"] * (t_r - p.T_inf)


def five_node_rates(temps, q_in, g, p, caps):
    """Temperature derivatives and heat flows of the network.

    Parameters
    ----------
    temps : tuple of float
        ``(T_e, T_C, T_rin, T_rout, T_r)`` [K].
    q_in : float
        Heat input [W].
    g : dict
        Conductances from :func:`resistances`.
    p : PlantParameters
    caps : dict
        From ``capacities``.

    Returns
    -------
    rates : tuple of float
        d/dt of the five temperatures [K/s].
    q_out : float
        Heat leaving to the ambient [W] (block loss R4, fan R8, ram air R9).
    """
    t_e, t_c, t_in, t_out, t_r = temps
    q4, q8, q9 = ambient_flows(t_e, t_r, g, p)
    d_e = (q_in - g["G1"] * (t_e - t_c) - q4) / caps["T_e"]
    d_c = (-g["G1"] * (t_c - t_e) - g["G2"] * (t_c - t_in) - g["G3"] * (t_c - t_out)) / caps["T_C"]
    d_in = (-g["G2"] * (t_in - t_c) - g["G6"] * (t_in - t_r) - g["G5"] * (t_in - t_out)) / caps["T_rin"]
    d_out = (-g["G5"] * (t_out - t_in) - g["G3"] * (t_out - t_c) - g["G7"] * (t_out - t_r)) / caps["T_rout"]
    d_r = (-q9 - g["G6"] * (t_r - t_in) - g["G7"] * (t_r - t_out) - q8) / caps["T_r"]
    return (d_e, d_c, d_in, d_out, d_r), q4 + q8 + q9
