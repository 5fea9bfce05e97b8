"""Benchmark: engine test 1 (3,000 s) at full fidelity, the adaptive path against the compiled loop.

Same run, same machine, CPU time (``time.process_time``, best of repeats: the machine is
shared): ``ecool.simulate(profile, fidelity="full")`` as it runs by default (adaptive LSODA
per smooth piece, event-exact PID modes, rtol 1e-8), the same at rtol 1e-6, and
``simulate(..., fidelity="full", method="compiled")`` (``ecool.fastloop_full``), with and
without building the result. Errors are against the adaptive path at rtol 1e-9. The goal
(issue 10, item 2): the compiled full fidelity at least 10x faster than the default. JIT
compile time is measured apart, in fresh interpreters, with an empty and with a warm on-disk
cache. Results: ``benchmarks/results/full_fidelity.json`` and ``.md``.
"""

import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from ecool import fastloop_full
from ecool.controllers import TABLE_A1_PID
from ecool.profiles import engine_test
from ecool.simulate import simulate

from bench_ecool import best_cpu     # benchmarks/ is the script's folder, first on sys.path

T_END = 3000.0
REPEATS = 5
GOAL = 10.0
HERE = os.path.dirname(os.path.abspath(__file__))


def jit_times():
    """CPU time of the first compiled run of test 1 in a fresh interpreter: empty and warm
    on-disk cache."""
    script = ("import time; t0 = time.process_time()\n"
              "from ecool import fastloop_full, engine_test, TABLE_A1_PID\n"
              "t1 = time.process_time()\n"
              "fastloop_full.integrate(engine_test(1), TABLE_A1_PID, t_end=3000.0)\n"
              "print(t1 - t0, time.process_time() - t1)\n")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for name in ("cold_cache", "warm_cache"):
            line = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                                  capture_output=True, text=True).stdout.split()
            out[name] = {"import_s": float(line[0]), "first_call_s": float(line[1])}
    return out


def _errors(run, ref):
    return {"max_err_T_e_K": float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
            "max_err_fan_rpm": float(np.max(np.abs(run["omega_fan_rpm"]
                                                   - ref["omega_fan_rpm"]))),
            "max_err_phi": float(np.max(np.abs(run["phi"] - ref["phi"]))),
            "energy_relative": run.energy_balance()["relative"]}


def main(out_dir=os.path.join(HERE, "results")):
    os.makedirs(out_dir, exist_ok=True)
    prof = engine_test(1)
    result = {"machine_cores": os.cpu_count(), "python": sys.version.split()[0],
              "load_average": os.getloadavg(), "numba": fastloop_full.COMPILED,
              "jit": jit_times()}
    ref = simulate(prof, TABLE_A1_PID, fidelity="full", t_end=T_END, rtol=1e-9)
    simulate(prof, TABLE_A1_PID, fidelity="full", t_end=T_END, method="compiled")  # warm-up
    rows = []
    for label, kwargs in (("ecool.simulate(fidelity='full'), adaptive, default rtol 1e-8", {}),
                          ("ecool.simulate(fidelity='full', rtol=1e-6), adaptive",
                           {"rtol": 1e-6}),
                          ("ecool.simulate(fidelity='full', method='compiled') (result "
                           "signals included)", {"method": "compiled"})):
        cpu, run = best_cpu(lambda: simulate(prof, TABLE_A1_PID, fidelity="full", t_end=T_END,
                                             **kwargs), REPEATS)
        rows.append({"method": label, "cpu_s": cpu, **_errors(run, ref)})
    cpu, _ = best_cpu(lambda: fastloop_full.integrate(prof, TABLE_A1_PID, t_end=T_END), 20)
    rows.append({"method": "ecool.fastloop_full.integrate (the loop alone)", "cpu_s": cpu})
    for r in rows:
        r["faster_than_default_by"] = rows[0]["cpu_s"] / r["cpu_s"]
    result["rows"] = rows
    result["load_average_after"] = os.getloadavg()
    with open(os.path.join(out_dir, "full_fidelity.json"), "w") as fh:
        json.dump(result, fh, indent=2)
    write_markdown(result, out_dir)
    return result


def write_markdown(result, out_dir):
    """``full_fidelity.md``, also printed."""
    rows, jit = result["rows"], result["jit"]
    speedup = rows[2]["faster_than_default_by"]
    lines = [f"# Full fidelity, engine test 1 ({T_END:.0f} s), PID of Table A.1", "",
             f"CPU time (process time, best of repeats) on a shared {result['machine_cores']}-"
             f"core machine, load average {result['load_average'][0]:.1f} at the start and "
             f"{result['load_average_after'][0]:.1f} at the end; errors against the adaptive "
             "path at rtol 1e-9.", "",
             "| method | CPU [ms] | faster than the default by | max err T_e [mK] | "
             "max err fan [rpm] | max err phi | energy residual / heat in |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        errs = (f"{1e3 * r['max_err_T_e_K']:.3f} | {r['max_err_fan_rpm']:.2f} | "
                f"{r['max_err_phi']:.1e} | {r['energy_relative']:.1e}"
                if "max_err_T_e_K" in r else "- | - | - | -")
        lines.append(f"| {r['method']} | {1e3 * r['cpu_s']:.2f} | "
                     f"{r['faster_than_default_by']:.1f}x | {errs} |")
    lines += ["", f"Goal: the compiled full fidelity >= {GOAL:.0f}x faster than the default: "
              f"{speedup:.1f}x, {'met' if speedup >= GOAL else 'not met'}.", "",
              "JIT compile (fresh interpreter, CPU time of the first run of test 1): "
              f"{jit['cold_cache']['first_call_s']:.2f} s with an empty cache, "
              f"{jit['warm_cache']['first_call_s']:.2f} s with the on-disk cache (import of "
              f"ecool {jit['warm_cache']['import_s']:.2f} s).", ""]
    text = "\n".join(lines)
    with open(os.path.join(out_dir, "full_fidelity.md"), "w") as fh:
        fh.write(text)
    print(text)


if __name__ == "__main__":
    main()
