"""Simulation results: named arrays with units, the energy account and error helpers."""

from dataclasses import dataclass, field

import numpy as np

from .csvfile import write_csv
from .engine import coolant_flow, heat_input
from .units import rad_s_to_rpm

__all__ = ["SimulationResult", "CSV_COLUMNS", "UNITS"]

# Columns of RUN.csv, in order (issue 2, item 11), then the extra signals.
CSV_COLUMNS = ("t_s", "omega_e_rpm", "T_e_K", "T_r_K", "phi", "V_f_V", "omega_fan_rpm",
               "Q_in_kW", "P_sys_kW", "T_ref_K", "e_K", "Q_air_kW", "v_vehicle_mps",
               "T_wax_K", "m_c_kg_s")
UNITS = {"t_s": "s", "omega_e_rpm": "rpm", "T_e_K": "K", "T_r_K": "K", "phi": "-",
         "V_f_V": "V", "omega_fan_rpm": "rpm", "Q_in_kW": "kW", "P_sys_kW": "kW",
         "T_ref_K": "K", "e_K": "K", "Q_air_kW": "kW", "v_vehicle_mps": "m/s", "T_wax_K": "K",
         "m_c_kg_s": "kg/s"}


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

    def __getitem__(self, name):
        return self.signals[name]

    @property
    def t(self):
        return self.signals["t_s"]

    @classmethod
    def from_states(cls, t, y, plant, law, profile, load_torque, stats, modes):
        """Compute the output signals from sampled states (used by ``simulate``)."""
        p = plant.params
        w, v = profile.at(t)
        n = len(t)
        sig = {k: np.empty(n) for k in CSV_COLUMNS}
        for k in range(n):
            yk = y[k]
            u = law.output(yk)
            q_in = heat_input(w[k], p, load_torque)
            m_c = coolant_flow(w[k], p)
            _, q_fan, q_ram, omega_fan, p_hyd = plant.heat_flows(yk, u, m_c, v[k])
            sig["V_f_V"][k] = plant.fan_voltage(u)
            sig["m_c_kg_s"][k] = plant.coolant(yk, m_c)
            sig["Q_in_kW"][k] = q_in / 1e3
            sig["Q_air_kW"][k] = (q_fan + q_ram) / 1e3
            sig["omega_fan_rpm"][k] = rad_s_to_rpm(omega_fan)
            sig["P_sys_kW"][k] = p_hyd / 1e3
            sig["phi"][k] = plant.valve_opening(yk)
        sig["t_s"] = np.asarray(t, dtype=float)
        sig["omega_e_rpm"] = rad_s_to_rpm(w)
        sig["v_vehicle_mps"] = v
        sig["T_e_K"] = y[:, 0]
        sig["T_r_K"] = y[:, 1]
        sig["T_wax_K"] = y[:, 2] if plant.has_thermostat else np.full(n, np.nan)
        sig["T_ref_K"] = np.full(n, profile.t_ref)
        sig["e_K"] = y[:, 0] - profile.t_ref
        names = list(plant.names) + list(law.state_names)
        states = {name: y[:, k] for k, name in enumerate(names)}
        capacities = plant.capacities()
        meta = {"profile": profile.name, "fidelity": plant.fidelity, "thermal": plant.thermal,
                "delay_cells": plant.delay_cells, "controller": repr(law.c),
                "T_ref_K": profile.t_ref}
        return cls(sig, states, capacities, meta, stats, modes)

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
        """Heat in, heat out and heat stored over the run [J], and the residual.

        Returns
        -------
        dict
            ``heat_in``, ``heat_out``, ``stored``, ``residual = in - out - stored`` and
            ``relative = |residual| / heat_in``.
        """
        stored = sum(c * (self.states[name][-1] - self.states[name][0])
                     for name, c in self.capacities.items())
        heat_in = self.states["E_in"][-1] - self.states["E_in"][0]
        heat_out = self.states["E_out"][-1] - self.states["E_out"][0]
        residual = heat_in - heat_out - stored
        return {"heat_in": float(heat_in), "heat_out": float(heat_out), "stored": float(stored),
                "residual": float(residual), "relative": float(abs(residual) / heat_in)}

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
