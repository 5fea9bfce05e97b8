"""Benchmark: ``assessment report`` end to end from the CSV against a pandas + pingouin script.

The survey: 100,000 students per term × 21 Likert items (1–5) × 2 phases × 10 terms, 2,000,000
rows in one wide CSV of 113 MB (seeded, written with numpy before any clock starts), and the
shipped item map (4 goals of 4/5/9/3 items).

Both sides are separate processes started from the shell's point of view, so both pay for the
interpreter, their imports, reading the CSV and writing their results:

* **ours**: ``python -m assessment report big.csv --items MAP.csv --out DIR``: validation,
  pairing, every statistic of the report (ANOVA with ε, t, CI, d_z/d_av/g_av, Wilcoxon, Holm,
  Cronbach's α, also pooled over the terms), tables, SVG figures, report.md, report.html and
  report.json.
* **pandas + pingouin** (:func:`baseline`, the script a coordinator would write):
  ``pandas.read_csv``, then per term × goal the goal scores, pairing by a pivot, and
  ``pingouin.rm_anova`` + ``pingouin.ttest(paired=True)`` + one-sample ``pingouin.wilcoxon`` of
  the differences + ``pingouin.cronbach_alpha`` of each phase; the results to a CSV. It does less
  than ours (no pooled block, no effect-size CIs, no plots, no report).

The floor (:data:`FLOOR`): fresh processes that do only part of the work, timed the same way
in each round: the interpreter alone, the third-party imports the report needs, the report's
own modules imported (nothing run), reading the file and one numpy pass over its bytes, and
``pandas.read_csv`` of the file alone (its C reader).

The report's modules are byte-compiled before any clock starts (``compileall``), as ``pip
install`` does and as pandas and pingouin are: a Python run with ``PYTHONDONTWRITEBYTECODE``
(some CI and sandbox environments set it) would otherwise compile assessment's sources in every
run, about 0.1 s of CPU that an installed package never pays.

Each side runs ``--repeat`` times, alternating (ours, baseline, ours, …), so that a shared
machine's load falls on both alike; wall time, CPU time (user + system of the child, and the
system part) and peak resident memory of every run are recorded (``os.wait4``), and F of
every term × goal of the baseline is compared with ours. Writes ``benchmarks/results/assessment.json`` and ``.md``.

Run: ``.venv/bin/python benchmarks/bench_assessment.py [--students N] [--terms T]``.
"""

import argparse
import compileall
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "assessment.json"
ROOT = Path(__file__).resolve().parents[1]
ITEMS = ROOT / "assessment" / "data" / "sample_items.csv"
N_ITEMS = 21


FLOOR = {
    "interpreter": "pass",
    "imports (numpy, the report's only third-party import)": "import numpy",
    "imports of the report (assessment's modules, numpy)":
        "import assessment.cli, assessment.survey, assessment.analysis, assessment.report",
    "imports + read the file + one numpy pass":
        "import sys, numpy; "
        "numpy.count_nonzero(numpy.fromfile(sys.argv[1], numpy.uint8) == 10)",
    "pandas.read_csv alone": "import sys, pandas; pandas.read_csv(sys.argv[1])",
}
"""Parts of the work, each in a fresh process given the survey path: where the floor is."""


def write_survey(path, students, terms, seed=0):
    """Write the seeded wide survey CSV (numpy, a term at a time)."""
    rng = np.random.default_rng(seed)
    header = "student_id,term,phase," + ",".join(f"Q{i + 1}" for i in range(N_ITEMS)) + "\n"
    with open(path, "wb") as handle:
        handle.write(header.encode())
        ids = np.repeat(np.char.add("s", np.arange(students).astype(str)), 2)
        phases = np.tile(np.array(["pre", "post"]), students)
        for t in range(terms):
            ability = rng.normal(3, 0.8, (students, 1, 1))
            gain = np.array([0.0, 0.6])[None, :, None]
            raw = ability + gain + rng.normal(0, 0.8, (students, 2, N_ITEMS))
            answers = np.clip(np.rint(raw), 1, 5).astype(np.uint8).reshape(-1, N_ITEMS)
            body = np.full((answers.shape[0], 2 * N_ITEMS + 1), ord(","), np.uint8)
            body[:, 1:-1:2] = answers + ord("0")
            body[:, -1] = ord("\n")
            keys = np.char.encode(np.char.add(np.char.add(ids, f",T{t},"), phases))
            cells = body.view(f"S{body.shape[1]}").ravel()
            handle.write(b"".join(k + c for k, c in zip(keys.tolist(), cells.tolist())))


def baseline(survey, items, out):
    """The plain pandas + pingouin script: per term × goal, four pingouin calls."""
    import pandas as pd
    import pingouin as pg

    df = pd.read_csv(survey)
    goals = pd.read_csv(items).groupby("goal", sort=False)["item"].apply(list)
    rows = []
    for term, part in df.groupby("term", sort=False):
        for goal, cols in goals.items():
            d = part[["student_id", "phase", *cols]].dropna()
            d = d.assign(score=d[cols].mean(axis=1))
            wide = d.pivot(index="student_id", columns="phase", values="score").dropna()
            long = wide.reset_index().melt(id_vars="student_id", var_name="phase",
                                           value_name="score")
            aov = pg.rm_anova(long, dv="score", within="phase", subject="student_id")
            tt = pg.ttest(wide["post"], wide["pre"], paired=True)
            wx = pg.wilcoxon(wide["post"] - wide["pre"])
            alpha = {}
            for phase in ("pre", "post"):
                answers = d[d["phase"] == phase].set_index("student_id").loc[wide.index, cols]
                alpha[phase] = pg.cronbach_alpha(answers)[0] if len(cols) > 1 else float("nan")
            rows.append({"term": term, "goal": goal, "n": len(wide),
                         "F": aov["F"].iloc[0], "p": aov["p_unc"].iloc[0]
                         if "p_unc" in aov else aov["p-unc"].iloc[0],
                         "t": tt["T"].iloc[0], "W": wx["W_val"].iloc[0]
                         if "W_val" in wx else wx["W-val"].iloc[0],
                         "alpha_pre": alpha["pre"], "alpha_post": alpha["post"]})
    pd.DataFrame(rows).to_csv(out, index=False)


LAUNCHER = """
import json, os, subprocess, sys, time
t0 = time.perf_counter()
proc = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
err = proc.stderr.read().decode()
_, status, usage = os.wait4(proc.pid, 0)
print(json.dumps({"wall_s": time.perf_counter() - t0, "cpu_s": usage.ru_utime + usage.ru_stime,
                  "sys_s": usage.ru_stime, "peak_kb": usage.ru_maxrss, "code": os.waitstatus_to_exitcode(status), "err": err[-2000:]}))
"""
"""Runs one timed command and reports its wall, CPU and peak memory. A child's peak resident
memory starts from its parent's (Linux keeps the high-water mark over fork and exec): this
small interpreter, not the benchmark holding pandas and the survey, is the parent."""


def timed(cmd):
    """Wall time, CPU time (and its system part) of the child and its peak resident memory
    [MB]."""
    done = subprocess.run([sys.executable, "-I", "-S", "-c", LAUNCHER, *cmd],
                          capture_output=True, text=True,
                          env={**os.environ, "MPLBACKEND": "Agg"}, check=True)
    got = json.loads(done.stdout)
    if got["code"] != 0:
        raise RuntimeError(f"{cmd[:4]} failed: {got['err']}")
    return {"wall_s": round(got["wall_s"], 3), "cpu_s": round(got["cpu_s"], 3),
            "sys_s": round(got["sys_s"], 3), "peak_mb": round(got["peak_kb"] / 1024, 1)}


def compare_F(ours_json, base_csv):
    """Largest relative difference between our F and pingouin's, over term × goal."""
    import csv

    data = json.loads(Path(ours_json).read_text())
    ours = {(t["term"], g["goal"]): g["F"] for t in data["terms"] for g in t["goals"]}
    with open(base_csv, newline="") as handle:
        base = {(r["term"], r["goal"]): float(r["F"]) for r in csv.DictReader(handle)}
    return max(abs(ours[k] - v) / v for k, v in base.items()), len(base)


def _met(ok):
    """``"met"`` or ``"not met"``."""
    return "met" if ok else "not met"


def markdown(result):
    """The results as a short Markdown page."""
    sz, s = result["size"], result["summary"]
    lines = [
        "# Assessment end to end from the CSV: `assessment report` vs pandas + pingouin",
        "",
        f"{sz['students_per_term']:,} students per term × {sz['items']} items × 2 phases × "
        f"{sz['terms']} terms: {sz['rows']:,} rows, a {sz['csv_mb']} MB CSV. Each side is a "
        f"fresh process (interpreter, imports, CSV, results); {result['repeat']} runs each, "
        f"alternating. Python {result['machine']['python']}, numpy "
        f"{result['machine']['numpy']}, pandas {result['machine']['pandas']}, pingouin "
        f"{result['machine']['pingouin']}, {result['machine']['cpus']} CPUs, load average "
        f"{result['machine']['load_before']} before and {result['machine']['load_after']} after.",
        "",
        "| side | wall, best [s] | wall, median [s] | CPU, best [s] | of it system [s] | "
        "CPU, median [s] | peak memory [MB] |",
        "|---|---|---|---|---|---|---|",
    ]
    for side in ("ours", "baseline"):
        lines.append(f"| {result['label'][side]} | {s[side]['wall_best']} | "
                     f"{s[side]['wall_median']} | {s[side]['cpu_best']} | "
                     f"{s[side]['sys_of_cpu_best']} | {s[side]['cpu_median']} | "
                     f"{s[side]['peak_mb']} |")
    lines += [
        "",
        f"Speed-up (baseline / ours): wall best {s['speedup_wall_best']}×, wall median "
        f"{s['speedup_wall_median']}×, CPU best {s['speedup_cpu_best']}×, CPU median "
        f"{s['speedup_cpu_median']}×. F agrees with "
        f"pingouin's on all {result['groups_compared']} term × goal groups to "
        f"{result['max_rel_diff_F']:.1e} (relative).",
        "",
        "CPU time of each round's baseline run over the report's run just before it: "
        + ", ".join(f"{b['cpu_s'] / o['cpu_s']:.1f}×" for o, b in
                    zip(result["runs"]["ours"], result["runs"]["baseline"]))
        + " (a report's run takes a second or two and falls into a spell of the machine's "
        "speed, the baseline's minute spans several).",
        "",
        "Targets of the issue, on the best of each side's runs (as `timeit` reports the "
        "minimum: slower runs are interference from the rest of the machine), on CPU time (the "
        "comparable number on a shared machine) and on wall time: at least 30× — CPU "
        + _met(s["speedup_cpu_best"] >= 30) + f" ({s['speedup_cpu_best']}×), wall "
        + _met(s["speedup_wall_best"] >= 30) + f" ({s['speedup_wall_best']}×); under 10 s — "
        f"CPU {_met(s['ours']['cpu_best'] < 10)} ({s['ours']['cpu_best']} s), wall "
        f"{_met(s['ours']['wall_best'] < 10)} ({s['ours']['wall_best']} s); peak memory "
        f"under 1.5 GB — {_met(s['ours']['peak_mb'] < 1536)} ({s['ours']['peak_mb']} MB).",
        "",
        f"The floor, each a fresh process (best of {result['repeat']}); 30× the baseline's "
        f"CPU time would be {s['baseline']['cpu_best'] / 30:.2f} s of CPU:",
        "",
        "| part of the work | wall, best [s] | CPU, best [s] | peak memory [MB] |",
        "|---|---|---|---|",
    ]
    for name, f in result["floor"].items():
        lines.append(f"| {name} | {f['wall_best']} | {f['cpu_best']} | {f['peak_mb']} |")
    lines += [
        "",
        result["notes"],
        "",
    ]
    return "\n".join(lines)


def main(argv=None):
    """Run the benchmark and write the results files."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--students", type=int, default=100_000, help="students per term")
    ap.add_argument("--terms", type=int, default=10)
    ap.add_argument("--repeat", type=int, default=3, help="runs of each side")
    ap.add_argument("--out", default=str(RESULTS))
    ap.add_argument("--baseline", nargs=3, metavar=("SURVEY", "ITEMS", "OUT"),
                    help=argparse.SUPPRESS)     # the child process of the baseline side
    # parse_known_args: under benchmarks/run_all.py, sys.argv holds the runner's own arguments
    args = ap.parse_known_args(argv)[0]
    if args.baseline:
        baseline(*args.baseline)
        return 0
    import pandas
    import pingouin

    compileall.compile_dir(ROOT / "assessment", quiet=1)
    with tempfile.TemporaryDirectory() as tmp:
        survey = Path(tmp) / "survey.csv"
        write_survey(survey, args.students, args.terms)
        ours_cmd = [sys.executable, "-m", "assessment", "-q", "report", str(survey),
                    "--items", str(ITEMS), "--out", str(Path(tmp) / "ours")]
        base_cmd = [sys.executable, __file__, "--baseline", str(survey), str(ITEMS),
                    str(Path(tmp) / "baseline.csv")]
        load_before = round(os.getloadavg()[0], 1)
        runs = {"ours": [], "baseline": []}
        floor_runs = {name: [] for name in FLOOR}
        for _ in range(args.repeat):
            runs["ours"].append(timed(ours_cmd))
            runs["baseline"].append(timed(base_cmd))
            for name, code in FLOOR.items():
                floor_runs[name].append(timed([sys.executable, "-c", code, str(survey)]))
        load_after = round(os.getloadavg()[0], 1)
        rel, groups = compare_F(Path(tmp) / "ours" / "report.json", Path(tmp) / "baseline.csv")
        csv_mb = round(survey.stat().st_size / 1e6, 1)

    def side(rs):
        walls = sorted(r["wall_s"] for r in rs)
        best = min(rs, key=lambda r: r["cpu_s"])
        cpus = sorted(r["cpu_s"] for r in rs)
        return {"wall_best": walls[0], "wall_median": walls[len(walls) // 2],
                "cpu_best": best["cpu_s"], "cpu_median": cpus[len(cpus) // 2],
                "sys_of_cpu_best": best["sys_s"],
                "peak_mb": max(r["peak_mb"] for r in rs)}

    summary = {name: side(rs) for name, rs in runs.items()}
    floor = {name: side(rs) for name, rs in floor_runs.items()}
    for key, field in (("wall_best", "wall_best"), ("wall_median", "wall_median"),
                       ("cpu_best", "cpu_best"), ("cpu_median", "cpu_median")):
        summary[f"speedup_{key}"] = round(summary["baseline"][field] / summary["ours"][field], 1)
    result = {
        "size": {"students_per_term": args.students, "terms": args.terms, "items": N_ITEMS,
                 "rows": 2 * args.students * args.terms, "csv_mb": csv_mb},
        "repeat": args.repeat,
        "label": {"ours": "`assessment report` (full report)",
                  "baseline": "pandas + pingouin script (4 calls per term × goal)"},
        "runs": runs, "summary": summary, "floor": floor, "floor_runs": floor_runs,
        "max_rel_diff_F": rel, "groups_compared": groups,
        "notes": ("Both sides start from the same CSV file in fresh processes and are timed "
                  "from start to exit, runs alternating. Wall times on a shared machine vary "
                  "with its load; CPU time (user + system of the process) varies less. The "
                  "floor rows do only that part of the work: when the imports alone take more "
                  "than 1/30 of the baseline's time, no report in this process reaches 30×. "
                  "Each command is started by a small interpreter of its own: a child's peak "
                  "memory starts from its parent's (Linux keeps the high-water mark over fork "
                  "and exec), which would otherwise be the benchmark's, holding pandas. Every "
                  "run is in assessment.json."),
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "pandas": pandas.__version__, "pingouin": pingouin.__version__,
                    "cpus": os.cpu_count(), "load_before": load_before,
                    "load_after": load_after,
                    "processor": platform.processor() or platform.machine()},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    out.with_suffix(".md").write_text(markdown(result), encoding="utf-8")
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    main()   # no SystemExit: benchmarks/run_all.py runs the scripts in one process
