"""Command line: ``ecool simulate``, ``ecool sweep``, ``ecool validate``, ``ecool demo``.

A thin layer over the library: each subcommand parses arguments and calls one function.
Bad input prints one line on stderr and exits with status 2.
"""

import argparse
import itertools
import logging
import math
import os
import sys
import time

from .controllers import TABLE_A1_P_ONLY, TABLE_A1_PID
from .csvfile import write_csv
from .faults import Fault
from .parameters import ParameterError
from .plant import FIDELITIES, THERMAL_MODELS
from .profiles import ProfileError, engine_test, read_profile_csv
from .simulate import SimulationError

__all__ = ["main"]

CONTROLLERS = ("pid", "p", "lqr")


def _controller(name, profile, configuration):
    if configuration == "future":
        if name != "lqr":
            raise ValueError("the future configuration has three actuators: use --controller lqr")
        from .future import lqr_future_controller
        return lqr_future_controller(profile)
    if name == "pid":
        return TABLE_A1_PID
    if name == "p":
        return TABLE_A1_P_ONLY
    from .linearize import lqr_controller
    return lqr_controller(profile)


def _rtol(text):
    """``--rtol`` as a number (its range is checked by ``simulate``)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ValueError(f"--rtol must be a number; got {text!r}") from None


def simulate_command(*, test=None, profile=None, controller="pid", fidelity="reduced",
                     delay_cells=0, thermal="two_node", configuration="thesis", out, plot=None,
                     force=False, method="LSODA", rtol=1e-8, fault=None):
    """Simulate one run and write RUN.csv (and a figure); ``fault`` an ``ecool.faults.Fault``.

    Returns
    -------
    SimulationResult
    """
    from .plotting import plot_run
    from .simulate import simulate

    start = time.perf_counter()
    prof = engine_test(test) if test is not None else read_profile_csv(profile)
    for path in (out, plot):
        if path and os.path.exists(path) and not force:
            raise FileExistsError(f"{path}: exists; refusing to overwrite (pass --force)")
    run = simulate(prof, _controller(controller, prof, configuration), fidelity=fidelity,
                   delay_cells=delay_cells, thermal=thermal, configuration=configuration,
                   method=method, rtol=rtol, fault=fault)
    run.to_csv(out, overwrite=force)
    if plot:
        plot_run(run).savefig(plot, dpi=110)
    written = f"{out} ({len(run.t)} rows)" + (f" and {plot}" if plot else "")
    print(f"wrote {written}: {run.t[-1] - run.t[0]:.0f} s simulated in "
          f"{time.perf_counter() - start:.2f} s wall time")
    return run


RIG_COLUMNS = ("t_s", "T_e_K", "T_e_meas_K", "T_r_K", "T_rin_meas_K", "T_rout_meas_K", "phi",
               "V_f_V", "omega_fan_rpm", "omega_fan_meas_rpm", "e_K", "e_meas_K")


def rig_command(*, test=None, profile=None, controller="pid", delay_cells=0, seed=0, out,
                force=False, fault=None):
    """The Table A.1 controller acting on the test cell's measured ``T_e`` (``--rig``), with
    an optional ``ecool.faults.Fault``.

    Writes the truth beside the readings (``*_meas``; ``inf`` where a speed sensor dropped
    out), one row a second.
    """
    from .rig import TestCell, closed_loop

    if controller not in ("pid", "p"):
        raise ValueError(f"--rig runs the Table A.1 PID or P-only controller; got --controller {controller}")
    prof = engine_test(test) if test is not None else read_profile_csv(profile)
    if os.path.exists(out) and not force:
        raise FileExistsError(f"{out}: exists; refusing to overwrite (pass --force)")
    cell = TestCell(prof, seed=seed, delay_cells=delay_cells, fault=fault)
    signals = closed_loop(cell, _controller(controller, prof, "thesis"), period=0.25)
    every_second = slice(None, None, 4)
    write_csv(out, RIG_COLUMNS, ([f"{x:.6g}" for x in row] for row in
                                 zip(*(signals[c][every_second] for c in RIG_COLUMNS))),
              overwrite=force)
    return signals


def gain_values(text, flag):
    """Gains of one CLI flag: ``a,b,c`` or ``start:stop:count`` (evenly spaced, ends included).

    Raises
    ------
    ValueError
        Naming the flag, for anything else.
    """
    try:
        if ":" in text:
            start, stop, count = text.split(":")
            n = int(count)
            if n < 1 or n > 10_000:
                raise ValueError
            values = [float(start) + (float(stop) - float(start)) * k / max(n - 1, 1)
                      for k in range(n)]
        else:
            values = [float(x) for x in text.split(",")]
    except ValueError:
        raise ValueError(f"{flag} must be 'a,b,c' or 'start:stop:count' (count 1-10000); "
                         f"got {text!r}") from None
    if not all(math.isfinite(v) and v >= 0 for v in values):
        raise ValueError(f"{flag} gains must be finite and >= 0; got {text!r}")
    return values


def sweep_command(*, test=None, profile=None, kp, ki, kd, window=None, workers=None, out,
                  force=False):
    """Every combination of the gain lists through the compiled loop; one CSV of metrics.

    Returns
    -------
    dict
        The metrics of :func:`ecool.batch.sweep`.
    """
    from .batch import sweep, write_csv

    prof = engine_test(test) if test is not None else read_profile_csv(profile)
    if os.path.exists(out) and not force:
        raise FileExistsError(f"{out}: exists; refusing to overwrite (pass --force)")
    gains = list(itertools.product(gain_values(kp, "--kp"), gain_values(ki, "--ki"),
                                   gain_values(kd, "--kd")))
    if len(gains) > 1_000_000:
        raise ValueError(f"--kp, --ki, --kd make {len(gains)} runs; at most 1000000")
    metrics = sweep(prof, gains, window=window, workers=workers)
    write_csv(metrics, out, overwrite=force)
    return metrics


def validate_command(*, out="docs/validation.md"):
    """Measure the validation targets, print them and write the report."""
    from .validation import format_table, write_report

    targets = write_report(out)
    _print_targets(targets, out)
    print(f"report: {out}")
    return targets


def demo_command(*, out="out"):
    """Test 1 under PID and under P-only, the validation table, figures in ``out``."""
    from .plotting import plot_comparison, plot_run
    from .simulate import simulate
    from .validation import write_report

    os.makedirs(out, exist_ok=True)
    prof = engine_test(1)
    runs = {}
    for label, ctrl in (("pid", TABLE_A1_PID), ("p_only", TABLE_A1_P_ONLY)):
        run = simulate(prof, ctrl)
        runs[label] = run
        run.to_csv(os.path.join(out, f"test1_{label}.csv"), overwrite=True)
        if label != "pid":   # the report below draws test 1 under PID as test1_pid.png
            plot_run(run).savefig(os.path.join(out, f"test1_{label}.png"), dpi=110)
        mean_e, _ = run.steady_state_error(2273, 2373)
        print(f"test 1, {label:6s}: |e_Te| at 2323 s = {mean_e:.2f} K, "
              f"wall time {run.stats['wall_s'] * 1e3:.0f} ms for {prof.t_end:.0f} s simulated")
    plot_comparison(list(runs.values()), "T_e_K", ["PID (Table A.1)", "P-only (Table A.1)"],
                    "engine temperature [°C]", "Test 1", 273.15).savefig(
        os.path.join(out, "test1_pid_vs_p.png"), dpi=110)
    report = os.path.join(out, "validation.md")
    targets = write_report(report, figures_dir=out)
    print()
    _print_targets(targets, report)
    print(f"report and figures in {out}/")


def _print_targets(targets, report):
    """The targets' table, the count met, and one line on the P-only rows not met."""
    from .validation import format_table, p_only_explanation

    print(_terminal(format_table(targets)))
    print(f"\n{sum(t.passed for t in targets)} of {len(targets)} targets met")
    note = p_only_explanation(targets, report)
    if note:
        print(note)


def _terminal(markdown):
    """Markdown table as printed on a terminal (no escaped pipes)."""
    return markdown.replace("\\|", "|")


def build_parser():
    parser = argparse.ArgumentParser(
        prog="ecool", description="Simulate the hydraulic-fan engine cooling plant of the thesis, "
        "measure it against the thesis's validation targets, or run the demo.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log solver progress")
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="simulate a test or a profile CSV")
    src = sim.add_mutually_exclusive_group(required=True)
    src.add_argument("--test", type=int, help="engine test of Table A.2 (1-10)")
    src.add_argument("--profile", help="CSV with t_s, omega_e_rpm[, v_vehicle_mps]")
    sim.add_argument("--controller", choices=CONTROLLERS, default="pid")
    sim.add_argument("--fidelity", choices=FIDELITIES, default="reduced")
    sim.add_argument("--delay-cells", type=int, default=0,
                     help="radiator transport cells (0: no transport delay)")
    sim.add_argument("--thermal", choices=THERMAL_MODELS, default="two_node",
                     help="eq. (2.1)-(2.2) or the five-node network of Appendix G")
    sim.add_argument("--configuration", choices=("thesis", "future"), default="thesis",
                     help="engine pump + wax thermostat, or hydraulic pump + electric valve")
    sim.add_argument("--method", default="LSODA",
                     help="integrator: LSODA (default), BDF, Radau, or compiled (ecool.fastloop, and "
                          "ecool.fastloop_full at --fidelity full: two-node, PID or P-only)")
    sim.add_argument("--rtol", default="1e-8",
                     help="relative tolerance of the integrator, 1e-12 to 1e-2 (default 1e-8)")
    sim.add_argument("--out", required=True, help="RUN.csv to write")
    sim.add_argument("--plot", help="figure (PNG) to write")
    sim.add_argument("--force", action="store_true", help="overwrite existing outputs")
    sim.add_argument("--rig", action="store_true",
                     help="run the controller on the test cell's measured T_e (ecool.rig): "
                          "adds *_meas columns beside the true ones")
    sim.add_argument("--seed", type=int, default=0, help="seed of the rig's noise and dropouts")
    sim.add_argument("--fault", metavar="KIND@ONSET[,NAME=VALUE...]",
                     help="a failure from ONSET s on (ecool.faults): thermostat_stuck@600,opening=0, "
                          "fan_stopped@2100; with --rig also sensor_dropout@300,channel=fan_rpm,"
                          "rate=0.3 and sensor_stuck@300")
    swp = sub.add_parser("sweep", help="many PID gain sets through the compiled loop, "
                                        "one CSV of metrics")
    src = swp.add_mutually_exclusive_group(required=True)
    src.add_argument("--test", type=int, help="engine test of Table A.2 (1-10)")
    src.add_argument("--profile", help="CSV with t_s, omega_e_rpm[, v_vehicle_mps]")
    a1 = TABLE_A1_PID
    for flag, value in (("--kp", a1.kp), ("--ki", a1.ki), ("--kd", a1.kd)):
        swp.add_argument(flag, default=str(value),
                         help=f"gains 'a,b,c' or 'start:stop:count' (default Table A.1, {value})")
    swp.add_argument("--window", type=float, nargs=2, metavar=("T0", "T1"),
                     help="metric window [s] (default the whole run)")
    swp.add_argument("--workers", type=int, help="threads (default every core)")
    swp.add_argument("--out", required=True, help="metrics CSV to write")
    swp.add_argument("--force", action="store_true", help="overwrite an existing output")
    val = sub.add_parser("validate", help="thesis targets beside the model; writes the report")
    val.add_argument("--out", default="docs/validation.md",
                     help="report to write, in an existing folder (default: docs/validation.md, "
                          "run from the repository root)")
    demo = sub.add_parser("demo", help="test 1 under PID and P-only, validation, figures")
    demo.add_argument("--out", default="out", help="output folder (default: out)")
    return parser


def _check_rig_options(args):
    """The rig runs the thesis's reduced two-node plant; refuse what it cannot honour."""
    for flag, value, default in (("--fidelity", args.fidelity, "reduced"),
                                 ("--thermal", args.thermal, "two_node"),
                                 ("--configuration", args.configuration, "thesis"),
                                 ("--plot", args.plot, None)):
        if value != default:
            raise ValueError(f"{flag} {value} is not available with --rig")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0; got {args.seed}")


def main(argv=None):
    """Entry point of the ``ecool`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        fault = Fault.parse(args.fault) if getattr(args, "fault", None) else None
        if args.command == "simulate" and args.rig:
            _check_rig_options(args)
            rig_command(test=args.test, profile=args.profile, controller=args.controller,
                        delay_cells=args.delay_cells, seed=args.seed, out=args.out,
                        force=args.force, fault=fault)
        elif args.command == "simulate":
            simulate_command(test=args.test, profile=args.profile, controller=args.controller,
                             fidelity=args.fidelity, delay_cells=args.delay_cells,
                             thermal=args.thermal, configuration=args.configuration,
                             out=args.out, plot=args.plot, force=args.force,
                             method=args.method, rtol=_rtol(args.rtol), fault=fault)
        elif args.command == "sweep":
            sweep_command(test=args.test, profile=args.profile, kp=args.kp, ki=args.ki,
                          kd=args.kd, window=args.window, workers=args.workers, out=args.out,
                          force=args.force)
        elif args.command == "validate":
            validate_command(out=args.out)
        else:
            demo_command(out=args.out)
    except (ProfileError, ParameterError, FileExistsError, ValueError, OSError) as exc:
        print(f"ecool {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:      # the input was valid; the integration failed
        print(f"ecool {args.command}: simulation failed: {exc}", file=sys.stderr)
        return 1
    return 0
