"""The future configuration of Section 2.3 and Chapter 4: hydraulic coolant pump, electric valve.

In place of the engine-driven pump and the wax thermostat, a hydraulic motor drives the
coolant pump (a centrifugal pedestal pump delivering up to 220 L/min, on a 6.36 cm^3/rev
motor: Section 2.3) and an electric valve sets the share of the flow sent to the radiator
(future work c). Three actuators then act on the loop: fan valve voltage ``V_f``, valve
opening command and pump flow command; :func:`lqr_future_controller` coordinates them with
an LQR whose input weights price each actuator (future work a: "cost functions for
operations of various actuators").

Each actuator is a first-order lag on its command; the pump's hydraulic power follows the
affinity law ``P = P_max (m / m_max)^3`` and is added to the fan's in the energy account.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .engine import heat_input
from .hydraulics import steady_drive
from .parameters import PlantParameters
from .plant import Plant

__all__ = ["FutureParameters", "FuturePlant", "MultiFeedback", "lqr_future_controller",
           "future_operating_point", "design_model"]


def _f(value, unit, source):
    return field(default=value, metadata={"unit": unit, "source": source})


@dataclass(frozen=True)
class FutureParameters:
    """Actuators of the future configuration."""

    m_pump_max: float = _f(220e-3 / 60 * 997.0, "kg/s",
                           "Section 2.3: pedestal pump delivering 220 L/min (rho_c of Table 2.2)")
    tau_pump: float = _f(1.0, "s", "chosen: hydraulic motor and pump spin-up")
    tau_valve: float = _f(2.0, "s", "chosen: electric valve stroke time")
    P_pump_max: float = _f(610.0, "W", "chosen: 1.5 bar pump rise at 220 L/min (550 W "
                                       "hydraulic) over a 0.9 efficient motor")

    def __post_init__(self):
        for name in ("m_pump_max", "tau_pump", "tau_valve", "P_pump_max"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0; got {getattr(self, name)!r}")


class FuturePlant(Plant):
    """The plant with the hydraulic coolant pump and electric valve.

    The controller output is ``(V_f [V], valve command [-], pump command [kg/s])``; the
    states ``phi_valve`` and ``m_pump`` replace the wax thermostat's ``T_w`` and ``T_p``.

    Examples
    --------
    >>> plant = FuturePlant()
    >>> plant.names[:4]
    ('T_e', 'T_r', 'phi_valve', 'm_pump')
    """

    has_thermostat = False
    flows_at_once = False     # its valve and pump maps take one state at a time
    n_inputs = 3

    def __init__(self, params=None, fidelity="reduced", thermal="two_node", future=None):
        super().__init__(params, fidelity, 0, thermal)
        self.future = future or FutureParameters()
        self.names = self.names[:2] + ("phi_valve", "m_pump") + self.names[4:]
        self.index = {name: k for k, name in enumerate(self.names)}

    def initial_state(self, t0=None):
        y = super().initial_state(t0)
        y[2] = y[3] = 0.0
        return y

    def valve_opening(self, y):
        return min(max(y[2], 0.0), 1.0)

    def coolant(self, y, m_c_engine):
        return max(y[3], 0.0)

    @staticmethod
    def fan_voltage(u):
        return u[0]

    def extra_power(self, y):
        f = self.future
        return f.P_pump_max * (max(y[3], 0.0) / f.m_pump_max) ** 3

    def _thermostat_and_drive(self, y, t_sensed, u, dy):
        f = self.future
        dy[2] = (min(max(u[1], 0.0), 1.0) - y[2]) / f.tau_valve
        dy[3] = (min(max(u[2], 0.0), f.m_pump_max) - y[3]) / f.tau_pump
        if self.fidelity == "full":
            self._drive_derivatives(y, u[0], dy)


def _rates(x, u, omega_e, p):
    """Two-node thermal rates with the three actuators at steady state (design model)."""
    t_e, t_r = x
    v_f, phi, m_c = u
    g = p.c_pc * max(m_c, 0.0) * min(max(phi, 0.0), 1.0)
    air = p.eps_fan * p.c_pa * p.rho_a * p.A_rad * (t_r - p.T_inf)
    q_air = air * p.k_fan_air * steady_drive(max(v_f, 0.0), p).omega_fan
    return np.array([(heat_input(omega_e, p) - g * (t_e - t_r)) / p.C_e,
                     (g * (t_e - t_r) - q_air) / p.C_r])


def future_operating_point(omega_e, t_ref, p=None, future=None, pump_share=0.5, valve=0.9):
    """Steady state with the valve at ``valve`` and the pump at ``pump_share`` of its maximum.

    The valve is designed about 0.9 open, not fully, so that it can act both ways.

    Returns
    -------
    x_star : numpy.ndarray
        ``[T_e, T_r]`` [K].
    u_star : numpy.ndarray
        ``[V_f, valve, m_pump]``.
    """
    p = p or PlantParameters()
    f = future or FutureParameters()
    m_c = pump_share * f.m_pump_max
    t_r = t_ref - heat_input(omega_e, p) / (p.c_pc * m_c * valve)
    v_f = brentq(lambda v: _rates((t_ref, t_r), (v, valve, m_c), omega_e, p)[1], 0.0, p.V_max,
                 xtol=1e-10)
    return np.array([t_ref, t_r]), np.array([v_f, valve, m_c])


def design_model(profile, p=None, future=None):
    """Linear model about the profile's top speed: ``(control.StateSpace, x*, u*)``.

    States ``T_e, T_r`` [K]; inputs ``V_f`` [V], valve opening [-], pump flow [kg/s]
    (actuator lags neglected); central differences of the two-node rates.
    """
    p = p or PlantParameters()
    f = future or FutureParameters()
    omega_e = float(np.max(profile.omega_e))
    x0, u0 = future_operating_point(omega_e, profile.t_ref, p, f)
    dx, du = 1e-3, np.array([1e-4, 1e-5, 1e-5])
    a = np.column_stack([(_rates(x0 + dx * e, u0, omega_e, p) - _rates(x0 - dx * e, u0, omega_e, p))
                         / (2 * dx) for e in np.eye(2)])
    b = np.column_stack([(_rates(x0, u0 + d * e, omega_e, p) - _rates(x0, u0 - d * e, omega_e, p))
                         / (2 * d) for d, e in zip(du, np.eye(3))])
    import control      # python-control costs about a second to import: only a design needs it
    return control.ss(a, b, np.eye(2), np.zeros((2, 3))), x0, u0


@dataclass(frozen=True)
class MultiFeedback:
    """``u = u* - K (x - x*)``, each output clipped to its own range."""

    gain: np.ndarray
    x_star: np.ndarray
    u_star: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray

    n_states = 0
    state_names = ()

    def check(self, plant):
        if not isinstance(plant, FuturePlant):
            raise ValueError("MultiFeedback drives the future configuration (FuturePlant)")
        return plant

    def output(self, y, t_ref):
        return self.u_star - self.gain @ (y[:2] - self.x_star)

    def saturate(self, u):
        return np.clip(u, self.u_min, self.u_max)


def lqr_future_controller(profile, p=None, future=None, q=(1.0, 0.0), r=(1.0, 10.0, 1.0)):
    """LQR for fan, valve and pump about the profile's top speed at its set point.

    Parameters
    ----------
    profile : Profile
    p : PlantParameters, optional
    future : FutureParameters, optional
    q : tuple of float
        Weights on the ``T_e`` and ``T_r`` deviations [1/K^2].
    r : tuple of float
        Prices of fan voltage [1/V^2], valve opening [-] and pump flow [s^2/kg^2].

    Returns
    -------
    MultiFeedback
    """
    p = p or PlantParameters()
    f = future or FutureParameters()
    sys, x0, u0 = design_model(profile, p, f)
    import control      # loaded by design_model; named here for the call
    k, _, _ = control.lqr(sys.A, sys.B, np.diag(q) + 1e-9 * np.eye(2), np.diag(r))
    return MultiFeedback(np.asarray(k), x0, u0, np.array([p.V_min, 0.0, 0.0]),
                         np.array([p.V_max, 1.0, f.m_pump_max]))
