"""Benchmark: engine test 1 (3,000 s simulated) at both fidelities against two baselines.

Ours: ``ecool.simulate`` (LSODA per smooth piece, controller modes switched by events), and
the same with BDF.
Baselines run the *same* plant equations and the same PID, with the clamping anti-windup
written the usual way (an ``if`` inside the right-hand side) over the whole horizon:

* SciPy's default ``solve_ivp`` (RK45) with the profile as a function of time;
* python-control ``nlsys`` + ``input_output_response`` with the engine speed as an input
  signal sampled every second (which it interpolates linearly, so each step becomes a
  1 s ramp).

Accuracy is the maximum |T_e - T_e,ref| against a tight reference (ours at rtol 1e-9). Times
are the best of ``REPEATS`` runs on this machine; ratios are taken within the same run.
Results: ``benchmarks/results/ecool.json`` and ``.md``.

The compiled loop (``ecool.fastloop``, reduced fidelity) has its own section,
:func:`compiled_section` (``python benchmarks/bench_ecool.py compiled`` runs it alone), with
CPU times (``time.process_time``: the machine is shared) against two baselines a user would
write at matched accuracy (<= 3 mK): a lean SciPy LSODA script of the same equations
(restarted at each profile breakpoint, the clamp as an ``if``) and python-control's
``input_output_response`` (the input grid refined to 1 ms around each step, so its linear
interpolation of the input stays within that accuracy). The loosest ``rtol`` of each baseline
that reaches 3 mK is the one timed. JIT compile time is measured in fresh interpreters, with
an empty and with a warm on-disk cache. Results: ``benchmarks/results/ecool_compiled.json``
and ``.md``.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

import control
from ecool import fastloop
from ecool.batch import sweep
from ecool.controllers import PID, TABLE_A1_PID
from ecool.engine import coolant_flow, heat_input
from ecool.hydraulics import steady_drive_map
from ecool.interpolation import MonotoneCubic
from ecool.plant import Plant
from ecool.profiles import engine_test
from ecool.simulate import simulate
from ecool.widgets import Explorer

T_END = 3000.0
REPEATS = 3
SLIDING_PID = PID(kp=0.7, ki=0.05, kd=0.0)
FULL_RK45_WINDOW = (2100.0, 2110.0)  # s: RK45 on the stiff full model, timed with the fan
                                     # running at light load (it needs microsecond steps)
HERE = os.path.dirname(os.path.abspath(__file__))


def best_time(fn):
    best, out = float("inf"), None
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def naive_closed_loop(plant, profile, pid=TABLE_A1_PID):
    """Closed-loop RHS with the PID's clamping as an if-statement (the usual way)."""
    n = plant.n_states
    p = plant.params

    def f(t, y, omega_e, v):
        e = y[0] - profile.t_ref
        u_raw = pid.output(e, y[n], y[n + 1])
        u = min(max(u_raw, pid.u_min), pid.u_max)
        dy = np.empty(n + 2)
        dy[:n] = plant.derivatives(y[:n], u, heat_input(omega_e, p), coolant_flow(omega_e, p), v)
        clamp = (u_raw < pid.u_min and e < 0) or (u_raw > pid.u_max and e > 0)
        dy[n] = 0.0 if clamp else e
        dy[n + 1] = (e - y[n + 1]) / pid.t_f
        return dy

    y0 = np.concatenate([plant.initial_state(), [0.0, plant.initial_state()[0] - profile.t_ref]])
    return f, y0


def run_rk45(fidelity, window, rtol, start_state=None, pid=TABLE_A1_PID):
    prof = engine_test(1)
    plant = Plant(fidelity=fidelity)
    f, y0 = naive_closed_loop(plant, prof, pid)
    y0 = y0 if start_state is None else start_state

    def rhs(t, y):
        w, v = prof.at(np.array([t]))
        return f(t, y, w[0], v[0])

    t_eval = np.arange(window[0], window[1] + 0.5, 1.0)
    sol = solve_ivp(rhs, window, y0, rtol=rtol, atol=1e-6, t_eval=t_eval)
    return sol.t, sol.y[0], sol.nfev


def state_at(run, t):
    """Closed-loop state of a run at sample time ``t`` (plant then controller)."""
    k = int(np.searchsorted(run.t, t))
    return np.array([values[k] for values in run.states.values()])


def run_control(fidelity, t_end, rtol, pid=TABLE_A1_PID):
    prof = engine_test(1)
    plant = Plant(fidelity=fidelity)
    f, y0 = naive_closed_loop(plant, prof, pid)
    sys = control.nlsys(lambda t, x, u, params: f(t, x, u[0], u[1]), None, inputs=2,
                        states=len(y0), outputs=len(y0), name="cooling")
    t = np.arange(0.0, t_end + 0.5, 1.0)
    w, v = prof.at(t)
    method = "BDF" if fidelity == "full" else "RK45"
    resp = control.input_output_response(sys, t, np.vstack([w, v]), y0, solve_ivp_method=method,
                                         solve_ivp_kwargs={"rtol": rtol, "atol": 1e-6})
    return resp.time, resp.states[0], None


def sliding_case(prof):
    """A PID whose clamped integrator slides along the 0 V floor (reduced fidelity).

    With ``ki`` = 0.05 V/(K s) the closed loop spends long stretches sliding on ``u = 0``:
    handled as a mode, that costs a few pieces; with the clamp as an ``if`` in the
    right-hand side the solvers chatter across the switch. The baselines run once (they take
    minutes).
    """
    pid = SLIDING_PID
    ref = simulate(prof, pid, t_end=T_END, rtol=1e-9)
    wall, run = best_time(lambda: simulate(prof, pid, t_end=T_END))
    rows = [{"fidelity": "reduced (sliding PID)", "method": "ecool.simulate (LSODA + mode events)",
             "simulated_s": T_END, "wall_s": wall, "real_time_factor": T_END / wall,
             "max_err_K": float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"]))),
             "nfev": run.stats["nfev"]}]
    print(f"sliding  ours: {wall:.3f} s", flush=True)
    for name, fn in (("scipy solve_ivp RK45 (default)",
                      lambda: run_rk45("reduced", (0.0, T_END), 1e-6, None, pid)),
                     ("python-control nlsys + input_output_response",
                      lambda: run_control("reduced", T_END, 1e-6, pid))):
        t0 = time.perf_counter()
        t, te, nfev = fn()
        wall_b = time.perf_counter() - t0
        rows.append({"fidelity": "reduced (sliding PID)", "method": name, "simulated_s": T_END,
                     "wall_s": wall_b, "real_time_factor": T_END / wall_b,
                     "max_err_K": float(np.max(np.abs(te - ref["T_e_K"][:len(te)]))),
                     "nfev": nfev})
        print(f"sliding  {name}: {wall_b:.1f} s", flush=True)
    return rows


def _rtf(x):
    return f"{x:,.0f}" if x >= 10 else f"{x:.3g}"


FULL_BEFORE_S = 0.307     # s: full fidelity, LSODA, test 1, as recorded before the caching
FULL_GOAL = 10.0          # times faster than FULL_BEFORE_S


def write_markdown(rows, out_dir, load):
    """Results table as Markdown (``ecool.md``), also printed."""
    lines = ["# ecool simulation benchmark (engine test 1, PID of Table A.1)", "",
             "| fidelity | method | simulated [s] | wall [s] | real-time factor | max err T_e [K] | ours faster by |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['fidelity']} | {r['method']} | {r['simulated_s']:.0f} | {r['wall_s']:.3f} | "
                     f"{_rtf(r['real_time_factor'])} | {r['max_err_K']:.1e} | {r['speedup_of_ours']:.1f}x |")
    lines += ["", "Real-time factors compare like with like when horizons differ: RK45 on the "
              f"full model runs only {FULL_RK45_WINDOW[0]:.0f}-{FULL_RK45_WINDOW[1]:.0f} s "
              "(fan running), started from the reference state; it needs microsecond steps.",
              "Errors are against ecool.simulate at rtol 1e-9 of the same fidelity.",
              f"Load average {load[0]:.1f} at the start (2 cores, shared): wall times are "
              "inflated; CPU times below."]
    for r in rows:
        if "cpu_s" in r:
            lines.append(f"- {r['fidelity']}, {r['method']}: {r['cpu_s']:.3f} s CPU")
    full = next(r for r in rows if r["fidelity"] == "full" and "cpu_s" in r)
    ratio = FULL_BEFORE_S / full["cpu_s"]
    lines += ["", f"Full fidelity against the {FULL_BEFORE_S} s recorded before (wall, a quieter "
              f"machine): {ratio:.1f}x, goal {FULL_GOAL:.0f}x "
              f"{'met' if ratio >= FULL_GOAL else 'not met'}."]
    with open(os.path.join(out_dir, "ecool.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


MATCHED_K = 3e-3          # accuracy every timed method of the compiled section must reach
SWEEP_GRID = 10           # 10 x 10 x 10 PID gain triples


def best_cpu(fn, repeats=REPEATS):
    """Best CPU time [s] of ``repeats`` calls (process time: all threads of this process)."""
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def lean_lsoda(prof, rtol, t_end=T_END, pid=TABLE_A1_PID):
    """The reduced two-node loop as a user would write it in plain SciPy: scalar right-hand
    side, fan map tabulated once, LSODA restarted at each profile breakpoint."""
    p = Plant().params
    table = steady_drive_map(p)
    omega_map = MonotoneCubic(table["v_f"], table["omega_fan"])
    air = p.eps_fan * p.c_pa * p.rho_a * p.A_rad
    t_ref = prof.t_ref

    def opening(t_p):
        return min(max((t_p - p.T_low) / (p.T_high - p.T_low), 0.0), 1.0) * p.psi

    def run():
        y = [p.T_inf] * 4 + [0.0, p.T_inf - t_ref]
        t_all, te_all = [], []
        for t0, t1, w0, w1, v0, v1 in prof.segments(t_end):
            slope = (w1 - w0) / (t1 - t0)

            def f(t, y):
                t_e, t_r, t_w, t_p, i_e, z = y
                w = w0 + slope * (t - t0)
                e = t_e - t_ref
                raw = pid.kp * e + pid.ki * i_e + pid.kd * (e - z) / pid.t_f
                u = min(max(raw, 0.0), 10.0)
                held = (raw < 0.0 and e < 0.0) or (raw > 10.0 and e > 0.0)
                g = p.c_pc * coolant_flow(w, p) * opening(t_p) * (t_e - t_r)
                q_air = air * (t_r - p.T_inf) * p.k_fan_air * max(omega_map(u), 0.0)
                gap = t_w - t_p
                dz = gap - p.hysteresis if gap > p.hysteresis else \
                    gap + p.hysteresis if gap < -p.hysteresis else 0.0
                return [(heat_input(w, p) - g) / p.C_e, (g - q_air) / p.C_r,
                        (t_e - t_w) / p.tau_thermostat, dz / p.tau_play,
                        0.0 if held else e, (e - z) / pid.t_f]

            t_eval = np.unique(np.r_[np.arange(np.ceil(t0), t1), t1])
            sol = solve_ivp(f, (t0, t1), y, method="LSODA", rtol=rtol, atol=1e-6,
                            t_eval=t_eval)
            first = 1 if t_all and sol.t[0] == t_all[-1] else 0
            t_all.extend(sol.t[first:])
            te_all.extend(sol.y[0][first:])
            y = sol.y[:, -1]
        return np.array(t_all), np.array(te_all)
    return run


def control_refined(prof, rtol, t_end=T_END):
    """python-control on the same equations, the input grid refined around each step."""
    plant = Plant(fidelity="reduced")
    f, y0 = naive_closed_loop(plant, prof)
    sys_ = control.nlsys(lambda t, x, u, params: f(t, x, u[0], u[1]), None, inputs=2,
                         states=len(y0), outputs=len(y0), name="cooling")
    steps = [t for t in prof.t[1:] if t < t_end]
    t = np.unique(np.r_[np.arange(0.0, t_end + 0.5, 1.0), [s - 1e-3 for s in steps]])
    w, v = prof.at(t)

    def run():
        resp = control.input_output_response(sys_, t, np.vstack([w, v]), y0,
                                             solve_ivp_kwargs={"rtol": rtol, "atol": 1e-6})
        on_grid = np.isclose(resp.time, np.round(resp.time))
        return resp.time[on_grid], resp.states[0][on_grid]
    return run


def _matched(name, make, ref, rtols):
    """Time the loosest rtol whose error is within MATCHED_K (errors of all tried listed)."""
    tried = []
    for rtol in rtols:
        t, te = make(rtol)()
        err = float(np.max(np.abs(te - np.interp(t, ref.t, ref["T_e_K"]))))
        tried.append((rtol, err))
        if err <= MATCHED_K:
            cpu, _ = best_cpu(make(rtol))
            return {"method": name, "rtol": rtol, "cpu_s": cpu, "max_err_K": err,
                    "tried": tried}
    return {"method": name, "rtol": None, "cpu_s": None, "max_err_K": tried[-1][1],
            "tried": tried}


COMPILED_STEPS = (2.5, 2.0, 1.5, 1.0)     # s: the compiled loop's ladder, as the baselines'


def _matched_step(prof, ref):
    """The compiled loop at the longest step of ``COMPILED_STEPS`` within MATCHED_K, timed."""
    tried = []
    for step in COMPILED_STEPS:
        t, y = fastloop.integrate(prof, TABLE_A1_PID, t_end=T_END, max_step=step)
        err = float(np.max(np.abs(y[:, 0] - ref["T_e_K"])))
        tried.append((step, err))
        if err <= MATCHED_K:
            break
    cpu, _ = best_cpu(lambda: fastloop.integrate(prof, TABLE_A1_PID, t_end=T_END,
                                                 max_step=step), 50)
    return {"method": f"ecool.fastloop.integrate (numba RK4, max_step {step:g} s: matched)",
            "rtol": None, "max_step": step, "cpu_s": cpu, "max_err_K": err,
            "tried_steps": tried}


def jit_times():
    """Fresh interpreters: CPU time of the first ``integrate`` with an empty cache, then with
    a warm one (and of the import before it)."""
    code = ("import time; t0 = time.process_time(); from ecool import fastloop, engine_test, "
            "TABLE_A1_PID; t1 = time.process_time(); fastloop.integrate(engine_test(1), "
            "TABLE_A1_PID); print(t1 - t0, time.process_time() - t1)")
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_cache", "warm_cache"):
            res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)
            imp, first = (float(x) for x in res.stdout.split())
            out[label] = {"import_s": imp, "first_call_s": first}
    return out


def run_queue_wait():
    """Seconds the threads of this process have spent runnable but waiting for a core
    (Linux ``/proc/self/task/*/schedstat``, second field), or None elsewhere: what a loaded
    machine adds to the wall time beyond CPU / workers."""
    total = 0
    try:
        for tid in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{tid}/schedstat") as fh:
                total += int(fh.read().split()[1])
    except (OSError, IndexError, ValueError):
        return None
    return total / 1e9


def compiled_section(out_dir=os.path.join(HERE, "results")):
    """The compiled loop against the lean LSODA script and python-control (CPU time)."""
    os.makedirs(out_dir, exist_ok=True)
    prof = engine_test(1)
    ref = simulate(prof, t_end=T_END, rtol=1e-9)
    result = {"machine_cores": os.cpu_count(), "python": sys.version.split()[0],
              "load_average": os.getloadavg(), "numba": fastloop.COMPILED,
              "jit": jit_times()}
    fastloop.integrate(prof, TABLE_A1_PID, t_end=T_END)            # warm-up
    rows = [_matched_step(prof, ref)]
    step = rows[0]["max_step"]
    cpu, (t, y) = best_cpu(lambda: fastloop.integrate(prof, TABLE_A1_PID, t_end=T_END), 50)
    rows.append({"method": f"ecool.fastloop.integrate (numba RK4, default {fastloop.MAX_STEP:g} s "
                           "steps)", "rtol": None, "cpu_s": cpu,
                 "max_err_K": float(np.max(np.abs(y[:, 0] - ref["T_e_K"])))})
    cpu_s, run = best_cpu(lambda: simulate(prof, t_end=T_END, method="compiled",
                                           max_step=step), 20)
    rows.append({"method": f"ecool.simulate(method='compiled', max_step={step:g}) (plant set-up "
                           "and result signals included)", "rtol": None, "cpu_s": cpu_s,
                 "max_err_K": float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"])))})
    cpu_a, run_a = best_cpu(lambda: simulate(prof, t_end=T_END))
    rows.append({"method": "ecool.simulate (adaptive reference, default rtol 1e-8)", "rtol": 1e-8,
                 "cpu_s": cpu_a, "max_err_K": float(np.max(np.abs(run_a["T_e_K"]
                                                                  - ref["T_e_K"])))})
    rows.append(_matched("lean SciPy LSODA script", lambda r: lean_lsoda(prof, r), ref,
                         (1e-5, 5e-6, 2e-6, 1e-6, 5e-7, 2e-7, 1e-7, 1e-8)))
    rows.append(_matched("python-control input_output_response (RK45)",
                         lambda r: control_refined(prof, r), ref,
                         (1e-5, 5e-6, 2e-6, 1e-6, 5e-7, 2e-7, 1e-7, 1e-8)))
    for r in rows:
        r["compiled_faster_by"] = r["cpu_s"] / rows[0]["cpu_s"] if r["cpu_s"] else None
    result["rows"] = rows
    grid = np.linspace(0.2, 2.0, SWEEP_GRID), np.linspace(0.002, 0.03, SWEEP_GRID), \
        np.linspace(0.0, 1.0, SWEEP_GRID)
    gains = np.stack(np.meshgrid(*grid, indexing="ij"), -1).reshape(-1, 3)
    sweep(prof, gains[:4], window=(2003.0, 2545.0))                 # warm-up (parallel kernel)
    sweeps = []
    for workers in (1, 2):
        best = None
        for _ in range(REPEATS):
            w0, c0, q0 = time.perf_counter(), time.process_time(), run_queue_wait()
            sweep(prof, gains, window=(2003.0, 2545.0), workers=workers)
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            wait = None if q0 is None else run_queue_wait() - q0
            if best is None or wall < best[0]:
                best = (wall, cpu, wait)
        sweeps.append({"runs": len(gains), "workers": workers, "wall_s": best[0],
                       "cpu_s": best[1], "run_queue_wait_s": best[2]})
    result["sweep"] = sweeps
    explorer = Explorer()
    changes = [{"kp": kp} for kp in np.linspace(0.6, 0.8, 10)] + [{"ki": 0.009}, {"kd": 0.3},
                                                                 {"hysteresis": 1.2}]
    spent = []
    for change in changes:
        w0, c0, q0 = time.perf_counter(), time.process_time(), run_queue_wait()
        explorer.update(**change)
        explorer.jpeg()
        spent.append((time.perf_counter() - w0, time.process_time() - c0,
                      math.nan if q0 is None else run_queue_wait() - q0))
    result["widget"] = {"changes": len(changes),
                        "median_wall_s": float(np.median([s[0] for s in spent])),
                        "median_cpu_s": float(np.median([s[1] for s in spent])),
                        "median_run_queue_wait_s": float(np.median([s[2] for s in spent]))}
    result["load_average_after"] = os.getloadavg()
    with open(os.path.join(out_dir, "ecool_compiled.json"), "w") as fh:
        json.dump(result, fh, indent=2)
    write_compiled_markdown(result, out_dir)
    return result


def write_compiled_markdown(result, out_dir):
    """``ecool_compiled.md``, also printed."""
    jit = result["jit"]
    lines = ["# Compiled closed loop (engine test 1, reduced fidelity, PID of Table A.1, "
             f"{T_END:.0f} s)", "",
             f"CPU time (process time, best of repeats) on a shared {result['machine_cores']}-"
             f"core machine, load average {result['load_average'][0]:.1f} at the start; "
             "errors against the adaptive path at rtol 1e-9.", "",
             "| method | rtol | CPU [ms] | real-time factor | max err T_e [mK] | "
             "compiled faster by |", "|---|---|---|---|---|---|"]
    for r in result["rows"]:
        cpu = f"{1e3 * r['cpu_s']:.2f}" if r["cpu_s"] else "no rtol reached 3 mK"
        rtf = f"{T_END / r['cpu_s']:,.0f}" if r["cpu_s"] else "-"
        by = f"{r['compiled_faster_by']:.0f}x" if r["compiled_faster_by"] else "-"
        lines.append(f"| {r['method']} | {r['rtol'] or '-'} | {cpu} | {rtf} | "
                     f"{1e3 * r['max_err_K']:.2f} | {by} |")
    tried = [f"{r['method']}: " + ", ".join(f"rtol {a:g} -> {1e3 * e:.2f} mK" for a, e in
                                           r["tried"]) for r in result["rows"] if "tried" in r]
    steps = ", ".join(f"{a:g} s -> {1e3 * e:.2f} mK" for a, e in result["rows"][0]["tried_steps"])
    goals = [f"{r['method']}: {r['compiled_faster_by']:.0f}x, goal 100x "
             f"{'met' if r['compiled_faster_by'] >= 100 else 'not met'}"
             for r in result["rows"] if "tried" in r and r["compiled_faster_by"]]
    lines += ["", "Baselines' rtol tried (the loosest within 3 mK is timed): "
              + "; ".join(tried) + f". Compiled steps tried (the longest within 3 mK is "
              f"timed): {steps}.", "",
              "At matched accuracy on test 1 (<= 3 mK): " + "; ".join(goals) + ".", "",
              "JIT compile (fresh interpreter, CPU time of the first `integrate` of test 1): "
              f"{jit['cold_cache']['first_call_s']:.2f} s with an empty cache, "
              f"{jit['warm_cache']['first_call_s']:.2f} s with the on-disk cache "
              f"(import of ecool.fastloop {jit['warm_cache']['import_s']:.2f} s).", "",
              "| sweep: PID gain triples on test 1 | workers | wall [s] | CPU [s] | "
              "waiting for a core [s] (all threads) |",
              "|---|---|---|---|---|"]
    for s in result["sweep"]:
        wait = "-" if s.get("run_queue_wait_s") is None else f"{s['run_queue_wait_s']:.3f}"
        lines.append(f"| {s['runs']} | {s['workers']} | {s['wall_s']:.3f} | {s['cpu_s']:.3f} | "
                     f"{wait} |")
    lines += ["", "The sweep runs in threads of this process (numba's parallel loop), with no "
              "process start, pickling or JIT in workers; its wall time is its CPU time over "
              "the workers plus the time its threads wait for a core on the shared machine "
              "(the last column, from the kernel's scheduler statistics)."]
    wid = result["widget"]
    lines += ["", f"Slider change (ecool.widgets.Explorer: re-simulate test 1, redraw, encode the "
              f"JPEG the widget shows), median of {wid['changes']} changes: "
              f"{1e3 * wid['median_cpu_s']:.1f} ms CPU, {1e3 * wid['median_wall_s']:.1f} ms wall, "
              f"of which {1e3 * wid['median_run_queue_wait_s']:.1f} ms waiting for a core."]
    lines += ["", f"Load average at the end: {result['load_average_after'][0]:.1f}; wall "
              "times on a loaded machine exceed CPU / workers."]
    with open(os.path.join(out_dir, "ecool_compiled.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(out_dir=os.path.join(HERE, "results")):
    os.makedirs(out_dir, exist_ok=True)
    load = os.getloadavg()
    prof = engine_test(1)
    rows = []
    for fidelity in ("reduced", "full"):
        ref = simulate(prof, t_end=T_END, fidelity=fidelity, rtol=1e-9)
        wall, run = best_time(lambda: simulate(prof, t_end=T_END, fidelity=fidelity))
        err = float(np.max(np.abs(run["T_e_K"] - ref["T_e_K"])))
        wall_bdf, run_bdf = best_time(lambda: simulate(prof, t_end=T_END, fidelity=fidelity,
                                                       method="BDF"))
        rows.append({"fidelity": fidelity, "method": "ecool.simulate, method BDF",
                     "simulated_s": T_END, "wall_s": wall_bdf, "real_time_factor": T_END / wall_bdf,
                     "max_err_K": float(np.max(np.abs(run_bdf["T_e_K"] - ref["T_e_K"]))),
                     "nfev": run_bdf.stats["nfev"]})
        cpu, _ = best_cpu(lambda: simulate(prof, t_end=T_END, fidelity=fidelity))
        rows.append({"fidelity": fidelity, "method": "ecool.simulate (LSODA + mode events)",
                     "simulated_s": T_END, "wall_s": wall, "real_time_factor": T_END / wall,
                     "max_err_K": err, "nfev": run.stats["nfev"], "cpu_s": cpu})
        print(f"{fidelity:8s} ours: {wall:.3f} s, {T_END / wall:,.0f}x real time, err {err:.1e} K",
              flush=True)
        window = (0.0, T_END) if fidelity == "reduced" else FULL_RK45_WINDOW
        start = None if fidelity == "reduced" else state_at(ref, window[0])
        horizon = window[1] - window[0]
        wall_rk, (t, te, nfev) = best_time(lambda: run_rk45(fidelity, window, 1e-6, start))
        err_rk = float(np.max(np.abs(te - ref["T_e_K"][ref.window(*window)])))
        rows.append({"fidelity": fidelity, "method": "scipy solve_ivp RK45 (default)",
                     "simulated_s": horizon, "wall_s": wall_rk,
                     "real_time_factor": horizon / wall_rk, "max_err_K": err_rk, "nfev": nfev})
        print(f"{fidelity:8s} RK45: {wall_rk:.3f} s for {horizon:.0f} s, err {err_rk:.1e} K",
              flush=True)
        wall_ct, (t, te, _) = best_time(lambda: run_control(fidelity, T_END, 1e-6))
        err_ct = float(np.max(np.abs(te - ref["T_e_K"][:len(te)])))
        rows.append({"fidelity": fidelity,
                     "method": "python-control nlsys + input_output_response",
                     "simulated_s": T_END, "wall_s": wall_ct, "real_time_factor": T_END / wall_ct,
                     "max_err_K": err_ct, "nfev": None})
        print(f"{fidelity:8s} python-control: {wall_ct:.3f} s, err {err_ct:.1e} K", flush=True)
    rows += sliding_case(prof)
    for r in rows:
        ours = next(o for o in rows if o["fidelity"] == r["fidelity"] and "LSODA" in o["method"])
        r["speedup_of_ours"] = r["real_time_factor"] and ours["real_time_factor"] / r["real_time_factor"]
    with open(os.path.join(out_dir, "ecool.json"), "w") as fh:
        json.dump({"machine_cores": os.cpu_count(), "python": sys.version.split()[0],
                   "load_average": load, "rows": rows}, fh, indent=2)
    write_markdown(rows, out_dir, load)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("section", nargs="?", choices=("all", "compiled"), default="all",
                        help="'compiled': only the compiled loop's section; "
                             "'all' (default): both sections")
    if parser.parse_args().section == "all":
        main()
    compiled_section()
