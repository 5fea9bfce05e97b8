"""Simulation results: named arrays with units, the energy account and error helpers.

The energy account is a check, not bookkeeping: the heat stored is taken from the
temperatures (``C dT`` of every node), the heat in and out from the model's flow functions
(``engine.heat_input``, ``Plant.boundary_flows``) evaluated along the solver's dense
trajectory and integrated by Gauss-Legendre quadrature on each solver step. The solver never
integrates a heat flow, so an integration error, a derivative that loses or creates heat, or
a trajectory that does not follow the model leaves a residual. Every flow is a column of
RUN.csv, with the stored energy, so that the account can be redone from the file.
"""

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .csvfile import write_csv
from .engine import coolant_flow, heat_input
from .units import rad_s_to_rpm

__all__ = ["SimulationResult", "Piece", "Trajectory", "CSV_COLUMNS", "UNITS"]

# Columns of RUN.csv, in order (issue 2, item 11), then the extra signals and the heat flows
# of the energy account (Q_air = Q_fan + Q_ram; Q_block is the five-node block loss, R4;
# Q_coolant leaves the engine node to the coolant; E_stored is sum C_k (T_k - T_inf) over
# every thermal node, delay cells and network nodes included).
CSV_COLUMNS = ("t_s", "omega_e_rpm", "T_e_K", "T_r_K", "phi", "V_f_V", "omega_fan_rpm",
               "Q_in_kW", "P_sys_kW", "T_ref_K", "e_K", "Q_air_kW", "v_vehicle_mps",
               "T_wax_K", "m_c_kg_s", "Q_fan_kW", "Q_ram_kW", "Q_block_kW", "Q_coolant_kW",
               "E_stored_kJ")
UNITS = {"t_s": "s", "omega_e_rpm": "rpm", "T_e_K": "K", "T_r_K": "K", "phi": "-",
         "V_f_V": "V", "omega_fan_rpm": "rpm", "Q_in_kW": "kW", "P_sys_kW": "kW",
         "T_ref_K": "K", "e_K": "K", "Q_air_kW": "kW", "v_vehicle_mps": "m/s", "T_wax_K": "K",
         "m_c_kg_s": "kg/s", "Q_fan_kW": "kW", "Q_ram_kW": "kW", "Q_block_kW": "kW",
         "Q_coolant_kW": "kW", "E_stored_kJ": "kJ"}

# Three-point Gauss-Legendre rule on [-1, 1] (exact for polynomials of degree 5).
_GL_X, _GL_W = np.polynomial.legendre.leggauss(3)
_OUT_FLOWS = ("q_fan", "q_ram", "q_block")
_SAME_T = 1e-9    # s: a sample this close to a breakpoint is on it


class Piece(NamedTuple):
    """One integrated piece: ``[t0, t1]``, the solver's dense solution and the control mode."""

    t0: float
    t1: float
    solution: object
    mode: str


@dataclass
class Trajectory:
    """The dense solution of a run and the model that produced it (for the energy check)."""

    pieces: list
    plant: object
    law: object
    profile: object
    load_torque: float

    def flows(self, y, mode, omega_e, v_vehicle):
        """``(q_in, flows, u)`` at one state: heat input [W], ``Plant.boundary_flows``
        [W] and the controller output."""
        p = self.plant.params
        u = self.law.output(y, mode)
        q_in = heat_input(omega_e, p, self.load_torque)
        return q_in, self.plant.boundary_flows(y, u, coolant_flow(omega_e, p), v_vehicle), u

    def heat_integrals(self, t_first, t_last):
        """Integrals [J] of the heat input and of each outgoing flow over ``[t_first, t_last]``.

        Each solver step is one interval of the quadrature, so the flows are smooth inside
        it except where a clip (thermostat, output limit) falls within a step.
        """
        total = dict.fromkeys(("q_in",) + _OUT_FLOWS, 0.0)
        for piece in self.pieces:
            lo, hi = max(piece.t0, t_first), min(piece.t1, t_last)
            if hi <= lo:
                continue
            edges = np.unique(np.clip(piece.solution.ts, lo, hi))
            a, b = edges[:-1], edges[1:]
            half = 0.5 * (b - a)
            nodes = (0.5 * (a + b))[:, None] + half[:, None] * _GL_X[None, :]
            weights = (half[:, None] * _GL_W[None, :]).ravel()
            nodes = nodes.ravel()
            states = piece.solution(nodes)
            w_e, v = self.profile.at(nodes)
            for k in range(len(nodes)):
                q_in, flows, _ = self.flows(states[:, k], piece.mode, w_e[k], v[k])
                total["q_in"] += weights[k] * q_in
                for name in _OUT_FLOWS:
                    total[name] += weights[k] * flows[name]
        return total


def _sampled_flows(traj, y, w, v):
    """Heat flows and fan signals at many states ``y`` (states x samples) [W, V, rad/s].

    The reduced two-node plant and a PID, P-only or ``StateFeedback`` law take the samples as
    arrays (the model's own functions, elementwise); any other model is evaluated sample by
    sample.
    """
    plant, law, p = traj.plant, traj.law, traj.plant.params
    w = np.asarray(w, dtype=float)
    q_in = heat_input(w, p, traj.load_torque)
    m_c = coolant_flow(w, p)
    if plant.flows_at_once and law.outputs_at_once:
        u = law.outputs(y)
        flows = plant.boundary_flows(y, u, m_c, v)
        omega, p_hyd = plant.fan_state(y, plant.fan_voltage(u))
        out = {name: np.broadcast_to(flows[name], q_in.shape).astype(float)
               for name in _OUT_FLOWS + ("q_coolant",)}
        out.update(V_f=plant.fan_voltage(u), omega_fan=omega, p_hyd=p_hyd,
                   m_c=plant.coolant(y, m_c), phi=plant.valve_opening(y))
    else:
        keys = _OUT_FLOWS + ("q_coolant", "V_f", "omega_fan", "p_hyd", "m_c", "phi")
        out = {name: np.empty(len(w)) for name in keys}
        for k in range(len(w)):
            yk = y[:, k]
            _, flows, u = traj.flows(yk, "active", w[k], v[k])
            for name in _OUT_FLOWS + ("q_coolant",):
                out[name][k] = flows[name]
            out["V_f"][k] = plant.fan_voltage(u)
            out["omega_fan"][k], out["p_hyd"][k] = plant.fan_state(yk, out["V_f"][k])
            out["m_c"][k] = plant.coolant(yk, m_c[k])
            out["phi"][k] = plant.valve_opening(yk)
    out["q_in"] = q_in
    return out


@dataclass
class SimulationResult:
    """Signals of one run, sampled at the output period.

    Index it by column name (``run["T_e_K"]``); ``signals`` holds every array, ``states`` the
    raw state trajectories by state name, ``stats`` solver counts and wall time.
    """

    signals: dict
    states: dict
    capacities: dict
    meta: dict = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    modes: list = field(default_factory=list)
    trajectory: Trajectory = None

    def __getitem__(self, name):
        return self.signals[name]

    @property
    def t(self):
        return self.signals["t_s"]

    @classmethod
    def from_states(cls, t, y, plant, law, profile, load_torque, stats, modes, pieces=()):
        """Compute the output signals from sampled states (used by ``simulate``).

        ``pieces`` (a list of :class:`Piece`) is the dense solution that
        :meth:`energy_balance` integrates the heat flows along; without it (the compiled
        loop) the account integrates the flows sampled on the output grid.
        """
        p = plant.params
        traj = Trajectory(list(pieces), plant, law, profile, load_torque)
        w, v = profile.at(t)
        n = len(t)
        flows = _sampled_flows(traj, y.T, w, v)
        sig = {"t_s": np.asarray(t, dtype=float), "omega_e_rpm": rad_s_to_rpm(w),
               "T_e_K": y[:, 0], "T_r_K": y[:, 1],
               "phi": flows["phi"], "V_f_V": flows["V_f"],
               "omega_fan_rpm": rad_s_to_rpm(flows["omega_fan"]),
               "Q_in_kW": flows["q_in"] / 1e3, "P_sys_kW": flows["p_hyd"] / 1e3,
               "T_ref_K": np.full(n, profile.t_ref), "e_K": y[:, 0] - profile.t_ref,
               "Q_air_kW": (flows["q_fan"] + flows["q_ram"]) / 1e3, "v_vehicle_mps": v,
               "T_wax_K": y[:, 2] if plant.has_thermostat else np.full(n, np.nan),
               "m_c_kg_s": flows["m_c"]}
        for name in ("q_fan", "q_ram", "q_block", "q_coolant"):
            sig[f"Q_{name[2:]}_kW"] = flows[name] / 1e3
        names = list(plant.names) + list(law.state_names)
        states = {name: y[:, k] for k, name in enumerate(names)}
        capacities = plant.capacities()
        sig["E_stored_kJ"] = sum(c * (states[name] - p.T_inf)
                                 for name, c in capacities.items()) / 1e3
        sig = {k: sig[k] for k in CSV_COLUMNS}
        meta = {"profile": profile.name, "fidelity": plant.fidelity, "thermal": plant.thermal,
                "delay_cells": plant.delay_cells, "controller": repr(law.c),
                "T_ref_K": profile.t_ref}
        return cls(sig, states, capacities, meta, stats, modes, traj)

    # --------------------------------------------------------------------------------
    def window(self, t0, t1):
        """Boolean mask of samples with ``t0 <= t <= t1``."""
        return (self.t >= t0) & (self.t <= t1)

    def steady_state_error(self, t0, t1):
        """Mean and maximum of ``|T_e - T_ref|`` over ``[t0, t1]`` [K].

        Table 2.1 reports one magnitude per test at an event time; the mean over a window
        of the high-speed stage is its counterpart here, and the maximum bounds it.
        """
        m = self.window(t0, t1)
        if not m.any():
            raise ValueError(f"no samples in the window [{t0!r}, {t1!r}] s")
        err = np.abs(self["e_K"][m])
        return float(err.mean()), float(err.max())

    def mean_hydraulic_power(self, t0, t1):
        """Eq. (2.19): time average of ``P_L Q_L`` over ``[t0, t1]`` [W], from the quadrature."""
        e = self.states["E_hyd"]
        k0, k1 = np.searchsorted(self.t, [t0, t1])
        k1 = min(k1, len(self.t) - 1)
        return float((e[k1] - e[k0]) / (self.t[k1] - self.t[k0]))

    def energy_balance(self):
        """Heat in, heat out and heat stored between the first and last sample [J].

        ``stored`` is ``sum C_k (T_k(end) - T_k(start))`` over every thermal node, from the
        sampled temperatures; ``heat_in`` and the outgoing heats are the integrals of
        ``engine.heat_input`` and ``Plant.boundary_flows`` along the dense trajectory
        (module notes). At the default tolerance the residual is about 1e-7 of the heat in;
        it grows with the solver's error and with any inconsistency between the
        temperatures and the flows. A result without a dense trajectory (the compiled loop)
        integrates the same flows recomputed on the output grid by the trapezoid rule,
        split at every profile breakpoint (the inputs jump there, and so do the flows at a
        fault's onset; an end between two samples takes the states interpolated linearly):
        about 1e-7 of the heat in on 1 s samples, the rule's error on the flows' curvature.

        Returns
        -------
        dict
            ``heat_in``, ``heat_out`` (the sum of ``q_fan``, ``q_ram``, ``q_block``, also
            returned), ``stored``, ``residual = in - out - stored`` and
            ``relative = |residual| / heat_in``.

        Raises
        ------
        ValueError
            For a result without the model that produced it (not made by ``simulate``).
        """
        if self.trajectory is None:
            raise ValueError("energy_balance needs the model that simulate() keeps with a run")
        stored = sum(c * (self.states[name][-1] - self.states[name][0])
                     for name, c in self.capacities.items())
        if self.trajectory.pieces:
            heats = self.trajectory.heat_integrals(float(self.t[0]), float(self.t[-1]))
        else:
            heats = self._sampled_heat_integrals()
        heat_in = heats["q_in"]
        heat_out = sum(heats[name] for name in _OUT_FLOWS)
        residual = heat_in - heat_out - stored
        out = {"heat_in": float(heat_in), "heat_out": float(heat_out), "stored": float(stored),
               "residual": float(residual), "relative": float(abs(residual) / heat_in)}
        out.update({name: float(heats[name]) for name in _OUT_FLOWS})
        return out

    def _sampled_heat_integrals(self):
        """Integrals [J] of the flows recomputed at the samples, trapezoid rule per profile
        segment (see :meth:`energy_balance`)."""
        traj, t = self.trajectory, self.t
        names = list(traj.plant.names) + list(traj.law.state_names)
        y = np.array([self.states[name] for name in names])
        total = dict.fromkeys(("q_in",) + _OUT_FLOWS, 0.0)
        clock = traj.plant.index.get("t_clock")
        for t0, t1, w0, w1, v0, v1 in traj.profile.segments(float(t[-1])):
            lo, hi = max(t0, float(t[0])), t1
            if hi <= lo:
                continue
            nodes = np.r_[lo, t[(t > lo + _SAME_T) & (t < hi - _SAME_T)], hi]
            states = np.array([np.interp(nodes, t, row) for row in y])
            if clock is not None:
                # a fault's onset is a breakpoint (ecool.faults): at its end node a segment's
                # flows are its own, the left limit, so the clock there reads inside it
                states[clock, -1] = 0.5 * (nodes[-2] + nodes[-1])
            frac = (nodes - t0) / (t1 - t0)
            flows = _sampled_flows(traj, states, w0 + (w1 - w0) * frac, v0 + (v1 - v0) * frac)
            for name in total:
                total[name] += float(np.trapezoid(flows[name], nodes))
        return total

    def first_time(self, name, threshold, after=0.0):
        """First sample time after ``after`` at which signal ``name`` exceeds ``threshold``."""
        m = (self.t >= after) & (self[name] > threshold)
        return float(self.t[np.argmax(m)]) if m.any() else None

    def to_csv(self, path, *, overwrite=False):
        """Write the signals as CSV (written to a temporary file, then renamed into place).

        Raises
        ------
        FileExistsError
            If ``path`` exists and ``overwrite`` is false.
        """
        rows = zip(*(self.signals[c] for c in CSV_COLUMNS))
        write_csv(path, CSV_COLUMNS, ([f"{x:.6g}" for x in row] for row in rows),
                  overwrite=overwrite)
