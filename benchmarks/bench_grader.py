"""Grading throughput: ``grader grade`` against otter-grader 7 ``otter run`` (no container).

Both grade the same 100 mixed submissions of the same assignment (the example lab of the
grader tests: six questions, public and hidden cases), on this machine, in the same run,
two submissions at a time. otter-grader is installed into its own virtual environment
(``.venv-otter/``, created on first use) so the test suite never needs it.

Usage::

    python benchmarks/bench_grader.py [--count 100] [--otter-count 100] [--jobs 2]
    python benchmarks/bench_grader.py --labs [--copies 8] [--tiers full,container]

Writes ``benchmarks/results/grader.json`` and ``benchmarks/results/grader.md``. When otter
cannot be installed or run, the reason is recorded there and our numbers are still reported.

``--labs`` measures real lab notebooks instead: for each lab's own ``submissions/correct.ipynb``,
one plain nbclient execution (the baseline an instructor would pick), then ``--copies`` copies
graded with ``--jobs`` under each isolation tier, in the same run. The fixed cost (loading the
lab, starting the fork server) and the per-submission cost are reported separately. Writes
``benchmarks/results/grader_labs.json`` and ``grader_labs.md``.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from grader.grade import grade  # noqa: E402
from grader_support import CORPUS_DIR, LAB_DIR, hostile_notebook, write_notebook  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
OTTER_VENV = REPO / ".venv-otter"
OTTER_SPEC = "otter-grader>=7,<8"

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
    args = ", ".join(f"np.array({np.asarray(a).tolist()!r})" if isinstance(a, np.ndarray) else repr(a)
                     for a in case.args)
    expected = ref(*case.args)
    if q.kind == "variable":
        check = f"assert np.isclose({q.function}, {float(expected)!r})"
    elif isinstance(expected, str):
        check = f"assert {q.function}({args}) == {expected!r}"
    elif np.ndim(expected):
        exp = np.asarray(expected, dtype=float).tolist()
        check = (f"_got = np.asarray({q.function}({args}))\nassert _got.shape == {np.shape(expected)!r}\n"
                 f"assert np.allclose(_got, np.array({exp!r}), rtol={q.compare.rtol!r}, atol={q.compare.atol!r})")
    else:
        check = (f"assert np.isclose({q.function}({args}), {float(expected)!r}, "
                 f"rtol={q.compare.rtol!r}, atol={q.compare.atol!r})")
    config = '""" # BEGIN TEST CONFIG\nhidden: true\n""" # END TEST CONFIG\n' if hidden else ""
    return config + check


def ensure_otter():
    """Return the otter executable, creating ``.venv-otter`` if needed; raise RuntimeError why not."""
    exe = OTTER_VENV / "bin" / "otter"
    if not exe.exists():
        subprocess.run([sys.executable, "-m", "venv", str(OTTER_VENV)], check=True)
    need = [OTTER_SPEC, "ipykernel", "numpy"]
    probe = subprocess.run([str(OTTER_VENV / "bin" / "python"), "-c", "import otter, ipykernel, numpy"],
                           capture_output=True)
    if probe.returncode != 0:
        pip = subprocess.run([str(OTTER_VENV / "bin" / "pip"), "install", "-q", *need],
                             capture_output=True, text=True)
        if pip.returncode != 0:
            raise RuntimeError(f"pip install {' '.join(need)} failed: {pip.stderr.strip()[-800:]}")
    return exe


def bench_otter(paths, work, jobs):
    exe = ensure_otter()
    master = work / "otter-master" / "bench.ipynb"
    master.parent.mkdir(parents=True, exist_ok=True)
    master.write_text(json.dumps(_otter_master(), indent=1))
    dist = work / "otter-dist"
    run = subprocess.run([str(exe), "assign", str(master), str(dist)], capture_output=True, text=True,
                         cwd=master.parent)
    if run.returncode != 0:
        raise RuntimeError(f"otter assign failed: {(run.stderr or run.stdout).strip()[-800:]}")
    zips = sorted((dist / "autograder").glob("*.zip"))
    if not zips:
        raise RuntimeError("otter assign wrote no autograder zip")

    def one(path):
        out = work / "otter-out" / path.stem
        out.mkdir(parents=True, exist_ok=True)
        t0 = time.monotonic()
        proc = subprocess.run([str(exe), "run", "-a", str(zips[0]), "-o", str(out), "--no-logo", str(path)],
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
    version = [ln.split(":", 1)[1].strip() for ln in subprocess.run(
        [str(exe), "--version"], capture_output=True, text=True).stdout.split("\n") if "Otter-Grader version" in ln]
    stats.update(jobs=jobs, version=version[0] if version else "7",
                 failed_runs=len(failed), first_failure=failed[0] if failed else None)
    return stats, {s: score for s, _, score, _, _ in rows}


# ---------------------------------------------------------------------------- real labs
def plain_execution(notebook):
    """Seconds of one nbclient execution of ``notebook`` in a fresh kernel (cwd: its folder)."""
    import nbclient
    import nbformat
    nb = nbformat.read(str(notebook), as_version=4)
    started = time.monotonic()
    nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
                            resources={"metadata": {"path": str(notebook.parent)}}).execute()
    return time.monotonic() - started


def fixed_cost(lab, tier):
    """Seconds to load the lab and to start its fork server (paid once per batch)."""
    from grader.forkserver import ForkServer
    from grader.labs import load_lab
    t0 = time.monotonic()
    loaded = load_lab(str(lab))
    t1 = time.monotonic()
    server = ForkServer(preload=loaded.preload, python_path=loaded.python_path, tier=tier,
                        hide=list(loaded.hide))
    t2 = time.monotonic()
    server.close()
    return round(t1 - t0, 3), round(t2 - t1, 3)


def bench_lab(lab, copies, jobs, tiers, work):
    """Plain execution against grading ``copies`` copies of the lab's correct submission."""
    notebook = lab / "submissions" / "correct.ipynb"
    row = {"lab": lab.name, "copies": copies, "jobs": jobs, "plain_nbclient_s": round(plain_execution(notebook), 3)}
    subs = work / lab.name
    subs.mkdir(parents=True)
    for i in range(copies):
        (subs / f"s{i}.ipynb").write_bytes(notebook.read_bytes())
    for tier in tiers:
        load_s, server_s = fixed_cost(lab, tier)
        started = time.monotonic()
        report = grade(str(lab), [str(subs)], out=work / f"{lab.name}-{tier}", jobs=jobs, force=True,
                       progress=False, tier=tier)
        wall = time.monotonic() - started
        per = sorted(r["elapsed_s"] for r in report.results)
        row[tier] = {"wall_s": round(wall, 3), "ratio_to_plain": round(wall / row["plain_nbclient_s"], 2),
                     "load_lab_s": load_s, "fork_server_s": server_s,
                     "per_submission_median_s": round(statistics.median(per), 3),
                     "scores": sorted({r["score"] for r in report.results})}
    return row


def main_labs(args):
    work = Path(tempfile.mkdtemp(prefix="bench-grader-labs-"))
    tiers = args.tiers.split(",")
    rows = [bench_lab(lab, args.copies, args.jobs, tiers, work)
            for lab in sorted((REPO / "labs").glob("[0-9]*")) if (lab / "submissions" / "correct.ipynb").is_file()]
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0], "root": os.geteuid() == 0,
                          "load_average_1min_at_end": round(os.getloadavg()[0], 1)}, "labs": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "grader_labs.json").write_text(json.dumps(result, indent=1) + "\n")
    lines = ["# Grading real lab notebooks", "",
             f"Each lab's `submissions/correct.ipynb`: one plain nbclient execution, then {args.copies} copies "
             f"graded {args.jobs} at a time, per isolation tier, same run; {os.cpu_count()} CPUs, Python "
             f"{result['machine']['python']}, 1-min load average at the end "
             f"{result['machine']['load_average_1min_at_end']} (the machine is shared).", "",
             "| lab | plain nbclient [s] | tier | batch wall [s] | ratio | load lab [s] | fork server [s] "
             "| per submission, median [s] |", "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        for tier in tiers:
            t = row[tier]
            lines.append(f"| {row['lab']} | {row['plain_nbclient_s']} | {tier} | {t['wall_s']} | "
                         f"{t['ratio_to_plain']}x | {t['load_lab_s']} | {t['fork_server_s']} | "
                         f"{t['per_submission_median_s']} |")
    (RESULTS / "grader_labs.md").write_text("\n".join(lines) + "\n")
    print(json.dumps(result, indent=1))
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--labs", action="store_true", help="real lab notebooks against plain nbclient")
    parser.add_argument("--copies", type=int, default=8, help="copies per lab with --labs (default 8)")
    parser.add_argument("--tiers", default="full,container", help="isolation tiers with --labs")
    parser.add_argument("--count", type=int, default=100)
    parser.add_argument("--otter-count", type=int, default=None, help="submissions for otter (default: all)")
    parser.add_argument("--jobs", type=int, default=2)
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
             f"| ecool-labs grader (fork server, sandbox per question group) | {o['throughput_per_s']} | "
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
