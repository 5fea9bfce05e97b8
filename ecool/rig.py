"""The engine test cell as students meet it: sensors read through a measurement chain.

The plant of :mod:`ecool.plant` is the truth; a :class:`TestCell` shows it the way the rig of
the thesis's experimental set-up (Section 2.4, Fig. 2.1, Appendix H) showed it: thermocouples
through signal conditioners and one multiplexed A/D channel, optical speed sensors that now
and then record ``inf``, pressure transducers, a turbine flow meter, and a 0-10 V D/A output for
the fan valve. The shape follows TCLab's emulator: read properties per channel, a write for
the actuator, a lab clock, a historian and a context manager.

Each part of the chain can be switched off (:meth:`MeasurementChain.ideal` switches all off).
Where the thesis gives no number, the value is an assumption, stated in the field's comment
and in the model reference; none is fitted to Table 2.1.

Examples
--------
>>> from ecool.rig import TestCell
>>> with TestCell(seed=1) as cell:
...     cell.V_f = 3.0
...     cell.advance(60.0)
...     round(cell.time), cell.V_f
(60, 3.0)
"""

import bisect
import math
import time as _time
from dataclasses import dataclass, fields

import numpy as np

from . import fastloop, rigloop
from .controllers import PID
from .csvfile import write_csv
from .engine import coolant_flow, heat_input
from .faults import PLANT_KINDS, FaultyPlant, SensorFaults
from .hydraulics import line_pressures
from .plant import Plant
from .profiles import engine_test
from .units import rad_s_to_rpm

__all__ = ["TestCell", "MeasurementChain", "closed_loop", "CHANNELS", "MUX_INPUTS", "RigError"]


class RigError(ValueError):
    """A channel, clock or chain setting that makes no sense (a ``ValueError``)."""


CHANNELS = {
    "T_e": ("K", "engine temperature, the average of the four cylinder probes (App. E `aver_engine_temp`)"),
    "T_LF": ("K", "left-front engine cylinder (Fig. 2.1)"),
    "T_LR": ("K", "left-rear engine cylinder (Fig. 2.1)"),
    "T_RF": ("K", "right-front engine cylinder (Fig. 2.1)"),
    "T_RR": ("K", "right-rear engine cylinder (Fig. 2.1)"),
    "T_C": ("K", "engine coolant out of the thermostat (Fig. 2.1, Table H.2 X7)"),
    "T_rin": ("K", "coolant at the radiator inlet (Fig. 2.1)"),
    "T_rout": ("K", "coolant at the radiator outlet (Fig. 2.1)"),
    "T_amb": ("K", "engine room (Table H.2 X5)"),
    "fan_rpm": ("rpm", "radiator fan speed, optical sensor (Monarch ROS-W)"),
    "engine_rpm": ("rpm", "engine speed, optical sensor (Monarch ROS-W)"),
    "P_A": ("Pa", "motor line A (Fig. 2.1; Sensotec A-5)"),
    "P_B": ("Pa", "motor line B (Fig. 2.1; Sensotec A-5)"),
    "P_S": ("Pa", "supply (Fig. 2.1; dial gauge)"),
    "P_T": ("Pa", "tank return (Fig. 2.1)"),
    "m_rad": ("kg/s", "coolant through the radiator, turbine flow meter (AW TR-1110)"),
}
"""The read channels, each name mapped to (unit, what and where, with the thesis's source)."""

MUX_INPUTS = ("T_LR", "T_RF", "T_C", "T_RR", "T_LF", "T_amb", "T_rin", "T_rout")
"""Thermocouples on the multiplexer's inputs X0-X7, scanned in this order. Table H.2 places
coolant left rear (X0), block right rear (X1), block right front (X3), block left front (X4),
engine room (X5) and thermostat outlet (X7); the two radiator probes take the free inputs
X2 and X6 (chosen here). The block probes stand for the model's lumped ``T_e``."""

_SPEEDS = ("fan_rpm", "engine_rpm")
_PRESSURES = ("P_A", "P_B", "P_S", "P_T")
_ENGINE_PROBES = ("T_LF", "T_LR", "T_RF", "T_RR")
_METHODS = (None, "compiled", "python")
_EPS_T = 1e-9       # s: two times this close are one instant (no integration piece between)


@dataclass(frozen=True)
class MeasurementChain:
    """What stands between the plant and a reading; every part can be switched off.

    Parameters
    ----------
    noise_K : float
        Thermocouple and conditioner noise, standard deviation per sample [K]; 0 switches
        it off. Assumed 0.2 K: the order of the Omega OM5-LTC conditioner's accuracy (about
        0.1 % of a 200 K span); not fitted to any test.
    span_K : tuple of float
        Temperature range the conditioner maps onto the A/D input range [K]; assumed
        0-200 C (the OM5-LTC is ranged per order).
    adc_bits : int
        Resolution of the A/D channel the multiplexer feeds; the dSPACE DS1104's multiplexed
        converter is 16 bit. 0 switches quantisation off.
    mux_slot_s : float
        Time the multiplexer dwells on one input [s]; each temperature is a sample-and-hold
        refreshed once per scan of the eight inputs. The thesis switches "at predetermined
        intervals" without a number: 0.25 s is assumed (a 2 s scan). 0 samples every input
        at every tick.
    lag_s : float
        First-order time constant of a thermocouple probe in the coolant [s]; assumed 2 s
        (sheathed probe). 0 switches the lag off.
    dropout_rate : float
        Probability that an optical speed sample records ``inf`` [-]; the Appendix E script
        removes such entries (``if fan_rpm1(i)==inf``) but the thesis gives no rate: 1 %
        assumed.
    pressure_noise_Pa : float
        Pressure transducer noise, standard deviation [Pa]; assumed 0.25 % of the 1000 psi
        supply (17 kPa). 0 switches it off.
    dac_bits : int
        Resolution of the D/A output that drives the valve over -10..10 V (DS1104: 16 bit).
        0 switches quantisation off.

    Raises
    ------
    RigError
        For a negative value, a rate outside [0, 1) or an empty span.
    """

    noise_K: float = 0.2
    span_K: tuple = (273.15, 473.15)
    adc_bits: int = 16
    mux_slot_s: float = 0.25
    lag_s: float = 2.0
    dropout_rate: float = 0.01
    pressure_noise_Pa: float = 17.2e3
    dac_bits: int = 16

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "span_K":
                lo, hi = (float(v) for v in value)
                if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                    raise RigError(f"span_K must be (low, high) with high > low; got {value!r}")
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise RigError(f"{f.name} must be a finite number >= 0; got {value!r}")
            if f.name.endswith("_bits") and (int(value) != value or value > 32):
                raise RigError(f"{f.name} must be a whole number of bits 0-32; got {value!r}")
        if not self.dropout_rate < 1:
            raise RigError(f"dropout_rate must be within [0, 1); got {self.dropout_rate!r}")

    @classmethod
    def ideal(cls):
        """A chain that reads the plant exactly: no noise, quantisation, hold, lag or dropout."""
        return cls(noise_K=0.0, adc_bits=0, mux_slot_s=0.0, lag_s=0.0, dropout_rate=0.0,
                   pressure_noise_Pa=0.0, dac_bits=0)


def _quantise(value, lo, hi, bits):
    """The nearest of the converter's ``2**bits`` levels ``lo + k (hi - lo) / 2**bits``."""
    if not bits:
        return value
    lsb = (hi - lo) / 2 ** int(bits)
    k = min(max(round((value - lo) / lsb), 0), 2 ** int(bits) - 1)
    return lo + lsb * k


class TestCell:
    """The engine test cell: plant, measurement chain, DAQ and lab clock.

    Parameters
    ----------
    profile : Profile, optional
        Engine speed and ram-air history (default: engine test 1 of Table A.2).
    params : PlantParameters, optional
        Plant values (default: the thesis's).
    chain : MeasurementChain, optional
        Default: the stated assumptions; ``MeasurementChain.ideal()`` reads the plant exactly.
    seed : int
        Seed of every random draw (noise, dropouts): the same seed gives the same data.
    speedup : float or None
        ``None`` runs as fast as the computer allows; a number makes the lab clock run that
        many times faster than the wall clock (``1`` is real time, as on the rig).
    delay_cells : int
        Radiator transport cells of the plant (0: eq. 2.1-2.2 exactly).
    fault : Fault, optional
        A failure from its onset on (``ecool.faults``): a thermostat or fan fault changes
        the plant, a sensor fault the readings. Its onset must fall within the profile.
    method : {None, 'compiled', 'python'}
        How the cell runs: ``'compiled'`` runs each advance's DAQ ticks, and
        :func:`closed_loop`'s controller, in one call of :mod:`ecool.rigloop` (numba; plain
        Python without it) over the RK4 step of :mod:`ecool.fastloop`, with or without
        transport cells, healthy or faulty; ``'python'`` runs every tick in Python over
        ``Plant.derivatives``, the reference; ``None`` (default) is ``'compiled'``. Both take
        the same steps and the same random numbers: their readings agree to round-off.

    Raises
    ------
    RigError
        For a bad ``speedup``, ``seed`` or ``method``.

    Notes
    -----
    The plant is the reduced-fidelity two-node model. Between ticks of the DAQ (one
    multiplexer slot, or 0.25 s without the multiplexer) it is integrated with classical
    Runge-Kutta steps no longer than a third of its fastest time constant, the valve voltage
    held (a zero-order hold, as the D/A holds it). The steps are cut at every time the plant
    jumps: the profile's breakpoints (an engine-speed step of Table A.2) and a plant fault's
    onset. A piece of a tick on either side of such a time is integrated in its own steps
    with that side's inputs and plant, so that no Runge-Kutta stage sees the other side (the
    state is continuous there, its derivative is not): the step that ends at a fault's onset
    runs the healthy plant, the first after it the faulty one, as the adaptive path of
    ``ecool.simulate`` splits there.

    Examples
    --------
    >>> cell = TestCell(chain=MeasurementChain.ideal())
    >>> round(cell.T_e - cell.T_amb, 6)            # at rest: everything at ambient
    0.0
    >>> cell.close()
    """

    __test__ = False     # a class named Test*, not a test: pytest must not collect it

    def __init__(self, profile=None, *, params=None, chain=None, seed=0, speedup=None,
                 delay_cells=0, fault=None, method=None):
        if speedup is not None and (isinstance(speedup, bool) or not isinstance(
                speedup, (int, float)) or not math.isfinite(speedup) or speedup <= 0):
            raise RigError(f"speedup must be None or a finite number > 0; got {speedup!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise RigError(f"seed must be a whole number >= 0; got {seed!r}")
        if method not in _METHODS:
            raise RigError(f"method must be None, 'compiled' or 'python'; got {method!r}")
        self.profile = profile if profile is not None else engine_test(1)
        self.chain = chain if chain is not None else MeasurementChain()
        self.speedup = speedup
        self.seed = int(seed)
        self.fault = fault
        if fault is not None:
            fault.check_run(float(self.profile.t[0]), self.profile.t_end)
        healthy = Plant(params, "reduced", delay_cells)
        self._onset = None
        self._healthy = None          # the plant before a plant fault's onset
        if fault is not None and fault.kind in PLANT_KINDS:
            self.plant = FaultyPlant(fault, float(self.profile.t[0]), params, "reduced",
                                     delay_cells)
            self._onset, self._healthy = fault.onset, healthy
        else:
            self.plant = healthy
        self._sensor_faults = SensorFaults(fault, self.seed, self.chain.span_K[1])
        self._rng = np.random.default_rng(self.seed)
        p = self.plant.params
        self._tick = self.chain.mux_slot_s or 0.25
        self._h = self._tick / math.ceil(self._tick / self._max_step())
        self._y = self.plant.initial_state()
        pieces = self.profile.segments(math.inf)
        self._pieces = ([piece[0] for piece in pieces], pieces)
        # times where the plant's inputs or the plant itself jump: no RK4 step straddles them
        self._breaks = sorted(set(self._pieces[0][1:]) | (
            set() if self._onset is None else {self._onset}))
        self.time = float(self.profile.t[0])
        self._v_f = 0.0
        self._kernel = None if method == "python" else self._build_kernel()
        self._line_table = (None, None)      # (voltage, P_A and P_B there): one entry
        self._scan = 0
        self._lagged = {name: p.T_inf for name in MUX_INPUTS}
        # eight conversions of the ambient before the first tick: the first tick overwrites
        # them, but their draws are part of every seed's stream
        self._held = {name: self._convert(p.T_inf, z) for name, z in zip(
            MUX_INPUTS, self._rng.standard_normal(len(MUX_INPUTS)) if self.chain.noise_K
            else np.zeros(len(MUX_INPUTS)))}
        self._speeds = {name: 0.0 for name in _SPEEDS}
        self._pressure_noise = dict.fromkeys(_PRESSURES, 0.0)
        self._sampled_volts = 0.0
        self.history = []
        self._wall0 = None
        self._sample(all_inputs=True)

    # --- context manager and clock ------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Set the valve to 0 V (the rig's safe state); the historian keeps its records."""
        self._v_f = 0.0

    def advance(self, dt):
        """Run the cell for ``dt`` seconds of lab time (waiting on the wall clock if ``speedup``).

        Raises
        ------
        RigError
            For a negative or non-finite ``dt``.
        """
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt >= 0):
            raise RigError(f"dt must be a finite time >= 0 s; got {dt!r}")
        if self._wall0 is None:    # the lab clock starts with the first advance
            self._wall0 = (_time.monotonic(), self.time)
        if self._kernel is not None:
            self._run_compiled(float(dt))
        else:
            t_stop = self.time + float(dt)
            while self.time + 1e-9 < t_stop:
                step = min(self._tick, t_stop - self.time)
                self._integrate(step)
                if step >= self._tick - 1e-9:
                    self._sample()
        self._wait()

    def clock(self, t_end, step=1.0):
        """Yield the lab time every ``step`` seconds until ``t_end`` (as ``tclab.clock``).

        Examples
        --------
        >>> cell = TestCell(chain=MeasurementChain.ideal())
        >>> [round(t) for t in cell.clock(3.0)]
        [0, 1, 2, 3]
        """
        _check_clock(t_end, step)
        yield self.time
        while self.time + step <= t_end + 1e-9:
            self.advance(step)
            yield self.time

    def _wait(self):
        if self.speedup is None:
            return
        wall0, lab0 = self._wall0
        ahead = (self.time - lab0) / self.speedup - (_time.monotonic() - wall0)
        if ahead > 0:
            _time.sleep(ahead)

    # --- actuator -----------------------------------------------------------------------
    @property
    def V_f(self):
        """Valve control voltage on the D/A output [V]; writes are clipped to 0-10 V and
        quantised as the DAQ's converter does."""
        return self._v_f

    @V_f.setter
    def V_f(self, volts):
        if isinstance(volts, bool) or not isinstance(volts, (int, float, np.floating)) \
                or math.isnan(volts):
            raise RigError(f"V_f must be a number of volts; got {volts!r}")
        v_max = self.plant.params.V_max
        self._v_f = float(_quantise(min(max(float(volts), 0.0), v_max), -10.0, 10.0,
                                    self.chain.dac_bits))
        self._record("V_f", self._v_f, "write")

    # --- sensors ------------------------------------------------------------------------
    def read(self, channel):
        """The current reading of ``channel`` (one of :data:`CHANNELS`), recorded.

        Raises
        ------
        RigError
            For an unknown channel, naming the valid ones.
        """
        if channel not in CHANNELS:
            raise RigError(f"unknown channel {channel!r}; channels are {', '.join(CHANNELS)}")
        if channel == "T_e":
            value = self._sensor_faults.temperature(
                sum(self._held[name] for name in _ENGINE_PROBES) / len(_ENGINE_PROBES), self.time)
        elif channel in self._held:
            value = self._held[channel]
        elif channel in self._speeds:
            value = self._speeds[channel]
        elif channel in self._pressure_noise:
            value = self._pressure(channel)
        else:
            value = self._m_rad
        self._record(channel, value, "read")
        return value

    def _pressure(self, channel):
        """A pressure reading: the value at the last DAQ tick plus that tick's noise. The
        Appendix E table is interpolated at a read, not at every tick or write (a control
        loop writes the valve every period and seldom reads a pressure)."""
        p = self.plant.params
        if channel in ("P_A", "P_B"):
            volts = self._sampled_volts
            if self._line_table[0] != volts:
                self._line_table = (volts, line_pressures(volts))
            value = self._line_table[1][channel == "P_B"]
        else:
            value = p.P_s if channel == "P_S" else p.P_t
        return value + self._pressure_noise[channel]

    def truth(self):
        """The plant's own values now (not recorded): ``T_e``, ``T_r``, ``phi``, ``omega_fan``."""
        y = self._y
        omega_fan, _ = self.plant.fan_state(y, self._v_f)
        return {"T_e": float(y[0]), "T_r": float(y[1]),
                "phi": float(self.plant.valve_opening(y)), "omega_fan": float(omega_fan)}

    # --- historian ----------------------------------------------------------------------
    def _record(self, channel, value, kind):
        self.history.append((self.time, kind, channel, float(value)))

    def save_csv(self, path, *, overwrite=False):
        """Write every read and write as ``t_s, kind, channel, value`` rows.

        Raises
        ------
        FileExistsError
            If ``path`` exists and ``overwrite`` is false.
        """
        write_csv(path, ("t_s", "kind", "channel", "value"),
                  ((f"{t:.3f}", kind, channel, repr(value))
                   for t, kind, channel, value in self.history), overwrite=overwrite)

    # --- plant and chain ----------------------------------------------------------------
    def _max_step(self):
        """A third of the plant's fastest time constant: the play relaxation or a delay cell."""
        p = self.plant.params
        fastest = 1.0 / p.tau_play
        if self.plant.delay_cells:
            m_c_max = coolant_flow(float(np.max(self.profile.omega_e)), p)
            fastest = max(fastest, p.c_pc * m_c_max * p.psi * self.plant.delay_cells
                          / self.plant._c_cells)
        return 1.0 / (3.0 * fastest)

    def _build_kernel(self):
        """What :func:`ecool.rigloop.run` takes of the plant: segment rows, their starts and
        the times no step straddles; the plant tuples of ``ecool.fastloop.held_plant``,
        healthy and faulty after a plant fault's onset (``inf`` without); with transport
        cells their tuple (``ecool.fastloop.held_cells``); the state's layout; the chain's
        tuple (:mod:`ecool.rigloop`'s notes). Built once: none of it changes while the cell
        runs."""
        p, t_ref, fault = self.plant.params, self.profile.t_ref, self.fault
        healthy = faulty = fastloop.held_plant(p, t_ref)
        if self._onset is not None:
            stuck = fault.opening if fault.kind == "thermostat_stuck" else None
            faulty = fastloop.held_plant(p, t_ref, stuck_opening=stuck,
                                         fan_stopped=fault.kind == "fan_stopped")
        cells = fastloop.held_cells(self.plant) if self.plant.delay_cells else (0.0, 0.0)
        layout = (self._h, self.plant.index["E_hyd"], self.plant.index.get("t_clock", -1),
                  self.plant.delay_cells)
        return (np.array(fastloop.held_segments(self.profile, p)),
                np.array(self._pieces[0], dtype=float), np.array(self._breaks, dtype=float),
                math.inf if self._onset is None else float(self._onset), healthy, faulty,
                cells, layout, self._chain_tuple())

    def _chain_tuple(self):
        """The chain as :mod:`ecool.rigloop` takes it (its module notes)."""
        c, faults = self.chain, self._sensor_faults
        miss = faults.fault.rate if faults.misses_speed else 0.0
        return (float(c.noise_K), float(c.span_K[0]), float(c.span_K[1]), float(c.adc_bits),
                1.0 if c.mux_slot_s else 0.0, float(c.lag_s), float(c.dropout_rate),
                float(self.plant.params.T_inf), float(miss))

    def _run_compiled(self, dt, t_end=math.nan, control=None):
        """Advance by ``dt`` (or as ``clock(t_end, dt)`` with ``control``, a controller tuple
        of :func:`ecool.rigloop.run`) in one kernel call; returns the controller's rows."""
        steps, full, first = rigloop.schedule(self.time, dt, self._tick, t_end)
        ticks = int(full.sum())
        z_temp, u_drop, z_press = self._draw(ticks, 1 if self.chain.mux_slot_s else
                                             len(MUX_INPUTS))
        if self._sensor_faults.misses_speed:
            times = np.add.accumulate(np.concatenate(([self.time], steps)))[1:][full == 1]
            u_miss = self._sensor_faults.speed_draws(times)
        else:
            u_miss = np.full(ticks, math.nan)
        # the kernel's memory, slot by slot as ecool.rigloop's notes list them
        mem = np.array([self._lagged[n] for n in MUX_INPUTS] + [self._held[n] for n in MUX_INPUTS]
                       + [self._scan, self._speeds["fan_rpm"], math.nan, 0.0, 0.0,
                          self._sensor_faults.frozen, self._v_f, 0.0, math.nan,
                          self.plant.valve_opening(self._y)])
        y = np.array(self._y, dtype=float)
        control = (0.0,) * 17 if control is None else control
        out = np.empty((len(first) if control[0] else 0, 10))
        self.time = rigloop.run(y, mem, self.time, steps, full, first, *self._kernel,
                                z_temp.ravel(), u_drop, u_miss, control, out)
        self._y = y
        self._lagged = dict(zip(MUX_INPUTS, mem[:8].tolist()))
        self._held = dict(zip(MUX_INPUTS, mem[8:16].tolist()))
        self._scan = int(mem[16])
        self._sensor_faults.frozen = float(mem[21])
        self._v_f = float(mem[22])
        if ticks:        # what only the last tick sets, from its draws
            t_last, phi, self._sampled_volts = mem[18:21].tolist()
            w, _ = self._inputs(t_last)
            lost = u_drop[-1, 1] < self.chain.dropout_rate
            self._speeds = {"fan_rpm": float(mem[17]),
                            "engine_rpm": math.inf if lost else rad_s_to_rpm(w)}
            self._pressure_noise = dict(zip(_PRESSURES, (self.chain.pressure_noise_Pa
                                                         * z_press[-1]).tolist()))
            self._m_rad = coolant_flow(w, self.plant.params) * phi
        return out

    def _draw(self, ticks, conversions):
        """The generator's numbers for ``ticks`` DAQ ticks, in the documented order per tick:
        a standard normal per conversion (probe noise), two uniforms (fan, engine dropouts),
        four standard normals (pressure noise), each only where the chain has it.

        Returns
        -------
        tuple of numpy.ndarray
            ``(ticks, conversions)`` normals (zeros without noise), ``(ticks, 2)`` uniforms
            (ones without dropouts), ``(ticks, 4)`` normals (zeros without pressure noise).
        """
        c = self.chain
        drawn = np.zeros((ticks, conversions)), np.ones((ticks, 2)), np.zeros((ticks, 4))
        rigloop.draws(self._rng, *drawn, bool(c.noise_K), bool(c.dropout_rate),
                      bool(c.pressure_noise_Pa))
        return drawn

    def _inputs(self, t, piece=None):
        """Engine speed [rad/s] and ram air [m/s] at ``t``, right-continuous at steps; on
        the profile's ``piece`` if given (a left limit at its end)."""
        if piece is None:
            starts, pieces = self._pieces
            piece = pieces[max(bisect.bisect_right(starts, t) - 1, 0)]
        t0, t1, w0, w1, v0, v1 = piece
        frac = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return w0 + (w1 - w0) * frac, v0 + (v1 - v0) * frac

    def _rate(self, plant, piece, t, y):
        w, v = self._inputs(t, piece)
        p = plant.params
        dy = plant.derivatives(y, self._v_f, heat_input(w, p), coolant_flow(w, p), v)
        # the healthy plant before a fault's onset has no clock state: the clock runs on
        return dy if len(dy) == len(y) else np.append(dy, 1.0)

    def _integrate(self, dt):
        """RK4 over ``dt`` with the voltage held, in steps of at most ``self._h``, in pieces
        cut at the breakpoints and the fault onset inside (class notes)."""
        t_end = self.time + dt
        start = self.time
        breaks = self._breaks
        k = bisect.bisect_right(breaks, start + _EPS_T)
        while True:
            end = breaks[k] if k < len(breaks) and breaks[k] < t_end - _EPS_T else t_end
            n = max(1, math.ceil((end - start) / self._h - 1e-9))
            self._y = self._steps(start, end, n)
            if end == t_end:
                break
            start, k = end, k + 1
        self.time = t_end
        tau = self.chain.lag_s
        true = self._true_temperatures()
        if not tau:
            self._lagged.update(true)
            return
        gain = 1 - math.exp(-dt / tau)   # exact first-order response to the (slow) temperature
        lagged = self._lagged
        for name in MUX_INPUTS:
            lagged[name] += (true[name] - lagged[name]) * gain

    def _steps(self, start, end, n):
        """The state after ``n`` equal RK4 steps from ``start`` to ``end``, a piece that lies
        within one profile segment and on one side of a fault's onset."""
        mid = 0.5 * (start + end)
        starts, pieces = self._pieces
        k = max(bisect.bisect_right(starts, mid) - 1, 0)
        faulty = self._onset is not None and mid >= self._onset
        h = (end - start) / n
        y = self._y
        plant = self.plant if faulty or self._healthy is None else self._healthy
        for i in range(n):
            t = start + i * h
            k1 = self._rate(plant, pieces[k], t, y)
            k2 = self._rate(plant, pieces[k], t + h / 2, y + h / 2 * k1)
            k3 = self._rate(plant, pieces[k], t + h / 2, y + h / 2 * k2)
            k4 = self._rate(plant, pieces[k], t + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return y

    def _true_temperatures(self):
        y, p = self._y, self.plant.params
        t_e = float(y[0])
        values = {name: t_e for name in _ENGINE_PROBES}
        # two-node model: coolant leaves the engine at T_e and, once the thermostat opens,
        # reaches the inlet probe at T_e ("rises sharply", Section 2.5); before the first
        # opening the hose is stagnant, taken at the radiator's temperature (assumed). The
        # well-mixed radiator's outlet is T_r (eq. 2.1-2.2).
        t_r = float(y[1])
        t_rin = t_e if self.plant.valve_opening(y) > 0 else t_r
        values.update(T_C=t_e, T_rin=t_rin, T_rout=t_r, T_amb=p.T_inf)
        return values

    def _convert(self, temperature, z):
        """One A/D conversion of a conditioned thermocouple signal [K], ``z`` the standard
        normal draw of its noise."""
        c = self.chain
        if c.noise_K:
            temperature += c.noise_K * z
        return _quantise(temperature, c.span_K[0], c.span_K[1], c.adc_bits)

    def _sample(self, all_inputs=False):
        """One DAQ tick: the multiplexer's current input, the speeds, pressures and flow."""
        c, p = self.chain, self.plant.params
        if c.mux_slot_s and not all_inputs:
            names = [MUX_INPUTS[self._scan % len(MUX_INPUTS)]]
            self._scan += 1
        else:
            names = MUX_INPUTS
        z_temp, u_drop, z_press = (a[0].tolist() for a in self._draw(1, len(names)))
        for name, z in zip(names, z_temp):
            self._held[name] = self._convert(self._lagged[name], z)
        w, _ = self._inputs(self.time)
        omega_fan, _ = self.plant.fan_state(self._y, self._v_f)
        for name, value, draw in (("fan_rpm", rad_s_to_rpm(max(omega_fan, 0.0)), u_drop[0]),
                                  ("engine_rpm", rad_s_to_rpm(w), u_drop[1])):
            self._speeds[name] = math.inf if draw < c.dropout_rate else value
        self._speeds["fan_rpm"] = self._sensor_faults.speed(self._speeds["fan_rpm"], self.time)
        if c.pressure_noise_Pa:
            self._pressure_noise = dict(zip(_PRESSURES, [c.pressure_noise_Pa * x
                                                         for x in z_press]))
        self._sampled_volts = self._v_f
        self._m_rad = coolant_flow(w, p) * self.plant.valve_opening(self._y)


def _check_clock(t_end, step):
    if not (isinstance(step, (int, float)) and math.isfinite(step) and step > 0):
        raise RigError(f"step must be a finite time > 0 s; got {step!r}")
    if not (isinstance(t_end, (int, float)) and math.isfinite(t_end)):
        raise RigError(f"t_end must be a finite time [s]; got {t_end!r}")


def _reading(name):
    return property(lambda self: self.read(name),
                    doc=f"The reading of ``{name}`` now, in {CHANNELS[name][0]}, recorded by the "
                        f"historian ({CHANNELS[name][1]}).")


for _name in CHANNELS:
    setattr(TestCell, _name, _reading(_name))
del _name


def closed_loop(cell, controller, t_end=None, period=0.25):
    """Run a Table A.1 controller on the cell's *measured* ``T_e``, as the rig's dSPACE did.

    Every ``period`` the controller reads ``T_e`` (the average of the four multiplexed
    cylinder probes) and writes ``V_f``. The PID is the continuous law of
    :class:`ecool.controllers.PID` in discrete time: rectangular integration, clamped while
    the output is saturated and the error pushes further; the derivative filter updated
    exactly for a held error.

    Parameters
    ----------
    cell : TestCell
    controller : PID or POnly
    t_end : float, optional
        End of the run [s]; default the profile's end.
    period : float
        Control period [s].

    Returns
    -------
    dict of numpy.ndarray
        ``t_s``; the truth ``T_e_K``, ``T_r_K``, ``phi``, ``omega_fan_rpm``; the readings
        ``T_e_meas_K``, ``T_rin_meas_K``, ``T_rout_meas_K``, ``omega_fan_meas_rpm`` (``inf``
        where the sensor dropped out); ``V_f_V``; ``e_K`` (truth) and ``e_meas_K``.

    Raises
    ------
    RigError
        For a period that is not a positive finite time.
    """
    if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
        raise RigError(f"period must be a finite time > 0 s; got {period!r}")
    t_end = cell.profile.t_end if t_end is None else t_end
    t_ref = cell.profile.t_ref
    if cell._kernel is not None and cell.speedup is None:
        _check_clock(t_end, period)
        cols = _compiled_loop(cell, controller, float(t_end), float(period))
    else:
        cols = _python_loop(cell, controller, t_end, period)
    out = dict(zip(("t_s", "T_e_K", "T_r_K", "phi", "omega_fan_rpm", "T_e_meas_K",
                    "T_rin_meas_K", "T_rout_meas_K", "omega_fan_meas_rpm", "V_f_V"), cols))
    out["e_K"] = out["T_e_K"] - t_ref
    out["e_meas_K"] = out["T_e_meas_K"] - t_ref
    return out


def _python_loop(cell, controller, t_end, period):
    """:func:`closed_loop` through the cell's reads and writes, period by period."""
    t_ref = cell.profile.t_ref
    is_pid = isinstance(controller, PID)
    integral, filtered = 0.0, None
    decay = math.exp(-period / controller.t_f) if is_pid else 0.0
    rows = []
    for t in cell.clock(t_end, period):
        e = cell.T_e - t_ref
        if is_pid:
            filtered = e if filtered is None else e + (filtered - e) * decay
            raw = controller.output(e, integral, filtered)
            clamped = controller.anti_windup and (
                (raw >= controller.u_max and e > 0) or (raw <= controller.u_min and e < 0))
            if not clamped:
                integral += e * period
        else:
            raw = controller.output(e)
        cell.V_f = min(max(raw, controller.u_min), controller.u_max)
        true = cell.truth()
        rows.append((t, true["T_e"], true["T_r"], true["phi"], rad_s_to_rpm(true["omega_fan"]),
                     e + t_ref, cell.T_rin, cell.T_rout, cell.fan_rpm, cell.V_f))
    return np.array(rows).T


def _compiled_loop(cell, controller, t_end, period):
    """:func:`closed_loop` in one call of :func:`ecool.rigloop.run`, the historian's rows
    written after it as the reads and writes of :func:`_python_loop` write them."""
    t_ref, p, f = cell.profile.t_ref, cell.plant.params, cell._sensor_faults
    te_fault = 0.0 if f.fault is None or f.fault.channel != "T_e" else (
        1.0 if f.fault.kind == "sensor_dropout" else 2.0)
    law = ((1.0, controller.kp, controller.ki, controller.kd, controller.t_f,
            controller.u_min, controller.u_max, float(controller.anti_windup), 0.0)
           if isinstance(controller, PID) else
           (2.0, controller.kp, 0.0, 0.0, 1.0, controller.u_min, controller.u_max, 0.0,
            controller.bias))
    decay = math.exp(-period / controller.t_f) if isinstance(controller, PID) else 0.0
    # floats throughout: an int limit (u_min=0) would be another signature, compiled anew
    control = tuple(float(x) for x in law + (
        period, decay, t_ref, p.V_max, cell.chain.dac_bits, te_fault,
        math.inf if f.fault is None else f.fault.onset, f.span_top))
    rows = cell._run_compiled(period, t_end, control)
    t, te_read, v_f, t_e, t_r, phi, omega_fan, t_rin, t_rout, fan = rows.T
    for row in zip(t.tolist(), te_read.tolist(), v_f.tolist(), t_rin.tolist(),
                   t_rout.tolist(), fan.tolist()):
        cell.history.extend(((row[0], "read", "T_e", row[1]), (row[0], "write", "V_f", row[2]),
                             (row[0], "read", "T_rin", row[3]),
                             (row[0], "read", "T_rout", row[4]),
                             (row[0], "read", "fan_rpm", row[5])))
    return (t, t_e, t_r, phi, rad_s_to_rpm(omega_fan), (te_read - t_ref) + t_ref, t_rin, t_rout,
            fan, v_f)
