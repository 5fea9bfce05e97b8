"""Compiled closed loop of the full fidelity: multirate, RK4 outside and Rosenbrock inside.

The adaptive, event-exact path of :func:`ecool.simulate.simulate` is the reference and the
default; ``simulate(..., fidelity="full", method="compiled")`` runs this loop instead. It
integrates the equations of :class:`ecool.plant.Plant` at full fidelity, two-node, thesis
configuration, under a PID or P-only controller:

* the slow part, state ``(T_e, T_r, T_w, T_p, E_in, E_out, E_hyd, I_e, e_filt)``: eq.
  (2.1)-(2.3), assumption A.1, the play and the controller of Appendix C, exactly the
  right-hand side of :mod:`ecool.fastloop` (``_rhs``), with the fan speed and the hydraulic
  power taken from the drive below instead of the steady map; classical RK4 on steps of at
  most ``max_step`` aligned with the profile's breakpoints, a step that crosses a kink redone
  in 8 substeps, samples between step ends the steps' cubic Hermite interpolants (all as in
  :mod:`ecool.fastloop`);
* the fast part, the drive ``(i, x, v, P_L, omega_fan)``: eq. (2.10), (2.11), (2.14) with
  the flow-force coefficients of eq. (2.12)-(2.13) tabulated over the voltage (as the
  reference plant does), (2.15)-(2.16) and (2.17) with the fitted fan load; stiff (time
  constants from 0.4 us, the Coulomb term at standstill, to 0.13 s, the spool's spring
  against its damping), so it is integrated by ROS2, the two-stage L-stable Rosenbrock
  method of order 2 (Verwer, Spee, Blom and Hundsdorfer 1999), in ``DRIVE_SUBSTEPS``
  substeps per slow step. The drive's Jacobian is block lower triangular (coil -> spool ->
  pressure and fan), so each stage is solved by substitution through blocks of size 1, 2
  and 2, with no factorisation. ``E_hyd`` (the integrand of eq. 2.19) is the trapezoid rule
  on the substeps.

The drive depends on the slow states only through the valve voltage ``u``. Each slow step
first integrates the drive on a voltage linear in time, from where the last step's voltage
ended to the controller's raw output extrapolated from this step's start (its rate from the
slow derivatives there), limited to the 0-10 V of the DAC; then the slow step reads the fan
speed and power at its stage times from those substeps ("fastest first" multirate). Where
the output the step ends with is more than ``_U_TOL`` off the extrapolated one (the output
bends: a profile step, a saturation), drive and slow step are redone once on the line to
that output. The voltage is continuous in time; the error against the reference is in
``docs/validation.md``.

Without numba the same functions run as plain Python: the same arithmetic, the same results,
about a hundred times slower (measured: the first 2200 s of test 1 in 1.6 s of CPU).

References
----------
Verwer, J. G., Spee, E. J., Blom, J. G. and Hundsdorfer, W. (1999). A second-order
Rosenbrock method applied to photochemical dispersion problems. SIAM J. Sci. Comput. 20(4),
1456-1480.
"""

import math
import time
from functools import lru_cache

import numpy as np
from scipy.interpolate import PchipInterpolator

from .fastloop import (COMPILED, _EPS_T, _SUBSTEPS, _axpy, _fan, _hermite, _jit, _regime, _rhs,
                       _segment, _setup, controller_vector)
from .hydraulics import _OMEGA_EPS, flow_force_coefficients, steady_drive_map
from .parameters import PlantParameters
from .plant import Plant

__all__ = ["COMPILED", "MAX_STEP", "DRIVE_SUBSTEPS", "OUTPUT_NAMES", "integrate", "simulate_full",
           "SampledFullPlant"]

# Slow (RK4) step and drive (ROS2) substeps: the coarsest pair measured that keeps every
# Table A.2 test within ecool.validation.COMPILED_TOLERANCE_K of the reference (the errors
# are in docs/validation.md); at 1 s steps test 5 is 3.3 mK off.
MAX_STEP = 0.5        # s
DRIVE_SUBSTEPS = 4    # per slow step: the drive's step is 1/8 s at the default
_DRIVE_NAMES = ("i_coil", "x_spool", "v_spool", "P_L", "omega_fan")
OUTPUT_NAMES = ("T_e", "T_r", "T_w", "T_p", "E_in", "E_out", "E_hyd", "I_e", "e_filt") \
    + _DRIVE_NAMES + ("V_f", "P_hyd")
_N_OUT = len(OUTPUT_NAMES)
_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)   # ROS2's gamma: L-stable, order 2
_INF = math.inf
_U_TOL = 1e-3   # V: a drive whose voltage ends this far off the step's output is redone


# --- the drive: right-hand side, Jacobian solve, one ROS2 step ------------------------------
# Drive tuple dc: 0 1/L_coil, 1 R_coil, 2 N^2 a mu_0 / (4 l_g m_s), 3 k_val/m_s, 4 b_val/m_s,
# 5 1/m_s, 6 2 beta/V_t, 7 C_d w, 8 P_s, 9 1/rho, 10 C_im, 11 D_m, 12 eta_hm D_m / J,
# 13 T_c/J, 14 1/omega_eps, 15 B/J.
# Drive state z: (i, x, v, P_L, omega). Flow-force tables: PCHIP of k_ff and b_ff on the
# steady map's voltage grid, evaluated by fastloop._fan (a two-table PCHIP, clamped).

@_jit()
def _valve_flow(x, p_l, dc):
    """Q_L = C_d w x sqrt((P_s - P_L)/rho), eq. (2.15), the valve shut for x <= 0 [m^3/s]."""
    return dc[7] * max(x, 0.0) * math.sqrt(max(dc[8] - p_l, 0.0) * dc[9])


@_jit()
def _drive_rhs(z, u, dc, kff, bff):
    """Drive derivatives at voltage ``u`` (eq. 2.10, 2.14, 2.16, 2.17), and the flow Q_L."""
    i, x, v, p_l, w = z[0], z[1], z[2], z[3], z[4]
    q_l = _valve_flow(x, p_l, dc)
    return ((u - i * dc[1]) * dc[0],                                   # eq. (2.10)
            v,
            dc[2] * i * i - (dc[3] + kff * dc[5]) * x - (dc[4] + bff * dc[5]) * v,  # (2.14)
            dc[6] * (q_l - dc[10] * p_l - dc[11] * w),                 # eq. (2.16)
            dc[12] * p_l - dc[13] * math.tanh(w * dc[14]) - dc[15] * w), q_l   # eq. (2.17)


@_jit()
def _drive_solve(z, a, r, dc, kff, bff):
    """``(I - a J) s = r`` for the drive's Jacobian ``J`` at ``z``, by block substitution."""
    i, x, p_l, w = z[0], z[1], z[3], z[4]
    s_i = r[0] / (1.0 + a * dc[1] * dc[0])
    # spool (x, v): [[1, -a], [a (k/m), 1 + a (b/m)]], driven by the coil through dF/di
    j_vx = -(dc[3] + kff * dc[5])
    j_vv = -(dc[4] + bff * dc[5])
    r_v = r[2] + a * 2.0 * dc[2] * i * s_i
    det = (1.0 - a * j_vv) - a * a * j_vx
    s_x = (r[1] * (1.0 - a * j_vv) + a * r_v) / det
    s_v = (r_v + a * j_vx * r[1]) / det
    # load pressure and fan (P_L, omega), driven by the spool through dQ_L/dx
    gap = max(dc[8] - p_l, 0.0)
    root = math.sqrt(gap * dc[9])
    j_px = dc[6] * dc[7] * root if x > 0.0 else 0.0
    j_pp = -dc[6] * dc[10]
    if x > 0.0 and gap > 0.0:
        j_pp -= dc[6] * dc[7] * x * 0.5 * dc[9] / root
    j_pw = -dc[6] * dc[11]
    th = math.tanh(w * dc[14])      # sech^2 = 1 - tanh^2: no overflow at any speed
    j_ww = -(dc[13] * dc[14] * (1.0 - th * th) + dc[15])
    r_p = r[3] + a * j_px * s_x
    m11, m12, m21, m22 = 1.0 - a * j_pp, -a * j_pw, -a * dc[12], 1.0 - a * j_ww
    det = m11 * m22 - m12 * m21
    return (s_i, s_x, s_v, (r_p * m22 - m12 * r[4]) / det, (m11 * r[4] - m21 * r_p) / det)


@_jit()
def _ros2(z, t, h, u0, du, t0, lo, hi, dc, x0, dx, c_kff, c_bff):
    """One ROS2 step of the drive from ``t``; the voltage is ``clip(u0 + du (tau - t0))``.

    Returns the new state and the flow Q_L at its end."""
    u_a = min(max(u0 + du * (t - t0), lo), hi)
    u_b = min(max(u0 + du * (t + h - t0), lo), hi)
    kff, bff = _fan(u_a, x0, dx, c_kff, c_bff)
    a = _GAMMA * h
    f_a, _ = _drive_rhs(z, u_a, dc, kff, bff)
    dudt = (u_b - u_a) / h          # the coil's explicit time dependence
    ft = dudt * dc[0]
    k1 = _drive_solve(z, a, (f_a[0] + a * ft, f_a[1], f_a[2], f_a[3], f_a[4]), dc, kff, bff)
    z1 = (z[0] + h * k1[0], z[1] + h * k1[1], z[2] + h * k1[2], z[3] + h * k1[3],
          z[4] + h * k1[4])
    kff_b, bff_b = _fan(u_b, x0, dx, c_kff, c_bff)
    f_b, _ = _drive_rhs(z1, u_b, dc, kff_b, bff_b)
    k2 = _drive_solve(z, a, (f_b[0] - a * ft - 2.0 * k1[0], f_b[1] - 2.0 * k1[1],
                             f_b[2] - 2.0 * k1[2], f_b[3] - 2.0 * k1[3],
                             f_b[4] - 2.0 * k1[4]), dc, kff, bff)
    z_new = (z[0] + h * (1.5 * k1[0] + 0.5 * k2[0]), z[1] + h * (1.5 * k1[1] + 0.5 * k2[1]),
             z[2] + h * (1.5 * k1[2] + 0.5 * k2[2]), z[3] + h * (1.5 * k1[3] + 0.5 * k2[3]),
             z[4] + h * (1.5 * k1[4] + 0.5 * k2[4]))
    return z_new, _valve_flow(z_new[1], z_new[3], dc)


@_jit()
def _drive_over(z, t, h, n, u0, du, lo, hi, dc, x0, dx, c_kff, c_bff, buf):
    """Integrate the drive over ``[t, t + h]`` in ``n`` ROS2 substeps; ``buf[m]`` gets the
    state, the voltage and the energy (trapezoid of P_L Q_L from ``t``) after substep m."""
    hd = h / n
    power = z[3] * _valve_flow(z[1], z[3], dc)
    energy = 0.0
    buf[0, 0], buf[0, 1], buf[0, 2], buf[0, 3], buf[0, 4] = z[0], z[1], z[2], z[3], z[4]
    buf[0, 5], buf[0, 6], buf[0, 7] = min(max(u0, lo), hi), energy, power
    for m in range(n):
        z, q_l = _ros2(z, t + m * hd, hd, u0, du, t, lo, hi, dc, x0, dx, c_kff, c_bff)
        p_new = z[3] * q_l
        energy += 0.5 * hd * (power + p_new)
        power = p_new
        buf[m + 1, 0], buf[m + 1, 1], buf[m + 1, 2] = z[0], z[1], z[2]
        buf[m + 1, 3], buf[m + 1, 4] = z[3], z[4]
        buf[m + 1, 5] = min(max(u0 + du * (m + 1) * hd, lo), hi)
        buf[m + 1, 6], buf[m + 1, 7] = energy, power
    return z


@_jit()
def _buf_at(buf, t0, hd, n, tau, col):
    """Column ``col`` of the substep buffer at ``tau``, linear between substep ends."""
    s = (tau - t0) / hd
    m = int(s)
    if m >= n:
        return buf[n, col]
    if m < 0:
        return buf[0, col]
    f = s - m
    return buf[m, col] + f * (buf[m + 1, col] - buf[m, col])


# --- the slow part: fastloop's right-hand side with the drive's fan speed -------------------

@_jit()
def _slow_rhs(y, tau, seg, c, k, buf, t0, hd, n, om_tab, pw_tab):
    """``fastloop._rhs`` at ``tau`` with omega_fan and P_L Q_L read from the drive substeps:
    handed over as one-row maps, which ``_fan`` returns for any voltage below ``+inf``."""
    om_tab[0, 3] = _buf_at(buf, t0, hd, n, tau, 4)
    pw_tab[0, 3] = _buf_at(buf, t0, hd, n, tau, 7)
    f = tau - seg[0]
    return _rhs(y, seg[2] + seg[3] * f, seg[4] + seg[5] * f, seg[6] + seg[7] * f, c, k, _INF,
                1.0, om_tab, pw_tab)


@_jit()
def _rk4_slow(y, d1, t, h, seg, c, k, buf, t0, hd, n, om_tab, pw_tab):
    """One RK4 step of the slow states with the drive's fan speed at the stage times."""
    d2 = _slow_rhs(_axpy(y, 0.5 * h, d1), t + 0.5 * h, seg, c, k, buf, t0, hd, n, om_tab,
                   pw_tab)
    d3 = _slow_rhs(_axpy(y, 0.5 * h, d2), t + 0.5 * h, seg, c, k, buf, t0, hd, n, om_tab,
                   pw_tab)
    d4 = _slow_rhs(_axpy(y, h, d3), t + h, seg, c, k, buf, t0, hd, n, om_tab, pw_tab)
    # E_hyd from the drive's own quadrature (its substeps resolve the power's transients)
    e_hyd = y[6] + _buf_at(buf, t0, hd, n, t + h, 6) - _buf_at(buf, t0, hd, n, t, 6)
    y = _axpy(y, h / 6.0, d1)
    y = _axpy(y, h / 3.0, d2)
    y = _axpy(y, h / 3.0, d3)
    y = _axpy(y, h / 6.0, d4)
    return (y[0], y[1], y[2], y[3], y[4], y[5], e_hyd, y[7], y[8])


@_jit()
def _record(j, t_out, y, buf, t0, hd, n, out):
    """Sample ``j``: slow state ``y``, the drive interpolated from the substeps."""
    for i in range(9):
        out[j, i] = y[i]
    tau = t_out[j]
    for i in range(5):
        out[j, 9 + i] = _buf_at(buf, t0, hd, n, tau, i)
    out[j, 14] = _buf_at(buf, t0, hd, n, tau, 5)
    out[j, 15] = _buf_at(buf, t0, hd, n, tau, 7)


@_jit()
def _samples_in(j, ya, da, yb, db, t_a, h, t_out, buf, t0, hd, n, out):
    """Record the samples in ``(t_a, t_a + h]``; returns the next sample index."""
    t_b = t_a + h
    while j < t_out.shape[0] and t_out[j] <= t_b + _EPS_T:
        if t_out[j] >= t_b - _EPS_T:
            y = yb
        else:
            y = _hermite(ya, da, yb, db, h, (t_out[j] - t_a) / h)
        _record(j, t_out, y, buf, t0, hd, n, out)
        j += 1
    return j


@_jit()
def _raw_output(y, c, k):
    """Controller output before the 0-10 V limits [V] (as ``fastloop._output``)."""
    e = y[0] - c[12]
    if k[0] == 1.0:
        return k[1] * e + k[2] * y[7] + k[3] * (e - y[8])
    return k[8] + k[1] * e


@_jit()
def _raw_rate(d, k):
    """Time derivative of ``_raw_output`` [V/s] from the slow derivatives ``d``."""
    if k[0] == 1.0:
        return k[1] * d[0] + k[2] * d[7] + k[3] * (d[0] - d[8])
    return k[1] * d[0]


@_jit()
def _run(segs, t_out, max_step, n_sub, c, kv, dc, x0, dx, c_kff, c_bff, out):
    """Integrate one run over the segments; ``out`` gets the samples of ``OUTPUT_NAMES``.
    Returns the number of slow steps (kink substeps included), of drive substeps and of
    slow right-hand sides."""
    k = (kv[0], kv[1], kv[2], kv[3] / kv[4], 1.0 / kv[4], kv[5], kv[6], kv[7], kv[8])
    t_inf = c[5]
    y = (t_inf, t_inf, t_inf, t_inf, 0.0, 0.0, 0.0, 0.0, t_inf - c[12])
    z = (0.0, 0.0, 0.0, 0.0, 0.0)
    buf = np.zeros((n_sub + 1, 8))
    om_tab = np.zeros((1, 4))
    pw_tab = np.zeros((1, 4))
    u_end = _raw_output(y, c, k)
    buf[:, 5] = min(max(u_end, k[5]), k[6])
    n_out = t_out.shape[0]
    j = 0
    while j < n_out and t_out[j] <= segs[0, 0] + _EPS_T:
        _record(j, t_out, y, buf, segs[0, 0], 1.0, n_sub, out)
        j += 1
    total = 0
    drive = 0
    redone = 0
    calls = 0
    for s in range(segs.shape[0]):
        seg, n_steps, h = _segment(segs, s, max_step)
        if n_steps == 0:
            continue
        t = seg[0]
        hd = h / n_sub
        total += n_steps
        drive += n_steps * n_sub
        for step in range(n_steps):
            t_step = t + step * h
            # the drive first, on the voltage extrapolated from the step's start
            # (the rates of T_e and of the controller states do not depend on the drive)
            d = _slow_rhs(y, t_step, seg, c, k, buf, t_step, hd, 0, om_tab, pw_tab)
            # continuous in time: from where the last step's voltage ended to the voltage
            # extrapolated from this step's start
            target = _raw_output(y, c, k) + h * _raw_rate(d, k)
            z_new = _drive_over(z, t_step, h, n_sub, u_end, (target - u_end) / h, k[5], k[6],
                                dc, x0, dx, c_kff, c_bff, buf)
            d = _slow_rhs(y, t_step, seg, c, k, buf, t_step, hd, n_sub, om_tab, pw_tab)
            y_new = _rk4_slow(y, d, t_step, h, seg, c, k, buf, t_step, hd, n_sub, om_tab,
                              pw_tab)
            actual = _raw_output(y_new, c, k)
            if abs(min(max(actual, k[5]), k[6]) - min(max(target, k[5]), k[6])) > _U_TOL:
                # the output bent within the step: the drive again, on the voltage the step
                # ended with, and the slow step again on that drive
                target = actual
                z_new = _drive_over(z, t_step, h, n_sub, u_end, (target - u_end) / h, k[5],
                                    k[6], dc, x0, dx, c_kff, c_bff, buf)
                d = _slow_rhs(y, t_step, seg, c, k, buf, t_step, hd, n_sub, om_tab, pw_tab)
                y_new = _rk4_slow(y, d, t_step, h, seg, c, k, buf, t_step, hd, n_sub, om_tab,
                                  pw_tab)
                redone += 1
            z, u_end = z_new, target
            calls += 6            # two at the start, three RK4 stages, one at the end
            side = _regime(y, c, k)
            if _regime(y_new, c, k) != side:
                sub = h / _SUBSTEPS
                for i in range(_SUBSTEPS):
                    t_sub = t_step + i * sub
                    y_new = _rk4_slow(y, d, t_sub, sub, seg, c, k, buf, t_step, hd, n_sub,
                                      om_tab, pw_tab)
                    d_new = _slow_rhs(y_new, t_sub + sub, seg, c, k, buf, t_step, hd, n_sub,
                                      om_tab, pw_tab)
                    j = _samples_in(j, y, d, y_new, d_new, t_sub, sub, t_out, buf, t_step,
                                    hd, n_sub, out)
                    y, d = y_new, d_new
                total += _SUBSTEPS
                calls += 4 * _SUBSTEPS
            else:
                d_new = _slow_rhs(y_new, t_step + h, seg, c, k, buf, t_step, hd, n_sub,
                                  om_tab, pw_tab)
                j = _samples_in(j, y, d, y_new, d_new, t_step, h, t_out, buf, t_step, hd,
                                n_sub, out)
                y = y_new
    return total, drive + redone * n_sub, calls + 4 * redone


# --- set-up in Python ------------------------------------------------------------------------

@lru_cache(maxsize=8)
def _flow_force_tables(p):
    """PCHIP coefficients of ``k_ff`` and ``b_ff`` on the steady map's voltage grid: the
    tables the reference plant interpolates (``ecool.plant``, full fidelity)."""
    v = steady_drive_map(p)["v_f"]
    steps = np.diff(v)
    if not np.allclose(steps, steps[0], rtol=1e-9, atol=0.0):
        raise ValueError("the flow-force tables must be on a uniform voltage grid")
    coeffs = np.array([flow_force_coefficients(float(vk), p) for vk in v])
    coef = [np.ascontiguousarray(PchipInterpolator(v, coeffs[:, m]).c.T) for m in (0, 1)]
    for table in coef:
        table.setflags(write=False)
    return float(v[0]), float(steps[0]), coef[0], coef[1]


def _drive_tuple(p):
    return (1.0 / p.L_coil, p.R_coil, p.N_t**2 * p.a * p.mu_0 / (4.0 * p.l_g * p.m_s),
            p.k_val / p.m_s, p.b_val / p.m_s, 1.0 / p.m_s, 2.0 * p.beta / p.V_t, p.C_d * p.w,
            p.P_s, 1.0 / p.rho, p.C_im, p.D_m, p.eta_hm * p.D_m / p.J, p.T_c_fan / p.J,
            1.0 / _OMEGA_EPS, p.B_fan / p.J)


def integrate(profile, controller, *, params=None, t_end=None, dt_out=1.0, load_torque=0.0,
              max_step=MAX_STEP):
    """Simulate one run of the full-fidelity two-node loop with the compiled step functions.

    Parameters
    ----------
    profile, controller, params, t_end, dt_out, load_torque
        As for :func:`ecool.fastloop.integrate`.
    max_step : float
        Longest slow (RK4) step [s], in (0, 10]; the drive takes ``DRIVE_SUBSTEPS`` ROS2
        substeps in each.

    Returns
    -------
    t : numpy.ndarray
        Sample times [s] (the grid of ``simulate``).
    y : numpy.ndarray
        ``(len(t), 16)`` samples of ``OUTPUT_NAMES``: the slow states, the drive states,
        the valve voltage the drive saw [V] and the hydraulic power [W].
    counts : tuple of int
        Slow steps (kink substeps included), drive substeps and slow right-hand sides.

    Raises
    ------
    ValueError
        As :func:`ecool.fastloop.integrate`.

    Examples
    --------
    >>> from ecool import engine_test, TABLE_A1_PID
    >>> t, y, counts = integrate(engine_test(1), TABLE_A1_PID)
    >>> len(t), bool(y[-1, 0] > 355.0)
    (2889, True)
    """
    k = tuple(float(x) for x in controller_vector(controller))
    if k[0] == 2.0:     # this loop's _raw_output and _raw_rate have the PID and P-only laws only
        raise ValueError("fidelity='full' with method='compiled' runs PID and POnly "
                         "controllers; got StateFeedback (use the adaptive path)")
    p, t_out, segs, c, _, h = _setup(profile, params, t_end, dt_out, load_torque, max_step)
    x0, dx, c_kff, c_bff = _flow_force_tables(p)
    out = np.empty((len(t_out), _N_OUT))
    counts = _run(segs, t_out, h, DRIVE_SUBSTEPS, c, k, _drive_tuple(p), x0, dx, c_kff, c_bff,
                  out)
    return t_out, out, tuple(int(n) for n in counts)


class SampledFullPlant(Plant):
    """The full-fidelity two-node plant whose result signals are taken on arrays of samples.

    :class:`ecool.plant.Plant` evaluates the full fidelity's fan state one sample at a time
    (``valve_flow`` is scalar); the signals of a compiled run are built on arrays here, with
    the same equations, so that building the result does not cost more than the run.

    Parameters
    ----------
    params : PlantParameters, optional
        Default: the thesis values.
    """

    flows_at_once = True

    def __init__(self, params=None):
        super().__init__(params, fidelity="full")

    def fan_state(self, y, u):
        """``(omega_fan [rad/s], P_L Q_L [W])``, eq. (2.15), at one state or many (states x
        samples)."""
        if np.ndim(y) < 2:
            return super().fan_state(y, u)
        p = self.params
        d = self._drive0
        x, p_l = y[d + 1], y[d + 3]
        q_l = p.C_d * p.w * np.maximum(x, 0.0) * np.sqrt(np.maximum(p.P_s - p_l, 0.0) / p.rho)
        return y[d + 4], p_l * q_l


def simulate_full(plant, law, controller, profile, *, t_end=None, dt_out=1.0, load_torque=0.0,
                  max_step=None):
    """The result of ``simulate(..., fidelity="full", method="compiled")``.

    Parameters
    ----------
    plant : Plant
        Must be the full-fidelity, two-node plant without transport cells (thesis
        configuration).
    law : object
        The control law ``simulate`` couples to the plant (kept with the result).
    controller : PID or POnly
    profile : Profile
    t_end, dt_out, load_torque
        As for :func:`integrate`.
    max_step : float, optional
        As for :func:`integrate`; default ``MAX_STEP``.

    Returns
    -------
    SimulationResult
        ``stats``: ``steps`` (slow), ``drive_substeps``, ``nfev`` (slow right-hand sides),
        ``wall_s``.

    Raises
    ------
    ValueError
        For another plant (naming the option: thermal, delay_cells, configuration) or a
        controller other than PID or POnly.
    """
    from .results import SimulationResult

    if type(plant) is not Plant:
        raise ValueError("fidelity='full' with method='compiled' runs configuration='thesis' "
                         f"only; got the plant {type(plant).__name__}")
    for name, wanted in (("thermal", "two_node"), ("delay_cells", 0)):
        if getattr(plant, name) != wanted:
            raise ValueError(f"fidelity='full' with method='compiled' runs the two-node plant "
                             f"without transport cells; got {name}={getattr(plant, name)!r}")
    started = time.perf_counter()
    t, y, (steps, drive, calls) = integrate(
        profile, controller, params=plant.params, t_end=t_end, dt_out=dt_out,
        load_torque=load_torque, max_step=MAX_STEP if max_step is None else max_step)
    wall = time.perf_counter() - started
    sampled = SampledFullPlant(plant.params)
    index = {name: m for m, name in enumerate(OUTPUT_NAMES)}
    layout = tuple(sampled.names) + tuple(controller.state_names)
    stats = {"steps": steps, "drive_substeps": drive, "nfev": calls,
             "njev": 0, "pieces": 0, "mode_switches": 0, "wall_s": wall}
    return SimulationResult.from_states(t, y[:, [index[name] for name in layout]], sampled,
                                        law, profile, load_torque, stats, [])
