"""Exercises of Lab 5, system identification on the test cell: what is graded, against what.

Every expected value comes from ``ecool.identification`` (the reference methods the students
re-write, so each is forbidden in the question that asks for it), the one number read off the
lab's own rig log (q8) too: the log is rebuilt here as the master builds it, so that loading
the lab does not run the master. Logs come from ``ecool.rig.TestCell`` with fixed seeds;
synthetic inputs are seeded too. Times in seconds [s], temperatures in kelvin [K],
speeds in rpm, heat in watts [W]. The written answer of Part E (q9) is marked by hand: its
rubric is the master's marking guide.
"""

import math

import numpy as np

from ecool import identification
from ecool.engine import heat_input
from ecool.parameters import PlantParameters
from ecool.profiles import engine_test
from ecool.rig import MeasurementChain, TestCell
from ecool.units import rpm_to_rad_s
from grader.compare import Array, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.manual import Manual, Rubric

_RNG = np.random.default_rng(20120505)     # inputs of the hidden and drawn cases only
N = 120                                     # samples of every drawn series


def _rig_speed(seed, volts, rate):
    """Fan speed [rpm] read once a second for N s at a held voltage, dropouts at ``rate``."""
    cell = TestCell(chain=MeasurementChain(dropout_rate=rate), seed=seed)
    cell.V_f = volts
    return np.array([cell.fan_rpm for _ in cell.clock(N - 1.0, 1.0)])


def _held(seed, slot_reads):
    """A sample-and-hold reading: a noisy ramp refreshed every ``slot_reads`` samples."""
    rng = np.random.default_rng(seed)
    fresh = 360.0 + 0.01 * np.arange(N) + rng.normal(0.0, 0.2, N)
    return fresh[(np.arange(N) // slot_reads) * slot_reads]


STEP_T = np.arange(-20.0, 2600.0, 1.0)       # s: one grid for every step response


def _fopdt_data(gain, tau, theta, du, noise, seed):
    """A step response on STEP_T, with seeded noise [K]."""
    y = identification.fopdt_step(STEP_T, gain, tau, theta, du=du, y0=365.0)
    return y + np.random.default_rng(seed).normal(0.0, noise, len(STEP_T))


DELAY_T = np.cumsum(np.r_[0.0, np.random.default_rng(18).uniform(0.4, 1.6, 399)])
"""s: an uneven grid, so that the inlet's and the outlet's crossings fall in steps of
different lengths (a shift of both by one sample does not cancel in the delay)."""


def _delay_pair(shift, seed):
    """Inlet step at 30 s and an outlet that follows ``shift`` seconds later, with noise [K]."""
    t = DELAY_T
    rng = np.random.default_rng(seed)
    t_in = 330.0 + 25.0 / (1 + np.exp(-(t - 30.0) / 3.0)) + rng.normal(0, 0.05, len(t))
    t_out = 320.0 + 12.0 * -np.expm1(-np.maximum(t - 30.0 - shift, 0.0) / 40.0)
    return t, t_in, t_out + rng.normal(0, 0.05, len(t))


T_GRID = np.arange(float(N))
T_UNEVEN = np.cumsum(np.r_[0.0, _RNG.uniform(0.5, 1.5, N - 1)])
SPEEDS = [_rig_speed(seed, v, 0.08) for seed, v in ((1, 3.0), (2, 6.0), (3, 9.0))]
HELD = [_held(seed, k) for seed, k in ((4, 4), (5, 8), (6, 3))]
STEP_DATA = [_fopdt_data(-0.8, 150.0, 40.0, 2.0, 0.0, 7), _fopdt_data(0.35, 60.0, 165.0, 5.0, 0.02, 8),
             _fopdt_data(-1.6, 300.0, 0.0, -1.5, 0.05, 9), _fopdt_data(0.1, 120.0, 30.0, 5.0, 0.01, 16),
             _fopdt_data(-0.2, 80.0, 10.0, 2.0, 0.01, 17)]
"""Step responses: falling and rising, changes of -1.6 to +2.4 K and of 0.5 and -0.4 K (the
direction test must be against 0), with and without dead time and noise."""
STEP_T2 = np.arange(-20.0, 2600.0, 2.0)      # s: a 2 s grid, where a time step is not 1
STEP_2S = identification.fopdt_step(STEP_T2, 0.6, 90.0, 25.0, du=3.0, y0=350.0)
DELAYS = [_delay_pair(shift, seed) for shift, seed in ((165.0, 10), (90.0, 11), (210.0, 12))]
TIE = "a sample exactly at the level: either comparison interpolates to that sample's own time"
Q_IDLE_W = 4.18e3            # Section 2.5: Q_in at 890 rpm, the idle of the warm-up


def _warmup(c_e, q_in, noise, seed):
    t = np.arange(0.0, 600.0, 2.0)
    rng = np.random.default_rng(seed)
    return t, 300.0 + q_in * t / c_e + rng.normal(0.0, noise, len(t))


WARMUPS = [_warmup(54e3, Q_IDLE_W, 0.0, 13), _warmup(60e3, 4.6e3, 0.1, 14),
           _warmup(48e3, 3.9e3, 0.2, 15)]


FORBID = ["ecool.identification.fill_dropouts", "ecool.identification.refresh_samples",
          "ecool.identification.fopdt_step", "ecool.identification.fit_fopdt_two_point",
          "ecool.identification.pade", "ecool.identification.transport_delay",
          "ecool.identification.capacity_from_warmup", "control.pade"]
"""Every reference method of the lab, forbidden in every question: the guided cells use the
students' own functions, and one forbidden set lets one run of the notebook grade them all."""


def ref_fit_two_point(t, y, du):
    """Two-point FOPDT fit through ecool, step at t = 0, final value over the last 10 samples."""
    return np.array(identification.fit_fopdt_two_point(t, y, du, t_step=0.0, tail=10))


def ref_pade_den(theta, order):
    """Monic denominator of the Padé approximant of exp(-theta s), through ecool."""
    return identification.pade(theta, order)[1]


def ref_rig_capacity():
    """C_e [J/K] from the rig log of Part E, through ecool: test 1's idle on the default chain
    (seed 2012), ``T_e`` read once a second to 700 s, fitted over 60-700 s with ``Q_in`` at
    the idle 883 rpm (the master's cells of Part E)."""
    cell = TestCell(engine_test(1), seed=2012)
    t, t_e = [], []
    for now in cell.clock(700.0, 1.0):
        t.append(now)
        t_e.append(cell.T_e)
    t, t_e = np.array(t), np.array(t_e)
    inside = (t >= 60.0) & (t <= 700.0)
    return identification.capacity_from_warmup(t[inside], t_e[inside],
                                               heat_input(rpm_to_rad_s(883.0), PlantParameters()))


def ref_refresh_times(t, x):
    """Refresh instants of a sample-and-hold reading, through ecool."""
    return identification.refresh_samples(t, x)[0]


LAB = Lab(
    name="identification",
    title="Lab 5: System identification on the test cell",
    master="master.ipynb",
    preload=["ecool", "ecool.rig", "ecool.identification", "ecool.profiles", "ecool.engine",
             "ecool.units", "ecool.parameters", "control", "matplotlib", "matplotlib.pyplot"],
    seed="lab05-fopdt-pade-4b2d",
    # the test cell runs its DAQ ticks in ecool.rigloop's compiled kernel, one signature for
    # the plain plant, Part D's transport cells and closed_loop: one tick compiles it (or
    # loads it from numba's disk cache) in the fork server, once per batch
    warm="from ecool.rig import TestCell\nTestCell().advance(0.25)",
    questions=[
        Question(
            "q1", function="fill_dropouts", points=1, reference=identification.fill_dropouts,
            compare=Array(rtol=1e-9, atol=1e-9), params=("t", "rpm"),
            forbid=FORBID,
            public=[Case(np.arange(5.0), np.array([100.0, math.inf, 300.0, 400.0, math.inf]),
                         label="a dropout inside and one at the end"),
                    Case(np.array([0.0, 1.0, 4.0, 5.0]), np.array([10.0, math.inf, math.inf, 60.0]),
                         label="uneven times: interpolate in time, not by index")],
            hidden=[Case(T_GRID, SPEEDS[0]), Case(T_UNEVEN, SPEEDS[1])],
            draw=Draw(3, t=[T_GRID, T_UNEVEN], rpm=SPEEDS),
            hint="a dropout is any sample that is not finite (np.isfinite); replace it by "
                 "np.interp(t, t[good], x[good]): linear in time between the finite neighbours, "
                 "the first or last finite value beyond them. Writing 0, as the Appendix E "
                 "script does, reads as a stopped fan",
            stub="return the speeds [rpm] with every dropout filled"),
        Question(
            "q2", function="refresh_times", points=1, reference=ref_refresh_times,
            compare=Array(rtol=0.0, atol=1e-12), params=("t", "x"),
            forbid=FORBID,
            public=[Case(np.arange(6.0), np.array([5.0, 5.0, 6.0, 6.0, 6.0, 6.5]),
                         label="held for two, then three samples")],
            hidden=[Case(T_GRID, HELD[0]), Case(T_UNEVEN, HELD[1])],
            draw=Draw(3, t=[T_GRID, T_UNEVEN], x=HELD),
            hint="the first sample is a refresh; after it, a refresh is a sample whose value "
                 "differs from the one before (x[1:] != x[:-1]); return their times",
            stub="return the times [s] at which the reading was refreshed"),
        Question(
            "q3", function="fopdt_step", points=2, reference=identification.fopdt_step,
            compare=Array(rtol=1e-9, atol=1e-9),
            params=("t", "gain", "tau", "dead_time", "du", "y0"),
            forbid=FORBID,
            public=[Case(np.array([0.0, 30.0, 130.0, 1000.0]), 3.0, 100.0, 30.0, 2.0, 1.0,
                         label="before, at and one tau after the dead time")],
            hidden=[Case(np.arange(-10.0, 300.0, 7.0), -0.8, 45.0, 0.0, -2.0, 365.0),
                    Case(np.linspace(0.0, 900.0, 91), 0.25, 300.0, 165.0, 4.0, 350.0)],
            draw=Draw(3, t=[np.arange(-20.0, 600.0, 5.0), np.linspace(0.0, 2000.0, 201)],
                      gain=(-2.0, 2.0), tau=(10.0, 400.0), dead_time=(0.0, 200.0),
                      du=(-5.0, 5.0), y0=(290.0, 370.0)),
            hint="y = y0 + gain du (1 - exp(-(t - dead_time)/tau)) for t >= dead_time, and y0 "
                 "before it; the step is at t = 0",
            stub="return the step response y at the times t"),
        Question(
            "q4", function="fit_two_point", points=3, reference=ref_fit_two_point,
            compare=Array(rtol=1e-6, atol=1e-6), params=("t", "y", "du"),
            forbid=FORBID,
            public=[Case(STEP_T, STEP_DATA[0], 2.0, label="exact response, cooling step")],
            hidden=[Case(STEP_T, STEP_DATA[1], 5.0), Case(STEP_T, STEP_DATA[2], -1.5),
                    Case(STEP_T, STEP_DATA[3], 5.0), Case(STEP_T, STEP_DATA[4], 2.0),
                    Case(STEP_T2, STEP_2S, 3.0)],
            draw=Draw(2, t=STEP_T, y=STEP_DATA, du=(0.5, 6.0)),
            credit="all",       # a fit that is right on some responses only is a wrong fit
            equivalent={
                "compare: change > 0 -> change >= 0": "the change is never 0: a flat response is "
                                                      "refused by the reference",
                "compare: ya >= level -> ya > level": TIE,
                "compare: ya <= level -> ya < level": TIE,
                "const: 0 -> -1": "np.nonzero of a 1-D array is a tuple of one array: its [0] and "
                                  "[-1] are the same array"},
            hint="y0 = the last sample at t <= 0; the final value is the mean of the last 10 "
                 "samples; find the times t28 and t63 at which y first covers 28.3 % and "
                 "63.2 % of the change (interpolate linearly between the two samples around "
                 "each); tau = 1.5 (t63 - t28), dead_time = max(t63 - tau, 0), gain = change/du",
            stub="return np.array([gain, tau, dead_time])"),
        Question(
            "q5", function="pade_den", points=2, reference=ref_pade_den,
            compare=Array(rtol=1e-9, atol=1e-12), params=("theta", "order"),
            forbid=FORBID,
            equivalent={
                "arith: math.factorial(2 * n - k) * math.factorial(n) -> "
                "math.factorial(2 * n - k) / math.factorial(n)":
                    "n! is a factor of every c_k: dividing by the leading coefficient cancels it",
                **dict.fromkeys(["const: 2 -> 3 [2]", "const: 2 -> 1 [2]"],
                                "(2n)! is a factor of every c_k: dividing by the leading "
                                "coefficient cancels it, whatever factorial stands there")},
            public=[Case(2.0, 1, label="first order, theta = 2 s: s + 1")],
            hidden=[Case(165.0, 2), Case(40.0, 3)],
            draw=Draw(3, theta=(1.0, 300.0), order=(1, 5)),
            hint="with n = order, c_k = (2n - k)! n! / ((2n)! k! (n - k)!), k = 0..n; the denominator is "
                 "sum c_k (theta s)^k: list its coefficients from s^n down to s^0 and divide "
                 "by the first so that it is monic",
            stub="return the denominator coefficients, highest power first, leading 1"),
        Question(
            "q6", function="transport_delay", points=2, reference=identification.transport_delay,
            compare=Scalar(rtol=1e-9, atol=1e-9), params=("t", "t_in", "t_out"),
            forbid=FORBID,
            equivalent={"compare: x >= level -> x > level": TIE},
            public=[Case(np.arange(10.0), np.array([0, 0, 2, 3, 3, 3, 3, 3, 3, 3.0]),
                         np.array([0, 0, 0, 0, 0, 1, 2, 3, 3, 3.0]),
                         label="inlet reaches +1 K at 1.5 s, outlet at 5 s")],
            hidden=[Case(*DELAYS[0]), Case(*DELAYS[1])],
            draw=Draw(2, t=DELAYS[0][0], t_in=[d[1] for d in DELAYS], t_out=[d[2] for d in DELAYS]),
            hint="for each signal, the first time it stands 1 K above its own first sample, "
                 "interpolated linearly between the two samples around the crossing; return "
                 "the outlet's time minus the inlet's",
            stub="return the delay [s] between the inlet's and the outlet's first rise"),
        Question(
            "q7", function="engine_capacity", points=2,
            reference=identification.capacity_from_warmup,
            compare=Scalar(rtol=1e-9, atol=1e-9), params=("t", "t_e", "q_in"),
            forbid=FORBID,
            public=[Case(*WARMUPS[0], Q_IDLE_W, label="exact warm-up of a 54 kJ/K block")],
            hidden=[Case(*WARMUPS[1], 4.6e3), Case(*WARMUPS[2], 3.9e3)],
            draw=Draw(2, t=WARMUPS[0][0], t_e=[w[1] for w in WARMUPS], q_in=(3.0e3, 6.0e3)),
            hint="with the thermostat shut, eq. (2.1) is C_e dT_e/dt = Q_in: fit a straight "
                 "line to T_e(t) by least squares (np.polyfit(t, t_e, 1)) and divide Q_in by "
                 "its slope",
            stub="return C_e [J/K]"),
        Question(
            "q8", function="C_E_RIG", points=1, kind="variable", reference=ref_rig_capacity,
            compare=Scalar(rtol=0.0, atol=300.0), forbid=FORBID,
            equivalent=dict.fromkeys(
                ["compare: w_t >= 60.0 -> w_t > 60.0", "compare: w_t <= 700.0 -> w_t < 700.0"]
                + [f"const: 60.0 -> {v}" for v in ("66.0", "61.0", "59.0", "333.15", "-213.15")]
                + [f"const: 700.0 -> {v}" for v in ("770.0", "701.0", "699.0", "973.15", "426.85")],
                "T_e rises on a straight line while the thermostat is shut (the whole 0-700 s "
                "log): any window inside it gives the same C_e within the tolerance; the question "
                "grades the capacity, not the window's ends"),
            hint="the rig log of Part E (seed 2012, the default chain): your engine_capacity "
                 "over 60 s <= t <= 700 s of the measured T_e, with Q_in at the idle 883 rpm "
                 "(heat_input(rpm_to_rad_s(883), PlantParameters()))"),
    ],
    manual=[
        Manual(
            "q9", heading="Written answer", answer="text",
            prompt="Which of the two published capacities does your estimate support, and by how "
                   "much could the probes' noise and lag move it? Name one effect of the real engine "
                   "that the two-node model leaves out and that would bias a warm-up estimate of "
                   "C_e, and say in which direction.",
            rubric=[
                Rubric("verdict", 1, "supports Table 2.2's 54 kJ/K (not Appendix E's 60), and says "
                                     "that the noise and the lag move the slope little"),
                Rubric("bias", 1, "one effect the model leaves out, with its direction: block-to-room "
                                  "loss or an overestimated idle Q_in make C_e look larger; early oil "
                                  "and metal warming make a window from t = 0 look smaller")]),
    ],
)
