"""Exercises of Lab 1, thermostat hysteresis: what is graded, and against what.

Every expected value comes from ``ecool`` when the handout is built and when grading: the
reference callables below wrap the ``ecool.thermostat`` functions the student re-writes (so
those are forbidden in the question that asks for them), and the two analysis numbers are
the master's own values, computed there with ``ecool``; q7's reference figure is the master's.
Temperatures are in kelvin [K], times in seconds [s], openings are fractions [-]; q7's
figure shows the engine temperature in degrees Celsius, as the handout's plots do.
"""

import numpy as np

from ecool import thermostat
from ecool.parameters import PlantParameters
from ecool.profiles import engine_test
from ecool.simulate import simulate
from grader.compare import Array, Curve, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.figure_check import FigureCheck

THESIS = PlantParameters()
T_LOW, T_HIGH, PSI = THESIS.T_low, THESIS.T_high, THESIS.psi    # 358.15 K, 368.15 K, 0.9

_RNG = np.random.default_rng(20120417)     # inputs of the hidden sequences only


def _walk(n, start, step, low, high):
    """A seeded random walk kept inside [low, high] [K]."""
    x = start + np.cumsum(_RNG.normal(0.0, step, n))
    return np.clip(x, low, high)


def _triangle(t_start_c, t_peak_c, rate, dt):
    """Warm-up from t_start_c to t_peak_c [degC] at rate [K/s] and back, sampled at dt [s], in K."""
    n = int(round((t_peak_c - t_start_c) / (rate * dt)))
    up = np.linspace(t_start_c, t_peak_c, n + 1)
    return np.concatenate([up, up[-2::-1]]) + 273.15


# --- input sequences (inputs only: expected outputs are always computed from ecool) ------
STEP_U = np.full(25, 368.15)                                    # coolant at 95 degC, held
RAMP_U = np.linspace(353.15, 373.15, 41)                        # 80 -> 100 degC
WALK_U = [_walk(60, 363.15, 1.2, 345.0, 380.0) for _ in range(3)]
PLAY_PUBLIC = np.array([355.0, 357.0, 359.0, 361.0, 360.0, 359.0, 358.0, 360.0, 362.0,
                        363.0, 361.0, 358.0, 356.0])
PLAY_WALKS = [_walk(80, 362.0, 0.9, 345.0, 380.0) for _ in range(3)]
T_TRIANGLE = _triangle(75.0, 100.0, 0.05, 2.0)                  # 500 s up, 500 s down
_t = np.arange(0.0, 900.0, 3.0)
T_SINE = 363.15 + 7.0 * np.sin(2 * np.pi * _t / 300.0)          # +-7 K around mid-band
T_WALK = _walk(300, 362.0, 0.6, 348.0, 378.0)


# --- references: thin wrappers of ecool (plain-data signatures for the sandbox) -----------
def ref_opening(T, T_low, T_high, psi):
    """eq. (2.3) through ecool, with the band and psi as arguments."""
    p = THESIS.replace(T_low=T_low, T_high=T_high, psi=psi)
    return thermostat.opening(T, p)


def ref_lag_exact(u, dt, tau, y0):
    """Exact (zero-order-hold) discrete first-order lag through ecool."""
    return thermostat.lag_discrete(u, dt, tau, initial=y0)


def ref_play(u, h, y0):
    """Exact play operator through ecool."""
    return thermostat.play(u, h, initial=y0)


def ref_thermostat_opening(T, dt, tau, h):
    """Lag, play and eq. (2.3) with the thesis band, through ecool."""
    return thermostat.hysteresis_loop(T, dt, THESIS.replace(tau_thermostat=tau, hysteresis=h))


def crossing(T, phi, level):
    """Temperature [K] where ``phi`` first reaches ``level``, interpolated linearly."""
    k = int(np.argmax(np.asarray(phi) >= level))
    if k == 0:
        return float(T[0])
    f = (level - phi[k - 1]) / (phi[k] - phi[k - 1])
    return float(T[k - 1] + f * (T[k] - T[k - 1]))


LOOP_DT = 1.0                                    # s: sample period of the q5 triangles
SWING_WINDOW = (900.0, 1500.0)                   # s: test 1, first openings (q6)


def ref_loop_width(rate, h):
    """Width [K] of the opening loop at psi/2 on a 75-100-75 degC triangle at ``rate`` [K/s]."""
    T = _triangle(75.0, 100.0, rate, LOOP_DT)
    phi = thermostat.hysteresis_loop(T, LOOP_DT, THESIS.replace(hysteresis=h))
    top = int(np.argmax(T))
    heating = crossing(T[:top + 1], phi[:top + 1], THESIS.psi / 2)
    cooling = crossing(T[top:][::-1], phi[top:][::-1], THESIS.psi / 2)
    return heating - cooling


def ref_swing(h):
    """Peak-to-peak T_e [K] of engine test 1 over SWING_WINDOW with play half-width h [K].

    The compiled loop, as the handout's simulations: within 3 mK of the adaptive path on
    every Table A.2 test (docs/validation.md), far inside q6's 0.1 K tolerance.
    """
    run = simulate(engine_test(1), params=THESIS.replace(hysteresis=h), method="compiled")
    return float(np.ptp(run["T_e_K"][run.window(*SWING_WINDOW)]))


ALL_THERMOSTAT = ["ecool.thermostat.opening", "ecool.thermostat.lag_discrete",
                  "ecool.thermostat.play", "ecool.thermostat.hysteresis_loop"]

LAB = Lab(
    name="thermostat",
    title="Lab 1: Thermostat hysteresis",
    master="master.ipynb",
    preload=["ecool", "ecool.thermostat", "ecool.simulate", "ecool.profiles",
             "ecool.parameters", "ecool.plotting", "matplotlib", "matplotlib.pyplot"],
    seed="lab01-wax-play-7c1e",
    # one short run of the compiled loop: every sandbox inherits its machine code
    warm="from ecool.profiles import engine_test\nfrom ecool.simulate import simulate\n"
         "simulate(engine_test(1), t_end=60.0, method='compiled')",
    questions=[
        Question(
            "q1", function="opening", points=2, reference=ref_opening,
            compare=Scalar(rtol=1e-9, atol=1e-12), params=("T", "T_low", "T_high", "psi"),
            forbid=["ecool.thermostat.opening"],
            public=[Case(363.15, T_LOW, T_HIGH, PSI, label="mid-band: half of psi"),
                    Case(350.0, T_LOW, T_HIGH, PSI, label="below T_Low: closed"),
                    Case(372.0, T_LOW, T_HIGH, PSI, label="above T_High: psi")],
            hidden=[Case(T_LOW, T_LOW, T_HIGH, PSI), Case(T_HIGH, T_LOW, T_HIGH, PSI),
                    Case(360.4, 355.0, 370.0, 1.0)],
            draw=Draw(5, T=(345.0, 380.0), T_low=(350.0, 360.0), T_high=(362.0, 372.0),
                      psi=(0.5, 1.0)),
            # All or nothing: eq. (2.3) has three pieces, and a function wrong on one of them
            # (a band 1 K too wide, a clip at the wrong level) is right on the cases of the
            # other two, which a share per case would pay for.
            credit="all",
            equivalent={"args: np.clip((T - T_low) / (T_high - T_low), 0.0, 1.0) -> "
                        "np.clip(0.0, (T - T_low) / (T_high - T_low), 1.0)":
                        "clip(0, x, 1) = min(max(0, x), 1) = clip(x, 0, 1) for every x"},
            hint="eq. (2.3): 0 up to T_low, psi (T - T_low)/(T_high - T_low) inside the band, "
                 "psi from T_high on; T is in kelvin, like the band",
            stub="return the opening phi [-] of eq. (2.3) at temperature T [K]"),
        Question(
            "q2", function="lag_exact", points=2, reference=ref_lag_exact,
            compare=Array(rtol=1e-9, atol=1e-9), params=("u", "dt", "tau", "y0"),
            forbid=["ecool.thermostat.lag_discrete"],
            public=[Case(STEP_U, 5.0, 30.0, 293.15, label="cold wax, hot coolant step"),
                    Case(RAMP_U, 10.0, 30.0, 353.15, label="ramp, dt = 10 s")],
            hidden=[Case(WALK_U[0], 1.0, 30.0, 290.0), Case(STEP_U, 45.0, 30.0, 300.0)],
            draw=Draw(4, u=WALK_U, dt=(0.5, 20.0), tau=(5.0, 60.0), y0=(280.0, 300.0)),
            hint="a = exp(-dt/tau) and y[k] = a*y_prev + (1 - a)*u[k], with y_prev = y0 for "
                 "k = 0: y[0] is already one step after y0. Forward Euler (a = 1 - dt/tau) is "
                 "only an approximation of it",
            stub="return the array y of the exactly discretised lag (same length as u)"),
        Question(
            "q3", function="play", points=3, reference=ref_play,
            compare=Array(rtol=1e-12, atol=1e-9), params=("u", "h", "y0"),
            forbid=["ecool.thermostat.play"],
            public=[Case(PLAY_PUBLIC, 1.5, 355.0, label="warm, dither, cool"),
                    Case(np.array([0.0, 2.0, 3.0, 2.0, 0.0]), 1.0, 0.0, label="small sequence, h = 1")],
            hidden=[Case(PLAY_WALKS[0], 1.5, 362.0), Case(PLAY_WALKS[1], 0.4, 340.0)],
            draw=Draw(4, u=PLAY_WALKS, h=(0.2, 3.0), y0=(355.0, 370.0)),
            hint="the output only moves when the input pulls it more than h away, and then it "
                 "sits exactly h behind the input: y[k] = min(max(y_prev, u[k] - h), u[k] + h); "
                 "it does not jump to the input",
            stub="return the array y of the play operator (same length as u)"),
        Question(
            "q4", function="thermostat_opening", points=3, reference=ref_thermostat_opening,
            compare=Curve(rtol=1e-6, atol=1e-9), params=("T", "dt", "tau", "h"),
            forbid=ALL_THERMOSTAT,
            public=[Case(T_TRIANGLE, 2.0, 30.0, 1.5, label="warm-up and cool-down")],
            hidden=[Case(T_SINE, 3.0, 30.0, 1.5), Case(T_WALK, 1.0, 45.0, 0.0)],
            draw=Draw(3, T=[T_TRIANGLE, T_SINE, T_WALK], dt=[1.0, 2.0, 3.0],
                      tau=(10.0, 60.0), h=(0.0, 3.0)),
            hint="chain your functions: wax = lag_exact(T, dt, tau, T[0]); "
                 "Tp = play(wax, h, wax[0]); then eq. (2.3) on Tp with the thesis band "
                 "358.15-368.15 K and psi = 0.9",
            stub="return the opening [-] at each sample of the history T [K]"),
        Question(
            "q5", function="loop_width", points=2, reference=ref_loop_width,
            compare=Scalar(rtol=0.0, atol=0.02), params=("rate", "h"),
            public=[Case(0.02, 1.5, label="0.02 K/s, h = 1.5 K")],
            # Most cases ramp fast: at 1 s per sample a slow ramp moves less than the 0.02 K
            # tolerance between samples, so it cannot tell a wrong interpolation from a right
            # one. A sampling error cancels in the width when both crossings fall at the same
            # phase between samples (2 h / rate an integer): the fast cases put them half a
            # sample apart. All or nothing: a wrong method is right wherever its error cancels.
            hidden=[Case(0.005, 0.5), Case(0.1, 3.0), Case(0.1, 1.525), Case(0.08, 1.02),
                    Case(0.06, 1.995)],
            draw=Draw(2, rate=(0.05, 0.1), h=(0.0, 3.0)), credit="all",
            equivalent={
                "args: triangle(75.0, 100.0, rate, 1.0) -> triangle(75.0, 100.0, 1.0, rate)":
                    "the triangle depends on rate and dt only through their product",
                **dict.fromkeys([f"const: {a} -> {b}" for a, b in (
                    ("75.0", "76.0"), ("75.0", "74.0"), ("75.0", "-198.15"),
                    ("100.0", "101.0"), ("100.0", "99.0"))],
                    "a ramp that starts or turns a degree (or more) further from the band "
                    "crosses it with the same settled lag: the width moves by under 0.02 K"),
                "const: 2 -> 3": "inside the band the loop is a parallelogram: its width is "
                                 "the same at psi/3 as at psi/2",
                "compare: phi_seq >= half -> phi_seq > half":
                    "no sample of the opening equals psi/2 exactly",
                **dict.fromkeys(["arith: k - 1 -> k + 1", "arith: k - 1 -> k + 1 [2]",
                                 "const: 1 -> 2", "const: 1 -> 0", "const: 1 -> 2 [2]",
                                 "const: 1 -> 0 [2]"],
                    "on a steady ramp the opening is linear in the samples inside the band, so "
                    "the line through any two neighbouring samples (interpolated or "
                    "extrapolated) crosses psi/2 at the same temperature"),
            },
            hint="on triangle(75.0, 100.0, rate, 1.0) with tau = 30 s, find the engine "
                 "temperature where the opening first reaches psi/2 = 0.45 on the way up and "
                 "on the way down (interpolate linearly between the two samples around each "
                 "crossing) and subtract: the loop is measured against T_e, not the wax "
                 "temperature, and is close to 2h + 2 rate tau",
            stub="return the loop width [K] at half opening"),
        Question(
            "q6", function="swing", points=2, reference=ref_swing,
            compare=Scalar(rtol=0.0, atol=0.1), params=("h",),
            public=[Case(0.0, label="no hysteresis")],
            # Up to h = 0.6 K the window's maximum is at its end (1500 s), and below about
            # 0.4 K a window ending at 1227 s misses it by more than the tolerance; from 0.7 K
            # on both extremes sit in the first 200 s. Most cases are of the first kind, or a
            # window cut short would still be right.
            hidden=[Case(1.5), Case(0.15), Case(0.35)],
            draw=Draw(1, h=(0.0, 0.35)),
            equivalent=dict.fromkeys(
                [f"const: {a} -> {b}" for a, b in (("900.0", "901.0"), ("900.0", "899.0"),
                                                    ("1500.0", "1501.0"), ("1500.0", "1499.0"))],
                "a window 1 s longer or shorter moves T_e's extremes by far less than the "
                "0.1 K tolerance"),
            hint="simulate(engine_test(1), params=PlantParameters().replace(hysteresis=h), "
                 "method='compiled'), "
                 "keep 900 s <= t <= 1500 s (run.window) and return max - min of "
                 "run['T_e_K'] [K]",
            stub="return the peak-to-peak engine temperature [K] over 900-1500 s of test 1"),
        Question(
            "q7", function="plot_loop", points=2, reference="master",
            # The loop is the point: its two lines' data, the axis units and the scales are
            # graded; the limits are not (a student may zoom on the band).
            compare=FigureCheck(rtol=1e-3, xunits=("°C", "degC"), yunits=("-", "1"),
                                limits=None),
            params=("T", "dt", "h"),
            public=[Case(T_TRIANGLE, 2.0, 1.5, label="warm-up and cool-down, h = 1.5 K")],
            hidden=[Case(T_SINE, 3.0, 0.5)],
            hint="one axes, two lines in this order: thermostat_opening(T, dt, 30.0, h) and "
                 "the lag alone (h = 0), both against kelvin_to_celsius(T); label the axes "
                 "with their units in brackets: 'engine temperature $T_e$ [°C]' and "
                 "'opening $\\phi$ [-]'",
            stub="draw the opening against T_e [°C] (with the play h, then h = 0) and return "
                 "the figure"),
    ],
)
