"""Exercises of Lab 7, the fan's parasitic power: what is graded, against what.

Every expected value comes from ``ecool.fan_energy`` (the reference methods the students
re-write, all forbidden in every question) or, for the table over Table A.2, from the master.
Traces are the PID runs of Table A.1 on three tests of Table A.2 (1, 5, 8: one, two and four
high-speed stages, the ram-air burst of test 5), reduced two-node plant through the compiled
loop (``method="compiled"``), resampled onto two
shared time grids over their first 2700 s, so that every drawn time grid fits every drawn
trace. Times in seconds [s], speeds in rad/s, powers in watts [W], energies in joules [J]. The
written answer of Part E (q9) is marked by hand: its rubric is the master's marking guide.
"""

import numpy as np

from ecool import TABLE_A1_PID, engine_test, simulate
from ecool import fan_energy
from ecool.units import celsius_to_kelvin, rpm_to_rad_s
from grader.compare import Array, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.manual import Manual, Rubric

_RNG = np.random.default_rng(20120707)      # the uneven grid only
SPAN = 2700.0                               # s: inside the shortest test (test 3, 2760 s)
GRID = np.linspace(0.0, SPAN, 271)          # s: every 10 s
UNEVEN = np.r_[0.0, np.sort(_RNG.uniform(0.0, SPAN, 269)), SPAN]
"""s: 271 uneven times, so that a rule that counts the wrong end of each interval, or takes a
time step of 1, is wrong on it."""
LATE = GRID + 600.0                         # s: a log that does not start at 0 (q5's share
                                            # is of t[-1] - t[0], not of t[-1])
RATIO = fan_energy.design_ratio()           # the belt of the lab (1.407)


def _traces(test):
    """Fan and engine speed [rad/s] and P_L Q_L [W] of a PID run, on GRID and on UNEVEN."""
    run = simulate(engine_test(test), TABLE_A1_PID, t_end=SPAN, method="compiled")
    out = {}
    for name, grid in (("grid", GRID), ("uneven", UNEVEN)):
        out[name] = (np.interp(grid, run.t, rpm_to_rad_s(run["omega_fan_rpm"])),
                     np.interp(grid, run.t, rpm_to_rad_s(run["omega_e_rpm"])),
                     np.interp(grid, run.t, 1e3 * run["P_sys_kW"]))
    return out


TRACES = {n: _traces(n) for n in (1, 5, 8)}
FANS = [TRACES[n][g][0] for n in TRACES for g in ("grid", "uneven")]
ENGINES = [TRACES[n][g][1] for n in TRACES for g in ("grid", "uneven")]
POWERS = [TRACES[n][g][2] for n in TRACES for g in ("grid", "uneven")]
BELTS = [RATIO * w for w in ENGINES]
TIED = np.where(np.arange(len(GRID)) % 3 == 0, FANS[1], BELTS[1])
"""rad/s: a belt speed equal to the fan's at every third sample, where "slower" must be strict."""

FORBID = ["ecool.fan_energy.fan_shaft_power", "ecool.fan_energy.drive_powers",
          "ecool.fan_energy.hydraulic_crank_power", "ecool.fan_energy.cooling_fan_speed",
          "ecool.fan_energy.design_ratio", "ecool.fan_energy.belt_crank_power",
          "ecool.fan_energy.trapezoid_energy", "ecool.fan_energy.fuel_mass",
          "ecool.fan_energy.slow_share", "ecool.fan_energy.break_even_pressure",
          "ecool.fan_energy.compare_run", "numpy.trapezoid", "scipy.integrate.trapezoid"]
"""Every reference method of the lab, and the library trapezoid rules, forbidden in every
question: the guided cells use the students' own functions, and one forbidden set lets one
run of the notebook grade them all."""


def ref_drive_powers(omega_fan):
    """``[shaft, motor, supply]`` [W] of the quasi-steady drive, through ecool."""
    return np.array(fan_energy.drive_powers(omega_fan))


def ref_belt_ratio(omega_e, t_ref):
    """Belt ratio that meets the steady need at ``(omega_e, t_ref)``, through ecool."""
    return fan_energy.cooling_fan_speed(omega_e, t_ref) / omega_e


def ref_fuel_grams(energy):
    """Fuel [g] for a crankshaft energy [J], through ecool."""
    return 1e3 * fan_energy.fuel_mass(energy)


LAB = Lab(
    name="energy",
    title="Lab 7: The fan's parasitic power",
    master="master.ipynb",
    preload=["ecool", "ecool.simulate", "ecool.fastloop", "ecool.fan_energy", "ecool.profiles",
             "ecool.engine", "ecool.thermostat", "ecool.hydraulics", "ecool.units",
             "ecool.parameters", "scipy.integrate", "matplotlib", "matplotlib.pyplot"],
    seed="lab07-belt-or-hydraulics-9c3e",
    # one short run of the compiled loop with the lab's PID: every sandbox inherits its
    # machine code instead of loading it from numba's cache (about 1 s of CPU each)
    warm="from ecool import TABLE_A1_PID, simulate\nfrom ecool.profiles import engine_test\n"
         "simulate(engine_test(1), TABLE_A1_PID, t_end=60.0, method='compiled')",
    questions=[
        Question(
            "q1", function="drive_powers", points=2, reference=ref_drive_powers,
            compare=Array(rtol=1e-9, atol=1e-9), params=("omega_fan",), forbid=FORBID,
            public=[Case(200.0, label="200 rad/s (1910 rpm)")],
            hidden=[Case(0.5), Case(30.0), Case(480.0)],
            draw=Draw(3, omega_fan=(1.0, 500.0)),
            hint="T = fan_load_torque(omega_fan, P); P_L = T / (eta_hm D_m); Q_L = D_m omega_fan "
                 "+ C_im P_L; return np.array([T omega_fan, P_L Q_L, P_s Q_L])",
            stub="return np.array([shaft, motor, supply]) in W"),
        Question(
            "q2", function="trapezoid_energy", points=1,
            reference=fan_energy.trapezoid_energy, compare=Scalar(rtol=1e-9, atol=1e-9),
            params=("t", "power"), forbid=FORBID,
            public=[Case(np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0, 2.0]),
                         label="a ramp, then 2 W for 2 s: 1 + 4 J")],
            hidden=[Case(UNEVEN, POWERS[1]), Case(GRID, POWERS[4])],
            draw=Draw(3, t=[GRID, UNEVEN], power=POWERS),
            hint="sum over the intervals of (P_k + P_k+1) / 2 times (t_k+1 - t_k): np.diff(t) "
                 "gives the steps, which are not all equal",
            stub="return the energy [J]"),
        Question(
            "q3", function="belt_ratio", points=2, reference=ref_belt_ratio,
            compare=Scalar(rtol=1e-9, atol=1e-12), params=("omega_e", "t_ref"), forbid=FORBID,
            public=[Case(rpm_to_rad_s(2500.0), celsius_to_kelvin(88.0),
                         label="the design point: 2500 rpm, 88 C")],
            hidden=[Case(rpm_to_rad_s(1935.0), celsius_to_kelvin(89.0)),
                    Case(rpm_to_rad_s(883.0), celsius_to_kelvin(93.0))],
            draw=Draw(3, omega_e=(rpm_to_rad_s(900.0), rpm_to_rad_s(2600.0)),
                      t_ref=(celsius_to_kelvin(87.0), celsius_to_kelvin(95.0))),
            hint="Q_in = heat_input(omega_e, P); phi = opening(t_ref, P); T_r = t_ref - Q_in / "
                 "(c_pc m_c phi) with m_c = coolant_flow(omega_e, P); the fan speed is Q_in / "
                 "(eps_fan c_pa rho_a A_rad k_fan_air (T_r - T_inf)); divide it by omega_e",
            stub="return the drive ratio (fan speed per engine speed)"),
        Question(
            "q4", function="belt_power", points=2, reference=fan_energy.belt_crank_power,
            compare=Array(rtol=1e-9, atol=1e-9), params=("omega_e", "ratio"), forbid=FORBID,
            public=[Case(rpm_to_rad_s(np.array([883.0, 1935.0, 2500.0])), 1.4,
                         label="idle, test 1's high stage and 2500 rpm at ratio 1.4")],
            hidden=[Case(ENGINES[0], RATIO), Case(ENGINES[3], 0.9)],
            draw=Draw(2, omega_e=ENGINES, ratio=(0.8, 2.0)),
            hint="the fan turns at ratio * omega_e; its shaft takes fan_load_torque times that "
                 "speed; the crankshaft pays that over the belt's efficiency 0.95",
            stub="return the crankshaft power [W] at each engine speed"),
        Question(
            "q5", function="slow_share", points=2, reference=fan_energy.slow_share,
            compare=Scalar(rtol=1e-9, atol=1e-12), params=("t", "omega_fan", "omega_belt"),
            forbid=FORBID,
            public=[Case(np.array([2.0, 3.0, 5.0, 8.0, 9.0]), np.array([0.0, 1.0, 3.0, 0.5, 0.0]),
                         np.ones(5), label="from 2 s to 9 s: slow on [2, 3) and [8, 9); equal "
                                           "on [3, 5)")],
            hidden=[Case(UNEVEN + 300.0, FANS[3], BELTS[3]), Case(LATE, FANS[4], BELTS[4]),
                    Case(UNEVEN + 1000.0, FANS[1], TIED)],
            draw=Draw(3, t=[LATE, UNEVEN + 300.0], omega_fan=FANS, omega_belt=BELTS),
            credit="all",       # ties and the log's start are branches: wrong on one is wrong
            hint="an interval [t_k, t_k+1) counts when omega_fan[k] < omega_belt[k] (strictly, at "
                 "its left sample); add those intervals' lengths and divide by t[-1] - t[0]",
            stub="return the share of the time in [0, 1]"),
        Question(
            "q6", function="fuel_grams", points=1, reference=ref_fuel_grams,
            compare=Scalar(rtol=1e-9, atol=1e-9), params=("energy",), forbid=FORBID,
            public=[Case(3.6e6, label="1 kWh")],
            hidden=[Case(2.45e6), Case(-1.5e6)],
            draw=Draw(3, energy=(-5.0e6, 5.0e6)),
            hint="m = E / (eta_b LHV) with eta_b = 0.30 and LHV = 44.0 MJ/kg; in grams",
            stub="return the fuel [g] (negative for an energy that is negative)"),
        Question(
            "q7", function="FUEL_SAVED_G", points=2, kind="variable", reference="master",
            compare=Array(rtol=0.01, atol=1.0), forbid=FORBID,
            hint="for each test 1-10: the PID run of Table A.1; its hydraulic crankshaft energy "
                 "(your supply power over eta_pump, integrated) and the belt's at RATIO; "
                 "fuel_grams of belt minus hydraulic"),
        Question(
            "q8", function="break_even_pressure", points=2,
            reference=fan_energy.break_even_pressure, compare=Scalar(rtol=1e-9, atol=1e-6),
            params=("t", "omega_fan", "belt_energy"), forbid=FORBID,
            public=[Case(np.array([0.0, 100.0]), np.array([200.0, 200.0]), 1.0e5,
                         label="a fan held at 200 rad/s for 100 s against 100 kJ")],
            hidden=[Case(UNEVEN, FANS[1], 8.0e5), Case(GRID, FANS[4], 1.3e6)],
            draw=Draw(3, t=[GRID, UNEVEN], omega_fan=FANS, belt_energy=(3.0e5, 2.0e6)),
            hint="the oil the supply delivers is the integral of Q_L (your drive_powers' supply "
                 "over P_s); the pump needs P_s times it over eta_pump = 0.85; solve for P_s",
            stub="return the break-even supply pressure [Pa]"),
    ],
    manual=[
        Manual(
            "q9", heading="Written answer", answer="text",
            prompt="When does the hydraulic drive not save energy against the belt fan, and why: "
                   "name the loss and where in the chain it sits, and say how it changes with the "
                   "cooling demand (tests 5 and 8, Part A's valve efficiency). What does the result "
                   "mean for a fleet: which change to the drive would you ask for before fitting it, "
                   "and what would you measure to state the fleet's fuel saving honestly?",
            rubric=[
                Rubric("loss", 1, "the valve's throttling of the fixed supply pressure, "
                                  "(P_s - P_L) Q_L with P_L/P_s below 25 % (not the motor, not the "
                                  "fan's off-time), worst where demand is long and steady (tests "
                                  "6-8), least where the fan is kept off (test 5: ram air)"),
                Rubric("fleet", 1, "as built the drive costs fuel; ask for a supply that follows the "
                                   "load (load-sensing or variable-displacement pump, lower P_s) "
                                   "below the break-even pressure; measure the pump's real "
                                   "efficiency and standby loss, the duty cycle and ambient "
                                   "conditions, and the engine's marginal fuel per kWh")]),
    ],
)
