"""Exercises of Lab 6, LQR fan control that prices actuator power (thesis future work a).

q1, q2 and q4 are graded against ``ecool.linearize`` (the operating point, the central-
difference linearisation and ``control.lqr`` on it), which the students re-write, so the three
``ecool.linearize`` routes to them are forbidden in every question (one forbidden set: the
notebook runs once per grading). q3 has an independent one-line reference (eigenvalues by
numpy). q5-q8 use the master's solutions; ``tests/test_lab_06_lqr.py`` checks those against
independent computations (a secant of the tabulated fan map, an integrated closed-loop response,
the Riccati cost). Temperatures in kelvin [K], speeds in rpm, voltages [V], power [W]. The
written answer of Part F (q9) is marked by hand: its rubric is the master's marking guide.
Part E's simulations, and so the references of q6 and q7, run on the compiled loop
(``method="compiled"``, which takes ``StateFeedback``), compiled once per batch in the fork
server (``warm``); Part F's future configuration stays on the adaptive path.
"""

import control
import numpy as np

from ecool.linearize import linearize, operating_point
from ecool.units import celsius_to_kelvin, rpm_to_rad_s
from grader.compare import Array, Scalar
from grader.exercise import Case, Draw, Lab, Question
from grader.manual import Manual, Rubric

T_REF_88C = celsius_to_kelvin(88.0)      # set point of test 1 (Table A.2) [K]
T_REF_89C = celsius_to_kelvin(89.0)      # set point of tests 2-5 [K]
RPM_LIGHT = 1935.0                       # test 1's light-load speed (Table A.2) [rpm]
T_REFS = (T_REF_88C - 1.0, T_REF_89C + 3.0)
"""Set points drawn inside the thermostat's band (85-95 degC, eq. 2.3) where the fan can hold
every drawn speed: 87 degC at 2400 rpm needs the most, 9.0 V of the 10 V."""
RPMS = (900.0, 2400.0)                   # drawn engine speeds: idle to above test 6's 2348 rpm

FORBID = ["ecool.linearize.operating_point", "ecool.linearize.linearize",
          "ecool.linearize.lqr_controller", "ecool.linearize._thermal_rhs"]
"""The reference routes of q1, q2 and q4, forbidden in every question: the guided cells build
the LQR from the students' own functions (``StateFeedback`` and ``OperatingPoint`` stay allowed)."""

STEP = "the difference step of the fan's slope: 10 % of 1e-4 V moves the slope by far less than " \
       "the tolerance (the fan map is smooth; its third derivative is what a step changes)"


def _model(rpm, t_ref):
    return linearize(operating_point(rpm_to_rad_s(rpm), t_ref))


def ref_hold_point(rpm, t_ref):
    """``[T_r*, V_f*]`` of ``ecool.linearize.operating_point``."""
    op = operating_point(rpm_to_rad_s(rpm), t_ref)
    return np.array([op.T_r, op.v_f])


def ref_jacobian(rpm, t_ref):
    """``[A | B]`` (2 x 3) of ``ecool.linearize.linearize`` (central differences)."""
    sys = _model(rpm, t_ref)
    return np.hstack([sys.A, sys.B])


def ref_time_constants(a):
    """``-1 / Re(lambda)`` of the eigenvalues of ``a``, ascending [s]."""
    return np.sort(-1.0 / np.linalg.eigvals(np.asarray(a, dtype=float)).real)


def ref_lqr_gain(rpm, t_ref, q_e, r):
    """``control.lqr`` on ecool's model with ``Q = diag(q_e, 0)``, ``R = r``: ``[k_e, k_r]``."""
    sys = _model(rpm, t_ref)
    k, _, _ = control.lqr(sys.A, sys.B, np.diag([q_e, 0.0]), np.array([[r]]))
    return np.asarray(k).ravel()


A_COMPLEX = np.array([[-0.02, 0.05], [-0.04, -0.01]])
"""A stable matrix with complex eigenvalues (-0.015 +/- 0.0447j): the time constant is the
real part's, 66.7 s for both."""
A_MODELS = [ref_jacobian(rpm, t)[:, :2] for rpm, t in ((1935.0, T_REF_88C), (883.0, T_REF_88C),
                                                         (2308.0, T_REF_89C))]

POINT_CASES = {
    "public": [Case(RPM_LIGHT, T_REF_88C, label="test 1, light load, 88 degC")],
    "hidden": [Case(883.0, T_REF_88C), Case(2308.0, T_REF_89C)],   # idle; test 2's 2308 rpm
    "draw": Draw(3, rpm=RPMS, t_ref=T_REFS)}
"""The operating points of q1 and q2 (q2 linearises about q1's point)."""

LAB = Lab(
    name="lqr",
    title="Lab 6: LQR fan control that prices actuator power",
    master="master.ipynb",
    preload=["ecool", "ecool.linearize", "ecool.future", "ecool.simulate", "ecool.hydraulics",
             "ecool.engine", "ecool.thermostat", "ecool.profiles", "ecool.units",
             "ecool.parameters", "ecool.controllers", "control", "scipy.optimize",
             "scipy.linalg", "matplotlib", "matplotlib.pyplot"],
    seed="lab06-riccati-prices-7c1e",
    # one short run of the compiled loop: every controller kind (the PID here, the LQR's
    # StateFeedback) is the same compiled function, whose machine code every sandbox inherits
    warm="from ecool.profiles import engine_test\nfrom ecool.simulate import simulate\n"
         "simulate(engine_test(1), t_end=60.0, method='compiled')",
    questions=[
        Question(
            "q1", function="hold_point", points=2, reference=ref_hold_point,
            compare=Array(rtol=1e-7, atol=1e-6), params=("rpm", "t_ref"), forbid=FORBID,
            **POINT_CASES,
            hint="eq. (2.1) at rest: Q_in = C_pc m_c phi(t_ref) (t_ref - T_r) gives T_r; eq. (2.2) "
                 "at rest, with ecool's T_r - T_inf in the air term, is one equation in V_f: "
                 "solve g (t_ref - T_r) = eps C_pa rho_a A_rad k_fan omega_fan(V_f) (T_r - T_inf) "
                 "with brentq on [0, 10] V, omega_fan from steady_drive(V_f, P)",
            stub="return np.array([T_r [K], V_f [V]]) at rest with T_e = t_ref"),
        Question(
            "q2", function="jacobian", points=3, reference=ref_jacobian,
            compare=Array(rtol=1e-5, atol=1e-9), params=("rpm", "t_ref"), forbid=FORBID,
            credit="all",       # every case has the same terms: a wrong term is wrong everywhere
            equivalent={"const: 0.0001 -> 0.00011": STEP},
            **POINT_CASES,
            hint="differentiate eq. (2.1)-(2.2) at the q1 point: phi = psi (T_e - T_low) / "
                 "(T_high - T_low) inside the band, so g = C_pc m_c phi depends on T_e and "
                 "dg/dT_e (T_e - T_r) enters both rows; B has 0 in the engine row (the fan acts "
                 "through the radiator) and -eps C_pa rho_a A_rad k_fan (T_r - T_inf) "
                 "d omega_fan/dV / C_r below (central difference of steady_drive)",
            stub="return np.array([[a11, a12, b1], [a21, a22, b2]]) [1/s, K/(V s)]"),
        Question(
            "q3", function="time_constants", points=1, reference=ref_time_constants,
            compare=Array(rtol=1e-9, atol=1e-9), params=("a",), forbid=FORBID,
            public=[Case(np.diag([-0.1, -0.004]), label="decoupled: 10 s and 250 s"),
                    Case(A_COMPLEX, label="complex pair: the real part sets the decay")],
            hidden=[Case(A_MODELS[0]), Case(A_MODELS[1])],
            draw=Draw(2, a=A_MODELS),
            hint="tau = -1 / Re(lambda) for each eigenvalue of a (np.linalg.eigvals), sorted "
                 "from fast to slow",
            stub="return the time constants [s], ascending"),
        Question(
            "q4", function="lqr_gain", points=2, reference=ref_lqr_gain,
            compare=Array(rtol=1e-4, atol=1e-7), params=("rpm", "t_ref", "q_e", "r"),
            forbid=FORBID,
            public=[Case(RPM_LIGHT, T_REF_88C, 1.0, 1.0, label="test 1, q_e = 1, r = 1")],
            hidden=[Case(883.0, T_REF_88C, 4.0, 0.2), Case(2308.0, T_REF_89C, 0.5, 30.0)],
            draw=Draw(3, rpm=RPMS, t_ref=T_REFS, q_e=(0.2, 5.0), r=(0.1, 50.0)),
            hint="control.lqr(A, B, Q, R) with your jacobian's A and B, Q = diag(q_e, 0) (the "
                 "radiator temperature is not priced) and R = [[r]]; return the gain as a "
                 "flat array [k_e, k_r] (python-control returns a 1 x 2 matrix)",
            stub="return np.array([k_e, k_r]) [V/K] of u = -K x"),
        Question(
            "q5", function="fan_price", points=1, reference="master",
            compare=Scalar(rtol=1e-5, atol=0.0), params=("v", "dp_max"), forbid=FORBID,
            equivalent={"const: 0.0001 -> 0.00011": STEP},
            public=[Case(7.1608, 100.0, label="test 1's holding voltage, 100 W accepted")],
            hidden=[Case(3.0, 50.0), Case(9.0, 400.0)],
            draw=Draw(3, v=(2.0, 9.5), dp_max=(20.0, 500.0)),
            hint="Bryson's rule on the fan's hydraulic power: a deviation dV costs dP = "
                 "(dP/dV) dV watts, so r = ((dP/dV) / dp_max)^2 with dP/dV a central "
                 "difference of steady_drive(v, P).power",
            stub="return r [1/V^2] that prices dp_max watts like 1 K of error"),
        Question(
            "q6", function="test1_metrics", points=2, reference="master",
            compare=Array(rtol=1e-3, atol=1e-3), params=("q_e", "r"), forbid=FORBID,
            public=[Case(1.0, 1.0, label="q_e = 1, r = 1")],
            draw=Draw(1, q_e=(0.5, 5.0), r=(0.5, 20.0)),
            hint="design at test 1's light load (1935 rpm, 88 degC) with your hold_point and "
                 "lqr_gain, run simulate(TEST1, StateFeedback(tuple(k), OperatingPoint(omega_e, "
                 "t_ref, T_r, V_f)), t_end=2545.0, method='compiled') and return your "
                 "window_metrics of the run: mean |e| over Table 2.1's 2323 +/- 50 s and the "
                 "fan's hydraulic energy over 2003-2545 s in kJ",
            stub="return np.array([mean |e| [K], fan energy [kJ]]) on test 1"),
        Question(
            "q7", function="ENERGY_SAVED_KJ", points=1, kind="variable", reference="master",
            compare=Scalar(rtol=0.0, atol=0.5), forbid=FORBID,
            hint="the PID of Table A.1's fan energy over 2003-2545 s on test 1 minus the "
                 "LQR's with q_e = 1 and r = fan_price(V_f*, 100 W), both from your "
                 "window_metrics [kJ]"),
        Question(
            "q8", function="effort_split", points=2, reference="master",
            compare=Array(rtol=1e-6, atol=1e-12), params=("r_pump",), forbid=FORBID,
            public=[Case(1.0, label="pump priced like the fan")],
            hidden=[Case(1000.0)],
            draw=Draw(2, r_pump=[0.01, 0.1, 10.0, 100.0]),
            hint="with k = lqr_future_controller(TEST1, r=(1.0, 10.0, r_pump)).gain and the "
                 "closed loop A_cl = A - B k of design_model(TEST1), each integral of a "
                 "quadratic form x' M x from x(0) = [1 K, 0] is x(0)' W x(0) with "
                 "A_cl' W + W A_cl + M = 0 (scipy.linalg.solve_continuous_lyapunov(A_cl.T, -M)); "
                 "M = diag(1, 0) for the error, outer(k[i], k[i]) for actuator i",
            stub="return np.array([int e^2, int dV_f^2, int dvalve^2, int dm_pump^2]) dt"),
    ],
    manual=[
        Manual(
            "q9", heading="Written answer", answer="text",
            prompt="Interpret the trade-off curve. Why does pricing the pump move the effort to the "
                   "fan, and why does the error integral grow at the same time (look at the columns "
                   "of B in design_model(TEST1))? The simulated pump energy over the stage does not "
                   "fall as the pump's price rises, it grows: what does the LQR's quadratic cost "
                   "price, and what would you change to cut the pump's energy?",
            rubric=[
                Rubric("shift", 1, "the LQR buys the correction from the actuator that stays cheap "
                                   "(the fan's effort rises as the pump's falls), and the error lasts "
                                   "longer because the fan reaches T_e only through the radiator and "
                                   "the coolant coupling, while the pump's column of B has an "
                                   "engine-row entry"),
                Rubric("cost", 1, "the cost prices deviations about u*, in (kg/s)^2, not watts: the "
                                  "pump's steady power is paid at any price and where the loop rests "
                                  "decides the energy; to cut it, price the power (its slope in R) or "
                                  "move the design point")]),
    ],
)
