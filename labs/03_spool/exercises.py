"""Lab 3: spool valve dynamics of the hydraulic fan drive (Patil 2012, eq. 2.10-2.19).

Expected outputs are computed from ``ecool`` at grading time by the reference functions
below, built on ``ecool.hydraulics`` (eq. 2.10, 2.14, the flow forces, the steady drive), not
on the master's solutions: loading the lab runs no notebook, and the master, graded as a
submission in the slow checks, is an independent check of them. The functions a question
asks the student to write are forbidden for that question.
"""

import math


import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ecool.hydraulics import (coil_current_rate, flow_force_coefficients, solenoid_force,
                              spool_acceleration, steady_drive)
from ecool.parameters import PlantParameters
from grader.compare import Array, Curve, Scalar
from grader.exercise import Case, Draw, Lab, Question

P = PlantParameters()

T_COIL = np.linspace(0.0, 0.025, 51)       # coil step grid [s]: 0-25 ms, about 5.6 L/R
T_COIL_COARSE = np.linspace(0.0, 0.1, 11)  # a coarser, longer grid [s]
T_SPOOL = np.linspace(0.0, 0.25, 101)      # spool step grid [s]: 3.6 slow time constants (97 %)
T_SPOOL_SHORT = np.linspace(0.0, 0.05, 26)  # the first 50 ms [s], where the coil lag shows

FORBID_STEADY = ["ecool.hydraulics.steady_drive", "ecool.hydraulics.steady_drive_map"]


def coil_current_reference(v_s, t):
    """Coil current [A] on the times ``t`` [s] after a voltage step ``v_s`` [V] from i = 0.

    Integrates ecool's eq. (2.10) right-hand side (``coil_current_rate``) to 1e-12, so the
    student's closed-form solution is checked against the library's ODE.
    """
    t = np.asarray(t, dtype=float)
    sol = solve_ivp(lambda _, y: [coil_current_rate(y[0], v_s, P)], (0.0, float(t[-1])), [0.0],
                    method="DOP853", t_eval=t, rtol=1e-12, atol=1e-14)
    return sol.y[0]


def spool_rest_reference(v_f):
    """``[F_s [N], x [m]]``: solenoid force and resting spool position at a constant ``v_f``."""
    return np.array([solenoid_force(v_f / P.R_coil, P), steady_drive(v_f, P).spool])


def spool_modes_reference(v_f):
    """``[omega_n [rad/s], zeta [-]]`` of eq. (2.14) linearised at ``v_f`` [V]: stiffness
    ``k_val + k_ff`` and damping ``b_val + b_ff``, the flow-force terms of
    ``ecool.hydraulics.flow_force_coefficients``."""
    k_ff, b_ff = flow_force_coefficients(v_f, P)
    stiffness, damping = P.k_val + k_ff, P.b_val + b_ff
    return np.array([math.sqrt(stiffness / P.m_s),
                     damping / (2.0 * math.sqrt(stiffness * P.m_s))])


def spool_step_reference(v_s, t):
    """Spool position [m] on the times ``t`` [s] after a step of ``v_s`` [V] from rest:
    ecool's eq. (2.10) (``coil_current_rate``) and eq. (2.14) (``spool_acceleration``, the
    force of the present current) integrated to rtol 1e-9, atol far below the 0.1-0.5 mm
    travel (LSODA: the fast mode is 0.65 ms, the slow one 70 ms)."""
    t = np.asarray(t, dtype=float)

    def rhs(_, y):
        i, x, x_dot = y
        return [coil_current_rate(i, v_s, P), x_dot, spool_acceleration(x, x_dot, i, v_s, P)]

    sol = solve_ivp(rhs, (0.0, float(t[-1])), [0.0, 0.0, 0.0], method="LSODA", t_eval=t,
                    rtol=1e-9, atol=[1e-12, 1e-14, 1e-12])
    return sol.y[1]


def steady_fan_speed_reference(v_f):
    """Steady fan speed [rad/s] at a constant valve voltage ``v_f`` [V]."""
    return steady_drive(v_f, P).omega_fan


def v_553_reference():
    """The valve voltage [V] whose steady hydraulic power ``P_L Q_L`` is 553 W (Table 2.3,
    test 1): the root of ``steady_drive(v).power - 553`` over 1-10 V (the power rises
    monotonically with the voltage)."""
    return brentq(lambda v: steady_drive(v, P).power - 553.0, 1.0, 10.0, xtol=1e-10)


LAB = Lab(
    name="spool",
    title="Lab 3: spool valve dynamics of the hydraulic fan drive",
    master="master.ipynb",
    preload=["scipy.integrate", "scipy.optimize", "matplotlib.pyplot", "ecool"],
    seed="spool-valve-ng6-2.14",
    questions=[
        Question("q1", function="coil_current", points=1, reference=coil_current_reference,
                 compare=Curve(rtol=1e-6, atol=1e-9), params=("v_s", "t"),
                 public=[Case(7.34, T_COIL, label="7.34 V, top of the Appendix E table"),
                         Case(4.5, T_COIL, label="4.5 V: 1 A at steady state")],
                 hidden=[Case(10.0, T_COIL), Case(2.65, T_COIL_COARSE)],
                 draw=Draw(3, v_s=(0.5, 10.0), t=T_COIL),
                 hint="i(t) = (V/R)(1 - exp(-t/tau)) with tau = L/R = 4.44 ms and i(0) = 0; "
                      "evaluate it on the whole array t (numpy broadcasts) and return an array "
                      "of the same shape",
                 stub="return the coil current [A] at the times t [s] after a step of v_s [V]"),
        Question("q2", function="spool_rest", points=2, reference=spool_rest_reference,
                 compare=Array(rtol=1e-6, atol=1e-12), params=("v_f",),
                 forbid=["ecool.hydraulics.solenoid_force"] + FORBID_STEADY,
                 public=[Case(7.34, label="7.34 V"), Case(2.65)],
                 hidden=[Case(4.3), Case(10.0)],
                 draw=Draw(3, v_f=(0.5, 10.0)),
                 hint="at rest i = V/R; F_s = N_t^2 a mu_0 i^2 / (4 l_g) with mu_0 = p.mu_0 = "
                      "4 pi 1e-7 H/m (Table 2.2's 4.9e-8 'H/mm' is that constant per inch, "
                      "mislabelled); the spring and the flow-force stiffness hold it: "
                      "x = F_s / (k_val + k_ff), k_ff from flow_force_coefficients(v_f, p)",
                 stub="return np.array([F_s, x]): solenoid force [N] and resting spool "
                      "position [m] at the constant voltage v_f [V]"),
        Question("q3", function="spool_modes", points=2, reference=spool_modes_reference,
                 compare=Array(rtol=1e-6, atol=1e-9), params=("v_f",),
                 public=[Case(7.34, label="7.34 V"), Case(2.65)],
                 hidden=[Case(0.0), Case(6.1)],
                 draw=Draw(3, v_f=(0.0, 10.0)),
                 hint="m_s x'' + (b_val + b_ff) x' + (k_val + k_ff) x = F_s: omega_n = "
                      "sqrt(K/m_s), zeta = B / (2 sqrt(K m_s)) with K = k_val + k_ff and "
                      "B = b_val + b_ff (both flow-force terms, at this voltage)",
                 stub="return np.array([omega_n, zeta]): natural frequency [rad/s] and damping "
                      "ratio [-] of the spool with flow forces at v_f [V]"),
        Question("q4", function="spool_step", points=3, reference=spool_step_reference,
                 compare=Curve(rtol=1e-3, atol=1e-9), params=("v_s", "t"),
                 forbid=["ecool.hydraulics.spool_acceleration"],
                 public=[Case(7.34, T_SPOOL, label="7.34 V step")],
                 # Most cases are the first 50 ms, where the damping sets the response: the
                 # flow-force damping b_ff is 0.15 % of b_val, and over the whole step its
                 # omission stays inside the tolerance. The two long cases end at 0.25 s, 97 %
                 # of the rest position: a student's step costs its integrator per simulated
                 # second (the example's hand-written RK4, 1 s of CPU per second), and 0.5 s
                 # killed no mutant that 0.25 s spares (grader audit, both grids).
                 hidden=[Case(2.0, T_SPOOL), Case(10.0, T_SPOOL_SHORT), Case(4.0, T_SPOOL_SHORT)],
                 draw=Draw(2, v_s=(1.0, 10.0), t=T_SPOOL_SHORT),
                 equivalent={"drop: p.b_val + b_ff -> p.b_val":
                             "b_ff is 0.15 % of the damping: leaving it out moves the step by "
                             "0.04-0.12 % of its range, the size of the error the 0.1 % "
                             "tolerance accepts from solve_ivp's default rtol; q3 checks b_ff "
                             "to 1e-6"},
                 hint="integrate the state (i, x, x') from rest: di/dt from eq. (2.10), then "
                      "x'' from eq. (2.14) with F_s(i) of the *current* i(t), not of V/R; keep "
                      "the solver's atol far below the 0.1-0.5 mm travel (e.g. 1e-12 m)",
                 stub="return the spool position x [m] at the times t [s] after a step of "
                      "v_s [V] applied at t = 0 to the coil at rest"),
        Question("q5", function="steady_fan_speed", points=3,
                 reference=steady_fan_speed_reference,
                 compare=Scalar(rtol=1e-6, atol=1e-6), params=("v_f",), forbid=FORBID_STEADY,
                 public=[Case(7.34, label="7.34 V"), Case(4.3)],
                 hidden=[Case(0.0), Case(10.0)],
                 draw=Draw(3, v_f=(0.5, 10.0)),
                 # All or nothing: the closed valve (0 V) is one input, so a share per case
                 # would pay a function that is wrong there most of the points.
                 credit="all",
                 equivalent={
                     **dict.fromkeys(["compare: x <= 0.0 -> x < 0.0", "const: 0.0 -> -1.0",
                                      "const: 0.0 -> -273.15"],
                                     "at x = 0 (0 V) the closed valve passes no flow, so the "
                                     "root search finds omega = 0 as well"),
                     **dict.fromkeys(["const: 1.0 -> 1.1", "const: 1.0 -> 2.0",
                                      "const: 1.0 -> 274.15",
                                      "compare: surplus(top) > 0.0 -> surplus(top) >= 0.0",
                                      "const: 0.0 -> -1.0 [3]", "const: 0.0 -> -273.15 [3]",
                                      "const: 2.0 -> 2.2", "const: 2.0 -> 3.0",
                                      "const: 2.0 -> 275.15", "const: 2.0 -> -271.15"],
                                     "the doubling loop only looks for a bracket: any start, "
                                     "growth factor or stop that ends with surplus(top) <= 0 "
                                     "(surplus is about 1e-4 m^3/s) brackets the same root"),
                 },
                 hint="at steady state the torque balance (2.17) gives P_L = T_load(omega) / "
                      "(eta_hm D_m), and continuity (2.15) C_d w x sqrt((P_s - P_L)/rho) = "
                      "D_m omega + C_im P_L: one equation in omega, decreasing, root between 0 "
                      "and a few thousand rad/s (brentq); at 0 V the spool is closed and the "
                      "fan stands still",
                 stub="return the steady fan speed [rad/s] at the constant voltage v_f [V]"),
        Question("q6", function="V_553", points=2, kind="variable", reference=v_553_reference,
                 compare=Scalar(rtol=0.0, atol=0.005),
                 hint="the steady hydraulic power P_L Q_L [W] rises monotonically with the "
                      "voltage: solve P_L Q_L = 553 W (0.553 kW, Table 2.3 test 1) for v_f; "
                      "the power is the load's, P_L times Q_L, not P_s times Q_L",
                 stub="return the steady hydraulic power P_L Q_L [W] at the constant voltage "
                      "v_f [V], from your q5 (then set V_553 below)"),
    ],
)
