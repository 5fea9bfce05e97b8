"""Command line: ``ecool simulate``, ``ecool validate``, ``ecool demo``.

A thin layer over the library: each subcommand parses arguments and calls one function.
Bad input prints one line on stderr and exits with status 2.
"""

import argparse
import logging
import os
import sys

from .controllers import TABLE_A1_P_ONLY, TABLE_A1_PID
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
                     force=False, method="LSODA", rtol=1e-8):
    """Simulate one run and write RUN.csv (and a figure).

    Returns
    -------
    SimulationResult
    """
    from .plotting import plot_run
    from .simulate import simulate

    prof = engine_test(test) if test is not None else read_profile_csv(profile)
    for path in (out, plot):
        if path and os.path.exists(path) and not force:
            raise FileExistsError(f"{path}: exists; refusing to overwrite (pass --force)")
    run = simulate(prof, _controller(controller, prof, configuration), fidelity=fidelity,
                   delay_cells=delay_cells, thermal=thermal, configuration=configuration,
                   method=method, rtol=rtol)
    run.to_csv(out, overwrite=force)
    if plot:
        plot_run(run).savefig(plot, dpi=110)
    return run


def validate_command(*, out="docs/validation.md"):
    """Measure the validation targets, print them and write the report."""
    from .validation import format_table, write_report

    targets = write_report(out)
    print(_terminal(format_table(targets)))
    print(f"\n{sum(t.passed for t in targets)} of {len(targets)} targets met; report: {out}")
    return targets


def demo_command(*, out="out"):
    """Test 1 under PID and under P-only, the validation table, figures in ``out``."""
    from .plotting import plot_comparison, plot_run
    from .simulate import simulate
    from .validation import write_report, format_table

    os.makedirs(out, exist_ok=True)
    prof = engine_test(1)
    runs = {}
    for label, ctrl in (("pid", TABLE_A1_PID), ("p_only", TABLE_A1_P_ONLY)):
        run = simulate(prof, ctrl)
        runs[label] = run
        run.to_csv(os.path.join(out, f"test1_{label}.csv"), overwrite=True)
        plot_run(run).savefig(os.path.join(out, f"test1_{label}.png"), dpi=110)
        mean_e, _ = run.steady_state_error(2273, 2373)
        print(f"test 1, {label:6s}: |e_Te| at 2323 s = {mean_e:.2f} K, "
              f"wall time {run.stats['wall_s'] * 1e3:.0f} ms for {prof.t_end:.0f} s simulated")
    plot_comparison(list(runs.values()), "T_e_K", ["PID (Table A.1)", "P-only (Table A.1)"],
                    "engine temperature [°C]", "Test 1", 273.15).savefig(
        os.path.join(out, "test1_pid_vs_p.png"), dpi=110)
    targets = write_report(os.path.join(out, "validation.md"))
    print()
    print(_terminal(format_table(targets)))
    print(f"\n{sum(t.passed for t in targets)} of {len(targets)} targets met; figures in {out}/")


def _terminal(markdown):
    """Markdown table as printed on a terminal (no escaped pipes)."""
    return markdown.replace("\\|", "|")


def build_parser():
    parser = argparse.ArgumentParser(prog="ecool", description=__doc__.splitlines()[0])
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
                     help="integrator: LSODA (default), BDF or Radau")
    sim.add_argument("--rtol", default="1e-8",
                     help="relative tolerance of the integrator, 1e-12 to 1e-2 (default 1e-8)")
    sim.add_argument("--out", required=True, help="RUN.csv to write")
    sim.add_argument("--plot", help="figure (PNG) to write")
    sim.add_argument("--force", action="store_true", help="overwrite existing outputs")
    val = sub.add_parser("validate", help="thesis targets beside the model; writes the report")
    val.add_argument("--out", default="docs/validation.md")
    demo = sub.add_parser("demo", help="test 1 under PID and P-only, validation, figures")
    demo.add_argument("--out", default="out")
    return parser


def main(argv=None):
    """Entry point of the ``ecool`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        if args.command == "simulate":
            simulate_command(test=args.test, profile=args.profile, controller=args.controller,
                             fidelity=args.fidelity, delay_cells=args.delay_cells,
                             thermal=args.thermal, configuration=args.configuration,
                             out=args.out, plot=args.plot, force=args.force,
                             method=args.method, rtol=_rtol(args.rtol))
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
