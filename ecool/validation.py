"""The thesis's validation targets, each measured on the model.

:func:`validation_targets` runs the simulations and returns one :class:`Target` per claim of
Patil (2012) that the model can be held to; :func:`write_report` writes them, with figures,
as ``docs/validation.md``. The tolerances and their reasons are part of each target.
"""

import dataclasses
import os
from dataclasses import dataclass

import numpy as np

from .controllers import POnly, TABLE_A1_P_ONLY, TABLE_A1_PID, controller_for_test
from .derivations import HEAT_INPUT_POINTS, TABLE_2_3
from .engine import heat_input
from .fastloop import MAX_STEP
from .faults import Fault
from .fastloop_full import DRIVE_SUBSTEPS, MAX_STEP as FULL_MAX_STEP
from .parameters import PlantParameters
from .profiles import engine_test
from .simulate import simulate
from .units import rpm_to_rad_s

__all__ = ["Target", "TABLE_2_1", "validation_targets", "format_table", "write_report",
           "DELAY_CELLS", "p_only_explanation", "compiled_errors", "compiled_full_errors",
           "compiled_fault_errors", "compiled_feedback_errors", "COMPILED_TOLERANCE_K",
           "COMPILED_FAULTS", "COMPILED_FEEDBACK"]

# Table 2.1: test -> (event time [s], engine speed [rpm], |e_Te| [K]).
TABLE_2_1 = {1: (2323, 1935, 0.25), 2: (2717, 2308, 0.32), 3: (2694, 2143, 0.44),
             4: (2570, 1935, 0.28), 5: (2485, 1875, 0.30), 6: (2279, 2124, 1.91),
             7: (2855, 2159, 1.89), 8: (2332, 2069, 1.46), 9: (2233, 2308, 1.76),
             10: (2128, 2000, 1.45)}
DELAY_CELLS = 40          # transport cells of the delay model (converged: see tests)
_WINDOW = 50.0            # s, half-width of the window around a Table 2.1 event time
COMPILED_TOLERANCE_K = 0.003   # compiled loop against the adaptive reference, max |dT_e|
COMPILED_COARSE_STEP = 2.5     # s: the coarser step reported beside the default (benchmarks)
COMPILED_FAULTS = ((1, "thermostat_stuck@1300,opening=0"), (1, "thermostat_stuck@1400,opening=0.9"),
                   (1, "fan_stopped@2100"), (1, "fan_stopped@2250.37"),
                   (5, "thermostat_stuck@3100.5,opening=0"), (5, "thermostat_stuck@900,opening=0.9"),
                   (5, "fan_stopped@2200"))
"""Plant faults of ``ecool.faults`` (``Fault.parse`` text) on which the compiled loop is held
to the adaptive path: each kind on test 1 (no ram air) and test 5 (ram air from 2910 s), at
idle and at high speed, one onset off the 1 s grid each."""
COMPILED_FEEDBACK = ((1.0, 0.0), 8.2), ((1.0, 0.1), 1.0), ((10.0, 1.0), 0.1)
"""LQR designs ``(q, r)`` of ``ecool.linearize.lqr_controller`` (weights on the ``T_e`` and
``T_r`` deviations, on the voltage) on which the compiled loop is held to the adaptive path:
lab 6's gentle design priced by the fan's power (never saturated), the default, and a stiff
one that saturates at both limits."""


@dataclass(frozen=True)
class Target:
    """One thesis claim beside the model's value."""

    name: str
    source: str
    thesis: str
    model: str
    tolerance: str
    passed: bool


def _at_table_speed(profile, rpm):
    """The profile with its longest light-load stage run at ``rpm``, and that stage's window.

    Table 2.3 states each test's steady speed (1890, 2243, 2100, 1930 rpm), which differs from
    the event speeds of Table A.2; the power is compared at Table 2.3's speed, from 200 s
    after the stage starts to its end.
    """
    idle = profile.omega_e[0]
    stages = []          # (duration, start, end, index of the stage's first point)
    for k in range(len(profile.t)):
        if profile.omega_e[k] > 1.5 * idle and (k == 0 or profile.t[k] != profile.t[k - 1]
                                                or profile.omega_e[k - 1] <= 1.5 * idle):
            end = next((t for t in profile.t[k + 1:] if t > profile.t[k]), profile.t_end)
            stages.append((end - profile.t[k], profile.t[k], end, k))
    _, start, end, k = max(stages)
    omega = profile.omega_e.copy()
    omega[(profile.t >= start) & (profile.t <= end) & (omega > 1.5 * idle)] = rpm_to_rad_s(rpm)
    changed = dataclasses.replace(profile, omega_e=omega, name=f"{profile.name} at {rpm} rpm")
    return changed, (start + 200.0, end)


def validation_targets(params=None):
    """Measure every validation target.

    Parameters
    ----------
    params : PlantParameters, optional

    Returns
    -------
    targets : list of Target
    runs : dict
        The simulations behind them, by name (for figures).
    """
    p = params or PlantParameters()
    out, runs = [], {}
    for rpm, q_kw in HEAT_INPUT_POINTS:
        q = heat_input(rpm_to_rad_s(rpm), p) / 1e3
        out.append(Target(f"Q_in at {rpm} rpm", "Section 2.5, Table 2.3", f"{q_kw:.2f} kW",
                          f"{q:.2f} kW", "2 % (straight-line fit of six points)",
                          abs(q - q_kw) <= 0.02 * q_kw))
    for test, rpm, _, p_kw in TABLE_2_3:
        prof, (t0, t1) = _at_table_speed(engine_test(test), rpm)
        run = runs[f"test{test}_pid_table_2_3"] = simulate(prof, TABLE_A1_PID, params=p)
        model = run.mean_hydraulic_power(t0, t1) / 1e3
        out.append(Target(f"P_sys, test {test} at {rpm} rpm", "Table 2.3, eq. (2.19)",
                          f"{p_kw:.3f} kW", f"{model:.3f} kW",
                          "15 %: k_fan_air is fitted to these four points (one parameter, "
                          "steady states on the cooling branch); this checks that fit through "
                          "the dynamics, where the play state depends on history",
                          abs(model - p_kw) <= 0.15 * p_kw))
    runs["test1_pid"] = simulate(engine_test(1), TABLE_A1_PID, params=p)
    run1 = runs["test1_pid"]
    t_open = run1.first_time("phi", 0.0)
    out.append(Target("thermostat begins to open, test 1", "Section 2.5 (Fig. 2.6)",
                      "about 800 s", f"{t_open:.0f} s",
                      "15 % (initial temperature not published; C_e 54 vs 60 kJ/K is 11 %)",
                      abs(t_open - 800.0) <= 120.0))
    t_e_open = float(np.interp(t_open, run1.t, run1["T_e_K"])) - 273.15
    out.append(Target("engine temperature when it opens, test 1", "Section 2.5", "88 C",
                      f"{t_e_open:.1f} C", "1.5 K (Section 2.6 model accuracy)",
                      abs(t_e_open - 88.0) <= 1.5))
    for test in range(1, 11):
        t_ev, _, e_thesis = TABLE_2_1[test]
        ctrl = TABLE_A1_PID if test <= 5 else TABLE_A1_P_ONLY
        key = f"test{test}_{'pid' if test <= 5 else 'p'}"
        if key not in runs:
            prof = engine_test(test)
            runs[key] = simulate(prof, ctrl, params=p, t_end=max(prof.t_end, t_ev + _WINDOW))
        run = runs[key]
        mean_e, max_e = run.steady_state_error(t_ev - _WINDOW, t_ev + _WINDOW)
        if test <= 5:
            out.append(Target(f"PID \\|e_Te\\|, test {test}", "Table 2.1", f"{e_thesis:.2f} K",
                              f"{mean_e:.2f} K (max {max_e:.2f})", "mean below 0.5 K",
                              mean_e < 0.5))
        else:
            out.append(Target(f"P-only \\|e_Te\\|, test {test}", "Table 2.1", f"{e_thesis:.2f} K",
                              f"{mean_e:.2f} K", "1.0-2.5 K; see the note on P-only",
                              1.0 <= mean_e <= 2.5))
    delayed = simulate(engine_test(1), TABLE_A1_PID, params=p, delay_cells=DELAY_CELLS)
    runs["test1_pid_delay"] = delayed
    t_open_d = delayed.first_time("phi", 0.0)
    t_rise = delayed.first_time("T_r_K", delayed["T_r_K"][0] + 1.0)
    out.append(Target("radiator outlet first rises after the inlet (delay model)",
                      "Section 2.5", "about 165 s", f"{t_rise - t_open_d:.0f} s",
                      "40 % (pump flow not published; read off a plot)",
                      abs(t_rise - t_open_d - 165.0) <= 0.4 * 165.0))
    t_rise_0 = run1.first_time("T_r_K", run1["T_r_K"][0] + 1.0)
    out.append(Target("same without the delay model", "Section 2.5 (the missing piece)",
                      "(no delay in eq. 2.1-2.2)", f"{t_rise_0 - t_open:.0f} s",
                      "below 30 s", t_rise_0 - t_open < 30.0))
    full = simulate(engine_test(1), TABLE_A1_PID, params=p, fidelity="full")
    runs["test1_pid_full"] = full
    diff = float(np.max(np.abs(full["T_e_K"] - run1["T_e_K"])))
    out.append(Target("full and reduced fidelity agree, test 1", "design: fidelity levels",
                      "-", f"max \\|dT_e\\| = {diff:.3f} K", "0.05 K", diff <= 0.05))
    runs["test1_pid_five_node"] = simulate(engine_test(1), TABLE_A1_PID, params=p,
                                           thermal="five_node")
    for key, errors, name, scope, note in (
            ("compiled_errors", compiled_errors, "compiled loop", "tests 1-10",
             "the matched accuracy of benchmarks/bench_ecool.py"),
            ("compiled_full_errors", compiled_full_errors, "compiled full-fidelity loop",
             "tests 1-10", "as the reduced compiled loop; full and reduced differ by 8-58 mK"),
            ("compiled_fault_errors", compiled_fault_errors, "compiled loop with a plant fault",
             f"{len(COMPILED_FAULTS)} faults on tests 1 and 5", "as the healthy compiled loop"),
            ("compiled_feedback_errors", compiled_feedback_errors,
             "compiled loop under LQR state feedback",
             f"{len(COMPILED_FEEDBACK)} designs on tests 1 and 5", "as the PID's")):
        rows = runs[key] = errors(p)
        worst = max(rows, key=lambda r: r[2])
        out.append(Target(f"{name} against the adaptive path, {scope}",
                          "design: simulator core", "-",
                          f"max \\|dT_e\\| = {1e3 * worst[2]:.1f} mK (test {worst[0]})",
                          f"{1e3 * COMPILED_TOLERANCE_K:.0f} mK ({note})",
                          worst[2] <= COMPILED_TOLERANCE_K))
    runs["test1_pid_full_compiled"] = simulate(engine_test(1), TABLE_A1_PID, params=p,
                                               fidelity="full", method="compiled")
    runs["test1_pid_fan_stopped_compiled"] = simulate(engine_test(1), TABLE_A1_PID, params=p,
                                                      method="compiled",
                                                      fault=Fault.parse("fan_stopped@2100"))
    for key in ("test1_pid", "test1_pid_full", "test1_pid_full_compiled", "test1_pid_delay",
                "test1_pid_five_node", "test1_pid_fan_stopped_compiled"):
        bal = runs[key].energy_balance()
        out.append(Target(f"energy closes ({key})", "first law", "0",
                          f"{bal['relative']:.1e} of heat in", "1e-6 of heat in",
                          bal["relative"] <= 1e-6))
    return out, runs


def compiled_errors(params=None):
    """The compiled loop (``simulate(method="compiled")``) against the adaptive path.

    Every Table A.2 test under its Table A.1 controller, at the default step and at
    ``COMPILED_COARSE_STEP``; the reference is the adaptive path at rtol 1e-9.

    Returns
    -------
    list of tuple
        ``(test, controller, max |dT_e| [K], max |d omega_fan| [rpm], max |dT_e| [K] at the
        coarse step)``.
    """
    rows = []
    for test in range(1, 11):
        prof, ctrl = engine_test(test), controller_for_test(test)
        ref = simulate(prof, ctrl, params=params, rtol=1e-9)
        run = simulate(prof, ctrl, params=params, method="compiled")
        coarse = simulate(prof, ctrl, params=params, method="compiled",
                          max_step=COMPILED_COARSE_STEP)
        rows.append((test, "PID" if test <= 5 else "P-only",
                     float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
                     float(np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"]))),
                     float(np.max(np.abs(coarse["T_e_K"] - ref["T_e_K"])))))
    return rows


def compiled_fault_errors(params=None):
    """The compiled loop with a plant fault against the adaptive path with the same fault.

    Each fault of ``COMPILED_FAULTS`` (``ecool.faults``, the thesis's future work (d),
    Section 4.2) on its Table A.2 test under the test's Table A.1 controller, the whole
    test; the reference is the adaptive path at rtol 1e-9.

    Parameters
    ----------
    params : PlantParameters, optional
        The plant's parameters (default: the thesis values), for both paths.

    Returns
    -------
    list of tuple
        ``(test, fault text, max |dT_e| [K], max |d omega_fan| [rpm])``.
    """
    rows = []
    for test, text in COMPILED_FAULTS:
        prof, ctrl, fault = engine_test(test), controller_for_test(test), Fault.parse(text)
        ref = simulate(prof, ctrl, params=params, rtol=1e-9, fault=fault)
        run = simulate(prof, ctrl, params=params, method="compiled", fault=fault)
        rows.append((test, text, float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
                     float(np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"])))))
    return rows


def compiled_feedback_errors(params=None):
    """The compiled loop under LQR state feedback against the adaptive path.

    Each design of ``COMPILED_FEEDBACK`` (``ecool.linearize.lqr_controller`` at the test's
    operating point, the thesis's future work (a), Section 4.2) on tests 1 and 5, the whole
    test; the reference is the adaptive path at rtol 1e-9.

    Parameters
    ----------
    params : PlantParameters, optional
        The plant's parameters (default: the thesis values), for both paths and the design.

    Returns
    -------
    list of tuple
        ``(test, design text, max |dT_e| [K], max |d omega_fan| [rpm])``.
    """
    from .linearize import lqr_controller     # python-control: imported only when measured

    rows = []
    for test in (1, 5):
        prof = engine_test(test)
        for q, r in COMPILED_FEEDBACK:
            ctrl = lqr_controller(prof, params, q=q, r=r)
            ref = simulate(prof, ctrl, params=params, rtol=1e-9)
            run = simulate(prof, ctrl, params=params, method="compiled")
            rows.append((test, f"q = {q}, r = {r:g}",
                         float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
                         float(np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"])))))
    return rows


def compiled_full_errors(params=None):
    """The compiled full-fidelity loop (``ecool.fastloop_full``) against the adaptive path.

    Every Table A.2 test under its Table A.1 controller at full fidelity; the reference is
    the adaptive path at rtol 1e-9.

    Parameters
    ----------
    params : PlantParameters, optional

    Returns
    -------
    list of tuple
        ``(test, controller, max |dT_e| [K], max |d omega_fan| [rpm], max |d phi| [-],
        energy residual of the compiled run / heat in, the same account on the reference's
        samples / heat in)``: the account of a compiled run is the trapezoid rule on its
        samples, whose own error the last column shows.
    """
    from .fastloop_full import SampledFullPlant
    from .results import SimulationResult

    rows = []
    for test in range(1, 11):
        prof, ctrl = engine_test(test), controller_for_test(test)
        ref = simulate(prof, ctrl, params=params, fidelity="full", rtol=1e-9)
        run = simulate(prof, ctrl, params=params, fidelity="full", method="compiled")
        traj = ref.trajectory
        names = list(traj.plant.names) + list(traj.law.state_names)
        sampled = SimulationResult.from_states(
            ref.t, np.array([ref.states[n] for n in names]).T, SampledFullPlant(params),
            traj.law, prof, 0.0, {}, [])
        rows.append((test, "PID" if test <= 5 else "P-only",
                     float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
                     float(np.max(np.abs(run["omega_fan_rpm"] - ref["omega_fan_rpm"]))),
                     float(np.max(np.abs(run["phi"] - ref["phi"]))),
                     run.energy_balance()["relative"], sampled.energy_balance()["relative"]))
    return rows


def p_only_with_reset(params=None, reset_rpm=1935):
    """Table 2.1's P-only tests under a hypothesis: a manual reset set at a reference point.

    The reset (bias) is the steady valve voltage that holds 88 C at ``reset_rpm`` (test 1's
    light load, from :func:`ecool.linearize.operating_point`), as a technician would set it
    once; the same bias then serves tests 6-10.

    Returns
    -------
    bias : float
        [V].
    rows : list of tuple
        ``(test, thesis |e| [K], model mean |e| [K], model peak-to-peak e [K])`` over the
        Table 2.1 window.
    """
    from .linearize import operating_point

    p = params or PlantParameters()
    bias = operating_point(rpm_to_rad_s(reset_rpm), 273.15 + 88.0, p).v_f
    ctrl = POnly(TABLE_A1_P_ONLY.kp, bias=bias)
    rows = []
    for test in range(6, 11):
        t_ev, _, e_thesis = TABLE_2_1[test]
        prof = engine_test(test)
        run = simulate(prof, ctrl, params=p, t_end=max(prof.t_end, t_ev + _WINDOW))
        e = run["e_K"][run.window(t_ev - _WINDOW, t_ev + _WINDOW)]
        rows.append((test, e_thesis, float(np.abs(e).mean()), float(e.max() - e.min())))
    return bias, rows


def rig_pid_errors(params=None, noise_K=None):
    """Table 2.1's PID tests with the PID acting on the *measured* ``T_e`` of ``ecool.rig``.

    The rig's error is the probe average's minus the set point, as the thesis's
    ``Terr = ref_temp - aver_engine_temp`` (Appendix E). Two chains: the stated assumptions
    of :class:`ecool.rig.MeasurementChain`, and the same chain with the one per-probe noise,
    common to all five tests, at which noise alone gives Table 2.1's mean: four independent
    probes average to ``sigma / 2``, whose mean magnitude is ``sigma/2 sqrt(2/pi)``.

    Returns
    -------
    sigma_match : float
        The inferred per-probe noise [K].
    rows : list of tuple
        ``(test, thesis |e|, true mean |e|, measured mean |e| (stated chain),
        measured mean |e| (sigma_match))`` [K] over each Table 2.1 window.
    """
    from dataclasses import replace

    from .rig import MeasurementChain, TestCell, closed_loop

    thesis = [TABLE_2_1[test][2] for test in range(1, 6)]
    sigma_match = 2 * float(np.mean(thesis)) / np.sqrt(2 / np.pi)
    stated = MeasurementChain() if noise_K is None else MeasurementChain(noise_K=noise_K)
    rows = []
    for test in range(1, 6):
        t_ev, _, e_thesis = TABLE_2_1[test]
        prof = engine_test(test)
        t_end = max(prof.t_end, t_ev + _WINDOW)
        row = [test, e_thesis]
        for chain in (stated, replace(stated, noise_K=sigma_match)):
            out = closed_loop(TestCell(prof, params=params, chain=chain, seed=test),
                              TABLE_A1_PID, t_end=t_end)
            m = (out["t_s"] >= t_ev - _WINDOW) & (out["t_s"] <= t_ev + _WINDOW)
            if len(row) == 2:
                row.append(float(np.mean(np.abs(out["e_K"][m]))))
            row.append(float(np.mean(np.abs(out["e_meas_K"][m]))))
        rows.append(tuple(row))
    return sigma_match, rows


def format_table(targets):
    """Markdown table of the targets."""
    lines = ["| target | source | thesis | model | tolerance | |", "|---|---|---|---|---|---|"]
    for t in targets:
        lines.append(f"| {t.name} | {t.source} | {t.thesis} | {t.model} | {t.tolerance} | "
                     f"{'pass' if t.passed else '**not met**'} |")
    return "\n".join(lines)


_P_ONLY_NOTE = """\
**P-only (Table 2.1, tests 6-10).** With the gain of Table A.1 (0.238 V/K) and no bias, a
proportional controller can hold the fan only by a standing error: at steady state
`e = V_f / K_P`, and the fan needs about 5-7 V at light load, so the model settles some 20 K
above the set point. Table 2.1's 1.45-1.91 K cannot come from that law on this plant: the
experimental P controller must have carried an offset (manual reset) or a cascade through the
fan-speed loop of Fig. C.9, which the thesis does not document. The model keeps the pure
law of Table A.1; `POnly(kp, bias=...)` adds a manual reset, and lab 4 asks students to
find the error from the final value theorem and compare.
"""


def p_only_explanation(targets, report):
    """One line on the unmet P-only rows of Table 2.1, for the terminal; None if all are met.

    Parameters
    ----------
    targets : list of Target
        As measured by :func:`validation_targets`.
    report : str
        Path of the written report, whose P-only note the line points at.

    Returns
    -------
    str or None
    """
    unmet = [t for t in targets if t.name.startswith("P-only") and not t.passed]
    if not unmet:
        return None
    tests = ", ".join(t.name.rsplit(" ", 1)[-1] for t in unmet)
    errors = [float(t.model.split()[0]) for t in unmet]
    return (f"not met, P-only tests {tests}: the pure P law of Table A.1 (K_P 0.238 V/K, no bias) "
            f"holds the fan only by a standing error e = V_f/K_P ({min(errors):.0f}-"
            f"{max(errors):.0f} K here), so it cannot give Table 2.1's 1.45-1.91 K; see the "
            f"P-only note in {report}")


_HEADING = "# Validation report"


def _check_destination(path):
    """Write only into an existing folder, and overwrite only a report written here before.

    ``ecool validate`` run elsewhere than the repository would otherwise create ``docs/``
    in that working directory, or replace someone's own ``docs/validation.md``.
    """
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise FileNotFoundError(
            f"{path}: the folder {folder} does not exist; the report is written only into an "
            "existing folder (the default docs/validation.md is the repository's: run from the "
            "repository root, or pass --out FILE)")
    if os.path.exists(path):
        with open(path, encoding="utf-8", errors="replace") as fh:
            first = fh.readline().rstrip("\n")
        if first != _HEADING:
            raise FileExistsError(f"{path}: exists and is not a report written by ecool validate "
                                  f"(its first line is not {_HEADING!r}); refusing to overwrite it")
    return folder


def write_report(path, figures_dir=None, params=None):
    """Measure the targets and write the Markdown report with its figures.

    Parameters
    ----------
    path : str
        The report (Markdown); its folder must exist, and an existing file there must be a
        report written before by this function.
    figures_dir : str, optional
        Where the figures go (created); ``figures/`` beside the report by default.
    params : PlantParameters, optional

    Returns
    -------
    list of Target

    Raises
    ------
    FileNotFoundError
        If the report's folder does not exist.
    FileExistsError
        If ``path`` exists and is not a validation report.
    """
    from .plotting import plot_comparison, plot_run

    folder = _check_destination(path)
    targets, runs = validation_targets(params)
    figures_dir = figures_dir or os.path.join(folder, "figures")
    os.makedirs(figures_dir, exist_ok=True)
    figs = {
        "test1_pid.png": plot_run(runs["test1_pid"], "Engine test 1, PID of Table A.1 (reduced)"),
        "test6_p.png": plot_run(runs["test6_p"], "Engine test 6, P-only of Table A.1"),
        "delay.png": plot_comparison([runs["test1_pid"], runs["test1_pid_delay"]], "T_r_K",
                                     ["no delay (eq. 2.1-2.2)", f"delay model, {DELAY_CELLS} cells"],
                                     "radiator outlet [°C]", "Test 1: transport delay", 273.15),
    }
    for name, fig in figs.items():
        fig.savefig(os.path.join(figures_dir, name), dpi=110)
    rel = os.path.relpath(figures_dir, folder)
    passed = sum(t.passed for t in targets)
    body = [
        _HEADING,
        "",
        "Written by `ecool validate`: each target of Patil (2012) beside the model's value, "
        "measured now. Reduced fidelity unless stated; Table A.1 gains; thesis parameters "
        "(`docs/model-reference.md`).",
        "",
        f"{passed} of {len(targets)} targets met.",
        "",
        format_table(targets),
        "",
        _P_ONLY_NOTE,
        "**Compiled loop.** `simulate(..., method=\"compiled\")` (`ecool.fastloop`: RK4, "
        f"steps of at most {MAX_STEP:g} s by default aligned with the profile's breakpoints, "
        "samples between steps interpolated, 8 substeps where a step crosses a kink) against "
        "the adaptive path at rtol 1e-9, reduced fidelity; the last column with "
        f"`max_step={COMPILED_COARSE_STEP:g}` (the step of the matched-accuracy benchmark on "
        f"test 1, not the default: compare it with {1e3 * COMPILED_TOLERANCE_K:.0f} mK test "
        "by test):",
        "",
        "| test | controller | max \\|dT_e\\| [mK] | max \\|d omega_fan\\| [rpm] | "
        f"max \\|dT_e\\| [mK], {COMPILED_COARSE_STEP:g} s steps |",
        "|---|---|---|---|---|",
        *[f"| {t} | {c} | {1e3 * de:.2f} | {dw:.2f} | {1e3 * dc:.2f} |"
          for t, c, de, dw, dc in runs["compiled_errors"]],
        "",
        "**Compiled loop with a plant fault.** `simulate(..., fault=..., method=\"compiled\")` "
        "(`ecool.fastloop`: from the onset on the faulty plant, the onset a breakpoint of the "
        "steps) against the adaptive path with the same fault at rtol 1e-9, over the whole "
        "test under its Table A.1 controller:",
        "",
        "| test | fault | max \\|dT_e\\| [mK] | max \\|d omega_fan\\| [rpm] |",
        "|---|---|---|---|",
        *[f"| {t} | `{f}` | {1e3 * de:.2f} | {dw:.2f} |"
          for t, f, de, dw in runs["compiled_fault_errors"]],
        "",
        "**Compiled loop under LQR state feedback.** `simulate(..., method=\"compiled\")` "
        "with an `ecool.linearize.StateFeedback` (the kernel's controller kind 2, "
        "`lqr_controller` at the test's operating point, thesis future work (a)) against the "
        "adaptive path with the same controller at rtol 1e-9, over the whole test:",
        "",
        "| test | design (weights on T_e, T_r; on V_f) | max \\|dT_e\\| [mK] | "
        "max \\|d omega_fan\\| [rpm] |",
        "|---|---|---|---|",
        *[f"| {t} | {d} | {1e3 * de:.2f} | {dw:.2f} |"
          for t, d, de, dw in runs["compiled_feedback_errors"]],
        "",
        "**Compiled loop, full fidelity.** `simulate(..., fidelity=\"full\", "
        "method=\"compiled\")` (`ecool.fastloop_full`: the slow states on the RK4 above, "
        f"steps of at most {FULL_MAX_STEP:g} s; the fan drive on ROS2, {DRIVE_SUBSTEPS} "
        "substeps per step, on the voltage extrapolated from each step's start) against the "
        "adaptive full fidelity at rtol 1e-9. Its energy account is the trapezoid rule on "
        "the 1 s samples, as for the reduced compiled loop; the last column is the same rule "
        "on the reference's own samples, the rule's error where the drive moves within a "
        "second:",
        "",
        "| test | controller | max \\|dT_e\\| [mK] | max \\|d omega_fan\\| [rpm] | "
        "max \\|d phi\\| | energy residual / heat in | same rule on the reference |",
        "|---|---|---|---|---|---|---|",
        *[f"| {t} | {c} | {1e3 * de:.2f} | {dw:.2f} | {dp:.1e} | {er:.1e} | {eref:.1e} |"
          for t, c, de, dw, dp, er, eref in runs["compiled_full_errors"]],
        "",
        "## Figures",
        "",
        f"![test 1]({rel}/test1_pid.png)",
        "",
        f"![test 6]({rel}/test6_p.png)",
        "",
        f"![delay]({rel}/delay.png)",
        "",
    ]
    bias, reset_rows = p_only_with_reset(params)
    body[body.index("## Figures"):body.index("## Figures")] = [
        f"Under the hypothesis of a manual reset of {bias:.2f} V (the steady voltage at test 1's "
        "light load, set once, as a technician would), the same gain gives, over the Table 2.1 "
        "windows (no pass/fail: a hypothesis, not a published controller):",
        "",
        "| test | Table 2.1 \\|e\\| [K] | model mean \\|e\\| [K] | model peak-to-peak e [K] |",
        "|---|---|---|---|",
        *[f"| {t} | {th:.2f} | {m:.2f} | {pp:.2f} |" for t, th, m, pp in reset_rows],
        "",
        f"The reset brings the model from some 24 K to {min(r[2] for r in reset_rows):.1f}-"
        f"{max(r[2] for r in reset_rows):.1f} K, the order of Table 2.1's 1.45-1.91 K but below "
        "it; nor does the temperature oscillate as the rig's did.",
        "",
    ]
    sigma, rig_rows = rig_pid_errors(params)
    body[body.index("## Figures"):body.index("## Figures")] = [
        "**PID through the measurement chain (Table 2.1, tests 1-5).** The thesis's error is "
        "measured: the average of the cylinder probes, read through conditioners and one "
        "multiplexed A/D channel. With the Table A.1 PID acting on that reading in the test cell "
        "of `ecool.rig` (`docs/model-reference.md`, Test cell), over the Table 2.1 windows:",
        "",
        "| test | Table 2.1 \\|e\\| [K] | plant mean \\|e\\| [K] | measured, stated chain (0.2 K per probe) [K] "
        f"| measured, {sigma:.2f} K per probe [K] |",
        "|---|---|---|---|---|",
        *[f"| {t} | {th:.2f} | {true:.2f} | {m1:.2f} | {m2:.2f} |" for t, th, true, m1, m2 in rig_rows],
        "",
        "The plant itself holds the set point to hundredths of a kelvin; what Table 2.1 reports "
        "is the noise of the reading. The stated chain (0.2 K per probe, an assumption) gives "
        f"{min(r[3] for r in rig_rows):.2f}-{max(r[3] for r in rig_rows):.2f} K, below the "
        f"thesis; a per-probe noise of {sigma:.2f} K, one value for all five tests inferred from "
        "Table 2.1's mean (not a measured property of the rig), gives "
        f"{min(r[4] for r in rig_rows):.2f}-{max(r[4] for r in rig_rows):.2f} K against "
        "0.25-0.44 K. The spread between tests in Table 2.1 is larger than noise of one level "
        "explains.",
        "",
    ]
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write("\n".join(body))
    os.replace(tmp, path)
    return targets
