"""Failure modes of the cooling system: a fault specification and the plant that carries it.

The thesis's future work (d) asks for the system to be "evaluated for failure modes which
are inherent with the hydraulic systems" (Section 4.2). Four faults are modelled, each from
an onset time on and for the rest of the run:

``thermostat_stuck``
    The wax valve no longer follows eq. (2.3): the fraction of the pump flow sent to the
    radiator stays at ``opening`` (0: stuck closed, the whole flow bypasses the radiator;
    ``psi`` = 0.9: stuck fully open). The wax and play states still follow ``T_e``; only the
    valve ignores them.
``fan_stopped``
    The hydraulic drive fails (a seized motor, a burst line, a stuck spool): the fan stands
    still whatever ``V_f`` the controller writes, so the radiator loses its fan air and keeps
    only the ram air of eq. (2.2); ``ecool`` models no natural convection. The fan draws no
    hydraulic power (assumed: the supply's relief valve returns the flow to the tank, a loss
    that is not part of the fan's ``P_L Q_L``). Reduced fidelity only: the full drive's own
    states would keep spinning.
``sensor_dropout``
    A sensor stops reading (:class:`ecool.rig.TestCell` only: the plant is untouched). The
    fan-speed sensor reads ``inf``, as the rig's optical sensors did (Appendix E), in each
    DAQ sample with probability ``rate`` (1: it never reads again; a dirty reflective mark
    drops some samples), drawn from a generator seeded by the cell's seed. The engine probes
    read the top of the conditioner's span (``MeasurementChain.span_K``): an open
    thermocouple drives the conditioner up-scale, the usual burn-out protection (assumed; the
    thesis does not name the OM5-LTC's option).
``sensor_stuck``
    The ``T_e`` reading freezes at the value it had at the onset (a multiplexer channel that
    stops refreshing; :class:`ecool.rig.TestCell` only).

The plant keeps a clock among its states, so that every quantity computed from a state (the
opening, the fan speed, the heat flows of the energy account) knows whether the fault has
begun; ``ecool.simulate`` splits the integration at the onset, so no solver step straddles it.

Examples
--------
>>> fault = Fault.parse("thermostat_stuck@600,opening=0")
>>> fault.kind, fault.onset, fault.opening
('thermostat_stuck', 600.0, 0.0)
>>> Fault("fan_stopped", onset=-1.0)
Traceback (most recent call last):
...
ecool.faults.FaultError: fault onset must be a finite time >= 0 s; got -1.0
"""

import math
from dataclasses import dataclass

import numpy as np

from .plant import Plant
from .profiles import Profile

__all__ = ["Fault", "FaultError", "FaultyPlant", "KINDS", "PLANT_KINDS", "SENSOR_KINDS",
           "SENSOR_CHANNELS", "SensorFaults", "with_breakpoint"]

PLANT_KINDS = ("thermostat_stuck", "fan_stopped")
"""Faults that change the plant (``simulate`` and ``TestCell``)."""
SENSOR_KINDS = ("sensor_dropout", "sensor_stuck")
"""Faults that change a reading (``TestCell`` only)."""
KINDS = PLANT_KINDS + SENSOR_KINDS
"""Every fault kind."""
SENSOR_CHANNELS = {"sensor_dropout": ("T_e", "fan_rpm"), "sensor_stuck": ("T_e",)}
"""The channels each sensor fault can hit."""
_PARAMETERS = {"thermostat_stuck": ("opening",), "fan_stopped": (),
               "sensor_dropout": ("channel", "rate"), "sensor_stuck": ("channel",)}
# The plant's clock is integrated by the solver; within this of the onset it counts as
# reached, so that rounding in the clock cannot keep the fault off after the split.
_CLOCK_TOL = 1e-6   # s


class FaultError(ValueError):
    """A fault specification that makes no sense (a ``ValueError``)."""


@dataclass(frozen=True)
class Fault:
    """One fault: what fails, from when, and how.

    Parameters
    ----------
    kind : {'thermostat_stuck', 'fan_stopped', 'sensor_dropout', 'sensor_stuck'}
        What fails (module notes).
    onset : float
        Time the fault begins [s], on the profile's clock; it must fall inside the run.
    opening : float, optional
        ``thermostat_stuck`` only, and required there: the stuck fraction of the pump flow
        sent to the radiator, within [0, 1] [-] (0 stuck closed, 0.9 the valve's full
        opening ``psi``).
    channel : {'T_e', 'fan_rpm'}
        Sensor faults: the channel that fails (``sensor_stuck``: ``T_e`` only).
    rate : float
        ``sensor_dropout`` of ``fan_rpm``: probability that a sample after the onset is lost,
        within (0, 1] [-].

    Raises
    ------
    FaultError
        For an unknown kind, a negative or non-finite onset, a missing or out-of-range
        opening, a parameter the kind does not take, or an unknown channel.
    """

    kind: str
    onset: float
    opening: float = None
    channel: str = "T_e"
    rate: float = 1.0

    def __post_init__(self):
        if self.kind not in KINDS:
            raise FaultError(f"fault kind must be one of {', '.join(KINDS)}; got {self.kind!r}")
        onset = self.onset
        if isinstance(onset, bool) or not isinstance(onset, (int, float)) \
                or not math.isfinite(onset) or onset < 0:
            raise FaultError(f"fault onset must be a finite time >= 0 s; got {onset!r}")
        object.__setattr__(self, "onset", float(onset))
        if self.kind == "thermostat_stuck":
            value = self.opening
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not 0.0 <= value <= 1.0:
                raise FaultError(f"thermostat_stuck needs an opening within [0, 1]; got {value!r}")
            object.__setattr__(self, "opening", float(value))
        elif self.opening is not None:
            raise FaultError(f"opening applies to thermostat_stuck, not to {self.kind}")
        if self.kind in SENSOR_KINDS and self.channel not in SENSOR_CHANNELS[self.kind]:
            raise FaultError(f"{self.kind} channel must be one of "
                             f"{', '.join(SENSOR_CHANNELS[self.kind])}; got {self.channel!r}")
        if self.kind not in SENSOR_KINDS and self.channel != "T_e":
            raise FaultError(f"channel applies to sensor faults, not to {self.kind}")
        rate = self.rate
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0.0 < rate <= 1.0:
            raise FaultError(f"fault rate must be within (0, 1]; got {rate!r}")
        if rate != 1.0 and (self.kind, self.channel) != ("sensor_dropout", "fan_rpm"):
            raise FaultError("rate applies to sensor_dropout of fan_rpm only")

    @classmethod
    def parse(cls, text):
        """A fault from ``KIND@ONSET[,NAME=VALUE...]``, the form ``ecool simulate --fault`` takes.

        Parameters
        ----------
        text : str
            E.g. ``thermostat_stuck@600,opening=0``, ``fan_stopped@2100`` or
            ``sensor_dropout@300,channel=fan_rpm,rate=0.3``.

        Returns
        -------
        Fault

        Raises
        ------
        FaultError
            For text not of that form, or a specification :class:`Fault` refuses.
        """
        form = "KIND@ONSET[,NAME=VALUE...]"
        head, *pairs = str(text).split(",")
        kind, at, onset = head.partition("@")
        if not at:
            raise FaultError(f"fault must read {form}; got {text!r}")
        if kind not in KINDS:
            raise FaultError(f"fault kind must be one of {', '.join(KINDS)}; got {kind!r}")
        try:
            onset = float(onset)
        except ValueError:
            raise FaultError(f"fault onset must be a number of seconds; got {onset!r}") from None
        options = {}
        for pair in pairs:
            name, eq, value = pair.partition("=")
            if not eq or name not in _PARAMETERS.get(kind, ()):
                allowed = ", ".join(_PARAMETERS.get(kind, ())) or "none"
                raise FaultError(f"fault {kind!r} takes parameters ({allowed}); got {pair!r}")
            if name == "channel":
                options[name] = value
                continue
            try:
                options[name] = float(value)
            except ValueError:
                raise FaultError(f"fault parameter {name} must be a number; got {value!r}") from None
        return cls(kind, onset, **options)

    def check_run(self, t_start, t_end):
        """Refuse an onset outside the run ``[t_start, t_end)``.

        Parameters
        ----------
        t_start, t_end : float
            Start and end of the run [s].

        Raises
        ------
        FaultError
            Naming the onset and the run.
        """
        if not t_start <= self.onset < t_end:
            raise FaultError(f"fault onset {self.onset:g} s is outside the run "
                             f"[{t_start:g}, {t_end:g}) s")


class FaultyPlant(Plant):
    """The thesis plant with a thermostat or fan fault from its onset on.

    A clock ``t_clock`` [s] is appended to the state (its derivative is 1), so that the
    opening, the fan state and every heat flow computed from a state know whether the fault
    has begun.

    Parameters
    ----------
    fault : Fault
        A fault of :data:`PLANT_KINDS`.
    t_start : float
        Time of the initial state [s] (the profile's start).
    params : PlantParameters, optional
    fidelity : {'reduced', 'full'}
        ``fan_stopped`` needs ``'reduced'``.
    delay_cells : int
    thermal : {'two_node', 'five_node'}

    Raises
    ------
    FaultError
        For a sensor fault, or a fan fault at full fidelity.

    Examples
    --------
    >>> plant = FaultyPlant(Fault("thermostat_stuck", 10.0, opening=0.5), 0.0)
    >>> y = plant.initial_state()
    >>> plant.valve_opening(y)          # before the onset: eq. (2.3), shut when cold
    0.0
    >>> y[plant.index["t_clock"]] = 10.0
    >>> plant.valve_opening(y)
    0.5
    """

    def __init__(self, fault, t_start, params=None, fidelity="reduced", delay_cells=0,
                 thermal="two_node"):
        if fault.kind not in PLANT_KINDS:
            raise FaultError(f"{fault.kind} acts on the measurement chain, not on the plant: "
                             "run it on the test cell (ecool.rig.TestCell, ecool simulate --rig)")
        if fault.kind == "fan_stopped" and fidelity != "reduced":
            raise FaultError("fan_stopped is modelled in the reduced fidelity only")
        super().__init__(params, fidelity, delay_cells, thermal)
        self.fault = fault
        self.t_start = float(t_start)
        self._clock = self.n_states      # after the quadrature: the layout before it stays
        self.names = self.names + ("t_clock",)
        self.n_states = len(self.names)
        self.index = {name: k for k, name in enumerate(self.names)}

    def active(self, y):
        """Whether the fault has begun at state ``y``.

        Parameters
        ----------
        y : numpy.ndarray
            The plant's state, or the closed loop's with the controller's states after it.
        """
        return y[self._clock] >= self.fault.onset - _CLOCK_TOL

    def initial_state(self, t0=None):
        """The plant's state at rest (``Plant.initial_state``), the clock at ``t_start``.

        Parameters
        ----------
        t0 : float, optional
            Every temperature [K]; default ``T_inf``.
        """
        y = super().initial_state(t0)
        y[self._clock] = self.t_start
        return y

    def valve_opening(self, y):
        """Opening [-]: the stuck value once a thermostat fault has begun, else eq. (2.3).

        Parameters
        ----------
        y : numpy.ndarray
            State (plant, or closed loop).
        """
        if self.fault.kind != "thermostat_stuck":
            return super().valve_opening(y)
        on = self.active(y)
        if np.ndim(on) == 0:                 # one state, as the solver asks
            return self.fault.opening if on else super().valve_opening(y)
        return np.where(on, self.fault.opening, super().valve_opening(y))   # samples of a result

    def fan_state(self, y, u):
        """``(omega_fan [rad/s], power [W])``: ``(0, 0)`` once the fan has stopped.

        Parameters
        ----------
        y : numpy.ndarray
            State (plant, or closed loop), or states as columns.
        u : float or numpy.ndarray
            Valve voltage [V].
        """
        if self.fault.kind != "fan_stopped":
            return super().fan_state(y, u)
        on = self.active(y)
        if np.ndim(on) == 0:
            return (0.0, 0.0) if on else super().fan_state(y, u)
        omega, power = super().fan_state(y, u)
        return np.where(on, 0.0, omega), np.where(on, 0.0, power)

    def derivatives(self, y, u, q_in, m_c, v_vehicle):
        """``Plant.derivatives`` with the faulted opening and fan, and the clock's rate 1.

        Parameters
        ----------
        y, u, q_in, m_c, v_vehicle
            State, valve voltage [V], heat input [W], pump flow [kg/s] and ram air [m/s], as
            for ``Plant.derivatives``.
        """
        dy = super().derivatives(y, u, q_in, m_c, v_vehicle)
        dy[self._clock] = 1.0
        return dy


class SensorFaults:
    """A sensor fault applied to a test cell's readings (used by :class:`ecool.rig.TestCell`).

    Parameters
    ----------
    fault : Fault or None
        A fault of :data:`SENSOR_KINDS`; anything else (or None) leaves the readings alone.
    seed : int
        The cell's seed: dropouts after the onset come from their own generator seeded by it,
        so the chain's noise is the same with and without the fault.
    span_top : float
        Top of the conditioner's span [K], what an open thermocouple reads.
    """

    def __init__(self, fault, seed, span_top):
        self.fault = fault if fault is not None and fault.kind in SENSOR_KINDS else None
        self._rng = np.random.default_rng([int(seed), 8])
        self.span_top = float(span_top)
        self.frozen = math.nan       # the stuck T_e reading [K] once it froze

    def _hits(self, channel, t):
        f = self.fault
        return f is not None and f.channel == channel and t >= f.onset

    def temperature(self, value, t):
        """The ``T_e`` reading [K] at lab time ``t``.

        Parameters
        ----------
        value : float
            The healthy reading [K].
        t : float
            Lab time [s].
        """
        if not self._hits("T_e", t):
            return value
        if self.fault.kind == "sensor_dropout":
            return self.span_top
        if math.isnan(self.frozen):
            self.frozen = value
        return self.frozen

    def speed(self, value, t):
        """The fan-speed sample [rpm] at lab time ``t``.

        Parameters
        ----------
        value : float
            The healthy sample [rpm].
        t : float
            Lab time [s].
        """
        if self._hits("fan_rpm", t) and self._rng.random() < self.fault.rate:
            return math.inf
        return value

    @property
    def misses_speed(self):
        """Whether the fault loses fan-speed samples (its own draws, :meth:`speed_draws`)."""
        return self.fault is not None and self.fault.channel == "fan_rpm"

    def speed_draws(self, times):
        """The draws :meth:`speed` makes at fan-speed samples at ``times``, drawn at once
        (``nan`` where it makes none): a sample is lost where its draw is below the rate.

        Parameters
        ----------
        times : numpy.ndarray
            Lab times of the samples [s], in order.
        """
        draws = np.full(len(times), math.nan)
        if self.misses_speed:
            hit = times >= self.fault.onset
            draws[hit] = self._rng.random(int(np.count_nonzero(hit)))
        return draws


def with_breakpoint(profile, t):
    """The same profile with a point at ``t`` [s], so its segments split there.

    Parameters
    ----------
    profile : Profile
    t : float
        A time inside the profile's span [s].

    Returns
    -------
    Profile
        Unchanged if ``t`` already is a point; otherwise the linear interpolation at ``t``
        inserted (the inputs are the same function of time).
    """
    if np.any(profile.t == t) or t <= profile.t[0]:
        return profile
    k = int(np.searchsorted(profile.t, t))
    w, v = profile.at([t])
    if k == len(profile.t):       # past the last point the inputs are held
        w, v = profile.omega_e[-1:], profile.v_vehicle[-1:]
    return Profile(np.insert(profile.t, k, t), np.insert(profile.omega_e, k, w[0]),
                   np.insert(profile.v_vehicle, k, v[0]), profile.t_ref, profile.t_end,
                   profile.name)
