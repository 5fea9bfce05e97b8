"""The test cell's DAQ ticks in one compiled loop (:class:`ecool.rig.TestCell`, compiled).

``TestCell(method='python')`` is the reference: per DAQ tick, Python integrates the plant,
lags the probes, converts the multiplexer's input and samples the speeds, and
:func:`ecool.rig.closed_loop` runs the controller per period. Lab 5's closed loop takes some
11,500 ticks, about 100 us of Python each. This module runs the same ticks, the same
arithmetic in the same order, in one call of a numba kernel (plain Python without numba):

* the plant steps of ``ecool.fastloop._held_steps`` / ``_held_cell_steps``, cut at the
  profile's breakpoints and a plant fault's onset as ``TestCell._integrate`` cuts them;
* the probes' first-order lag, exact for a held input: ``T += (T_true - T) (1 - e^{-dt/tau})``;
* one multiplexer slot per tick (or every input), A/D conversion with noise and
  quantisation (``ecool.rig._quantise``);
* the fan-speed sample (``omega_fan / RPM``, ``inf`` at a dropout or a sensor fault's miss);
* in :func:`ecool.rig.closed_loop`, the Table A.1 controller on the measured ``T_e`` every period,
  the D/A's clip and quantisation of its write.

The random numbers are drawn before the kernel runs, in the cell's documented order
(:func:`draws`, which the reference's ticks use too): none depends on the plant, so the stream
is the reference's and the generator ends where the reference leaves it. What only the last tick sets (engine speed,
pressure noise, flow) the cell completes after the kernel from the last tick's draws.
``tests/test_rig_steps.py`` holds the compiled cell to the reference's historian, truth and
generator.
"""

import math

import numpy as np

from .fastloop import _fan, _held_cell_steps, _held_steps, _jit, held_voltage
from .faults import _CLOCK_TOL
from .units import RPM

# chain tuple: 0 noise_K, 1 span low, 2 span high, 3 adc_bits, 4 mux (1/0), 5 lag_s,
# 6 dropout_rate, 7 T_inf, 8 fault-miss rate of the fan speed (0: none)
# memory (float array, in and out): 0-7 lagged inputs, 8-15 held conversions (MUX_INPUTS
# order), 16 multiplexer scan, 17 fan_rpm, 18 time of the last full tick (nan: none yet),
# 19 its opening phi, 20 its valve voltage, 21 the frozen T_e reading (nan: not frozen),
# 22 V_f, 23 integral, 24 filtered error (nan: none yet), 25 the opening phi now
_N_MEM = 26
_EPS_T = 1e-9       # s: as TestCell: two times this close are one instant
_TICK_TOL = 1e-9    # s: as TestCell.advance: a step this close to a tick is a full tick
_T_IN, _T_OUT = 6, 7                      # T_rin, T_rout in MUX_INPUTS
_PROBES = (4, 0, 1, 3)                    # T_LF, T_LR, T_RF, T_RR in MUX_INPUTS


@_jit()
def schedule(time, dt, tick, t_end):
    """The pieces of ``TestCell.advance(dt)``: once (``t_end`` nan) or as ``clock(t_end, dt)``
    advances, while ``time + dt <= t_end + 1e-9``.

    Parameters
    ----------
    time : float
        Lab time now [s].
    dt : float
        Length of one advance [s].
    tick : float
        The DAQ tick [s].
    t_end : float
        End of the clock [s]; ``nan`` for one advance.

    Returns
    -------
    steps : numpy.ndarray
        Length of each piece [s]; the cell's time after it is ``time + step``, accumulated.
    full : numpy.ndarray
        1 where the piece is a whole tick (the DAQ samples after it), else 0.
    first : numpy.ndarray
        Index of each advance's first piece; one more entry, the number of pieces.
    """
    once = math.isnan(t_end)
    n_adv = 1 if once else max(int((t_end - time) / dt) + 2, 1)
    per = int(math.ceil(dt / tick)) + 1
    steps, full = np.empty(n_adv * per), np.empty(n_adv * per, np.int64)
    first = np.empty(n_adv + 1, np.int64)
    n, a = 0, 0
    while a < n_adv and (once or time + dt <= t_end + 1e-9):
        first[a] = n
        t_stop = time + dt
        while time + _TICK_TOL < t_stop:
            step = min(tick, t_stop - time)
            time = time + step
            steps[n] = step
            full[n] = 1 if step >= tick - _TICK_TOL else 0
            n += 1
        a += 1
    first[a] = n
    return steps[:n], full[:n], first[:a + 1]


@_jit()
def draws(rng, z_temp, u_drop, z_press, noise, drop, press):
    """Fill the DAQ ticks' random numbers from ``rng`` in ``TestCell``'s documented order
    per tick: a standard normal per conversion (``noise``), two uniforms (``drop``: the fan's
    and the engine's dropouts), four standard normals (``press``: the pressures' noise).
    numba draws from a NumPy ``Generator`` with NumPy's own algorithms, so the numbers, and
    where the generator stops, are NumPy's scalar draws in the same order.

    Parameters
    ----------
    rng : numpy.random.Generator
        The cell's generator (advanced).
    z_temp, u_drop, z_press : numpy.ndarray
        ``(ticks, conversions)``, ``(ticks, 2)`` and ``(ticks, 4)`` arrays, filled where
        their flag is set and left as they are elsewhere.
    noise, drop, press : bool
        Which draws the chain makes.
    """
    for i in range(z_temp.shape[0]):
        if noise:
            for j in range(z_temp.shape[1]):
                z_temp[i, j] = rng.standard_normal()
        if drop:
            u_drop[i, 0] = rng.random()
            u_drop[i, 1] = rng.random()
        if press:
            for j in range(4):
                z_press[i, j] = rng.standard_normal()


@_jit(inline=True)
def _quantise(value, lo, hi, bits):
    """``ecool.rig._quantise``: the nearest of ``2**bits`` levels, ties to even as ``round``."""
    if bits == 0.0:
        return value
    lsb = (hi - lo) / 2.0 ** bits
    k = min(max(np.rint((value - lo) / lsb), 0.0), 2.0 ** bits - 1.0)
    return lo + lsb * k


@_jit(inline=True)
def _convert(value, z, i, chain):
    """One A/D conversion (``TestCell._convert``): noise ``z[i]`` if the chain has noise."""
    noise, lo, hi, bits = chain[0], chain[1], chain[2], chain[3]
    if noise:
        value += noise * z[i]
    return _quantise(value, lo, hi, bits)


# inlined into run (numba's IR): numba links a called kernel's code into its caller and
# optimises it again there, so each level of calls between run and the RK4 step added some
# 6 s of CPU to the first compile in a fresh environment (35 -> 27 s with this level gone)
@_jit(inline=True)
def _piece(y, start, end, rows, starts, breaks, onset, healthy, faulty, cells, layout, v_f):
    """The plant over one piece of a tick, cut at the breakpoints inside (``_integrate``)."""
    h_max, e_hyd, clock, n_cells = layout
    k = np.searchsorted(breaks, start + _EPS_T, side="right")
    while True:
        stop = breaks[k] if k < breaks.shape[0] and breaks[k] < end - _EPS_T else end
        n = max(1, int(math.ceil((stop - start) / h_max - 1e-9)))
        mid = 0.5 * (start + stop)
        s = max(np.searchsorted(starts, mid, side="right") - 1, 0)
        seg = (rows[s, 0], rows[s, 1], rows[s, 2], rows[s, 3], rows[s, 4], rows[s, 5],
               rows[s, 6], rows[s, 7])
        c, (x0, dx, c_omega, c_power) = faulty if mid >= onset else healthy
        h = (stop - start) / n
        if n_cells:
            y[:e_hyd + 1] = _held_cell_steps(y[:e_hyd + 1], start, n, h, seg, v_f, c, cells,
                                             x0, dx, c_omega, c_power)
        else:
            state = _held_steps((y[0], y[1], y[2], y[3], 0.0, 0.0, y[e_hyd], 0.0, 0.0), start,
                                n, h, seg, c, held_voltage(v_f), x0, dx, c_omega, c_power)
            y[0], y[1], y[2], y[3], y[e_hyd] = state[0], state[1], state[2], state[3], state[6]
        if clock >= 0:
            y[clock] = stop
        if stop == end:
            return
        start, k = stop, k + 1


@_jit()
def run(y, mem, time, steps, full, first, rows, starts, breaks, onset, healthy, faulty, cells,
        layout, chain, z_temp, u_drop, u_miss, control, out):
    """Advance the cell through the pieces of :func:`schedule`; with a controller, run it
    before each advance and after the last, as ``closed_loop`` does. The opening after each
    piece is eq. (2.3) on the play output (the ``T_rin`` probe's coolant, the flow meter).

    Parameters
    ----------
    y : numpy.ndarray
        Plant state (the cell's layout), changed in place.
    mem : numpy.ndarray
        The chain's and controller's memory (module notes), changed in place.
    time : float
        Lab time at the start [s].
    steps, full, first : numpy.ndarray
        :func:`schedule`'s pieces.
    rows, starts, breaks : numpy.ndarray
        Segment rows (``fastloop.held_segments``), their start times, the times no step
        straddles (breakpoints and a plant fault's onset).
    onset : float
        A plant fault's onset [s] (``inf``: none).
    healthy, faulty : tuple
        ``(c, tables)`` of ``fastloop.held_plant`` before and after the onset.
    cells : tuple of float
        ``fastloop.held_cells`` (unused without transport cells).
    layout : tuple
        ``(h_max, index of E_hyd, index of the fault clock or -1, number of cells)``.
    chain : tuple of float
        The measurement chain (module notes).
    z_temp : numpy.ndarray
        Standard normal draws of the conversions, in order.
    u_drop : numpy.ndarray
        ``(ticks, 2)`` uniform draws of the fan and engine dropouts.
    u_miss : numpy.ndarray
        Per tick the sensor fault's uniform draw of the fan speed, ``nan`` where none.
    control : tuple of float
        ``(kind: 0 none, 1 PID, 2 P-only, kp, ki, kd, t_f, u_min, u_max, anti-windup,
        bias, period, decay, t_ref, V_max, dac_bits, T_e fault: 0 none 1 dropout 2 stuck,
        its onset, span top)``.
    out : numpy.ndarray
        ``(advances + 1, 10)`` rows of each controller step: time, ``T_e`` read, ``V_f``
        written, truth ``T_e, T_r, phi, omega_fan``, ``T_rin, T_rout, fan_rpm`` read.

    Returns
    -------
    float
        Lab time at the end [s].
    """
    noise, lo, hi, bits, mux, tau, drop, t_inf, miss = chain
    kind = control[0]
    clock = layout[2]
    n_adv = first.shape[0] - 1
    i_z, tick = 0, 0
    for a in range(n_adv + (1 if kind else 0)):
        if kind:
            _controller_step(y, mem, time, healthy, faulty, onset, clock, control, out[a])
        if a == n_adv:
            break
        for i in range(first[a], first[a + 1]):
            end = time + steps[i]              # as TestCell._integrate
            _piece(y, time, end, rows, starts, breaks, onset, healthy, faulty, cells, layout,
                   mem[22])
            time = end
            active = clock >= 0 and y[clock] >= onset - _CLOCK_TOL
            c, (x0, dx, c_omega, c_power) = faulty if active else healthy
            # eq. (2.3) as a clamp of the band's line, as fastloop._cell_rates (a stuck
            # valve's band at -inf makes it the stuck opening)
            phi = min(max(c[13] * (y[3] - c[6]), 0.0), c[8])
            mem[25] = phi
            t_e, t_r = y[0], y[1]
            t_rin = t_e if phi > 0.0 else t_r
            gain = 1.0 - math.exp(-steps[i] / tau) if tau else 1.0
            for j in range(8):        # MUX_INPUTS: five at T_e, then T_amb, T_rin, T_rout
                true = t_inf if j == 5 else t_rin if j == _T_IN else t_r if j == _T_OUT else t_e
                mem[j] = mem[j] + (true - mem[j]) * gain if tau else true
            if not full[i]:
                continue
            if mux:                   # one slot per tick, the scan carried on
                slot = int(mem[16]) % 8
                mem[8 + slot] = _convert(mem[slot], z_temp, i_z, chain)
                i_z += 1 if noise else 0
                mem[16] += 1.0
            else:
                for j in range(8):
                    mem[8 + j] = _convert(mem[j], z_temp, i_z, chain)
                    i_z += 1 if noise else 0
            fan = max(_fan(mem[22], x0, dx, c_omega, c_power)[0], 0.0) / RPM
            if drop and u_drop[tick, 0] < drop:
                fan = math.inf
            if u_miss[tick] < miss:           # nan (no draw) compares false
                fan = math.inf
            mem[17], mem[18], mem[19], mem[20] = fan, time, phi, mem[22]
            tick += 1
    return time


@_jit()
def _controller_step(y, mem, time, healthy, faulty, onset, clock, control, row):
    """One period of ``closed_loop``: read ``T_e``, the controller's law, the D/A's write,
    then the truth and the reads of ``T_rin``, ``T_rout`` and ``fan_rpm``, into ``row``."""
    (kind, kp, ki, kd, t_f, u_min, u_max, anti_windup, bias, period, decay, t_ref, v_max,
     dac_bits, te_fault, te_onset, span_top) = control
    value = (0.0 + mem[8 + _PROBES[0]] + mem[8 + _PROBES[1]] + mem[8 + _PROBES[2]]
             + mem[8 + _PROBES[3]]) / 4.0
    if te_fault and time >= te_onset:           # ecool.faults.SensorFaults.temperature
        if te_fault == 1.0:
            value = span_top
        else:
            if math.isnan(mem[21]):
                mem[21] = value
            value = mem[21]
    e = value - t_ref
    if kind == 1.0:                            # rig.closed_loop's discrete PID
        mem[24] = e if math.isnan(mem[24]) else e + (mem[24] - e) * decay
        raw = kp * e + ki * mem[23] + kd * (e - mem[24]) / t_f
        clamped = anti_windup != 0.0 and ((raw >= u_max and e > 0) or (raw <= u_min and e < 0))
        if not clamped:
            mem[23] += e * period
    else:
        raw = bias + kp * e
    volts = min(max(min(max(raw, u_min), u_max), 0.0), v_max)      # TestCell.V_f's clip
    mem[22] = _quantise(volts, -10.0, 10.0, dac_bits)
    active = clock >= 0 and y[clock] >= onset - _CLOCK_TOL
    x0, dx, c_omega, c_power = (faulty if active else healthy)[1]
    row[0], row[1], row[2], row[3], row[4], row[5] = time, value, mem[22], y[0], y[1], mem[25]
    row[6] = _fan(mem[22], x0, dx, c_omega, c_power)[0]
    row[7], row[8], row[9] = mem[8 + _T_IN], mem[8 + _T_OUT], mem[17]
