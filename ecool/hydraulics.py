"""Hydraulic fan drive: coil, solenoid, spool valve, motor and fan shaft, eq. (2.10)-(2.19).

The servo-solenoid valve (Bosch NG6) meters flow to the fan's hydraulic motor. The chain is

    V_f --(2.10)--> i --(2.11)--> F_s --(2.12)-(2.14)--> x --(2.15)-(2.16)--> P_L --(2.17)--> omega_fan

All functions take SI values and a :class:`~ecool.parameters.PlantParameters`. The measured
line pressures of Appendix E (``V_f -> P_A, P_B``) enter the spool's flow forces; they are
interpolated with a monotone piecewise-cubic (PCHIP) instead of the thesis's 6th-order
``polyfit``, which oscillates between the 18 points.

References
----------
1. Merritt, H. E. (1967). Hydraulic Control Systems. Wiley.
2. Patil, R. B. (2012). *Mechatronic System Design - A Hydraulic-Based Engine Cooling System
   Design and Refinement of a Technical Elective Mechatronics Course*. MS thesis, Clemson
   University. Section 2.3 and Appendix E.
3. Fritsch, F. N. and Carlson, R. E. (1980). Monotone piecewise cubic interpolation.
   SIAM J. Numer. Anal. 17(2), 238-246.
"""

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from .units import psi_to_pa

__all__ = [
    "APPENDIX_E_VOLTAGE", "APPENDIX_E_P_A_PSI", "APPENDIX_E_P_B_PSI",
    "line_pressures", "coil_current_rate", "solenoid_force", "flow_force_coefficients",
    "spool_acceleration", "valve_flow", "load_pressure_rate", "fan_load_torque",
    "fan_acceleration", "hydraulic_power", "SteadyDrive", "steady_drive", "steady_drive_map",
]

# Appendix E: measured control voltage and line pressures (Fan_valve_Vf, Fan_Pa_f, Fan_Pb_f).
APPENDIX_E_VOLTAGE = np.array([0, 0.27, 0.6, 0.96, 1.33, 1.76, 2.19, 2.65, 3.16, 3.7,
                               4.3, 4.9, 5.28, 5.7, 6.1, 6.51, 6.93, 7.34])
APPENDIX_E_P_A_PSI = np.array([340, 380, 390, 394, 392, 389, 375, 371, 370, 370, 370, 370,
                               375, 377, 377, 380, 383, 387], dtype=float)
APPENDIX_E_P_B_PSI = np.array([316, 350, 354, 346, 335, 323, 298, 288, 279, 267, 255, 242,
                               237, 230, 220, 213, 206, 200], dtype=float)


@lru_cache(maxsize=1)
def _pressure_interpolants():
    pa = PchipInterpolator(APPENDIX_E_VOLTAGE, psi_to_pa(APPENDIX_E_P_A_PSI), extrapolate=False)
    pb = PchipInterpolator(APPENDIX_E_VOLTAGE, psi_to_pa(APPENDIX_E_P_B_PSI), extrapolate=False)
    return pa, pb


def _end_slopes(values):
    v = APPENDIX_E_VOLTAGE
    return (values[1] - values[0]) / (v[1] - v[0]), (values[-1] - values[-2]) / (v[-1] - v[-2])


def line_pressures(v_f):
    """Measured motor line pressures ``P_A, P_B`` at a valve voltage (Appendix E table).

    Inside the measured range 0-7.34 V the table is interpolated by PCHIP, which passes through
    every point and never overshoots between them; beyond 7.34 V (the controller may command up
    to 10 V) each pressure is extended linearly with its last measured slope.

    Parameters
    ----------
    v_f : float
        Valve control voltage [V], >= 0.

    Returns
    -------
    p_a, p_b : float
        Pressures at motor ports A and B [Pa].

    Raises
    ------
    ValueError
        If ``v_f`` is negative or not finite.

    Examples
    --------
    >>> p_a, p_b = line_pressures(4.3)
    >>> round(p_a / 6894.757), round(p_b / 6894.757)   # table row: 370 psi, 255 psi
    (370, 255)
    """
    if not math.isfinite(v_f) or v_f < 0:
        raise ValueError(f"v_f must be a finite voltage >= 0 V; got {v_f!r}")
    v_top = APPENDIX_E_VOLTAGE[-1]
    if v_f <= v_top:
        pa, pb = _pressure_interpolants()
        return float(pa(v_f)), float(pb(v_f))
    out = []
    for table in (APPENDIX_E_P_A_PSI, APPENDIX_E_P_B_PSI):
        slope = _end_slopes(psi_to_pa(table))[1]
        out.append(float(psi_to_pa(table[-1]) + slope * (v_f - v_top)))
    return tuple(out)


def coil_current_rate(i, v_s, p):
    r"""Coil current derivative, eq. (2.10).

    .. math:: \frac{di}{dt} = \frac{1}{L_{coil}} (V_s - i R_{coil})

    Parameters
    ----------
    i : float
        Coil current [A].
    v_s : float
        Applied voltage [V].
    p : PlantParameters

    Returns
    -------
    float
        di/dt [A/s].

    Examples
    --------
    >>> from ecool.parameters import PlantParameters
    >>> coil_current_rate(0.0, 4.5, PlantParameters())   # V/L at i = 0
    225.0
    """
    return (v_s - i * p.R_coil) / p.L_coil


def solenoid_force(i, p):
    r"""Solenoid force on the spool, eq. (2.11) (Merritt 1967).

    .. math:: F_s = \frac{N_t^2 a \mu_o}{4 l_g} i^2

    Parameters
    ----------
    i : float
        Coil current [A].
    p : PlantParameters

    Returns
    -------
    float
        Force [N].

    Examples
    --------
    >>> from ecool.parameters import PlantParameters
    >>> round(solenoid_force(1.0, PlantParameters()), 2)
    11.04
    """
    return p.N_t**2 * p.a * p.mu_0 / (4.0 * p.l_g) * i * i


def flow_force_coefficients(v_f, p):
    r"""Net steady and transient flow-force coefficients on the spool, eq. (2.12)-(2.13).

    With :math:`c = 2 C_d w \cos\theta`, the steady forces are
    :math:`F_{ss}^1 = c (P_S - P_A) x` (supply to port A) and :math:`F_{ss}^2 = c (P_B - P_T) x`
    (port B to tank); the transient forces are
    :math:`F_{tr}^{1,2} = L_d C_d w \sqrt{2 \rho \Delta P^{1,2}} \dot x`. Eq. (2.14) uses their
    differences, so the spool sees an extra stiffness ``k_ff`` and damping ``b_ff``:

    .. math:: (F_{ss}^2 - F_{ss}^1) + (F_{tr}^2 - F_{tr}^1) = -k_{ff} x - b_{ff} \dot x

    Parameters
    ----------
    v_f : float
        Valve voltage [V], selecting the measured ``P_A, P_B``.
    p : PlantParameters

    Returns
    -------
    k_ff : float
        Flow-force stiffness [N/m] (positive: restoring).
    b_ff : float
        Flow-force damping [N s/m].
    """
    p_a, p_b = line_pressures(max(v_f, 0.0))
    dp1 = max(p.P_s - p_a, 0.0)
    dp2 = max(p_b - p.P_t, 0.0)
    c_ss = 2.0 * p.C_d * p.w * math.cos(p.theta)
    c_tr = p.L_d * p.C_d * p.w
    k_ff = c_ss * (dp1 - dp2)
    b_ff = c_tr * (math.sqrt(2.0 * p.rho * dp1) - math.sqrt(2.0 * p.rho * dp2))
    return k_ff, b_ff


def spool_acceleration(x, x_dot, i, v_f, p):
    r"""Spool acceleration, eq. (2.14).

    .. math:: \ddot x = \frac{1}{m_s}\left[F_s + (F_{ss}^2 - F_{ss}^1) + (F_{tr}^2 - F_{tr}^1)
              - k_{val} x - b_{val} \dot x\right]

    Parameters
    ----------
    x, x_dot : float
        Spool displacement [m] and velocity [m/s].
    i : float
        Coil current [A].
    v_f : float
        Valve voltage [V] (selects the line pressures of the flow forces).
    p : PlantParameters

    Returns
    -------
    float
        Acceleration [m/s^2].
    """
    k_ff, b_ff = flow_force_coefficients(v_f, p)
    return (solenoid_force(i, p) - (p.k_val + k_ff) * x - (p.b_val + b_ff) * x_dot) / p.m_s


def valve_flow(x, p_l, p):
    r"""Flow through the metering orifice to the motor, right-hand side of eq. (2.15).

    .. math:: Q_L = C_d w x \sqrt{(P_s - P_L)/\rho}

    Parameters
    ----------
    x : float
        Spool displacement [m] (the valve is closed for x <= 0).
    p_l : float
        Load pressure [Pa].
    p : PlantParameters

    Returns
    -------
    float
        Flow [m^3/s].
    """
    return p.C_d * p.w * max(x, 0.0) * math.sqrt(max(p.P_s - p_l, 0.0) / p.rho)


def load_pressure_rate(x, p_l, omega_fan, p):
    r"""Load pressure derivative, eq. (2.16).

    .. math:: \dot P_L = \frac{2\beta}{V_t}\left(C_d w \sqrt{\frac{P_s - P_L}{\rho}}\,x
              - C_{im} P_L - D_m \omega_{fan}\right)

    Returns
    -------
    float
        dP_L/dt [Pa/s].
    """
    return 2.0 * p.beta / p.V_t * (valve_flow(x, p_l, p) - p.C_im * p_l - p.D_m * omega_fan)


_OMEGA_EPS = 1.0  # rad/s, smoothing speed of the Coulomb term


def fan_load_torque(omega_fan, p):
    r"""Load torque of the fan on the motor shaft (replaces T_L and B_m of eq. 2.17).

    .. math:: T_{load} = T_c \tanh(\omega_{fan}/\omega_\epsilon) + B \,\omega_{fan}

    ``T_c`` and ``B`` are fitted to the Appendix E pressures (see ``ecool.derivations``); the
    ``tanh`` with :math:`\omega_\epsilon = 1` rad/s is a smooth Coulomb term, so the ODE stays
    differentiable at standstill.

    Returns
    -------
    float
        Torque [N m].
    """
    return p.T_c_fan * math.tanh(omega_fan / _OMEGA_EPS) + p.B_fan * omega_fan



def fan_acceleration(p_l, omega_fan, p):
    r"""Fan shaft acceleration, eq. (2.17), with the hydro-mechanical efficiency on T_g.

    .. math:: J \dot\omega_{fan} = \eta_{hm} D_m P_L - T_{load}(\omega_{fan})

    (The thesis prints :math:`B_m \dot\omega_{fan}`; the damping acts on the speed.)

    Returns
    -------
    float
        d(omega_fan)/dt [rad/s^2].
    """
    return (p.eta_hm * p.D_m * p_l - fan_load_torque(omega_fan, p)) / p.J


def hydraulic_power(p_l, q_l):
    r"""Instantaneous hydraulic power of the fan drive, integrand of eq. (2.19).

    .. math:: P_{sys} = \frac{1}{T}\int_{t_0}^{T} P_L Q_L \, d\tau

    The time average is taken by the caller (``SimulationResult.mean_hydraulic_power``).

    Examples
    --------
    >>> hydraulic_power(1.0e6, 5.0e-4)
    500.0
    """
    return p_l * q_l


@dataclass(frozen=True)
class SteadyDrive:
    """Quasi-steady state of the fan drive at one valve voltage (all SI)."""

    v_f: float
    current: float
    spool: float
    load_pressure: float
    flow: float
    omega_fan: float

    @property
    def power(self):
        """Hydraulic power P_L Q_L [W]."""
        return hydraulic_power(self.load_pressure, self.flow)


def steady_drive(v_f, p):
    """Steady state of eq. (2.10)-(2.17) at a constant valve voltage.

    Sets every derivative to zero: ``i = V/R``; the spool rests where the solenoid force
    balances spring and flow-force stiffness; then ``P_L`` and ``omega_fan`` solve the flow
    continuity of eq. (2.15) and the torque balance of eq. (2.17) together (one monotone
    equation in ``omega_fan``, solved by Brent's method).

    Parameters
    ----------
    v_f : float
        Valve voltage [V], >= 0.
    p : PlantParameters

    Returns
    -------
    SteadyDrive

    Examples
    --------
    >>> from ecool.parameters import PlantParameters
    >>> s = steady_drive(0.0, PlantParameters())
    >>> s.spool, s.omega_fan
    (0.0, 0.0)
    """
    if not math.isfinite(v_f) or v_f < 0:
        raise ValueError(f"v_f must be a finite voltage >= 0 V; got {v_f!r}")
    i = v_f / p.R_coil
    k_ff, _ = flow_force_coefficients(v_f, p)
    x = solenoid_force(i, p) / (p.k_val + k_ff)

    def pressure_for(omega):
        return fan_load_torque(omega, p) / (p.eta_hm * p.D_m)

    def continuity(omega):
        p_l = pressure_for(omega)
        return valve_flow(x, p_l, p) - p.C_im * p_l - p.D_m * omega

    if x <= 0.0:
        return SteadyDrive(v_f, i, 0.0, 0.0, 0.0, 0.0)
    omega_top = 1.0
    while continuity(omega_top) > 0:
        omega_top *= 2.0
    omega = brentq(continuity, 0.0, omega_top, xtol=1e-10, rtol=1e-12)
    p_l = pressure_for(omega)
    return SteadyDrive(v_f, i, x, p_l, valve_flow(x, p_l, p), omega)


def steady_drive_map(p, v_grid=None):
    """Tabulate :func:`steady_drive` over voltages for the reduced-fidelity plant.

    Parameters
    ----------
    p : PlantParameters
    v_grid : array_like, optional
        Voltages [V]; default 0 to ``p.V_max`` in 0.025 V steps.

    Returns
    -------
    dict of numpy.ndarray
        ``v_f``, ``omega_fan`` [rad/s], ``load_pressure`` [Pa], ``flow`` [m^3/s].
    """
    if v_grid is None:
        v_grid = np.linspace(0.0, p.V_max, int(round(p.V_max / 0.025)) + 1)
    states = [steady_drive(float(v), p) for v in v_grid]
    return {
        "v_f": np.asarray(v_grid, dtype=float),
        "omega_fan": np.array([s.omega_fan for s in states]),
        "load_pressure": np.array([s.load_pressure for s in states]),
        "flow": np.array([s.flow for s in states]),
    }
