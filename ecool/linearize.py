"""State-space linearisation of the thermal loop and LQR state feedback (thesis future work a).

About an operating point (engine speed, set point) the reduced plant with the thermostat at
its static opening is

.. math:: \\dot x = A x + B u, \\qquad x = [T_e - T_e^*,\\; T_r - T_r^*],\\; u = V_f - V_f^*

with ``A``, ``B`` from central differences of eq. (2.1)-(2.2) and the quasi-steady fan map.
:func:`lqr_controller` designs ``u = V_f^* - K x`` with ``control.lqr``.

References
----------
1. Patil (2012), Section 4.2, future work (a).
2. python-control: ``control.ss``, ``control.lqr``.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .engine import coolant_flow, heat_input
from .hydraulics import steady_drive
from .parameters import PlantParameters
from .thermostat import opening

__all__ = ["OperatingPoint", "operating_point", "linearize", "StateFeedback", "lqr_controller"]


@dataclass(frozen=True)
class OperatingPoint:
    """Steady state of the loop at one engine speed and set point (SI)."""

    omega_e: float
    T_e: float
    T_r: float
    v_f: float


def _thermal_rhs(x, u, omega_e, p, v_vehicle=0.0):
    t_e, t_r = x
    g = p.c_pc * coolant_flow(omega_e, p) * opening(t_e, p)
    air = p.eps_fan * p.c_pa * p.rho_a * p.A_rad * (t_r - p.T_inf)
    q_air = air * (p.k_fan_air * steady_drive(max(u, 0.0), p).omega_fan + v_vehicle)
    return np.array([(heat_input(omega_e, p) - g * (t_e - t_r)) / p.C_e,
                     (g * (t_e - t_r) - q_air) / p.C_r])


def operating_point(omega_e, t_ref, p=None):
    """Valve voltage and radiator temperature that hold ``T_e = t_ref`` at ``omega_e``.

    The thermostat is taken at its static opening, eq. (2.3), without the play hysteresis
    that :func:`ecool.simulate.simulate` includes; inside the band, a simulated steady state
    can sit up to ``p.hysteresis`` kelvin away from this point.

    Raises
    ------
    ValueError
        If the set point is outside the thermostat's band (no coolant flow) or the fan
        cannot remove the heat within the voltage range.
    """
    p = p or PlantParameters()
    g = p.c_pc * coolant_flow(omega_e, p) * opening(t_ref, p)
    if g <= 0:
        raise ValueError(f"t_ref {t_ref!r} K leaves the thermostat closed; no operating point")
    q_in = heat_input(omega_e, p)
    t_r = t_ref - q_in / g
    if t_r <= p.T_inf:
        raise ValueError(f"set point {t_ref!r} K cannot reject {q_in:.0f} W through the radiator")

    def residual(v):
        return _thermal_rhs((t_ref, t_r), v, omega_e, p)[1]

    if residual(p.V_max) > 0:
        raise ValueError(f"the fan cannot remove {q_in:.0f} W at {p.V_max} V")
    return OperatingPoint(omega_e, t_ref, t_r, brentq(residual, 0.0, p.V_max, xtol=1e-10))


def linearize(op, p=None, step=(1e-3, 1e-4)):
    """State-space model ``control.StateSpace`` about an operating point.

    Parameters
    ----------
    op : OperatingPoint
    p : PlantParameters, optional
    step : tuple of float
        Difference steps for the temperatures [K] and the voltage [V].

    Returns
    -------
    control.StateSpace
        States ``[T_e, T_r]`` deviations [K], input ``V_f`` deviation [V], output ``T_e``.
    """
    p = p or PlantParameters()
    x0, dx, du = np.array([op.T_e, op.T_r]), step[0], step[1]
    a = np.column_stack([(_thermal_rhs(x0 + dx * e, op.v_f, op.omega_e, p)
                          - _thermal_rhs(x0 - dx * e, op.v_f, op.omega_e, p)) / (2 * dx)
                         for e in np.eye(2)])
    b = ((_thermal_rhs(x0, op.v_f + du, op.omega_e, p)
          - _thermal_rhs(x0, op.v_f - du, op.omega_e, p)) / (2 * du)).reshape(2, 1)
    import control      # python-control costs about a second to import: only a design needs it
    return control.ss(a, b, [[1.0, 0.0]], [[0.0]])


@dataclass(frozen=True)
class StateFeedback:
    """``u = v_f* - K (x - x*)`` clipped to the voltage range."""

    gain: tuple
    op: OperatingPoint
    u_min: float = 0.0
    u_max: float = 10.0

    n_states = 0
    state_names = ()

    def check(self, plant):
        """State feedback reads ``T_e`` and ``T_r`` only: any plant layout works."""
        return plant

    def saturate(self, u):
        """Output limited to ``[u_min, u_max]`` [V]."""
        return min(max(u, self.u_min), self.u_max)

    def output(self, y, t_ref):
        """Unsaturated output [V] at plant state ``y``."""
        return (self.op.v_f - self.gain[0] * (y[0] - self.op.T_e)
                - self.gain[1] * (y[1] - self.op.T_r))


def lqr_controller(profile, p=None, q=(1.0, 0.1), r=1.0):
    """LQR state feedback designed at the profile's highest engine speed and its set point.

    Parameters
    ----------
    profile : Profile
    p : PlantParameters, optional
    q : tuple of float
        State weights on ``T_e`` and ``T_r`` deviations [1/K^2].
    r : float
        Input weight [1/V^2].

    Returns
    -------
    StateFeedback
    """
    p = p or PlantParameters()
    op = operating_point(float(np.max(profile.omega_e)), profile.t_ref, p)
    sys = linearize(op, p)
    import control      # loaded by linearize; named here for the call
    k, _, _ = control.lqr(sys.A, sys.B, np.diag(q), np.array([[r]]))
    return StateFeedback(tuple(float(v) for v in np.asarray(k).ravel()), op, p.V_min, p.V_max)
