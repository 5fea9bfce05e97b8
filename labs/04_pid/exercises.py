"""Exercise definitions of lab 4: PID versus P-only fan control (Patil 2012, Table 2.1).

Expected outputs are computed at grading time: q1 wraps
``ecool.results.SimulationResult.steady_state_error``; the other questions use the master
notebook's solutions, which call ``ecool`` (operating point, linearisation, controllers,
closed-loop simulation), except q6, whose solution writes the PID law out (so the mutation
audit can reach each of its terms) and is checked against ``ecool.controllers.PID`` by the
lab's tests; q8's reference figure is the master's (test 1 over the light-load stage). Case inputs are synthetic signals or engine speeds and gains
drawn within ranges where every simulation takes well under a second. The master's
simulations, and so the references of q4, q7 and q8, run on the compiled loop
(``method="compiled"``), compiled once per batch in the fork server (``warm``).
"""

import numpy as np

from ecool.results import SimulationResult
from ecool.units import celsius_to_kelvin
from grader.compare import Array, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.figure_check import FigureCheck

# Synthetic signals on a 1 s grid [s]: a decaying oscillating error [K] and a fan power
# that spins up with a ripple [W].
T_GRID = np.arange(0.0, 601.0, 1.0)
E_SIGNAL = 3.0 * np.exp(-T_GRID / 80.0) * np.cos(2 * np.pi * T_GRID / 60.0) \
    + 0.1 * np.sin(T_GRID / 7.0)
P_SIGNAL = 600.0 * (1.0 - np.exp(-T_GRID / 40.0)) + 50.0 * np.sin(T_GRID / 15.0)

# A non-uniform grid (logged at an irregular rate): a mean of the samples is wrong here.
T_IRREGULAR = np.cumsum(np.r_[0.0, np.tile([0.2, 0.5, 1.0, 3.0], 40)])
E_IRREGULAR = 2.0 * np.exp(-T_IRREGULAR / 50.0) * np.sin(T_IRREGULAR / 9.0) - 0.05
P_IRREGULAR = 400.0 + 300.0 * np.tanh((T_IRREGULAR - 80.0) / 30.0)

T_REF_88C = celsius_to_kelvin(88.0)    # set point of tests 1 and 6-10 [K]
T_REF_89C = celsius_to_kelvin(89.0)    # set point of tests 2-5 [K]
KP_A1, KI_A1, KD_A1 = 0.706571, 0.007939, 0.277865   # Table A.1, tests 1-5
KP_P_ONLY = 0.23817                                   # Table A.1, tests 6-10


def steady_state_error_reference(t, e, t0, t1):
    """Mean and maximum of |e| over [t0, t1], from ``SimulationResult.steady_state_error``."""
    run = SimulationResult({"t_s": np.asarray(t, dtype=float),
                            "e_K": np.asarray(e, dtype=float)}, {}, {})
    return np.array(run.steady_state_error(t0, t1))


LAB = Lab(
    name="pid",
    title="Lab 4: PID versus P-only fan control",
    master="master.ipynb",
    preload=["ecool", "ecool.plotting", "ecool.simulate", "ecool.linearize", "ecool.results",
             "matplotlib.pyplot", "scipy.integrate", "scipy.optimize", "control"],
    # one short run of the compiled loop: every sandbox inherits its machine code
    warm="from ecool.profiles import engine_test\nfrom ecool.simulate import simulate\n"
         "simulate(engine_test(1), t_end=60.0, method='compiled')",
    seed="lab4-windup-and-reset-2012",
    questions=[
        Question("q1", function="steady_state_error", points=1,
                 reference=steady_state_error_reference,
                 forbid=["ecool.results.SimulationResult.steady_state_error"],
                 compare=Array(rtol=1e-9, atol=1e-12), params=("t", "e", "t0", "t1"),
                 public=[Case(T_GRID, E_SIGNAL, 100.0, 400.0, label="decaying oscillation"),
                         Case(T_GRID, E_SIGNAL, 0.0, 600.0, label="whole record")],
                 hidden=[Case(T_IRREGULAR, E_IRREGULAR, 20.0, 150.0)],
                 draw=Draw(3, t=T_GRID, e=E_SIGNAL, t0=(0, 250), t1=(300, 600)),
                 hint="keep the samples with t0 <= t <= t1 (both ends included), take |e| "
                      "and return [its mean, its maximum] in K; the error changes sign, so "
                      "the absolute value comes before the mean",
                 stub="return np.array([mean |e|, max |e|]) over t0 <= t <= t1 [K]"),
        Question("q2", function="system_power", points=1, reference="master",
                 forbid=["ecool.results.SimulationResult.mean_hydraulic_power"],
                 compare=Scalar(rtol=1e-9, atol=1e-9), params=("t", "p_w", "t0", "t1"),
                 public=[Case(T_GRID, P_SIGNAL, 100.0, 400.0, label="spin-up with ripple")],
                 hidden=[Case(T_IRREGULAR, P_IRREGULAR, float(T_IRREGULAR[10]),
                              float(T_IRREGULAR[130]))],
                 draw=Draw(3, t=T_GRID, p_w=P_SIGNAL, t0=(0, 250), t1=(300, 600)),
                 hint="eq. (2.19): integrate P over the samples in [t0, t1] with the "
                      "trapezoidal rule on the actual times (not a plain mean of the "
                      "samples: the log may be irregular), then divide by the time spanned",
                 stub="return the mean fan power of eq. (2.19) over [t0, t1] [W]"),
        Question("q3", function="p_only_error", points=2, reference="master",
                 compare=Scalar(rtol=1e-4, atol=1e-4), params=("rpm", "t_ref", "kp", "bias"),
                 public=[Case(1935.0, T_REF_88C, KP_P_ONLY, 0.0,
                              label="test 1 light load, Table A.1 P-only"),
                         Case(883.0, T_REF_88C, 0.5, 2.0, label="idle, larger gain, a bias")],
                 hidden=[Case(2348.0, T_REF_88C, KP_P_ONLY, 7.0)],
                 draw=Draw(3, rpm=(900.0, 2400.0), t_ref=[T_REF_88C, T_REF_89C],
                           kp=(0.1, 1.5), bias=(0.0, 6.0)),
                 hint="linearise at operating_point(rpm_to_rad_s(rpm), t_ref); the law "
                      "u = bias + kp e is, in deviations, du = kp y + (bias - V*); the "
                      "final value of y for that constant input is G(0) (bias - V*) / "
                      "(1 - kp G(0)) with G(0) the plant's DC gain (negative: more fan, "
                      "cooler engine)",
                 stub="return the final-value-theorem steady error T_e - t_ref [K]"),
        Question("q4", function="E_TEST6_K", points=1, kind="variable", reference="master",
                 compare=Scalar(rtol=0.0, atol=0.1),
                 hint="simulate engine test 6 with TABLE_A1_P_ONLY (method='compiled') and take "
                      "the mean |e| of your steady_state_error over Table 2.1's window, "
                      "2279 +/- 50 s"),
        Question("q5", function="BIAS_V", points=1, kind="variable", reference="master",
                 compare=Scalar(rtol=0.0, atol=0.05),
                 equivalent=dict.fromkeys(["const: 2348.0 -> 2349.0", "const: 2348.0 -> 2347.0"],
                                          "1 rpm in 2348 moves the holding voltage by far less "
                                          "than the 0.05 V tolerance"),
                 hint="at steady state bias + kp e = V_ss, where V_ss is the voltage that "
                      "holds the engine at T_ref + e: operating_point(rpm_to_rad_s(2348), "
                      "T_ref + 1.91).v_f (the nonlinear balance, not the linear model)"),
        Question("q6", function="pid_step", points=2, reference="master",
                 compare=Array(rtol=1e-9, atol=1e-9),
                 params=("e", "integral", "e_filt", "dt", "kp", "ki", "kd", "anti_windup"),
                 public=[Case(0.5, 100.0, 0.2, 1.0, KP_A1, KI_A1, KD_A1, True,
                              label="inside the limits"),
                         Case(20.0, 500.0, 15.0, 1.0, KP_A1, KI_A1, KD_A1, True,
                              label="saturated high, error pushing further: integrator held"),
                         Case(-30.0, -200.0, -30.0, 1.0, KP_A1, KI_A1, KD_A1, False,
                              label="saturated low without anti-windup: it keeps winding")],
                 hidden=[Case(-5.0, 2000.0, -5.0, 0.5, KP_A1, KI_A1, KD_A1, True),
                         Case(-30.0, -200.0, -30.0, 1.0, KP_A1, KI_A1, KD_A1, True),
                         # inside the limits with a large derivative term (0.42 V)
                         Case(1.0, 200.0, -2.0, 1.0, KP_A1, KI_A1, KD_A1, True),
                         # saturated with a small error of either sign: the hold must test
                         # the sign of e itself (e > 0, e < 0), not a threshold near it
                         Case(0.4, 1500.0, 0.1, 1.0, KP_A1, KI_A1, KD_A1, True),
                         Case(-0.4, 1500.0, -0.1, 1.0, KP_A1, KI_A1, KD_A1, True),
                         Case(-0.4, -200.0, -0.1, 1.0, KP_A1, KI_A1, KD_A1, True),
                         Case(0.4, -200.0, 0.1, 1.0, KP_A1, KI_A1, KD_A1, True)],
                 draw=Draw(4, e=(-30.0, 30.0), integral=(-1500.0, 1500.0),
                           e_filt=(-30.0, 30.0), dt=(0.1, 2.0), kp=(0.1, 1.5),
                           ki=(0.001, 0.02), kd=(0.0, 1.0), anti_windup=[True, False]),
                 # All or nothing: a case either saturates (and tests the hold) or not (and
                 # tests the law), so a share per case pays a function wrong in one of them
                 # (a derivative term of the wrong sign kept 1.56 of 2 points).
                 credit="all",
                 equivalent={
                     **dict.fromkeys(["compare: u_raw > U_MAX -> u_raw >= U_MAX",
                                      "compare: u_raw < U_MIN -> u_raw <= U_MIN"],
                                     "differs only when u_raw is exactly 0 or 10 V, which no "
                                     "real-valued case reaches"),
                     **dict.fromkeys(["compare: e > 0 -> e >= 0", "compare: e < 0 -> e <= 0"],
                                     "at e = 0 holding the integral and adding e dt = 0 to "
                                     "it give the same integral"),
                 },
                 hint="u_raw = kp e + ki I + kd (e - e_filt) / T_F from the states at the "
                      "start of the step; u = u_raw clipped to [0, 10] V; with anti-windup "
                      "hold I only when u_raw is beyond a limit and e pushes it further out "
                      "(above 10 V with e > 0, below 0 V with e < 0), else I + e dt; the "
                      "filter moves by dt (e - e_filt) / T_F",
                 stub="return np.array([u, integral_new, e_filt_new])"),
        Question("q7", function="tuning_metrics", points=2, reference="master",
                 compare=Array(rtol=2e-3, atol=1e-3), params=("kp", "ki", "kd"),
                 equivalent=dict.fromkeys(["const: 1000.0 -> 1001.0", "const: 1000.0 -> 999.0"],
                                          "a kW-to-W factor 0.1 % off stays inside the 0.2 % "
                                          "tolerance"),
                 public=[Case(KP_A1, KI_A1, KD_A1, label="Table A.1 gains")],
                 draw=Draw(2, kp=(0.3, 1.5), ki=(0.002, 0.03), kd=(0.0, 1.0)),
                 hint="simulate(engine_test(1), PID(kp, ki, kd), method='compiled'), "
                      "then your steady_state_error (the mean) and system_power (with "
                      "P_sys_kW converted to W) over the light-load stage 2003-2545 s",
                 stub="return np.array([mean |e| [K], P_sys [W]]) over the light-load stage"),
        Question("q8", function="plot_light_load", points=2, reference="master",
                 # The closed-loop response is the point: the line's data, both units, the
                 # scales and the limits (x: the stage) are graded.
                 compare=FigureCheck(rtol=1e-3, atol=1e-6, xunits=("s",), yunits=("°C", "degC")),
                 params=("kp", "ki", "kd"),
                 public=[Case(KP_A1, KI_A1, KD_A1, label="Table A.1 gains")],
                 hidden=[Case(1.2, 0.02, 0.4)],
                 hint="run = simulate(engine_test(1), PID(kp, ki, kd), method='compiled'); "
                      "keep the samples of run.window(*T1_STAGE); plot "
                      "kelvin_to_celsius(run['T_e_K']) against "
                      "run.t, as one line; ax.set_xlim(*T1_STAGE); labels 'time [s]' and "
                      "'engine temperature $T_e$ [°C]'",
                 stub="draw T_e [°C] against time over the light-load stage and return the figure"),
    ],
)
