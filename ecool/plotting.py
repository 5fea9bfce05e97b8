"""Figures of a run, kept apart from the models: the thesis's figure set (Fig. 2.10-2.14).

Every function draws on Matplotlib axes it creates or receives and returns the figure; none
calls ``show`` or chooses a backend (a notebook keeps its inline figures; without a display
Matplotlib falls back to Agg by itself). Axes carry units.
"""

import re

import matplotlib.pyplot as plt
import numpy as np

from .controllers import TABLE_A1_P_ONLY, TABLE_A1_PID

__all__ = ["plot_run", "plot_comparison", "run_title"]

_C = 273.15
_KINDS = {"PID": "PID", "POnly": "P-only", "StateFeedback": "LQR state feedback",
          "MultiFeedback": "LQR state feedback of pump, valve and fan"}
_THERMAL = {"two_node": "two-node thermal model", "five_node": "five-node network (App. G)"}
_GAINS = (("kp", "K_P", "V/K"), ("ki", "K_I", "V/(K s)"), ("kd", "K_D", "V s/K"), ("bias", "bias", "V"))


def _controller_words(text):
    """The controller of a run's metadata (its ``repr``) in words, with its gains."""
    kind = text.split("(", 1)[0]
    words = _KINDS.get(kind, kind or "unknown controller")
    if text in (repr(TABLE_A1_PID), repr(TABLE_A1_P_ONLY)):
        return f"{words} with the gains of Table A.1"
    values = dict(re.findall(r"(\w+)=([-+0-9.eE]+)", text))
    gains = [f"{sym} {float(values[key]):.3g} {unit}" for key, sym, unit in _GAINS
             if key in values and not (key == "bias" and float(values[key]) == 0.0)]
    return f"{words} ({', '.join(gains)})" if gains else words


def run_title(run):
    """A figure title that says in words what was simulated.

    Parameters
    ----------
    run : SimulationResult

    Returns
    -------
    str
        For example ``"Engine test 1, PID with the gains of Table A.1: reduced fidelity,
        two-node thermal model"``.
    """
    meta = run.meta
    profile = meta.get("profile", "")
    what = f"Engine {profile}" if profile.startswith("test ") else f"Profile {profile}"
    details = [f"{meta.get('fidelity', '?')} fidelity",
               _THERMAL.get(meta.get("thermal"), str(meta.get("thermal", "")))]
    if meta.get("delay_cells"):
        details.append(f"transport delay in {meta['delay_cells']} cells")
    return f"{what}, {_controller_words(meta.get('controller', ''))}: {', '.join(details)}"


def _error_panel(ax, t, e):
    """The tracking error, scaled to the closed loop (from the first time ``T_e`` reaches the
    set point): the cold start's tens of kelvin would flatten the part worth reading."""
    ax.plot(t, e, color="tab:brown")
    ax.axhline(0.0, color="k", lw=0.6)
    reached = np.flatnonzero(e >= 0.0)
    if reached.size:
        lim = max(1.0, 1.15 * float(np.max(np.abs(e[reached[0]:]))))
        ax.set_ylim(-lim, lim)
        if e.min() < -lim:
            ax.text(0.01, 0.88, f"warm-up off scale (from {e.min():.0f} K)", fontsize=7,
                    transform=ax.transAxes)


def plot_run(run, title=None):
    """Six panels: temperatures, valve opening, speeds, heat input, valve voltage, error.

    Each panel has one unit, so the heat input [kW], the valve voltage [V] and the tracking
    error [K] each get their own axis.

    Parameters
    ----------
    run : SimulationResult
    title : str, optional
        Figure title; :func:`run_title` by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(6, 1, figsize=(8, 12), sharex=True, constrained_layout=True)
    t = run.t
    ax[0].plot(t, run["T_e_K"] - _C, label="engine $T_e$")
    ax[0].plot(t, run["T_r_K"] - _C, label="radiator outlet $T_r$")
    ax[0].plot(t, run["T_ref_K"] - _C, "k--", lw=0.8, label="set point")
    ax[0].set_ylabel("temperature [°C]")
    ax[0].legend(loc="lower right")
    ax[1].plot(t, 100 * run["phi"], color="tab:green")
    ax[1].set_ylabel("thermostat\nopening [%]")
    ax[2].plot(t, run["omega_e_rpm"], label="engine")
    ax[2].plot(t, run["omega_fan_rpm"], label="fan")
    ax[2].set_ylabel("speed [rpm]")
    ax[2].legend(loc="upper left")
    ax[3].plot(t, run["Q_in_kW"], color="tab:red")
    ax[3].set_ylabel("heat input\n$Q_{in}$ [kW]")
    ax[4].plot(t, run["V_f_V"], color="tab:purple", lw=0.8)
    ax[4].set_ylabel("valve voltage\n$V_f$ [V]")
    _error_panel(ax[5], t, run["e_K"])
    ax[5].set_ylabel("tracking error\n$T_e - T_{ref}$ [K]")
    ax[5].set_xlabel("time [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
    fig.suptitle(title or run_title(run), fontsize=9)
    return fig


def plot_comparison(runs, signal, labels, ylabel, title=None, offset=0.0):
    """One signal of several runs on one axis (e.g. PID against P-only).

    Parameters
    ----------
    runs : sequence of SimulationResult
    signal : str
        Column name.
    labels : sequence of str
    ylabel : str
        Axis label with unit.
    title : str, optional
    offset : float
        Subtracted from the signal (``273.15`` to plot kelvin columns in °C).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
    for run, label in zip(runs, labels):
        ax.plot(run.t, run[signal] - offset, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.legend()
    if title:
        ax.set_title(title, fontsize=9)
    return fig
