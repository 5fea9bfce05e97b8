"""Closed-loop simulation of a profile, a controller and a plant fidelity.

The integration is split where the right-hand side is not smooth:

* at every profile breakpoint (engine-speed steps of Table A.2);
* at every controller mode switch. A PID with clamping anti-windup has five modes: ``active``
  (integrating), ``frozen_low``/``frozen_high`` (saturated, integrator held), and
  ``slide_low``/``slide_high``, where the saturated output sits exactly on its limit while
  the integrator moves just enough to keep it there (the Filippov sliding motion). Each mode
  is smooth; events on the output, the error and the sliding conditions end it. Integrated
  naively, the sliding phase makes an adaptive solver chatter across the switch with tiny
  steps; as explicit modes it costs a handful of steps.

Inside a piece LSODA runs by default: it integrates with Adams steps where the dynamics are
slow and smooth and switches to BDF (implicit, finite-difference Jacobian) where they are stiff,
as the full fidelity is while the fan runs. BDF and Radau are available with the Jacobian's
sparsity (no derivative depends on the energy quadrature).

LSODA starts every piece with Adams steps and fixed-point iteration, and picks its first step
from the derivatives. In the full fidelity with the fan at rest those are near zero, so it
tried steps of a second against the drive's 0.4 us time scale at standstill
(``Plant.drive_time_scale``): with a P-only controller the iteration failed ten times and
LSODA gave up ("Unexpected istate", 9 of 40 random profiles); at rtol 1e-10 it stayed on
stability-limited Adams steps of 3e-7 s (1.6 million calls for 0.5 s near t = 927 s of test
1). Each full-fidelity piece therefore starts with that time scale as its first step, which
ends the crashes. LSODA's switch to BDF stays a heuristic: a piece that starts with the fan at
rest can still stall (test 5 at rtol 1e-7, from 3003 s), so a piece that advances less than
``_STALL_SPAN`` in ``_STALL_CALLS`` calls is redone with BDF from its start (counted in
``stats["bdf_redone"]``). A work budget (``max_nfev``) bounds the rest: past it the run stops
with a :class:`SimulationError` naming the time, the mode and the state.
"""

import logging
import time

import numpy as np
from scipy.integrate import solve_ivp

from .controllers import PID, POnly, TABLE_A1_PID
from .engine import ENGINE_SPEED_MIN, ENGINE_SPEED_MIN_RPM, coolant_flow, heat_input
from .faults import Fault, FaultyPlant, with_breakpoint
from .future import FuturePlant
from .linearize import StateFeedback
from .plant import Plant
from .results import Piece, SimulationResult
from .units import rad_s_to_rpm

__all__ = ["simulate", "SimulationError", "METHODS", "RTOL_RANGE", "MAX_NFEV"]

log = logging.getLogger(__name__)

_MODES = ("active", "frozen_low", "frozen_high", "slide_low", "slide_high")
_U_TOL = 1e-9   # V: an output this close to a limit is on it
# Past zero by this much an event fires: above the rounding of its quantity (output 1e-13 V,
# error 1e-13 K, output rate 1e-17 V/s), far below anything the solution resolves.
_EVENT_MARGIN = {"u_lo": 1e-12, "u_hi": 1e-12, "e": 1e-12, "g0": 1e-15, "g1": 1e-15}
METHODS = ("LSODA", "BDF", "Radau", "compiled")
# Tighter than 1e-12 the temperatures (~360 K) reach rounding; looser than 1e-2 the error
# is kelvins.
RTOL_RANGE = (1e-12, 1e-2)
# Right-hand-side calls per run: the largest of 40 random full-fidelity profiles of up to
# 20,000 s took 227,000 at the default rtol; at about 20 us a call this stops a runaway run
# within a minute.
MAX_NFEV = 2_000_000


class SimulationError(RuntimeError):
    """The integration failed or ran out of its work budget; the message names where."""


def simulate(profile, controller=TABLE_A1_PID, *, params=None, fidelity="reduced",
             delay_cells=0, thermal="two_node", configuration="thesis", t_end=None, dt_out=1.0,
             rtol=1e-8, atol=None, method="LSODA", load_torque=0.0, progress=None,
             max_nfev=MAX_NFEV, max_step=None, fault=None):
    """Simulate the closed loop over a profile.

    Parameters
    ----------
    profile : Profile
        Engine speed and ram-air history with set point (``ecool.profiles``).
    controller : PID or POnly or StateFeedback
        Default: the PID of Table A.1. ``method="compiled"`` takes a ``StateFeedback`` too,
        at reduced fidelity (``ecool.fastloop``).
    params : PlantParameters, optional
    fidelity : {'reduced', 'full'}
    delay_cells : int
        Radiator transport cells (0: no transport delay).
    thermal : {'two_node', 'five_node'}
        Eq. (2.1)-(2.2) or the Appendix G network.
    configuration : {'thesis', 'future'}
        Engine-driven pump and wax thermostat, or the hydraulic pump and electric valve of
        ``ecool.future`` (driven by a ``MultiFeedback`` controller).
    t_end : float, optional
        End time [s]; default ``profile.t_end``.
    dt_out : float
        Output sample period [s].
    rtol : float
        Relative tolerance of the solver, within ``RTOL_RANGE``. The default 1e-8 keeps
        ``T_e`` within 0.4 mK of a 1e-10 reference on every Table A.2 test, either fidelity,
        PID or P-only, and the energy account within 2e-7 of the heat in, for 10-15 % more
        CPU than 1e-6, which left up to 28 mK (docs/model-reference.md, "Solver tolerance").
    atol : float or array_like, optional
        Absolute tolerance; default scaled per state (1e-6 K, 1e-9 A, 1e-12 m, 1 Pa, ...).
    method : {'LSODA', 'BDF', 'Radau', 'compiled'}
        ``"compiled"``: the fixed-step compiled loop of ``ecool.fastloop`` (reduced two-node
        plant, PID, P-only or ``StateFeedback``, healthy or with a plant fault), or with
        ``fidelity="full"`` that of ``ecool.fastloop_full`` (two-node plant, PID or P-only,
        no fault); ``rtol`` and ``atol`` do not apply, their errors against this adaptive
        path are in ``docs/validation.md``. Otherwise the ``solve_ivp`` method. The
        default LSODA (ODEPACK) switches between Adams and BDF as
        stiffness comes and goes (the full fidelity is stiff while the fan runs); ``"BDF"``
        and ``"Radau"`` use the plant's Jacobian sparsity. Measured on test 1 at rtol 1e-6:
        LSODA 2-3 times faster than BDF at the same error (``benchmarks/bench_ecool.py``).
    load_torque : float
        Engine brake load [N m] for ``Q_in``.
    progress : callable, optional
        Called as ``progress(t, t_end)`` after each integrated piece.
    max_nfev : int
        Work budget: right-hand-side calls allowed over the run.
    max_step : float, optional
        ``method="compiled"`` only: its longest RK4 step [s], in (0, 10]; default
        ``ecool.fastloop.MAX_STEP`` (``ecool.fastloop_full.MAX_STEP`` at full fidelity),
        the step that keeps every Table A.2 test within
        ``ecool.validation.COMPILED_TOLERANCE_K`` of the reference (``docs/validation.md``).
    fault : Fault, optional
        A thermostat or fan fault of ``ecool.faults`` (``PLANT_KINDS``: the failure modes of
        the thesis's future work (d), Section 4.2) from its onset on, in the thesis
        configuration; sensor faults act on ``ecool.rig.TestCell``. The adaptive methods
        run it at either fidelity (``fan_stopped``: reduced only), ``method="compiled"`` at
        reduced fidelity (``ecool.fastloop``, module notes; its error against the adaptive
        path with the same fault is in ``docs/validation.md``). The integration is split at
        the onset, so no step straddles it; the result carries the plant's clock as the
        state ``t_clock``.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        For a bad argument, or a profile whose engine speed leaves the ``Q_in`` fit's valid
        range (below ``ecool.engine.ENGINE_SPEED_MIN_RPM``), naming the time.
    SimulationError
        If the solver fails or exhausts ``max_nfev``, naming the time, mode and state.

    Examples
    --------
    >>> from ecool.profiles import engine_test
    >>> run = simulate(engine_test(1), t_end=600.0)
    >>> bool(run["T_e_K"][-1] > run["T_e_K"][0])
    True
    """
    if configuration == "thesis":
        plant = Plant(params, fidelity, delay_cells, thermal)
    elif configuration == "future":
        if delay_cells:
            raise ValueError("delay_cells is not available in the future configuration")
        plant = FuturePlant(params, fidelity, thermal)
    else:
        raise ValueError(f"configuration must be 'thesis' or 'future'; got {configuration!r}")
    p = plant.params
    t_end = float(profile.t_end if t_end is None else t_end)
    if not t_end > float(profile.t[0]):
        raise ValueError(f"t_end must be after the profile start {profile.t[0]!r} s; got {t_end!r}")
    if not dt_out > 0:
        raise ValueError(f"dt_out must be > 0 s; got {dt_out!r}")
    _check_solver_options(method, rtol, max_nfev)
    if max_step is not None and method != "compiled":
        raise ValueError(f"max_step applies to method='compiled' only; got method={method!r}")
    _check_engine_speed(profile, t_end)
    if fault is not None:
        plant, profile = _faulted(fault, plant, profile, t_end, method)
    law = _ControlLaw(controller, plant, profile.t_ref)
    if method == "compiled" and plant.fidelity == "full":
        from .fastloop_full import simulate_full
        return simulate_full(plant, law, controller, profile, t_end=t_end, dt_out=dt_out,
                             load_torque=load_torque, max_step=max_step)
    if method == "compiled":
        from .fastloop import plant_states
        t_s, y_s, stats = plant_states(plant, controller, profile, t_end=t_end, dt_out=dt_out,
                                       load_torque=load_torque, max_step=max_step)
        return SimulationResult.from_states(t_s, y_s, plant, law, profile, load_torque, stats, [])
    y = np.concatenate([plant.initial_state(), law.initial_state(plant.initial_state())])
    if atol is None:
        atol = _default_atol(plant, law)
    budget = _Budget(max_nfev, plant, law)
    solver = _Solver(method, rtol, atol, plant, law, budget)
    pieces = []
    t_out = np.arange(float(profile.t[0]), t_end + 0.5 * dt_out, dt_out)
    t_out = t_out[t_out <= t_end + 1e-9]
    y_out = np.empty((len(t_out), len(y)))
    filled = 0
    stats = {"nfev": 0, "njev": 0, "pieces": 0, "mode_switches": 0}
    modes_log = []
    started = time.perf_counter()
    for t0, t1, w0, w1, v0, v1 in profile.segments(t_end):
        inputs = _Inputs(t0, t1, w0, w1, v0, v1, p, load_torque)
        t = t0
        stuck = 0
        fired = None
        while t < t1:
            mode, region = law.classify(t, y, inputs, fired)
            y = law.enter(mode, t, y, inputs)
            if not modes_log or modes_log[-1][1] != mode:
                modes_log.append((t, mode))
                stats["mode_switches"] += 1
            events = law.events(mode, region, inputs)
            sol = solver.piece(law.rhs(mode, inputs), (t, t1), y, events, mode)
            if sol.sol is not None and sol.t[-1] > t:
                pieces.append(Piece(t, float(sol.t[-1]), sol.sol, mode))
            stats["njev"] += sol.njev
            stats["pieces"] += 1
            t_new = float(sol.t[-1])
            take = (t_out >= t - 1e-12) & (t_out <= t_new + 1e-12)
            take[:filled] = False
            idx = np.nonzero(take)[0]
            if len(idx):
                y_out[idx] = sol.sol(t_out[idx]).T
                filled = idx[-1] + 1
            stuck = stuck + 1 if t_new - t < 1e-9 else 0
            if stuck > 20:
                raise SimulationError("mode switching stalled " + budget.where(t, y, mode))
            fired = next((ev.tag for ev, times in zip(events, sol.t_events or []) if len(times)),
                         None) if sol.status == 1 else None
            t, y = t_new, sol.y[:, -1].copy()
        if progress is not None:
            progress(t, t_end)
    stats["nfev"] = budget.calls        # every call, those of pieces redone included
    stats["bdf_redone"] = solver.redone
    stats["wall_s"] = time.perf_counter() - started
    log.info("simulated %s: %.0f s in %.3f s wall (%d rhs calls, %d pieces)", profile.name,
             t_end, stats["wall_s"], stats["nfev"], stats["pieces"])
    return SimulationResult.from_states(t_out[:filled], y_out[:filled], plant, law, profile,
                                        load_torque, stats, modes_log, pieces)


def _faulted(fault, plant, profile, t_end, method):
    """The plant carrying ``fault`` and the profile split at its onset (``ecool.faults``)."""
    if not isinstance(fault, Fault):
        raise ValueError(f"fault must be an ecool.faults.Fault; got {fault!r}")
    if type(plant) is not Plant:
        raise ValueError("faults apply to the thesis configuration")
    if method == "compiled" and plant.fidelity == "full":
        raise ValueError("method='compiled' runs faults at reduced fidelity only; got "
                         "fidelity='full' (use the adaptive path)")
    fault.check_run(float(profile.t[0]), t_end)
    faulty = FaultyPlant(fault, float(profile.t[0]), plant.params, plant.fidelity,
                         plant.delay_cells, plant.thermal)
    return faulty, with_breakpoint(profile, fault.onset)


def _check_solver_options(method, rtol, max_nfev):
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    lo, hi = RTOL_RANGE
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not lo <= rtol <= hi:
        raise ValueError(f"rtol must be a number within [{lo:g}, {hi:g}]; got {rtol!r}")
    if isinstance(max_nfev, bool) or not isinstance(max_nfev, int) or max_nfev < 1:
        raise ValueError(f"max_nfev must be an integer >= 1; got {max_nfev!r}")


def _check_engine_speed(profile, t_end):
    """Refuse a profile that leaves the Q_in fit's valid range (never a negative heat input).

    The inputs are linear between the profile's points, so its points bound every speed.
    """
    for t0, t1, w0, w1, _, _ in profile.segments(t_end):
        for t, w in ((t0, w0), (t1, w1)):
            if not w >= ENGINE_SPEED_MIN:
                raise ValueError(f"profile {profile.name!r}: engine speed {rad_s_to_rpm(w):.6g} "
                                 f"rpm at t = {t:g} s is below {ENGINE_SPEED_MIN_RPM:.0f} rpm, "
                                 "the low end of the Q_in fit's valid range")


class _Stalled(Exception):
    """LSODA advanced less than ``_STALL_SPAN`` in ``_STALL_CALLS`` calls (module notes)."""


# At the stalls measured (test 1 at rtol 1e-10, test 5 at 1e-7) LSODA's stability-limited
# Adams steps moved 2e-7 s per call: 20,000 calls, 4e-3 s. An accuracy-limited integration,
# even through a fan spin-up, moves by orders of magnitude more.
_STALL_CALLS = 20_000
_STALL_SPAN = 0.05   # s


class _Solver:
    """``solve_ivp`` on one piece, with the first step, sparsity, stall watch and budget."""

    def __init__(self, method, rtol, atol, plant, law, budget):
        self.method, self.rtol, self.atol, self.budget = method, rtol, atol, budget
        self.sparsity = plant.jacobian_sparsity(law.n_states)
        self.first_step = plant.drive_time_scale() if plant.fidelity == "full" else None
        self.redone = 0

    def piece(self, rhs, span, y, events, mode):
        """Integrate ``rhs`` over ``span`` until a terminal event; return the solution.

        LSODA that stalls on a piece (its switch to BDF is a heuristic) is replaced by BDF for
        that piece, from the piece's start; BDF or Radau that fail raise.
        """
        try:
            return self._run(self.method, rhs, span, y, events, mode)
        except _Stalled as stall:
            log.info("LSODA stalled at t = %.6g s (mode %s); piece redone with BDF", *stall.args,
                     mode)
            self.redone += 1
            return self._run("BDF", rhs, span, y, events, mode)

    def _run(self, method, rhs, span, y, events, mode):
        options = {} if method == "LSODA" else {"jac_sparsity": self.sparsity}
        if self.first_step is not None:
            options["first_step"] = min(self.first_step, span[1] - span[0])
        counted = self.budget.count(rhs, mode, span[0], watch=method == "LSODA")
        try:
            sol = solve_ivp(counted, span, y, method=method, rtol=self.rtol, atol=self.atol,
                            events=events or None, dense_output=True, **options)
        except ValueError as exc:      # scipy's event root finder on a degenerate bracket
            raise SimulationError(f"{method} failed ({exc}) on the piece starting "
                                  + self.budget.where(span[0], y, mode)) from None
        if sol.status < 0:
            if method == "LSODA":
                raise _Stalled(float(sol.t[-1]))
            raise SimulationError(f"{method} failed ({sol.message.rstrip('.')}) "
                                  + self.budget.where(float(sol.t[-1]), sol.y[:, -1], mode))
        return sol


class _Budget:
    """Counts right-hand-side calls over a run and stops it past ``max_nfev``.

    The message says how far the last 1 % of the budget advanced time: a stalled run
    (steps of microseconds) reads differently from one that merely needs more work.
    """

    def __init__(self, max_nfev, plant, law):
        self.max_nfev, self.plant, self.law = max_nfev, plant, law
        self.calls = 0
        self.mark_at = max_nfev - max(1, max_nfev // 100)
        self.mark = None

    def count(self, rhs, mode, t_start, watch=False):
        """``rhs`` counted against the budget; with ``watch``, raising ``_Stalled``."""
        first = self.calls
        check = [t_start]

        def f(t, y):
            self.calls += 1
            if watch and (self.calls - first) % _STALL_CALLS == 0:
                if abs(t - check[0]) < _STALL_SPAN:
                    raise _Stalled(t)
                check[0] = t
            if self.calls == self.mark_at:
                self.mark = t
            if self.calls > self.max_nfev:
                advanced = "" if self.mark is None else (
                    f", the last {self.max_nfev - self.mark_at} calls advancing "
                    f"{abs(t - self.mark):.2g} s")
                raise SimulationError(
                    f"work budget of {self.max_nfev} right-hand-side calls exhausted"
                    f"{advanced}, " + self.where(t, y, mode)
                    + "; loosen rtol, try another method or raise max_nfev")
            return rhs(t, y)
        return f

    def where(self, t, y, mode):
        """``at t = ... s in mode ...: T_e = ..., ...`` for an error message."""
        names = list(self.plant.names) + list(self.law.state_names)
        keep = ("T_e", "T_r", "omega_fan", "P_L") + tuple(self.law.state_names)
        state = ", ".join(f"{n} = {y[k]:.6g}" for k, n in enumerate(names) if n in keep)
        return f"at t = {t:.6g} s in mode {mode}: {state}"


def _default_atol(plant, law):
    scale = {"i_coil": 1e-7, "x_spool": 1e-10, "v_spool": 1e-8, "P_L": 10.0, "omega_fan": 1e-3,
             "E_hyd": 1e-1}
    plant_tol = [scale.get(name, 1e-6) for name in plant.names]
    return np.array(plant_tol + [1e-6] * law.n_states)


class _Inputs:
    """Profile inputs over one linear piece, with the engine maps evaluated on them."""

    def __init__(self, t0, t1, w0, w1, v0, v1, p, load_torque):
        self.t0, self.w0, self.v0 = t0, w0, v0
        self.dw = (w1 - w0) / (t1 - t0)
        self.dv = (v1 - v0) / (t1 - t0)
        self.p, self.load = p, load_torque

    def __call__(self, t):
        """``(q_in [W], m_c [kg/s], v_vehicle [m/s])`` at time ``t``."""
        w = self.w0 + self.dw * (t - self.t0)
        return (heat_input(w, self.p, self.load), coolant_flow(w, self.p),
                self.v0 + self.dv * (t - self.t0))


class _ControlLaw:
    """Couples a controller to the plant: output, controller states, modes and events."""

    def __init__(self, controller, plant, t_ref):
        self.c, self.plant, self.t_ref = controller, plant, t_ref
        self.n_p = plant.n_states
        self.n_states = controller.n_states
        self.is_pid = isinstance(controller, PID)
        self.is_feedback = not self.is_pid and not isinstance(controller, POnly)
        if self.is_feedback:
            controller.check(plant)

    @property
    def state_names(self):
        return self.c.state_names

    def initial_state(self, y_plant):
        if self.is_pid:      # filter starts on the error: no derivative kick at t = 0
            return np.array([0.0, y_plant[0] - self.t_ref])
        return np.zeros(self.n_states)

    def raw_output(self, y):
        e = y[0] - self.t_ref
        if self.is_pid:
            return self.c.output(e, y[self.n_p], y[self.n_p + 1])
        if self.is_feedback:
            return self.c.output(y[:self.n_p], self.t_ref)
        return self.c.output(e)

    @property
    def outputs_at_once(self):
        """Whether :meth:`outputs` applies (PID, P-only and ``StateFeedback``, whose laws
        are elementwise on arrays; another feedback may not be)."""
        return not self.is_feedback or type(self.c) is StateFeedback

    def outputs(self, y):
        """Saturated outputs at many states ``y`` (states x samples), PID, P-only or
        ``StateFeedback``: each sample's ``output``, as arrays."""
        return np.clip(self.raw_output(y), self.c.u_min, self.c.u_max)

    def output(self, y, mode="active"):
        if self.is_feedback:
            return self.c.saturate(self.raw_output(y))
        if mode == "slide_low":
            return self.c.u_min
        if mode == "slide_high":
            return self.c.u_max
        return min(max(self.raw_output(y), self.c.u_min), self.c.u_max)

    # --- PID sliding-mode quantities ---------------------------------------------------
    def _rates(self, t, y, inputs):
        """``(e, g0, g1)``: error and d(u_raw)/dt with the integrator held / integrating."""
        q_in, m_c, _ = inputs(t)
        e = y[0] - self.t_ref
        de = self.plant.engine_rate(y, q_in, m_c)
        dz = (e - y[self.n_p + 1]) / self.c.t_f
        g0 = self.c.kp * de + self.c.kd * (de - dz) / self.c.t_f
        return e, g0, g0 + self.c.ki * e

    def classify(self, t, y, inputs, fired=None):
        """Mode at a point, and where the output lies: ``below``, ``inside`` or ``above``.

        An event root leaves its function at zero only up to the root finder's tolerance, so
        the quantity of the event that just fired (``fired = (name, direction)``) is taken to
        have crossed: the output sits on its limit, or the error or rate has the sign the
        crossing gave it. Deciding on the computed values alone can send the solver back into
        the mode it just left, where the same event fires again at once.
        """
        if not self.is_pid or not self.c.anti_windup:
            return "active", "inside"
        u = self.raw_output(y)
        e, g0, g1 = self._rates(t, y, inputs)
        lo, hi = self.c.u_min, self.c.u_max
        if fired is not None:
            name, direction = fired
            if name == "u_lo":
                u = lo
            elif name == "u_hi":
                u = hi
            elif name == "e":
                e = direction * abs(e) if e else direction * 1e-300
            elif name == "g1":
                g1 = direction * max(abs(g1), 1e-300)
            elif name == "g0":
                g0 = direction * max(abs(g0), 1e-300)
        if u < lo - _U_TOL:
            return ("frozen_low" if e < 0 else "active"), "below"
        if u > hi + _U_TOL:
            return ("frozen_high" if e > 0 else "active"), "above"
        if u <= lo + _U_TOL:
            if e < 0 and g1 < 0:
                return ("frozen_low" if g0 <= 0 else "slide_low"), "below"
            return "active", ("inside" if g1 > 0 else "below")
        if u >= hi - _U_TOL:
            if e > 0 and g1 > 0:
                return ("frozen_high" if g0 >= 0 else "slide_high"), "above"
            return "active", ("inside" if g1 < 0 else "above")
        return "active", "inside"

    def enter(self, mode, t, y, inputs):
        """Put the state exactly on the limit when a sliding mode starts."""
        if mode in ("slide_low", "slide_high"):
            y = y.copy()
            target = self.c.u_min if mode == "slide_low" else self.c.u_max
            e = y[0] - self.t_ref
            rest = self.c.kp * e + self.c.kd * (e - y[self.n_p + 1]) / self.c.t_f
            y[self.n_p] = (target - rest) / self.c.ki
        return y

    def rhs(self, mode, inputs):
        plant, n_p, c = self.plant, self.n_p, self.c
        t_ref = self.t_ref

        if not self.is_pid:
            def f(t, y):
                dy = np.empty_like(y)
                q_in, m_c, v = inputs(t)
                dy[:n_p] = plant.derivatives(y[:n_p], self.output(y), q_in, m_c, v)
                return dy
            return f

        def f(t, y):
            dy = np.empty_like(y)
            q_in, m_c, v = inputs(t)
            dy[:n_p] = plant.derivatives(y[:n_p], self.output(y, mode), q_in, m_c, v)
            e = y[0] - t_ref
            dz = (e - y[n_p + 1]) / c.t_f
            dy[n_p + 1] = dz
            if mode == "active":
                dy[n_p] = e
            elif mode.startswith("frozen"):
                dy[n_p] = 0.0
            else:   # sliding: hold u_raw on the limit, d(u_raw)/dt = 0
                de = dy[0]
                dy[n_p] = -(c.kp * de + c.kd * (de - dz) / c.t_f) / c.ki
            return dy
        return f

    def events(self, mode, region, inputs):
        """Terminal events that end ``mode``, each tagged ``(quantity, direction)``."""
        lo, hi = self.c.u_min, self.c.u_max
        evs = []

        def make(name, fun, direction):
            margin = direction * _EVENT_MARGIN[name]

            def event(t, y):
                return fun(t, y) - margin
            event.terminal = True
            event.direction = direction
            event.tag = (name, direction)
            evs.append(event)

        def u_minus(limit):
            return lambda t, y: self.raw_output(y) - limit

        def error(t, y):
            return y[0] - self.t_ref

        if not self.is_pid or not self.c.anti_windup:
            return evs       # P-only, state feedback, unclamped PID: the clip is only a kink
        if mode == "active" and region == "inside":
            make("u_lo", u_minus(lo), -1)
            make("u_hi", u_minus(hi), +1)
        elif mode == "active" and region == "below":   # integrating below the floor (e >= 0)
            make("e", error, -1)
            make("u_lo", u_minus(lo), +1)
        elif mode == "active":                          # integrating above the ceiling (e <= 0)
            make("e", error, +1)
            make("u_hi", u_minus(hi), -1)
        elif mode == "frozen_low":
            make("u_lo", u_minus(lo), +1)
            make("e", error, +1)
        elif mode == "frozen_high":
            make("u_hi", u_minus(hi), -1)
            make("e", error, -1)
        elif mode == "slide_low":
            make("g1", lambda t, y: self._rates(t, y, inputs)[2], +1)
            make("g0", lambda t, y: self._rates(t, y, inputs)[1], -1)
        else:  # slide_high
            make("g1", lambda t, y: self._rates(t, y, inputs)[2], -1)
            make("g0", lambda t, y: self._rates(t, y, inputs)[1], +1)
        # Every event has a direction: one that is already at zero where the piece starts
        # (the switch just made) is moving away from its trigger and cannot fire again. Each
        # fires a rounding margin past zero, so that rounding noise about zero at the start
        # cannot look like a crossing (BDF's root bracketing failed on one: test 5, full,
        # rtol 1e-8, u_raw 3e-14 V below the floor after a sliding phase).
        return evs
