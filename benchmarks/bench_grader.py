"""Grading throughput: ``grader grade`` against otter-grader 7 ``otter run`` (no container).

Both grade the same 100 mixed submissions of the same assignment (the example lab of the
grader tests: six questions, public and hidden cases), on this machine, in the same run,
two submissions at a time. otter-grader is not a dependency of this project: it is looked
for in a virtual environment of its own outside the checkout, ``$OTTER_VENV`` (default
``/tmp/otter-venv``), made by hand::

    python -m venv /tmp/otter-venv
    /tmp/otter-venv/bin/pip install 'otter-grader>=7,<8' ipykernel numpy scipy control matplotlib numba

When it is absent (or cannot run), the reason is recorded in place of otter's row and our
numbers are still reported.

Usage::

    python benchmarks/bench_grader.py [--count 100] [--otter-count 100] [--jobs 2]
    python benchmarks/bench_grader.py --labs [--copies 8] [--tiers full,container,container-kept]
                                      [--lab 01_thermostat]
                                      [--otter-labs 01_thermostat] [--otter-copies 2]

Writes ``benchmarks/results/grader.json`` and ``benchmarks/results/grader.md``.

``--labs`` measures real lab notebooks instead: for each lab's own ``submissions/correct.ipynb``,
one plain nbclient execution (the baseline an instructor would pick; timed after an untimed one
that warms numba's disk cache), then ``--copies`` copies
graded with ``--jobs`` under each isolation tier (``container-kept``: the container tier with
its tree kept across batches in ``GRADER_TREE``, built once untimed), in the same run, and for the labs of
``--otter-labs`` ``otter run`` on the same notebook against an otter master holding the lab's
own cases. Each batch runs in an interpreter of its own, as ``grader grade`` does (its wall
time includes starting Python and importing the lab's modules). The fixed cost (loading the
lab, starting the fork server: measured one after the other in another fresh interpreter)
and the per-submission cost are reported separately, in wall and CPU seconds (the machine
may be shared). Writes
``benchmarks/results/grader_labs_run.json`` and ``.md`` (``--results-name`` to change;
``grader_labs.md`` is the written summary of the runs).
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from grader.grade import grade  # noqa: E402
from grader_support import CORPUS_DIR, LAB_DIR, hostile_notebook, write_notebook  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
OTTER_VENV = Path(os.environ.get("OTTER_VENV", "/tmp/otter-venv"))
OTTER_SPEC = "otter-grader>=7,<8"
OTTER_LAB_NEEDS = ["ipykernel", "numpy", "scipy", "control", "matplotlib", "numba"]
"""What ``pip install`` puts beside otter for the labs' notebooks (ecool's dependencies)."""
OTTER_LAB_MODULES = ["scipy", "control", "matplotlib", "numba"]
TARGET_RATIO = 1.5
"""Goal of ``--labs``: N copies graded in at most this many times one plain execution's wall time."""

# (corpus file giving the cells, share of the 100): honest, wrong values, errors, shapes/types, missing
MIX = [("honest", 60), ("nan_inf", 10), ("lookup_table", 5), ("system_exit_question", 5),
       ("bad_exceptions_fast", 5), ("wrong_shapes", 5), ("wrong_types", 5), ("missing", 5)]
EXTRA = {
    "honest": "",
    # like bad_exceptions but without the sleeping question (otter has no timeout at all)
    "bad_exceptions_fast": "# %% replace q3\ndef heat_rate(m_dot, cp, dT):\n    raise ValueError('no')\n",
    "missing": "# %% drop q4\n# %% drop q5\n",
}


def _cells_for(kind, tmp):
    if kind in EXTRA:
        path = tmp / f"{kind}.cells"
        path.write_text(EXTRA[kind])
        return hostile_notebook(path)
    return hostile_notebook(CORPUS_DIR / f"{kind}.cells")


def make_submissions(folder, count):
    """Write ``count`` mixed submissions; return their paths in order."""
    folder.mkdir(parents=True, exist_ok=True)
    plan = [kind for kind, share in MIX for _ in range(share)]
    paths = []
    for i in range(count):
        kind = plan[i * len(plan) // count]
        cells = _cells_for(kind, folder.parent)
        cells[0] = "import numpy as np"  # no lab package import, so otter's kernel runs it too
        paths.append(write_notebook(folder / f"s{i:03d}_{kind}.ipynb", cells))
    return paths


def _stats(latencies, wall, n):
    lat = sorted(latencies)
    p95 = lat[min(len(lat) - 1, int(round(0.95 * (len(lat) - 1))))] if lat else None
    return {"submissions": n, "wall_s": round(wall, 3), "throughput_per_s": round(n / wall, 3),
            "median_s": round(statistics.median(lat), 4) if lat else None,
            "p95_s": round(p95, 4) if p95 is not None else None}


def bench_ours(paths, out, jobs):
    started = time.monotonic()
    report = grade(str(LAB_DIR), [str(p) for p in paths], out=out, jobs=jobs, timeout=10,
                   memory_mb=512, force=True, progress=False)
    wall = time.monotonic() - started
    stats = _stats([r["elapsed_s"] for r in report.results], wall, len(paths))
    stats["jobs"] = jobs
    stats["protections"] = report.results[0]["protections"]
    return stats, {Path(r["source"]).stem: r["score"] for r in report.results}


# ---------------------------------------------------------------------------------- otter
OTTER_HEADER = """# ASSIGNMENT CONFIG
init_cell: false
check_all_cell: false
export_cell: false
run_tests: false
generate: true
"""


def _otter_master():
    """The example lab written in otter's master format: same questions, cases and points."""
    sys.path.insert(0, str(LAB_DIR.parent / "refpkg"))
    from grader.labs import load_lab
    loaded = load_lab(str(LAB_DIR))
    honest = dict(__import__("grader_support").honest_cells())
    cells = [("raw", OTTER_HEADER), ("code", "import numpy as np")]
    for q in loaded.lab.questions:
        cells.append(("raw", f"# BEGIN QUESTION\nname: {q.name}\npoints: {q.points:g}"))
        body = honest[q.name].split("\n", 1)[1]
        cells.append(("code", "# BEGIN SOLUTION\n" + body + "\n# END SOLUTION"))
        cells.append(("raw", "# BEGIN TESTS"))
        ref = loaded.references[q.name]
        for group, cases in (("public", q.public), ("hidden", list(q.hidden) + (q.draw.cases(
                __import__("numpy").random.default_rng(0)) if q.draw else []))):
            for case in cases:
                cells.append(("code", _otter_test(q, ref, case, hidden=group == "hidden")))
        cells.append(("raw", "# END TESTS"))
        cells.append(("raw", "# END QUESTION"))
    return _otter_notebook(cells)


def _otter_notebook(cells):
    """An nbformat-4 notebook of ``(kind, source)`` cells."""
    nb_cells = []
    for kind, src in cells:
        cell = {"cell_type": kind, "metadata": {}, "source": src}
        if kind == "code":
            cell.update(execution_count=None, outputs=[])
        nb_cells.append(cell)
    return {"cells": nb_cells, "metadata": {"kernelspec": {"name": "python3", "display_name": "Python 3",
                                                           "language": "python"}},
            "nbformat": 4, "nbformat_minor": 4}


def _otter_test(q, ref, case, hidden):
    import numpy as np
    case_args = case.args if case is not None else ()
    args = ", ".join(f"np.array({np.asarray(a).tolist()!r})" if isinstance(a, np.ndarray) else repr(a)
                     for a in case_args)
    expected = ref(*case_args)
    rtol, atol = q.compare.rtol, q.compare.atol
    if q.compare.kind == "curve":     # the tolerance is relative to the expected curve's range
        rtol, atol = 0.0, atol + rtol * float(np.ptp(np.asarray(expected, dtype=float)))
    if q.kind == "variable":
        check = f"assert np.isclose({q.function}, {float(expected)!r}, rtol={rtol!r}, atol={atol!r})"
    elif isinstance(expected, dict):   # a figure's summary: otter calls it, checks no lines
        check = f"assert {q.function}({args}) is not None"
    elif isinstance(expected, str):
        check = f"assert {q.function}({args}) == {expected!r}"
    elif np.ndim(expected):
        exp = np.asarray(expected, dtype=float).tolist()
        check = (f"_got = np.asarray({q.function}({args}))\nassert _got.shape == {np.shape(expected)!r}\n"
                 f"assert np.allclose(_got, np.array({exp!r}), rtol={rtol!r}, atol={atol!r})")
    else:
        check = f"assert np.isclose({q.function}({args}), {float(expected)!r}, rtol={rtol!r}, atol={atol!r})"
    config = '""" # BEGIN TEST CONFIG\nhidden: true\n""" # END TEST CONFIG\n' if hidden else ""
    return config + check


def ensure_otter(lab_modules=False):
    """Return the ``otter`` executable of ``$OTTER_VENV``; raise RuntimeError saying why not.

    otter-grader is not a dependency of this project: it lives in a virtual environment of
    its own, outside the checkout, made by hand (see the module docstring). With
    ``lab_modules``, its kernel must also import what the labs need (ecool's dependencies;
    ecool itself comes from this checkout through ``PYTHONPATH``).
    """
    exe = OTTER_VENV / "bin" / "otter"
    if not exe.exists():
        raise RuntimeError(f"otter-grader is not installed in {OTTER_VENV} (not a dependency of this "
                           f"project; make it with: python -m venv {OTTER_VENV} && {OTTER_VENV}/bin/pip "
                           f"install '{OTTER_SPEC}' {' '.join(OTTER_LAB_NEEDS)})")
    need = ["otter", "ipykernel", "numpy"] + (OTTER_LAB_MODULES if lab_modules else [])
    probe = subprocess.run([str(OTTER_VENV / "bin" / "python"), "-c", f"import {', '.join(need)}"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        raise RuntimeError(f"{OTTER_VENV} cannot import {', '.join(need)}: "
                           f"{probe.stderr.strip().splitlines()[-1] if probe.stderr.strip() else 'no reason given'}")
    return exe


def _otter_assign(exe, master, dist):
    """Run ``otter assign`` on ``master``; return the autograder zip it wrote."""
    run = subprocess.run([str(exe), "assign", str(master), str(dist)], capture_output=True, text=True,
                         cwd=master.parent)
    if run.returncode != 0:
        raise RuntimeError(f"otter assign failed: {(run.stderr or run.stdout).strip()[-800:]}")
    zips = sorted((dist / "autograder").glob("*.zip"))
    if not zips:
        raise RuntimeError("otter assign wrote no autograder zip")
    return zips[0]


def _otter_version(exe):
    out = subprocess.run([str(exe), "--version"], capture_output=True, text=True).stdout
    version = [ln.split(":", 1)[1].strip() for ln in out.split("\n") if "Otter-Grader version" in ln]
    return version[0] if version else "7"


def bench_otter(paths, work, jobs):
    exe = ensure_otter()
    master = work / "otter-master" / "bench.ipynb"
    master.parent.mkdir(parents=True, exist_ok=True)
    master.write_text(json.dumps(_otter_master(), indent=1))
    zip_path = _otter_assign(exe, master, work / "otter-dist")

    def one(path):
        out = work / "otter-out" / path.stem
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.monotonic()
        proc = subprocess.run([str(exe), "run", "-a", str(zip_path), "-o", str(out), "--no-logo", str(path)],
                              capture_output=True, text=True, timeout=600)
        elapsed = time.monotonic() - t0
        score = None
        res = out / "results.json"
        if proc.returncode == 0 and res.exists():
            data = json.loads(res.read_text())
            score = data.get("score", sum(t.get("score", 0.0) for t in data.get("tests", [])))
        return path.stem, elapsed, score, proc.returncode, proc.stderr[-400:]

    started = time.monotonic()
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        rows = list(pool.map(one, paths))
    wall = time.monotonic() - started
    failed = [(s, rc, err) for s, _, score, rc, err in rows if score is None]
    stats = _stats([e for _, e, _, _, _ in rows], wall, len(paths))
    stats.update(jobs=jobs, version=_otter_version(exe),
                 failed_runs=len(failed), first_failure=failed[0] if failed else None)
    return stats, {s: score for s, _, score, _, _ in rows}


# ---------------------------------------------------------------------------- real labs
def plain_execution(notebook):
    """Wall and CPU seconds of one nbclient execution of ``notebook`` in a fresh kernel.

    The CPU time counts this process (the client) and the kernel, a child process that
    nbclient waits for when it shuts the kernel down.
    """
    import nbclient
    import nbformat
    nb = nbformat.read(str(notebook), as_version=4)
    cpu0, kids0, started = time.process_time(), _children_cpu(), time.monotonic()
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
                            resources={"metadata": {"path": str(notebook.parent)}}).execute()
    return time.monotonic() - started, time.process_time() - cpu0 + _children_cpu() - kids0


def _children_cpu():
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _proc_cpu(pid):
    """CPU seconds (user + system) of a live process, from ``/proc/<pid>/stat``."""
    with open(f"/proc/{pid}/stat") as fh:
        fields = fh.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class CpuMeter:
    """CPU seconds of the sandboxes (as their supervisors report them) and of the fork servers.

    Patches :class:`grader.forkserver.Sandbox` and :class:`~grader.forkserver.ForkServer`
    while in use: the fork server's children are reaped without ``wait``, so their CPU time
    reaches no ``getrusage`` of this process.
    """

    def __init__(self):
        self.sandboxes, self.servers, self.count = 0.0, 0.0, 0
        self._lock = threading.Lock()

    def __enter__(self):
        from grader import forkserver
        self._saved = forkserver.Sandbox.close, forkserver.ForkServer.close
        sandbox_close, server_close = self._saved
        meter = self

        def close_sandbox(sb):
            sandbox_close(sb)
            with meter._lock:
                meter.sandboxes += sb.cpu_s or 0.0
                meter.count += 1

        def close_server(server):
            try:
                meter.servers += _proc_cpu(server.proc.pid)
            except OSError:
                pass
            server_close(server)

        forkserver.Sandbox.close, forkserver.ForkServer.close = close_sandbox, close_server
        return self

    def __exit__(self, *exc):
        from grader import forkserver
        forkserver.Sandbox.close, forkserver.ForkServer.close = self._saved


def _own_cpu():
    """CPU seconds of this whole process so far (interpreter start and imports included)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def fixed_cost(lab, tier):
    """Wall and CPU seconds to load the lab and to start its fork server, one after the other.

    Run in a fresh process (:func:`in_fresh_process`), so that loading pays for its imports
    as a batch's does; the batch itself overlaps the two (the server starts first). The
    server's start costs its own CPU and this process's while it starts (the container
    tier's chroot tree is built here, beside the server's imports).
    """
    from grader import grade as grade_module
    from grader.labs import load_lab
    with CpuMeter() as meter:
        t0, c0 = time.monotonic(), time.process_time()
        loaded = load_lab(str(lab))
        t1, c1 = time.monotonic(), time.process_time()
        # hidden as in a batch (the outputs and submissions lie outside the tree's sources):
        # a kept tree built here is the one the batch uses
        hide = list(loaded.hide) + [str(Path(grade_module.__file__).resolve().parent)]
        server = grade_module.start_server(loaded, tier, hide)
        t2, c2 = time.monotonic(), time.process_time()
        server.close()
    return {"load_lab_s": round(t1 - t0, 3), "load_lab_cpu_s": round(c1 - c0, 3),
            "fork_server_s": round(t2 - t1, 3), "fork_server_cpu_s": round(meter.servers + c2 - c1, 3),
            "server_start_here_cpu_s": round(c2 - c1, 3)}


def grade_tier(lab, subs, out, jobs, tier):
    """Grade the copies under ``tier`` in this (fresh) process: CPU (this process from its start,
    sandboxes, fork servers), sandboxes, scores."""
    with CpuMeter() as meter:
        report = grade(str(lab), [str(subs)], out=out, jobs=jobs, force=True, progress=False, tier=tier)
    parent = _own_cpu()
    per = sorted(r["elapsed_s"] for r in report.results)
    return {"cpu_s": round(parent + meter.sandboxes + meter.servers, 3),
            "parent_cpu_s": round(parent, 3), "sandbox_cpu_s": round(meter.sandboxes, 3),
            "sandboxes": meter.count, "fork_server_cpu_s": round(meter.servers, 3),
            "per_submission_median_s": round(statistics.median(per), 3),
            "scores": sorted({r["score"] for r in report.results})}


KEPT = "-kept"
"""Suffix of a tier whose batches use a tree kept across batches (``container-kept``)."""


def in_fresh_process(what, lab, tier, subs="", out="", jobs=2, work=None):
    """Run :func:`fixed_cost` (``what="fixed"``) or :func:`grade_tier` (``"batch"``) in a new
    interpreter, as ``grader grade`` runs; return its numbers with ``process_wall_s``, the wall
    time from the interpreter's start to its exit. A tier ending in ``-kept`` runs with
    ``GRADER_TREE`` set to a folder of ``work`` for the lab (as the Gradescope bundle's image
    keeps one)."""
    env = dict(os.environ, MPLBACKEND="Agg")
    if tier.endswith(KEPT):
        tier = tier[:-len(KEPT)]
        env["GRADER_TREE"] = str(Path(work) / f"kept-tree-{Path(lab).name}")
    cmd = [sys.executable, __file__, "--measure", what, str(lab), tier, str(subs), str(out), str(jobs)]
    started = time.monotonic()
    done = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.monotonic() - started
    if done.returncode != 0:
        raise RuntimeError(f"{what} of {lab} ({tier}) failed: {done.stderr.strip()[-500:]}")
    return dict(json.loads(done.stdout.strip().splitlines()[-1]), process_wall_s=round(wall, 3))


def _measure(argv):
    what, lab, tier, subs, out, jobs = argv
    result = fixed_cost(lab, tier) if what == "fixed" else grade_tier(lab, subs, out, int(jobs), tier)
    print(json.dumps(result))
    return 0


def bench_lab(lab, copies, jobs, tiers, work, otter_copies):
    """Plain execution against grading ``copies`` copies of the lab's correct submission."""
    notebook = lab / "submissions" / "correct.ipynb"
    # untimed: a fresh checkout's first run compiles ecool's loop into numba's disk cache
    # (lab 1's plain run took 38 s instead of 9 there), which every later run, plain or
    # graded, loads; both sides are timed warm
    warm_up, _ = plain_execution(notebook)
    wall, cpu = plain_execution(notebook)
    print(f"{lab.name}: plain execution {wall:.1f} s (warm-up {warm_up:.1f} s)", file=sys.stderr, flush=True)
    row = {"lab": lab.name, "copies": copies, "jobs": jobs, "plain_nbclient_s": round(wall, 3),
           "plain_nbclient_cpu_s": round(cpu, 3), "warm_up_wall_s": round(warm_up, 3)}
    subs = work / lab.name
    subs.mkdir(parents=True)
    for i in range(copies):
        (subs / f"s{i}.ipynb").write_bytes(notebook.read_bytes())
    for tier in tiers:
        if tier.endswith(KEPT):     # untimed: the tree is built once (the bundle's setup.sh)
            in_fresh_process("fixed", lab, tier, work=work)
        fixed = in_fresh_process("fixed", lab, tier, work=work)
        t = in_fresh_process("batch", lab, tier, subs, work / f"{lab.name}-{tier}", jobs, work=work)
        t["wall_s"] = t.pop("process_wall_s")
        fixed["fixed_process_wall_s"] = fixed.pop("process_wall_s")
        fixed_cpu = fixed["load_lab_cpu_s"] + fixed["fork_server_cpu_s"]
        t.update(fixed, ratio_to_plain=round(t["wall_s"] / wall, 2), cpu_ratio_to_plain=round(t["cpu_s"] / cpu, 2),
                 fixed_cpu_s=round(fixed_cpu, 3),
                 per_submission_cpu_s=round((t["cpu_s"] - fixed_cpu) / copies, 3),
                 target_met=t["wall_s"] <= TARGET_RATIO * wall)
        row[tier] = t
        print(f"{lab.name}: {copies} copies, tier {tier}: {t['wall_s']:.1f} s, "
              f"{t['ratio_to_plain']}x the plain execution", file=sys.stderr, flush=True)
    if otter_copies:
        try:
            row["otter"] = bench_otter_lab(lab, notebook, work, otter_copies)
        except (RuntimeError, OSError, subprocess.SubprocessError) as exc:
            row["otter"] = {"error": str(exc)}
    return row


def _otter_lab_cells(notebook):
    """The correct notebook's code cells without the self-checks (otter's kernel has no grader)."""
    import nbformat
    nb = nbformat.read(str(notebook), as_version=4)
    return [c.source for c in nb.cells if c.cell_type == "code"
            and not any(w in c.source for w in ("check(", "from grader", "GRADER_LAB"))]


def otter_lab_master(lab, notebook):
    """Lab ``lab`` in otter's master format: the correct notebook's cells, and per question
    the same public, hidden and (one draw of the) drawn cases with expected values from the
    lab's references."""
    from grader.labs import load_lab
    import numpy as np
    loaded = load_lab(str(lab))
    cells = [("raw", OTTER_HEADER)]
    questions = {q.name: q for q in loaded.lab.questions}
    for src in _otter_lab_cells(notebook):
        first = src.strip().split("\n", 1)[0]
        name = first.split()[-1] if first.startswith("# QUESTION") else None
        if name not in questions:
            cells.append(("code", src))
            continue
        q = questions[name]
        cells.append(("raw", f"# BEGIN QUESTION\nname: {q.name}\npoints: {q.points:g}"))
        cells.append(("code", "# BEGIN SOLUTION\n" + src.strip().split("\n", 1)[1] + "\n# END SOLUTION"))
        cells.append(("raw", "# BEGIN TESTS"))
        drawn = q.draw.cases(np.random.default_rng(0)) if q.draw else []
        ref = loaded.references[q.name]
        for group, cases in (("public", q.public), ("hidden", list(q.hidden) + drawn)):
            for case in cases or ([None] if q.kind == "variable" and group == "public" else []):
                cells.append(("code", _otter_test(q, ref, case, hidden=group == "hidden")))
        cells.append(("raw", "# END TESTS"))
        cells.append(("raw", "# END QUESTION"))
    return _otter_notebook(cells)


def bench_otter_lab(lab, notebook, work, copies):
    """Per-submission wall and CPU seconds of ``otter run`` on the lab's correct notebook."""
    exe = ensure_otter(lab_modules=True)
    folder = work / f"otter-{lab.name}"
    master = folder / "master" / "lab.ipynb"
    master.parent.mkdir(parents=True)
    master.write_text(json.dumps(otter_lab_master(lab, notebook), indent=1))
    zip_path = _otter_assign(exe, master, folder / "dist")
    submission = folder / "submission.ipynb"
    submission.write_text(json.dumps(_otter_notebook([("code", s) for s in _otter_lab_cells(notebook)]),
                                     indent=1))
    env = dict(os.environ, PYTHONPATH=str(REPO))     # the kernel imports ecool from this checkout
    walls, cpus, scores = [], [], []
    for i in range(copies):
        out = folder / f"out{i}"
        out.mkdir()
        kids0, t0 = _children_cpu(), time.monotonic()
        proc = subprocess.run([str(exe), "run", "-a", str(zip_path), "-o", str(out), "--no-logo",
                               str(submission)], capture_output=True, text=True, timeout=1800, env=env,
                              cwd=folder)
        walls.append(time.monotonic() - t0)
        cpus.append(_children_cpu() - kids0)
        res = out / "results.json"
        if proc.returncode != 0 or not res.exists():
            raise RuntimeError(f"otter run failed: {(proc.stderr or proc.stdout).strip()[-800:]}")
        data = json.loads(res.read_text())
        scores.append(round(sum(t.get("score", 0.0) for t in data.get("tests", [])), 4))
    return {"copies": copies, "per_submission_median_s": round(statistics.median(walls), 3),
            "per_submission_cpu_s": round(statistics.median(cpus), 3), "scores": sorted(set(scores)),
            "version": _otter_version(exe)}


def main_labs(args):
    work = Path(tempfile.mkdtemp(prefix="bench-grader-labs-"))
    tiers = args.tiers.split(",")
    wanted = set(args.lab or [])
    otter_labs = set(args.otter_labs.split(",")) if args.otter_labs else set()
    rows = [bench_lab(lab, args.copies, args.jobs, tiers, work, args.otter_copies if lab.name in otter_labs else 0)
            for lab in sorted((REPO / "labs").glob("[0-9]*"))
            if (lab / "submissions" / "correct.ipynb").is_file() and (not wanted or lab.name in wanted)]
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "root": os.geteuid() == 0,
                          "load_average_1min_at_end": round(os.getloadavg()[0], 1)},
              "target_ratio": TARGET_RATIO, "labs": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    name = args.results_name
    (RESULTS / f"{name}.json").write_text(json.dumps(result, indent=1) + "\n")
    (RESULTS / f"{name}.md").write_text(_labs_markdown(result, args, tiers))
    print(json.dumps(result, indent=1))
    return 0


def _labs_markdown(result, args, tiers):
    m = result["machine"]
    lines = ["# Grading real lab notebooks", "",
             f"Each lab's `submissions/correct.ipynb`: one plain nbclient execution, then {args.copies} copies "
             f"graded {args.jobs} at a time, per isolation tier, same run; {m['cpus']} CPUs, Python "
             f"{m['python']}, 1-min load average at the end {m['load_average_1min_at_end']} (the machine is "
             f"shared, so CPU seconds are given beside wall seconds). Target: batch wall <= "
             f"{TARGET_RATIO}x the plain execution's wall, timed after one untimed plain execution (which "
             "fills numba's disk cache on a fresh checkout). Each batch runs in a fresh interpreter, as "
             "`grader grade` does. Fixed cost: loading the lab and starting the fork server, once per "
             "batch (measured one after the other in another fresh interpreter; the batch overlaps "
             "them); per submission: the rest of the batch's CPU, divided by the number of copies. Tier "
             "`container` builds its chroot tree for each batch; `container-kept` keeps it across batches "
             "(`GRADER_TREE`, as the Gradescope bundle's image does), built once before the timed runs "
             "and checked against its sources at every batch.", "",
             "| lab | plain wall [s] | plain CPU [s] | tier | batch wall [s] | wall ratio | target | batch CPU [s] "
             "| CPU ratio | fixed CPU [s] | per submission CPU [s] | per submission wall, median [s] | sandboxes |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in result["labs"]:
        for tier in tiers:
            t = row[tier]
            lines.append(f"| {row['lab']} | {row['plain_nbclient_s']} | {row['plain_nbclient_cpu_s']} | {tier} | "
                         f"{t['wall_s']} | {t['ratio_to_plain']}x | {'met' if t['target_met'] else 'not met'} | "
                         f"{t['cpu_s']} | {t['cpu_ratio_to_plain']}x | {t['fixed_cpu_s']} | "
                         f"{t['per_submission_cpu_s']} | {t['per_submission_median_s']} | {t['sandboxes']} |")
    otter = [(row["lab"], row["otter"]) for row in result["labs"] if "otter" in row]
    if otter:
        lines += ["", "`otter run` on the same notebook (otter's master built from the lab's own cases and "
                  "references, one draw of the drawn cases), one submission at a time, same run:", "",
                  "| lab | otter per submission wall [s] | otter per submission CPU [s] | otter scores |"
                  " ours per submission CPU [s] |", "|---|---|---|---|---|"]
        for lab, o in otter:
            ours = " / ".join(f"{t}: {r[t]['per_submission_cpu_s']}" for r in result["labs"] if r["lab"] == lab
                              for t in tiers)
            if "error" in o:
                lines.append(f"| {lab} | skipped: {o['error']} | | | {ours} |")
            else:
                lines.append(f"| {lab} | {o['per_submission_median_s']} | {o['per_submission_cpu_s']} | "
                             f"{o['scores']} (otter {o['version']}) | {ours} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["--measure"]:        # one batch or fixed cost, in a process of its own
        return _measure(argv[1:])
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--labs", action="store_true", help="real lab notebooks against plain nbclient")
    parser.add_argument("--copies", type=int, default=8, help="copies per lab with --labs (default 8)")
    parser.add_argument("--tiers", default="full,container,container-kept", help="isolation tiers with --labs")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--otter-count", type=int, default=None, help="submissions for otter (default: all)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--lab", action="append", help="with --labs: only this lab (repeatable)")
    parser.add_argument("--otter-labs", default="01_thermostat",
                        help="with --labs: labs also timed with otter run (comma-separated; empty: none)")
    parser.add_argument("--otter-copies", type=int, default=2, help="otter runs per lab with --labs")
    parser.add_argument("--results-name", default="grader_labs_run", help="with --labs: results file stem")
    args = parser.parse_args(argv)
    if args.labs:
        return main_labs(args)
    work = Path(tempfile.mkdtemp(prefix="bench-grader-"))
    paths = make_submissions(work / "subs", args.count)
    ours, our_scores = bench_ours(paths, work / "ours-out", args.jobs)
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0],
                          "root": os.geteuid() == 0},
              "mix": dict(MIX), "ours": ours}
    otter_paths = paths[: args.otter_count] if args.otter_count else paths
    try:
        otter, otter_scores = bench_otter(otter_paths, work, args.jobs)
        result["otter"] = otter
        result["speedup_throughput"] = round(ours["throughput_per_s"] / otter["throughput_per_s"], 1)
        both = [s for s in otter_scores if otter_scores[s] is not None]
        result["score_agreement"] = {"compared": len(both),
                                     "equal": sum(abs(our_scores[s] - otter_scores[s]) < 1e-3 for s in both),
                                     "differ": sorted(s for s in both if abs(our_scores[s] - otter_scores[s]) >= 1e-3),
                                     "note": "otter's tests use one fixed draw of the drawn cases; ours "
                                             "draws per submission. Known difference: np.isclose in "
                                             "otter's tests accepts a complex number where a real one "
                                             "is asked; ours rejects it as a wrong type"}
    except (RuntimeError, OSError, subprocess.SubprocessError) as exc:
        result["otter"] = {"error": str(exc)}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "grader.json").write_text(json.dumps(result, indent=1) + "\n")
    (RESULTS / "grader.md").write_text(_markdown(result))
    print(json.dumps(result, indent=1))
    return 0


def _markdown(r):
    o, t = r["ours"], r.get("otter", {})
    lines = ["# Grading throughput", "",
             f"{o['submissions']} mixed submissions of the example lab, {r['machine']['cpus']} CPUs, "
             f"{o['jobs']} at a time, Python {r['machine']['python']}, grader as root: {r['machine']['root']}.", "",
             "| grader | submissions/s | median per submission [s] | p95 [s] | wall [s] |", "|---|---|---|---|---|",
             f"| ecool-labs grader (fork server, one sandbox per submission where it can) | {o['throughput_per_s']} | "
             f"{o['median_s']} | {o['p95_s']} | {o['wall_s']} |"]
    if "error" in t:
        lines += ["", f"otter-grader could not be measured: {t['error']}"]
    else:
        lines.append(f"| otter-grader {t['version']} `otter run` | {t['throughput_per_s']} | {t['median_s']} | "
                     f"{t['p95_s']} | {t['wall_s']} |")
        agree = r["score_agreement"]
        lines += ["", f"Throughput ratio: {r['speedup_throughput']}x. Score agreement: "
                  f"{agree['equal']} of {agree['compared']} totals equal; differing: "
                  f"{', '.join(agree['differ']) or 'none'} ({agree['note']})."]
    lines += ["", f"Mix: {r['mix']}. No submission hangs: `otter run` has no timeout, so a hanging "
              "notebook would stall it indefinitely.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
