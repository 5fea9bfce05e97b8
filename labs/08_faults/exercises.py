"""Exercises of Lab 8, failure modes and a fault detector: what is graded, against what.

Every expected value comes from ``ecool.diagnosis`` (the reference methods the students
re-write, all forbidden in every question), the threshold of q7 too (computed on the same
seeded runs as the handout's), so grading never runs the master. Fault runs come from ``ecool.simulate`` with the faults
of ``ecool.faults`` (engine test 1 of Table A.2 under the Table A.1 PID, reduced fidelity,
the compiled loop as in the handout, within ``ecool.validation.COMPILED_TOLERANCE_K`` of the
adaptive path with the same fault); their measured ``T_e`` adds seeded noise; speed logs come from
``ecool.rig.TestCell`` with fixed seeds. Times in seconds [s], temperatures in kelvin [K],
speeds in rpm and m/s. The
written answer of Part F (q8) is marked by hand: its rubric is the master's marking guide.
"""

import math

import numpy as np

from ecool import TABLE_A1_PID, diagnosis
from ecool.faults import Fault
from ecool.profiles import engine_test
from ecool.rig import TestCell
from ecool.simulate import simulate
from ecool.units import rpm_to_rad_s
from grader.compare import Array, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.manual import Manual, Rubric

T_END = 2400.0   # s: test 1 through the start of its high-speed stage (2003-2545 s)
NOISE_K = 0.1
"""K: noise of the measured T_e, the average of four probes of 0.2 K each
(``MeasurementChain.noise_K / 2``); the parallel model predicts without noise."""


def _truth(fault):
    """Plant T_e [K] of test 1 up to T_END, once a second, with ``fault`` (None: healthy)."""
    return simulate(engine_test(1), TABLE_A1_PID, t_end=T_END, fault=fault,
                    method="compiled")["T_e_K"]


def _measured(truth, seed):
    return truth + np.random.default_rng(seed).normal(0.0, NOISE_K, len(truth))


T = np.arange(0.0, T_END + 1.0)
PREDICTED = _truth(None)
RUNS = [(None, 81), (None, 82),
        (Fault("thermostat_stuck", 1300.0, opening=0.0), 83),
        (Fault("thermostat_stuck", 1650.0, opening=0.0), 84),
        (Fault("fan_stopped", 2100.0), 85), (Fault("fan_stopped", 2250.0), 86),
        (Fault("thermostat_stuck", 1400.0, opening=0.9), 87)]
"""The lab's seeded runs: two healthy, two stuck closed, two fan stops at the high speed,
one stuck open at idle (the controller hides most of it)."""
MEASURED = [_measured(PREDICTED if f is None else _truth(f), seed) for f, seed in RUNS]
ONSETS = np.array([math.nan if f is None else f.onset for f, _ in RUNS])


def _speed_log(seed, rate, onset):
    """Fan speed [rpm] once a second for 200 s at 6 V, the sensor failing at ``onset``."""
    fault = Fault("sensor_dropout", onset, channel="fan_rpm", rate=rate) if rate else None
    cell = TestCell(seed=seed, fault=fault)
    cell.V_f = 6.0
    return np.array([cell.fan_rpm for _ in cell.clock(199.0, 1.0)])


def _lost_at(n, *lost):
    """``n`` readings of 1000 rpm with dropouts (inf) at the indices ``lost``."""
    rpm = np.full(n, 1000.0)
    rpm[list(lost)] = math.inf
    return rpm


T_SPEED = np.arange(200.0)
SPEEDS = [_speed_log(31, 0.0, 0.0), _speed_log(32, 0.3, 120.0), _speed_log(33, 0.6, 60.0),
          _speed_log(34, 0.15, 90.0), _speed_log(35, 1.0, 150.0)]
"""A healthy sensor (1 % random dropouts of the default chain) and four that fail at 15-100 %.
The synthetic hidden cases of q6 put three dropouts just inside and just outside a window of
7 or 10 samples, so that a window one sample too short or too long, or one that leaves out the
current sample, alarms at another time."""

FORBID = [f"ecool.diagnosis.{name}" for name in diagnosis.__all__]
"""Every reference method of the lab, forbidden in every question: one forbidden set lets one
run of the notebook grade them all."""

TIE = "a residual exactly at the threshold has probability zero on noisy data"


THRESHOLD_GRID = np.round(np.arange(1, 21) * 0.05, 2)     # K: 0.05, 0.10, ..., 1.00


def ref_quiet_threshold():
    """The smallest grid threshold [K] at which persistence 1 raises no alarm on either
    healthy run (MEASURED[0], MEASURED[1]), through ecool."""
    return next(float(g) for g in THRESHOLD_GRID
                if all(math.isnan(diagnosis.residual_alarm(T, MEASURED[k], PREDICTED, g, 1))
                       for k in (0, 1)))


def ref_stuck_closed_rate(rpm):
    """dT_e/dt [K/s] with the valve shut, at ``rpm``, through ecool."""
    return diagnosis.stuck_closed_rate(rpm_to_rad_s(rpm))


def ref_stuck_open_temperature(rpm, v_vehicle, opening):
    """Steady T_e [K] with the valve stuck at ``opening`` and the fan at rest, through ecool."""
    return diagnosis.stuck_open_temperature(rpm_to_rad_s(rpm), v_vehicle, opening)


def ref_fan_stopped_rate(rpm):
    """Long-run dT_e/dt [K/s] with the fan stopped and no ram air, through ecool."""
    return diagnosis.fan_stopped_rate(rpm_to_rad_s(rpm))


LAB = Lab(
    name="faults",
    title="Lab 8: Failure modes and a fault detector",
    master="master.ipynb",
    preload=["ecool", "ecool.faults", "ecool.diagnosis", "ecool.rig", "ecool.profiles",
             "ecool.engine", "ecool.units", "ecool.parameters", "matplotlib",
             "matplotlib.pyplot"],
    # one short run of the compiled loop (every simulation of the handout uses it, its fault
    # runs the same machine code: the faulty plant is data, not another signature) and one
    # tick of the compiled test cell (the sensor faults' runs): every sandbox inherits their
    # machine code
    warm="from ecool.profiles import engine_test\nfrom ecool.simulate import simulate\n"
         "from ecool.rig import TestCell\n"
         "simulate(engine_test(1), t_end=60.0, method='compiled')\nTestCell().advance(0.25)",
    seed="lab08-faults-residual-7c1e",
    questions=[
        Question(
            "q1", function="stuck_closed_rate", points=1,
            reference=ref_stuck_closed_rate,
            compare=Scalar(rtol=1e-9, atol=0.0), params=("rpm",), forbid=FORBID,
            public=[Case(883.0, label="test 1's idle")],
            hidden=[Case(1935.0), Case(2500.0)],
            draw=Draw(3, rpm=(600.0, 2500.0)),
            hint="with the valve shut eq. (2.1) is C_e dT_e/dt = Q_in: heat_input(rpm_to_rad_s(rpm), "
                 "P) / P.C_e",
            stub="return dT_e/dt [K/s]"),
        Question(
            "q2", function="stuck_open_temperature", points=2,
            reference=ref_stuck_open_temperature,
            compare=Scalar(rtol=1e-9, atol=0.0), params=("rpm", "v_vehicle", "opening"),
            forbid=FORBID,
            public=[Case(1935.0, 11.67, 0.9, label="test 5's ram air, valve fully open")],
            hidden=[Case(883.0, 25.0, 0.9), Case(2500.0, 11.67, 0.5)],
            draw=Draw(3, rpm=(800.0, 2500.0), v_vehicle=(5.0, 30.0), opening=(0.2, 1.0)),
            hint="at rest eq. (2.2) with the fan off balances Q_in against the ram-air term: "
                 "T_r = T_inf + Q_in / (eps_fan c_pa rho_a A_rad v); eq. (2.1) at rest then gives "
                 "T_e = T_r + Q_in / (c_pc m_c opening), m_c = coolant_flow(omega_e, P)",
            stub="return the steady T_e [K]"),
        Question(
            "q3", function="fan_stopped_rate", points=1,
            reference=ref_fan_stopped_rate,
            compare=Scalar(rtol=1e-9, atol=0.0), params=("rpm",), forbid=FORBID,
            public=[Case(1935.0, label="test 1's high speed")],
            hidden=[Case(883.0), Case(2308.0)],
            draw=Draw(3, rpm=(600.0, 2500.0)),
            hint="add eq. (2.1) and (2.2) with no air: C_e dT_e/dt + C_r dT_r/dt = Q_in; once "
                 "T_e - T_r is steady both rise at the same rate",
            stub="return the long-run dT_e/dt [K/s]"),
        Question(
            "q4", function="residual_alarm", points=3, reference=diagnosis.residual_alarm,
            compare=Scalar(rtol=0.0, atol=1e-9),
            params=("t", "measured", "predicted", "threshold", "persistence"), forbid=FORBID,
            credit="all",     # a detector right on some runs only is a wrong detector
            public=[Case(np.arange(8.0), np.array([0, 0, 1, 1, 0, 1, 1, 1.0]), np.zeros(8), 0.5, 3,
                         label="a run of two, then a run of three"),
                    Case(np.arange(4.0), np.array([0, -1, -1, 0.0]), np.zeros(4), 0.5, 3,
                         label="never three in a row: no alarm (nan)"),
                    Case(np.arange(5.0), np.array([1, 1, 1, 0, 0.0]), np.zeros(5), 0.5, 3,
                         label="abnormal from the first sample")],
            hidden=[Case(T, MEASURED[0], PREDICTED, 0.3, 3), Case(T, MEASURED[2], PREDICTED, 0.3, 3),
                    Case(T, MEASURED[4], PREDICTED, 0.5, 5), Case(T, MEASURED[6], PREDICTED, 0.4, 4)],
            draw=Draw(3, t=T, measured=MEASURED, predicted=PREDICTED, threshold=(0.25, 0.8),
                      persistence=(1, 8)),
            equivalent={"compare: np.abs(np.asarray(measured) - np.asarray(predicted)) > "
                        "threshold -> np.abs(np.asarray(measured) - np.asarray(predicted)) >= "
                        "threshold": TIE},
            hint="the residual is measured - predicted; a sample is abnormal when |residual| > "
                 "threshold; the alarm is raised at the sample that completes the first run of "
                 "`persistence` abnormal samples in a row; return its time, or math.nan",
            stub="return the alarm time [s], or math.nan"),
        Question(
            "q5", function="detection_score", points=2, reference=diagnosis.detection_score,
            compare=Array(rtol=1e-9, atol=1e-9), params=("alarms", "onsets"), forbid=FORBID,
            credit="all",     # a score right on some run sets only is a wrong score
            public=[Case(np.array([math.nan, 1310.0, 2105.0, 900.0]),
                         np.array([math.nan, 1300.0, 2100.0, 1500.0]),
                         label="two detections, one alarm before its fault")],
            hidden=[Case(np.array([math.nan, 40.0, 1305.0, math.nan]),
                         np.array([math.nan, math.nan, 1300.0, 1650.0])),
                    Case(np.array([1300.0, 2130.0, 700.0]), np.array([1300.0, 2100.0, math.nan]),
                         label="an alarm at the onset itself detects it"),
                    Case(np.array([math.nan, math.nan]), np.array([math.nan, 10.0]))],
            draw=Draw(2, alarms=[np.array([math.nan, 5.0, 1320.0, math.nan, 2130.0]),
                                 np.array([math.nan, math.nan, 1302.0, 1660.0, 2101.0])],
                      onsets=[np.array([math.nan, math.nan, 1300.0, 1650.0, 2100.0]),
                              np.array([math.nan, 400.0, 1300.0, 1650.0, 2100.0])]),
            hint="a false alarm is an alarm on a healthy run (onset nan) or before the onset; a "
                 "detection an alarm at or after the onset; a miss a faulty run with no alarm. "
                 "Return np.array([mean delay of the detections (nan if none), false alarms, "
                 "misses])",
            stub="return np.array([mean_delay, false_alarms, misses])"),
        Question(
            "q6", function="dropout_alarm", points=2, reference=diagnosis.dropout_alarm,
            compare=Scalar(rtol=0.0, atol=1e-9), params=("t", "rpm", "window", "count"),
            forbid=FORBID,
            credit="all",     # a detector right on some runs only is a wrong detector
            public=[Case(np.arange(8.0), np.array([1.0, math.inf, 1, math.inf, math.inf, 1, 1, 1]),
                         4, 3, label="three lost in the window t = 1..4")],
            hidden=[Case(T_SPEED, SPEEDS[0], 10, 3), Case(T_SPEED, SPEEDS[1], 10, 3),
                    Case(T_SPEED, SPEEDS[3], 20, 4),
                    Case(np.arange(10.0), _lost_at(10, 0, 4, 7), 7, 3),
                    Case(np.arange(10.0), _lost_at(10, 0, 3, 6), 7, 3),
                    Case(np.arange(12.0), _lost_at(12, 0, 1, 2), 10, 3)],
            draw=Draw(3, t=T_SPEED, rpm=SPEEDS, window=(5, 20), count=(2, 6)),
            hint="lost = ~np.isfinite(rpm); at each sample count the lost samples among the last "
                 "`window` ones (the current included; fewer at the start); the alarm is the "
                 "first sample where that count reaches `count`; return its time, or math.nan",
            stub="return the alarm time [s], or math.nan"),
        Question(
            "q7", function="THRESHOLD_K", points=1, kind="variable", reference=ref_quiet_threshold,
            compare=Scalar(rtol=0.0, atol=1e-6), forbid=FORBID,
            equivalent={"const: 2 -> 1": "meas[:1]: the first healthy run (seed 81) is the "
                                         "noisier, so its quiet threshold is that of both runs",
                        "args: residual_alarm(t, m, predicted, g, 1) -> residual_alarm(t, "
                        "predicted, m, g, 1)": "the detector uses |measured - predicted|: "
                                               "swapping the two leaves it unchanged"},
            hint="the smallest threshold of GRID at which your residual_alarm with persistence "
                 "1 raises no alarm on either healthy run (meas[0], meas[1])"),
    ],
    manual=[
        Manual(
            "q8", heading="Written answer", answer="text",
            prompt="The threshold of q7 has no false alarm on these two runs. Would you put it into "
                   "a car? Explain the trade-off between false alarms and detection delay that the "
                   "threshold and the persistence set (the table of Part D), how you would choose "
                   "both for a fleet of engines, and which fault of this lab your detector finds "
                   "late or not at all, and why.",
            rubric=[
                Rubric("tradeoff", 1, "with numbers from Part D: a lower threshold or a shorter "
                                      "persistence detects sooner but alarms on noise; a persistence "
                                      "of n takes the per-sample false-alarm probability p to about "
                                      "p^n for n - 1 samples of delay"),
                Rubric("fleet", 1, "two runs say nothing about the tail a year of samples reaches: "
                                   "start from the noise distribution and a target false-alarm "
                                   "rate, add a margin for the parallel model's error on a real "
                                   "engine; and a fault found late or never (a valve stuck near its "
                                   "working opening, a fan that fails while it is off), because it "
                                   "does not move the measured quantity")]),
    ],
)
