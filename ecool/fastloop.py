"""Compiled closed loop of the reduced fidelity: fixed-step RK4 in one step function.

The adaptive, event-exact path of :func:`ecool.simulate.simulate` is the reference. This
module integrates the same equations for the reduced, two-node plant of the thesis
configuration, for sweeps over thousands of controllers and for sliders that re-simulate at
once; its step also takes the DAQ ticks of :class:`ecool.rig.TestCell` (``_held_steps``,
with a variant for the plant's transport cells, ``_held_cell_steps``, which
:mod:`ecool.rigloop` runs with the ``held_*`` tuples below). State
``(T_e, T_r, T_w, T_p, E_in, E_out, E_hyd, I_e, e_filt)``, the layout of
:class:`ecool.plant.Plant` followed by the PID's states:

* engine, eq. (2.1): :math:`C_e \\dot T_e = Q_{in} - c_{pc} \\dot m_c \\phi (T_e - T_r)`;
* radiator, eq. (2.2) with the air terms on :math:`T_r - T_\\infty` (model reference):
  :math:`C_r \\dot T_r = c_{pc} \\dot m_c \\phi (T_e - T_r) - \\epsilon c_{pa} \\rho_a A_{rad}
  (k_{fan} \\omega_{fan} + V) (T_r - T_\\infty)`;
* thermostat: wax lag (assumption A.1) :math:`\\tau \\dot T_w = T_e - T_w`, play as a
  dead-zone relaxation :math:`\\tau_p \\dot T_p = dz_h(T_w - T_p)`, opening eq. (2.3) on
  :math:`T_p`;
* fan drive, quasi-steady: :math:`\\omega_{fan}(V_f)` and :math:`P_L Q_L (V_f)` from the
  steady state of eq. (2.10)-(2.17), tabulated once by
  :func:`ecool.hydraulics.steady_drive_map` and interpolated by the same PCHIP as the
  reference plant;
* controller (Appendix C, Table A.1): PID :math:`u = K_P e + K_I I + K_D (e - e_f)/t_f` with
  a first-order derivative filter and clamping anti-windup (the integrator holds while the
  output is saturated and the error drives it further), or P-only :math:`u = b + K_P e`,
  or the LQR state feedback of :class:`ecool.linearize.StateFeedback` (thesis future work a,
  Section 4.2) :math:`u = V_f^* - k_e (T_e - T_e^*) - k_r (T_r - T_r^*)`; each limited to its
  output range, the 0-10 V of the DAC;
* energy quadratures: :math:`\\dot E_{in} = Q_{in}`, :math:`\\dot E_{out} = Q_{air}`,
  :math:`\\dot E_{hyd} = P_L Q_L` (the integrand of eq. 2.19).

``Q_in`` and ``m_c`` come from :func:`ecool.engine.heat_input` and
:func:`ecool.engine.coolant_flow` evaluated at every profile breakpoint: both maps are affine
in the engine speed and the profile is linear between breakpoints, so the linear
interpolation between those values is exact, and any check those functions make on the speed
applies here too.

Steps are of equal length inside each interval between profile breakpoints, at most
``max_step``: no step straddles a breakpoint, where the inputs jump. Output samples between
step ends are the cubic Hermite interpolants of the steps (end states and derivatives,
fourth-order accurate as RK4 is; the derivative at a step's end is the first stage of the
next), so the step is not tied to the output period. The clamp, the play's dead zone and the
thermostat's corners are kinks, which RK4 crosses at first order; a step that ends on another
side of any kink than it started is redone in 8 substeps, which shrinks that error some
sixty-fold at the cost of a few hundred extra steps per run. ``MAX_STEP`` is the longest
step that keeps every Table A.2 test within ``ecool.validation.COMPILED_TOLERANCE_K`` of the
reference; the errors are in ``docs/validation.md`` (``ecool validate``).

Plant faults (``ecool.faults.PLANT_KINDS``, the thesis's future work (d), Section 4.2): from
the onset on, the plant tuple and fan tables of :func:`held_plant`, as the test cell uses
them: a ``thermostat_stuck`` valve sends the fraction ``opening`` of the pump flow to the
radiator whatever eq. (2.3) says (its band moved to ``-inf``; the wax and play states still
follow ``T_e``), a ``fan_stopped`` fan stands still and draws no hydraulic power (fan tables
of zeros: eq. (2.2) keeps its ram-air term only). The onset is a breakpoint of the
segments, so the step before it ends on it and none straddles it; the state, the
controller's included, carries on across it, and the derivatives are taken afresh there.
Sensor faults act on :class:`ecool.rig.TestCell` and have no place here.

Without numba (a browser kernel, say) the same functions run as plain Python: the same
arithmetic, the same results, about a hundred times slower.
"""

import dataclasses
import math
import time
from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

from .controllers import PID, POnly
from .engine import coolant_flow, heat_input
from .faults import FaultyPlant, with_breakpoint
from .hydraulics import steady_drive_map
from .linearize import StateFeedback
from .parameters import PlantParameters
from .plant import Plant

try:
    import numba
except ImportError:          # the fallback: plain Python, identical arithmetic
    numba = None

__all__ = ["COMPILED", "MAX_STEP", "STATE_NAMES", "OUTPUT_NAMES", "controller_vector",
           "held_cells", "held_plant", "held_segments", "held_voltage", "integrate",
           "plant_states", "run_metrics", "sample_times", "fan_tables", "set_threads", "threads"]

COMPILED = numba is not None
MAX_STEP = 1.0      # s: RK4 step; error against the reference in docs/validation.md
STATE_NAMES = ("T_e", "T_r", "T_w", "T_p", "E_in", "E_out", "E_hyd", "I_e", "e_filt")
OUTPUT_NAMES = STATE_NAMES + ("V_f", "omega_fan", "P_hyd")
_N_STATE = len(STATE_NAMES)
_N_OUT = len(OUTPUT_NAMES)
_N_METRICS = 6
_EPS_T = 1e-9       # s: two times this close are one instant
_SUBSTEPS = 8       # RK4 substeps of a step that crosses a kink
# Fields of PlantParameters that the steady fan map does not read (thermal, thermostat and
# engine-map values): the map is cached on the others, so a slider that moves the
# hysteresis or the set point does not rebuild it. A test checks that each leaves it unchanged.
_NOT_IN_FAN_MAP = ("C_e", "C_r", "c_pc", "c_pa", "eps_fan", "rho_a", "rho_c", "A_rad", "V_rad",
                   "T_inf", "T_low", "T_high", "psi", "tau_thermostat", "hysteresis",
                   "tau_play", "q_in_0", "q_in_1", "load_heat_ratio", "k_coolant", "k_fan_air")


def _jit(parallel=False, inline=False):
    """numba's ``njit`` cached to disk, or the function itself without numba.

    ``inline``: numba inlines the function into its callers (in numba's IR), so that LLVM
    optimises the step as one function and keeps the state tuples in registers; called
    across functions, a step took twice as long. Only the step itself (``_rk4`` and what it
    calls) is inlined: inlining the sampling and kink helpers too took test 1 from 0.93 to
    0.75 ms but the first compile in a fresh environment from 23 to 40 s of CPU, which a
    student pays at the first compiled simulation (none inlined: 9 s, 2.1 ms)."""
    def wrap(fn):
        if numba is None:
            return fn
        opts = {"parallel": parallel, "inline": "always" if inline else "never"}
        try:
            return numba.njit(cache=True, **opts)(fn)
        except RuntimeError:    # no writable cache folder (read-only install, no home)
            return numba.njit(**opts)(fn)
    return wrap


_prange = numba.prange if numba is not None else range


# --- the model: one right-hand side, one RK4 step ------------------------------------------
# Scalars travel as tuples, which numba passes by value: with arrays, every call of the
# right-hand side paid for reference counts, and the run took twice as long.
# Divisions are taken once, as reciprocals, out of the inner loop.
# Plant tuple c: 0 1/C_e, 1 1/C_r, 2 c_pc, 3 air = eps c_pa rho_a A_rad, 4 k_fan_air, 5 T_inf,
# 6 T_low, 7 T_high, 8 psi, 9 1/tau_thermostat, 10 hysteresis, 11 1/tau_play, 12 t_ref,
# 13 psi/(T_high - T_low).
# Controller tuple k (in the kernel): 0 kind (1 PID, 0 P-only), 1 kp, 2 ki, 3 kd/t_f, 4 1/t_f,
# 5 u_min, 6 u_max, 7 anti-windup (1/0), 8 bias (controller_vector has kd and t_f). Kind 2,
# state feedback, in the same nine slots (so that every kind is one compiled signature, and a
# sweep can mix them): 1 k_e, 2 k_r, 3 T_e* (t_f = 1, so that kd/t_f is T_e* exactly),
# 5 u_min, 6 u_max, 7 T_r*, 8 V_f*.
# Segment rows: (t0, t1, Q_in(t0), dQ_in/dt, m_c(t0), dm_c/dt, V(t0), dV/dt).
# Fan tables: uniform voltage grid x0 + j dx, PCHIP coefficients.

@_jit(inline=True)
def _fan(u, x0, dx, c_omega, c_power):
    """Fan speed [rad/s] and hydraulic power [W] at ``u``: the PCHIP pieces of the steady map,
    clamped to the grid as ``MonotoneCubic`` is."""
    n = c_omega.shape[0]
    if u <= x0:
        return c_omega[0, 3], c_power[0, 3]
    j = int((u - x0) / dx)
    if j >= n:
        j = n - 1
        d = dx
    else:
        d = u - (x0 + j * dx)
    omega = ((c_omega[j, 0] * d + c_omega[j, 1]) * d + c_omega[j, 2]) * d + c_omega[j, 3]
    power = ((c_power[j, 0] * d + c_power[j, 1]) * d + c_power[j, 2]) * d + c_power[j, 3]
    return omega, power


@_jit(inline=True)
def _raw_output(y, c, k):
    """Controller output [V] at state ``y`` before the limits: the PID or P-only law of
    Appendix C, Table A.1, or the state feedback of ``ecool.linearize.StateFeedback.output``
    (thesis future work a), in its operations and their order."""
    if k[0] == 2.0:
        return k[8] - k[1] * (y[0] - k[3]) - k[2] * (y[1] - k[7])
    e = y[0] - c[12]
    if k[0] == 1.0:
        return k[1] * e + k[2] * y[7] + k[3] * (e - y[8])
    return k[8] + k[1] * e


@_jit(inline=True)
def _clamps(k):
    """Whether the controller holds its integrator while saturated: a PID with anti-windup
    (slot 7 is T_r* for state feedback)."""
    return k[0] == 1.0 and k[7] == 1.0


@_jit(inline=True)
def _output(y, c, k):
    """Controller output [V], limited as ``StateFeedback.saturate`` and the DAC, and the
    integrator rate (clamped) at state ``y``."""
    e = y[0] - c[12]
    raw = _raw_output(y, c, k)
    u = min(max(raw, k[5]), k[6])
    held = _clamps(k) and ((raw < k[5] and e < 0.0) or (raw > k[6] and e > 0.0))
    return u, (0.0 if held else e)


@_jit(inline=True)
def _rhs(y, q_in, m_c, v, c, k, x0, dx, c_omega, c_power):
    """Closed-loop derivatives, eq. (2.1)-(2.3), A.1, the play, the PID (module docstring)."""
    t_e, t_r, t_w, t_p = y[0], y[1], y[2], y[3]
    if t_p <= c[6]:                          # eq. (2.3) on the play output
        phi = 0.0
    elif t_p >= c[7]:
        phi = c[8]
    else:
        phi = c[13] * (t_p - c[6])
    u, rate_i = _output(y, c, k)
    omega, power = _fan(u, x0, dx, c_omega, c_power)
    g = c[2] * m_c * phi * (t_e - t_r)
    q_air = c[3] * (t_r - c[5]) * (c[4] * max(omega, 0.0) + v)
    gap = t_w - t_p
    h = c[10]
    return ((q_in - g) * c[0],                                 # eq. (2.1)
            (g - q_air) * c[1],                                # eq. (2.2)
            (t_e - t_w) * c[9],                                # assumption A.1
            (gap - h if gap > h else gap + h if gap < -h else 0.0) * c[11],   # play
            q_in, q_air, power,                                # E_in, E_out, E_hyd (2.19)
            rate_i, (t_e - c[12] - y[8]) * k[4])


@_jit(inline=True)
def _axpy(y, a, d):
    """``y + a d`` on the 9-state tuple."""
    return (y[0] + a * d[0], y[1] + a * d[1], y[2] + a * d[2], y[3] + a * d[3],
            y[4] + a * d[4], y[5] + a * d[5], y[6] + a * d[6], y[7] + a * d[7],
            y[8] + a * d[8])


@_jit(inline=True)
def _rk4(y, d1, t, h, seg, c, k, x0, dx, c_omega, c_power):
    """One classical Runge-Kutta step of length ``h`` from ``t``; returns the new state.

    ``d1``: the derivatives at ``(t, y)``, known from the step before (first same as last);
    ``seg``: a segment row (the inputs are linear over it)."""
    f1, f2 = t + 0.5 * h - seg[0], t + h - seg[0]
    q, m, v = seg[2] + seg[3] * f1, seg[4] + seg[5] * f1, seg[6] + seg[7] * f1
    d2 = _rhs(_axpy(y, 0.5 * h, d1), q, m, v, c, k, x0, dx, c_omega, c_power)
    d3 = _rhs(_axpy(y, 0.5 * h, d2), q, m, v, c, k, x0, dx, c_omega, c_power)
    d4 = _rhs(_axpy(y, h, d3), seg[2] + seg[3] * f2, seg[4] + seg[5] * f2,
              seg[6] + seg[7] * f2, c, k, x0, dx, c_omega, c_power)
    y = _axpy(y, h / 6.0, d1)
    y = _axpy(y, h / 3.0, d2)
    y = _axpy(y, h / 3.0, d3)
    return _axpy(y, h / 6.0, d4)


@_jit()
def _rhs_at(y, t, seg, c, k, x0, dx, c_omega, c_power):
    """``_rhs`` at time ``t`` of segment ``seg``."""
    f = t - seg[0]
    return _rhs(y, seg[2] + seg[3] * f, seg[4] + seg[5] * f, seg[6] + seg[7] * f, c, k, x0,
                dx, c_omega, c_power)


@_jit()
def _hermite(ya, da, yb, db, h, s):
    """Cubic Hermite interpolant of a step at ``t_a + s h`` (``0 <= s <= 1``) from the end
    states and derivatives: fourth-order accurate, as the RK4 step is."""
    s2 = s * s
    s3 = s2 * s
    h00, h10 = 2.0 * s3 - 3.0 * s2 + 1.0, (s3 - 2.0 * s2 + s) * h
    h01, h11 = 3.0 * s2 - 2.0 * s3, (s3 - s2) * h
    return (h00 * ya[0] + h10 * da[0] + h01 * yb[0] + h11 * db[0],
            h00 * ya[1] + h10 * da[1] + h01 * yb[1] + h11 * db[1],
            h00 * ya[2] + h10 * da[2] + h01 * yb[2] + h11 * db[2],
            h00 * ya[3] + h10 * da[3] + h01 * yb[3] + h11 * db[3],
            h00 * ya[4] + h10 * da[4] + h01 * yb[4] + h11 * db[4],
            h00 * ya[5] + h10 * da[5] + h01 * yb[5] + h11 * db[5],
            h00 * ya[6] + h10 * da[6] + h01 * yb[6] + h11 * db[6],
            h00 * ya[7] + h10 * da[7] + h01 * yb[7] + h11 * db[7],
            h00 * ya[8] + h10 * da[8] + h01 * yb[8] + h11 * db[8])


@_jit()
def _sample(j, y, t_out, c, k, x0, dx, c_omega, c_power, window, out, acc):
    """Record sample ``j`` (state ``y`` at ``t_out[j]``): the output row, if stored, and the
    window accumulators ``acc`` = (sum |e|, peak |e|, count, E_hyd at t0, its time, E_hyd at
    t1, its time, have t0, have t1)."""
    t = t_out[j]
    e = abs(y[0] - c[12])
    if window[0] <= t <= window[1]:
        acc[0] += e
        acc[1] = max(acc[1], e)
        acc[2] += 1.0
    if acc[7] == 0.0 and t >= window[0]:
        acc[3], acc[4], acc[7] = y[6], t, 1.0
    if acc[8] == 0.0 and t >= window[1]:
        acc[5], acc[6], acc[8] = y[6], t, 1.0
    if out.shape[0] > 0:
        for i in range(_N_STATE):
            out[j, i] = y[i]
        u, _ = _output(y, c, k)
        out[j, 9] = u
        out[j, 10], out[j, 11] = _fan(u, x0, dx, c_omega, c_power)


@_jit()
def _samples_in_step(j, ya, da, yb, db, t_a, h, t_out, c, k, x0, dx, c_omega, c_power, window,
                     out, acc):
    """Record the samples in ``(t_a, t_a + h]``; returns the next sample index."""
    n_out = t_out.shape[0]
    t_b = t_a + h
    while j < n_out and t_out[j] <= t_b + _EPS_T:
        if t_out[j] >= t_b - _EPS_T:
            y = yb
        else:
            y = _hermite(ya, da, yb, db, h, (t_out[j] - t_a) / h)
        _sample(j, y, t_out, c, k, x0, dx, c_omega, c_power, window, out, acc)
        j += 1
    return j


@_jit()
def _regime(y, c, k):
    """Which side of every kink the state is on: thermostat corners (eq. 2.3), the play's
    dead zone, the output limits and, when saturated, the sign of the error (the clamp)."""
    t_p, gap, e = y[3], y[2] - y[3], y[0] - c[12]
    phi_side = 0 if t_p <= c[6] else (2 if t_p >= c[7] else 1)
    play_side = 0 if gap < -c[10] else (2 if gap > c[10] else 1)
    raw = _raw_output(y, c, k)
    u_side = 0 if raw < k[5] else (2 if raw > k[6] else 1)
    clamp_side = 0 if u_side == 1 or not _clamps(k) else (1 if e > 0.0 else 2)
    return phi_side + 3 * play_side + 9 * u_side + 27 * clamp_side


@_jit(inline=True)
def _segment(segs, s, max_step):
    """Row ``s`` of the segments as a tuple, its number of steps of at most ``max_step`` and
    their length (0 steps for a segment shorter than ``_EPS_T``)."""
    seg = (segs[s, 0], segs[s, 1], segs[s, 2], segs[s, 3], segs[s, 4], segs[s, 5],
           segs[s, 6], segs[s, 7])
    if seg[0] >= seg[1] - _EPS_T:
        return seg, 0, 0.0
    n_steps = int(math.ceil((seg[1] - seg[0]) / max_step - 1e-12))
    return seg, n_steps, (seg[1] - seg[0]) / n_steps


@_jit()
def _run(segs, t_out, max_step, c, kv, x0, dx, c_omega, c_power, window, out, metrics,
         s_fault, faulty):
    """Integrate one run over the segments, sampling at ``t_out``.

    ``out`` (``len(t_out)`` x 12, or 0 rows) receives the samples of ``OUTPUT_NAMES``;
    ``metrics`` receives, over the samples inside ``window`` = ``(t0, t1)``: mean and peak of
    ``|e|``, and the hydraulic energy between the first samples at or after ``t0`` and
    ``t1`` (the rule of ``SimulationResult.mean_hydraulic_power``) with their times, and
    the number of RK4 steps. Samples between step ends are the steps' Hermite interpolants.
    From segment ``s_fault`` on (``segs.shape[0]``: never) the plant is ``faulty``,
    ``(c, x0, dx, c_omega, c_power)`` of :func:`held_plant` (module notes, plant faults).
    """
    k = (kv[0], kv[1], kv[2], kv[3] / kv[4], 1.0 / kv[4], kv[5], kv[6], kv[7], kv[8])
    # Every temperature at T_inf (Plant.initial_state); the PID's filter starts on the error,
    # so that there is no derivative kick at t = 0.
    t_inf = c[5]
    y = (t_inf, t_inf, t_inf, t_inf, 0.0, 0.0, 0.0, 0.0, t_inf - c[12])
    n_out = t_out.shape[0]
    acc = np.zeros(9)
    j = 0
    while j < n_out and t_out[j] <= segs[0, 0] + _EPS_T:
        _sample(j, y, t_out, c, k, x0, dx, c_omega, c_power, window, out, acc)
        j += 1
    total_steps = 0
    for s in range(segs.shape[0]):
        if s == s_fault:
            # the onset is this segment's start: the step before ends on it, and the
            # state (the controller's included) carries on into the faulty plant
            c, x0, dx, c_omega, c_power = faulty
        seg, n_steps, h = _segment(segs, s, max_step)
        if n_steps == 0:
            continue
        t = seg[0]
        total_steps += n_steps
        side = _regime(y, c, k)
        d = _rhs_at(y, t, seg, c, k, x0, dx, c_omega, c_power)
        for step in range(n_steps):
            t_step = t + step * h
            y_new = _rk4(y, d, t_step, h, seg, c, k, x0, dx, c_omega, c_power)
            side_new = _regime(y_new, c, k)
            if side_new != side:
                # a kink inside the step: redo it in substeps, so that the first-order
                # error of crossing it shrinks by the square of their number
                sub = h / _SUBSTEPS
                for i in range(_SUBSTEPS):
                    t_sub = t_step + i * sub
                    y_new = _rk4(y, d, t_sub, sub, seg, c, k, x0, dx, c_omega, c_power)
                    d_new = _rhs_at(y_new, t_sub + sub, seg, c, k, x0, dx, c_omega, c_power)
                    j = _samples_in_step(j, y, d, y_new, d_new, t_sub, sub, t_out, c, k, x0,
                                         dx, c_omega, c_power, window, out, acc)
                    y, d = y_new, d_new
                total_steps += _SUBSTEPS
                side = _regime(y, c, k)
            else:
                d_new = _rhs_at(y_new, t_step + h, seg, c, k, x0, dx, c_omega, c_power)
                j = _samples_in_step(j, y, d, y_new, d_new, t_step, h, t_out, c, k, x0, dx,
                                     c_omega, c_power, window, out, acc)
                y, d, side = y_new, d_new, side_new
    if acc[8] == 0.0 and n_out:          # window beyond the last sample: end at the last
        acc[5], acc[6] = y[6], t_out[n_out - 1]
    count = acc[2]
    metrics[0] = acc[0] / count if count else math.nan
    metrics[1] = acc[1] if count else math.nan
    metrics[2] = acc[5] - acc[3]
    metrics[3] = acc[4]
    metrics[4] = acc[6]
    metrics[5] = total_steps


@_jit()
def _held_steps(y, t, n, h, seg, c, k, x0, dx, c_omega, c_power):
    """``n`` RK4 steps of length ``h`` from ``t``, all inside segment ``seg``: the steps of
    one DAQ tick of :class:`ecool.rig.TestCell` (``k``: :func:`held_voltage`)."""
    for i in range(n):
        t_i = t + i * h
        y = _rk4(y, _rhs_at(y, t_i, seg, c, k, x0, dx, c_omega, c_power), t_i, h, seg, c, k,
                 x0, dx, c_omega, c_power)
    return y


# The held step with transport cells (Plant(delay_cells=N)): the state is an array in the
# plant's own layout (T_e, T_r, T_w, T_p, T_cell1..T_cellN, E_hyd), N varies per cell, so no
# fixed tuple holds it. Cell tuple w: 0 1/(C_r - C_cells), 1 N/C_cells.

@_jit()
def _cell_rates(y, dy, q_in, m_c, v, volts, c, w, x0, dx, c_omega, c_power):
    """Derivatives ``dy`` of the plant with transport cells at a held valve voltage (the
    equations of ``Plant.derivatives``):

    * engine, eq. (2.1): :math:`C_e \\dot T_e = Q_{in} - g (T_e - T_r)`,
      :math:`g = c_{pc} \\dot m_c \\phi`;
    * cell ``i`` of ``N`` upwind cells, each of :math:`C_{cells}/N` with
      :math:`C_{cells} = \\rho_c V_{rad} c_{pc}` (model reference, Section 2.5's missing
      delay): :math:`(C_{cells}/N) \\dot T_i = g (T_{i-1} - T_i)`, :math:`T_0 = T_e`;
    * radiator, eq. (2.2) fed by the last cell, its capacity less the cells':
      :math:`(C_r - C_{cells}) \\dot T_r = g (T_N - T_r) - Q_{air}`;
    * thermostat (A.1, the play, eq. 2.3) and :math:`\\dot E_{hyd} = P_L Q_L` as ``_rhs``.
    """
    n = y.shape[0] - 5
    t_e, t_r, t_w, t_p = y[0], y[1], y[2], y[3]
    omega, power = _fan(volts, x0, dx, c_omega, c_power)
    # eq. (2.3) as a clamp of the band's line to [0, psi]; a stuck valve's band at -inf
    # (held_plant) makes the line +inf, so phi is the stuck opening
    g = c[2] * m_c * min(max(c[13] * (t_p - c[6]), 0.0), c[8])
    upstream = t_e
    for i in range(4, 4 + n):
        dy[i] = g * (upstream - y[i]) * w[1]
        upstream = y[i]
    q_air = c[3] * (t_r - c[5]) * (c[4] * max(omega, 0.0) + v)
    gap = t_w - t_p
    h = c[10]
    dy[0] = (q_in - g * (t_e - t_r)) * c[0]                   # eq. (2.1)
    dy[1] = (g * (upstream - t_r) - q_air) * w[0]             # eq. (2.2) after the cells
    dy[2] = (t_e - t_w) * c[9]                                 # assumption A.1
    dy[3] = (gap - h if gap > h else gap + h if gap < -h else 0.0) * c[11]   # play
    dy[4 + n] = power                                          # E_hyd (2.19)


@_jit()
def _cell_stage(y, a, d, z):
    """``z = y + a d`` on arrays (an RK4 stage's state)."""
    for i in range(y.shape[0]):
        z[i] = y[i] + a * d[i]


@_jit()
def _held_cell_steps(y, t, n, h, seg, volts, c, w, x0, dx, c_omega, c_power):
    """``n`` RK4 steps of length ``h`` from ``t`` inside segment ``seg`` of the plant with
    transport cells (``_cell_rates``), the voltage held; returns a new state array."""
    y = y.copy()
    k1, k2, k3, k4, z = (np.empty_like(y), np.empty_like(y), np.empty_like(y),
                         np.empty_like(y), np.empty_like(y))
    for step in range(n):
        f0 = t + step * h - seg[0]
        f1, f2 = f0 + 0.5 * h, f0 + h
        _cell_rates(y, k1, seg[2] + seg[3] * f0, seg[4] + seg[5] * f0, seg[6] + seg[7] * f0,
                    volts, c, w, x0, dx, c_omega, c_power)
        _cell_stage(y, 0.5 * h, k1, z)
        _cell_rates(z, k2, seg[2] + seg[3] * f1, seg[4] + seg[5] * f1, seg[6] + seg[7] * f1,
                    volts, c, w, x0, dx, c_omega, c_power)
        _cell_stage(y, 0.5 * h, k2, z)
        _cell_rates(z, k3, seg[2] + seg[3] * f1, seg[4] + seg[5] * f1, seg[6] + seg[7] * f1,
                    volts, c, w, x0, dx, c_omega, c_power)
        _cell_stage(y, h, k3, z)
        _cell_rates(z, k4, seg[2] + seg[3] * f2, seg[4] + seg[5] * f2, seg[6] + seg[7] * f2,
                    volts, c, w, x0, dx, c_omega, c_power)
        for i in range(y.shape[0]):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return y


@_jit(parallel=True)
def _run_many(segs, t_out, max_step, c, ks, x0, dx, c_omega, c_power, window, metrics):
    """``_run`` for every controller row of ``ks``, in parallel, metrics only."""
    empty = np.empty((0, _N_OUT))
    for r in _prange(ks.shape[0]):
        k = (ks[r, 0], ks[r, 1], ks[r, 2], ks[r, 3], ks[r, 4], ks[r, 5], ks[r, 6], ks[r, 7],
             ks[r, 8])
        _run(segs, t_out, max_step, c, k, x0, dx, c_omega, c_power, window, empty, metrics[r],
             segs.shape[0], (c, x0, dx, c_omega, c_power))


# --- set-up in Python ------------------------------------------------------------------------

_THESIS = PlantParameters()
_FAN_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParameters)
                    if f.name not in _NOT_IN_FAN_MAP)


def _fan_key(p):
    # the values the map reads: a tuple, cheap to build and to hash (a slider's update
    # builds it once; replacing fields of the dataclass validates every one of them)
    return tuple(getattr(p, f) for f in _FAN_FIELDS)


@lru_cache(maxsize=8)
def _tables_for(key):
    table = steady_drive_map(_THESIS.replace(**dict(zip(_FAN_FIELDS, key))))
    v = table["v_f"]
    steps = np.diff(v)
    if not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
        raise ValueError("the steady fan map must be tabulated on a uniform voltage grid")
    # The same PCHIP as the reference plant (ecool.plant builds MonotoneCubic on this table).
    coef = [np.ascontiguousarray(PchipInterpolator(v, y).c.T)
            for y in (table["omega_fan"], table["load_pressure"] * table["flow"])]
    for c in coef:
        c.setflags(write=False)
    return float(v[0]), float(steps[0]), coef[0], coef[1]


def fan_tables(params=None):
    """The steady fan map as PCHIP coefficients on its uniform voltage grid.

    Tabulated once per set of drive parameters from :func:`ecool.hydraulics.steady_drive_map`
    (the reference plant's table), then cached.

    Parameters
    ----------
    params : PlantParameters, optional
        Default: the thesis values.

    Returns
    -------
    x0, dx : float
        First voltage and grid step [V].
    omega_coef, power_coef : numpy.ndarray
        ``(n, 4)`` cubic coefficients (highest power first) of ``omega_fan`` [rad/s] and of
        ``P_L Q_L`` [W] on each interval.
    """
    return _tables_for(_fan_key(params or _THESIS))


def _plant_tuple(p, t_ref):
    return (1.0 / p.C_e, 1.0 / p.C_r, p.c_pc, p.eps_fan * p.c_pa * p.rho_a * p.A_rad,
            p.k_fan_air, p.T_inf, p.T_low, p.T_high, p.psi, 1.0 / p.tau_thermostat,
            p.hysteresis, 1.0 / p.tau_play, float(t_ref), p.psi / (p.T_high - p.T_low))


def controller_vector(controller):
    """The controller as the kernel's parameter vector.

    Parameters
    ----------
    controller : PID or POnly or StateFeedback
        A :class:`ecool.linearize.StateFeedback` itself (a subclass may change its law) with
        two finite gains and a finite operating point.

    Returns
    -------
    numpy.ndarray
        ``(kind, kp, ki, kd, t_f, u_min, u_max, anti_windup, bias)``; for state feedback
        ``(2, k_e, k_r, T_e*, 1, u_min, u_max, T_r*, V_f*)`` (module notes).

    Raises
    ------
    ValueError
        For any other controller (those run on the adaptive path only), or state feedback
        whose gain is not two finite numbers or whose operating point is not finite.
    """
    if isinstance(controller, PID):
        return np.array([1.0, controller.kp, controller.ki, controller.kd, controller.t_f,
                         controller.u_min, controller.u_max, float(controller.anti_windup), 0.0])
    if isinstance(controller, POnly):
        return np.array([0.0, controller.kp, 0.0, 0.0, 1.0, controller.u_min, controller.u_max,
                         0.0, controller.bias])
    if type(controller) is StateFeedback:
        return _feedback_vector(controller)
    raise ValueError(f"the compiled loop runs PID, POnly and StateFeedback controllers; got "
                     f"{type(controller).__name__} (use the adaptive path)")


def _feedback_vector(controller):
    """``controller_vector`` of a ``StateFeedback``, its gain and operating point checked."""
    gain = _finite(lambda: controller.gain, 2)
    if gain is None:
        raise ValueError(f"StateFeedback gain must be two finite numbers (k_e, k_r) [V/K] for "
                         f"the compiled loop; got {controller.gain!r}")
    op = controller.op
    point = _finite(lambda: (op.T_e, op.T_r, op.v_f), 3)
    if point is None:
        raise ValueError(f"StateFeedback op must hold finite T_e, T_r [K] and v_f [V] for the "
                         f"compiled loop; got {op!r}")
    return np.array([2.0, gain[0], gain[1], point[0], 1.0, controller.u_min, controller.u_max,
                     point[1], point[2]])


def _finite(values, n):
    """``values()`` as ``n`` finite floats, or None if it is anything else."""
    try:
        x = np.asarray(values(), dtype=float).reshape(-1)
    except (AttributeError, TypeError, ValueError):
        return None
    return x if x.shape == (n,) and np.all(np.isfinite(x)) else None


def _segments(profile, t_end, p, load_torque):
    rows = []
    for t0, t1, w0, w1, v0, v1 in profile.segments(t_end):
        q0, m0 = heat_input(w0, p, load_torque), coolant_flow(w0, p)
        q1, m1 = heat_input(w1, p, load_torque), coolant_flow(w1, p)
        # The interpolation below is exact only for maps affine in the speed: check it at
        # the midpoint, so that a changed engine map fails here instead of drifting.
        w_mid = 0.5 * (w0 + w1)
        for name, mid, a, b in (("heat_input", heat_input(w_mid, p, load_torque), q0, q1),
                                ("coolant_flow", coolant_flow(w_mid, p), m0, m1)):
            if not math.isclose(mid, 0.5 * (a + b), rel_tol=1e-9, abs_tol=1e-9):
                raise ValueError(f"the compiled loop needs ecool.engine.{name} affine in the "
                                 f"engine speed; it is not over {t0!r}-{t1!r} s")
        span = t1 - t0
        rows.append((t0, t1, q0, (q1 - q0) / span, m0, (m1 - m0) / span, v0, (v1 - v0) / span))
    return np.array(rows, dtype=float).reshape(-1, 8)


def _check_step(max_step):
    if isinstance(max_step, bool) or not isinstance(max_step, (int, float)) \
            or not 0 < max_step <= 10.0:
        raise ValueError(f"max_step must be a number of seconds in (0, 10]; got {max_step!r}")
    return float(max_step)


def sample_times(profile, t_end=None, dt_out=1.0):
    """Output sample times of a run, as ``simulate`` samples it.

    Parameters
    ----------
    profile : Profile
    t_end : float, optional
        End time [s]; default ``profile.t_end``.
    dt_out : float
        Sample period [s], > 0.

    Returns
    -------
    numpy.ndarray
        From the profile's start to ``t_end`` [s].

    Raises
    ------
    ValueError
        If ``t_end`` is not after the start or ``dt_out`` is not positive.
    """
    t_start = float(profile.t[0])
    t_end = float(profile.t_end if t_end is None else t_end)
    if not t_end > t_start:
        raise ValueError(f"t_end must be after the profile start {t_start!r} s; got {t_end!r}")
    if isinstance(dt_out, bool) or not isinstance(dt_out, (int, float)) or not dt_out > 0:
        raise ValueError(f"dt_out must be > 0 s; got {dt_out!r}")
    t_out = np.arange(t_start, t_end + 0.5 * dt_out, dt_out)
    return t_out[t_out <= t_end + _EPS_T]


def _setup(profile, params, t_end, dt_out, load_torque, max_step, fault=None):
    p = params or _THESIS
    t_out = sample_times(profile, t_end, dt_out)
    t_end = float(profile.t_end if t_end is None else t_end)
    if fault is not None:       # a breakpoint at the onset: no step straddles it
        fault.check_run(float(t_out[0]), t_end)
        profile = with_breakpoint(profile, fault.onset)
    segs = _segments(profile, t_end, p, load_torque)
    return p, t_out, segs, _plant_tuple(p, profile.t_ref), fan_tables(p), _check_step(max_step)


def integrate(profile, controller, *, params=None, t_end=None, dt_out=1.0, load_torque=0.0,
              max_step=MAX_STEP):
    """Simulate one run of the reduced two-node loop with the compiled step function.

    Parameters
    ----------
    profile : Profile
        Engine speed and ram-air history with set point.
    controller : PID or POnly or StateFeedback
    params : PlantParameters, optional
    t_end : float, optional
        End time [s]; default ``profile.t_end``.
    dt_out : float
        Output sample period [s], > 0.
    load_torque : float
        Engine brake load [N m] for ``Q_in``.
    max_step : float
        Longest RK4 step [s], in (0, 10].

    Returns
    -------
    t : numpy.ndarray
        Sample times [s] (the grid of ``simulate``).
    y : numpy.ndarray
        ``(len(t), 12)`` samples of ``OUTPUT_NAMES``: the states, then the valve voltage
        [V], fan speed [rad/s] and hydraulic power [W].

    Raises
    ------
    ValueError
        For a controller :func:`controller_vector` refuses, or a bad ``t_end``, ``dt_out`` or
        ``max_step``.

    Examples
    --------
    >>> from ecool import engine_test, TABLE_A1_PID
    >>> t, y = integrate(engine_test(1), TABLE_A1_PID)
    >>> len(t), bool(y[-1, 0] > 355.0)
    (2889, True)
    """
    t, y, _ = _integrate(profile, controller, params=params, t_end=t_end, dt_out=dt_out,
                         load_torque=load_torque, max_step=max_step)
    return t, y


def _integrate(profile, controller, *, params=None, t_end=None, dt_out=1.0, load_torque=0.0,
               max_step=MAX_STEP, fault=None):
    k = tuple(float(x) for x in controller_vector(controller))
    p, t_out, segs, c, (x0, dx, c_omega, c_power), h = _setup(profile, params, t_end, dt_out,
                                                             load_torque, max_step, fault)
    healthy = (c, x0, dx, c_omega, c_power)
    s_fault, faulty = _fault_phase(fault, segs, p, profile.t_ref, healthy)
    out = np.empty((len(t_out), _N_OUT))
    metrics = np.empty(_N_METRICS)
    _run(segs, t_out, h, c, k, x0, dx, c_omega, c_power,
         np.array([t_out[0], t_out[-1]]), out, metrics, s_fault, faulty)
    return t_out, out, int(metrics[5])


def _fault_phase(fault, segs, p, t_ref, healthy):
    """The first segment of the faulty plant and that plant as ``_run`` takes it.

    ``(segs.shape[0], healthy)`` without a fault; otherwise the first segment that starts at
    the onset (``_setup`` split the profile there) and ``held_plant`` with the fault of
    ``ecool.faults``: a thermostat stuck at its ``opening`` (``None`` for ``fan_stopped``)
    or the fan at rest."""
    if fault is None:
        return segs.shape[0], healthy
    c, tables = held_plant(p, t_ref, stuck_opening=fault.opening,
                           fan_stopped=fault.kind == "fan_stopped")
    return int(np.searchsorted(segs[:, 0], fault.onset - _EPS_T)), (c,) + tables


def plant_states(plant, controller, profile, *, t_end=None, dt_out=1.0, load_torque=0.0,
                 max_step=None):
    """Samples in the state layout of ``plant`` and ``controller``, for ``simulate``.

    Parameters
    ----------
    plant : Plant or FaultyPlant
        Must be the reduced, two-node plant without transport cells (thesis configuration),
        healthy or with a plant fault of ``ecool.faults`` (module notes, plant faults).
    controller : PID or POnly
        Or a ``StateFeedback``: any controller :func:`controller_vector` takes.
    profile : Profile
    t_end, dt_out, load_torque
        As for :func:`integrate`.
    max_step : float, optional
        As for :func:`integrate`; default ``MAX_STEP``.

    Returns
    -------
    t : numpy.ndarray
        Sample times [s].
    y : numpy.ndarray
        Samples of ``plant.names`` followed by ``controller.state_names``; a faulty plant's
        clock ``t_clock`` is the sample time (its rate is 1 from the profile's start).
    stats : dict
        ``steps`` and ``nfev`` (four right-hand sides per RK4 step), ``wall_s``.

    Raises
    ------
    ValueError
        For any other plant, or a state of the layout this loop does not integrate.
    """
    options = {"fidelity": "reduced", "thermal": "two_node", "delay_cells": 0}
    for name, wanted in options.items():
        if getattr(plant, name) != wanted:
            raise ValueError(f"method='compiled' runs the reduced two-node plant without "
                             f"transport cells; got {name}={getattr(plant, name)!r}")
    if type(plant) not in (Plant, FaultyPlant):
        raise ValueError("method='compiled' runs the thesis configuration only; got "
                         f"{type(plant).__name__}")
    fault = getattr(plant, "fault", None)
    started = time.perf_counter()
    t, y, steps = _integrate(profile, controller, params=plant.params, t_end=t_end,
                             dt_out=dt_out, load_torque=load_torque,
                             max_step=MAX_STEP if max_step is None else max_step, fault=fault)
    wall = time.perf_counter() - started
    columns = dict(zip(OUTPUT_NAMES, y.T))
    if fault is not None:
        columns["t_clock"] = t
    layout = tuple(plant.names) + tuple(controller.state_names)
    missing = [name for name in layout if name not in columns]
    if missing:
        raise ValueError(f"method='compiled' does not integrate the state(s) {missing}")
    return t, np.column_stack([columns[name] for name in layout]), {
        "steps": steps, "nfev": 4 * steps, "njev": 0, "pieces": 0, "mode_switches": 0,
        "wall_s": wall}


def run_metrics(profile, controllers, window, *, params=None, t_end=None, dt_out=1.0,
                load_torque=0.0, max_step=MAX_STEP):
    """Window metrics of many controllers on one profile, in parallel (no trajectories).

    Parameters
    ----------
    profile : Profile
    controllers : numpy.ndarray
        ``(N, 9)`` rows of :func:`controller_vector`.
    window : tuple of float
        ``(t0, t1)`` [s], inside the simulated time.
    params, t_end, dt_out, load_torque, max_step
        As for :func:`integrate`.

    Returns
    -------
    numpy.ndarray
        ``(N, 6)``: mean ``|e|`` [K], peak ``|e|`` [K], hydraulic energy [J] between the
        window's first samples at or after ``t0`` and ``t1``, those two times [s], and the
        number of RK4 steps.
    """
    p, t_out, segs, c, (x0, dx, c_omega, c_power), h = _setup(profile, params, t_end, dt_out,
                                                             load_torque, max_step)
    ks = np.ascontiguousarray(controllers, dtype=float)
    metrics = np.empty((len(ks), _N_METRICS))
    _run_many(segs, t_out, h, c, ks, x0, dx, c_omega, c_power,
              np.asarray(window, dtype=float), metrics)
    return metrics


# --- the test cell's steps (ecool.rig) -------------------------------------------------------

_STOPPED_FAN = np.zeros((1, 4))
_STOPPED_FAN.setflags(write=False)     # read-only like fan_tables': one compiled signature


@_jit(inline=True)
def held_voltage(volts):
    """The kernel's controller tuple for a valve voltage held by the D/A: the P-only law with
    zero gain and bias ``volts``, without output limits (the caller clips its writes).

    Parameters
    ----------
    volts : float
        Valve voltage [V].

    Returns
    -------
    tuple of float
        The converted controller tuple ``_rk4`` takes (module notes).
    """
    return (0.0, 0.0, 0.0, 0.0, 1.0, -math.inf, math.inf, 0.0, float(volts))


def held_plant(params, t_ref, *, stuck_opening=None, fan_stopped=False):
    """The kernel's plant tuple and fan tables, healthy or with a plant fault of
    ``ecool.faults``.

    Parameters
    ----------
    params : PlantParameters
    t_ref : float
        Set point [K] (the kernel's error states use it; a held voltage does not).
    stuck_opening : float, optional
        The valve stuck at this fraction of the flow [-]: eq. (2.3) with its band moved to
        ``-inf``, so that ``phi`` is the stuck value whatever the play output.
    fan_stopped : bool
        The fan at rest and drawing no hydraulic power: fan tables of zeros.

    Returns
    -------
    c : tuple of float
        The plant tuple (module notes).
    tables : tuple
        ``(x0, dx, omega_coef, power_coef)`` as :func:`fan_tables`.
    """
    c = _plant_tuple(params, t_ref)
    if stuck_opening is not None:
        c = c[:6] + (-math.inf, -math.inf, float(stuck_opening)) + c[9:]
    tables = (0.0, 1.0, _STOPPED_FAN, _STOPPED_FAN) if fan_stopped else fan_tables(params)
    return c, tables


def held_segments(profile, params):
    """The profile's segments as kernel rows, the last one held for ever (a test cell runs
    as long as it is advanced).

    Parameters
    ----------
    profile : Profile
    params : PlantParameters

    Returns
    -------
    list of tuple
        One ``(t0, t1, Q_in(t0), dQ_in/dt, m_c(t0), dm_c/dt, V(t0), dV/dt)`` per segment of
        ``profile.segments(math.inf)``.
    """
    return [tuple(float(x) for x in row) for row in _segments(profile, math.inf, params, 0.0)]


def held_cells(plant):
    """The transport cells' tuple of the held step with cells (``_held_cell_steps``).

    Parameters
    ----------
    plant : Plant
        A plant with transport cells (``Plant(delay_cells=N)``, ``N >= 1``), healthy or faulty.

    Returns
    -------
    tuple of float
        ``(1 / (C_r - C_cells), N / C_cells)`` [1/(J/K)]: the reciprocals of the radiator's
        and of one cell's heat capacity as ``Plant.capacities`` gives them (``C_cells`` the
        coolant in the tubes, taken out of ``C_r``).

    Raises
    ------
    ValueError
        For a plant without transport cells.
    """
    if not plant.delay_cells:
        raise ValueError("held_cells needs a plant with transport cells; got delay_cells=0")
    caps = plant.capacities()
    return 1.0 / caps["T_r"], 1.0 / caps["T_cell1"]


def set_threads(n):
    """Use ``n`` threads for :func:`run_metrics` (numba); returns the number in use.

    Raises
    ------
    ValueError
        If ``n`` is not an integer from 1 to the number numba was started with.
    """
    limit = numba.config.NUMBA_NUM_THREADS if numba is not None else 1
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= limit:
        raise ValueError(f"workers must be an integer from 1 to {limit}; got {n!r}")
    if numba is not None:
        numba.set_num_threads(n)
    return n


def threads():
    """Threads :func:`run_metrics` uses now (1 without numba)."""
    return numba.get_num_threads() if numba is not None else 1
