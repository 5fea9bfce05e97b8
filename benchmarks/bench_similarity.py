"""Similarity report speed and ranking: ``grader similarity`` against copydetect 0.5.

A class of N synthetic submissions of lab 1 (thermostat): each is the real handout with the
questions answered by one of a few solution styles (so many students share each answer, as
in a real class) under random variable names, plus two exploration cells of random code of
its own. P planted pairs are copies with every bound name renamed, comments rewritten and
lines re-spaced. Both tools get the same code with the handout as base code; copydetect
(a winnowing detector on PyPI, the one a Python course would install) reads the code cells
written out as ``.py`` files. copydetect lives in its own ``.venv-copydetect`` (created on
first use) so the package never depends on it.

Measured in one run: wall and CPU time (ours with ``--jobs`` processes, everything from
reading the notebooks to writing the CSV and HTML; copydetect's ``run()`` and report), and how
many of the planted pairs each tool ranks among its top P pairs; ours on the full class (the
500-in-a-minute criterion), then both tools on a second, smaller class (copydetect compares
every pair of files in one process: on 500 it had not finished after 19 minutes on this
shared machine, where 100 took it 40 s).

Usage::

    python benchmarks/bench_similarity.py [--count 500] [--planted 10] [--jobs 2]
                                          [--copydetect-count 200]

Writes ``benchmarks/results/similarity.json`` and ``benchmarks/results/similarity.md``.
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests")]

from grader.notebook import code_cells, read_notebook  # noqa: E402
from grader.similarity import Settings, similarity  # noqa: E402
from grader.similarity_report import write_report  # noqa: E402
from grader_support.lab1_variants import STYLES, disguise  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
LAB = REPO / "labs" / "01_thermostat"
CD_VENV = REPO / ".venv-copydetect"
CD_SPEC = "copydetect==0.5.0"

def _code_cells(nb):
    return [c for c in nb["cells"] if c["cell_type"] == "code"]


def _src(cell):
    return "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]


def _question(cell):
    first = _src(cell).split("\n", 1)[0]
    return first.removeprefix("# QUESTION ").strip() if first.startswith("# QUESTION") else None


FUNCS = ["np.sin", "np.cos", "np.exp", "abs", "max", "min", "round", "np.sqrt", "len", "sum", "float"]
OPS = ["+", "-", "*", "/", "**", "//", "%"]


def _expr(rng, names, depth=0):
    """A random expression: what students type while exploring differs in shape, not only names."""
    form = int(rng.integers(6 if depth < 2 else 2))
    if form == 0:
        return str(rng.choice(names))
    if form == 1:
        return f"{rng.uniform(0, 99):.{int(rng.integers(0, 3))}f}"
    if form in (2, 3):
        return f"{_expr(rng, names, depth + 1)} {rng.choice(OPS)} {_expr(rng, names, depth + 1)}"
    if form == 4:
        args = ", ".join(_expr(rng, names, depth + 1) for _ in range(int(rng.integers(1, 3))))
        return f"{rng.choice(FUNCS)}({args})"
    return f"[{_expr(rng, names, depth + 1)} for i in range({int(rng.integers(2, 30))})][{int(rng.integers(2))}]"


def _statement(rng, names, depth=0):
    a = str(rng.choice(names))
    form = int(rng.integers(6 if depth == 0 else 3))
    if form == 0:
        return [f"{a} = {_expr(rng, names)}"]
    if form == 1:
        return [f"{a} {rng.choice(['+=', '-=', '*='])} {_expr(rng, names)}"]
    if form == 2:
        return [f"print({', '.join(_expr(rng, names) for _ in range(int(rng.integers(1, 4))))})"]
    body = [" " * 4 + line for _ in range(int(rng.integers(1, 3))) for line in _statement(rng, names, 1)]
    if form == 3:
        return [f"for {a} in range({int(rng.integers(2, 9))}):"] + body
    if form == 4:
        other = [" " * 4 + line for line in _statement(rng, names, 1)]
        return [f"if {_expr(rng, names)} > {_expr(rng, names)}:"] + body + ["else:"] + other
    return [f"def helper_{a}({', '.join(names[:int(rng.integers(1, 4))])}):"] + body + \
        [f"    return {_expr(rng, names)}"]


def random_cell(rng):
    """A cell of exploration code no other student writes the same way."""
    names = [f"v{int(x)}" for x in rng.integers(0, 10_000, 5)]
    lines = [f"{n} = {rng.uniform(1, 5):.1f}" for n in names]
    for _ in range(int(rng.integers(5, 10))):
        lines.extend(_statement(rng, names))
    return "\n".join(lines)


def make_class(folder, count, planted, seed=20261215):
    """Write ``count`` submissions; return the planted pairs as (original, copy) names."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True, exist_ok=True)
    base = json.loads((LAB / "submissions" / "untouched.ipynb").read_text(encoding="utf-8"))
    shipped = [json.loads((LAB / "submissions" / f"{n}.ipynb").read_text(encoding="utf-8"))
               for n in ("correct", "partial")]
    questions = {_question(c) for c in _code_cells(base)} - {None}
    styles = {q: [next(_src(c) for c in _code_cells(nb) if _question(c) == q) for nb in shipped]
              + [f"# QUESTION {q}\n" + s for s in STYLES.get(q, [])] for q in questions}
    notebooks = []
    for i in range(count - planted):
        nb = json.loads(json.dumps(base))
        for cell in _code_cells(nb):
            q = _question(cell)
            if q:
                cell["source"] = disguise(styles[q][int(rng.integers(len(styles[q])))], lambda n: rng.integers(1000))
        for _ in range(2):
            nb["cells"].append({"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [],
                                "source": random_cell(rng)})
        notebooks.append((f"s{i:03d}", nb))
    pairs = []
    for j, k in enumerate(rng.choice(count - planted, planted, replace=False).tolist()):
        name, nb = notebooks[k]
        copy = json.loads(json.dumps(nb))
        for cell in _code_cells(copy):
            cell["source"] = disguise(_src(cell), lambda n: rng.integers(1000))
        notebooks.append((f"s{count - planted + j:03d}", copy))
        pairs.append((name, f"s{count - planted + j:03d}"))
    for name, nb in notebooks:
        (folder / f"{name}.ipynb").write_text(json.dumps(nb), encoding="utf-8")
    return pairs


def _found(ranked, pairs):
    top = {frozenset(p) for p in ranked[:len(pairs)]}
    return sum(frozenset(p) in top for p in pairs)


def _cpu():
    """CPU seconds of this process and its finished children (the fingerprinting workers)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def bench_ours(folder, out, jobs):
    t0, c0 = time.perf_counter(), _cpu()
    report = similarity(str(LAB), [str(folder)], jobs=jobs)
    write_report(report, out)
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    ranked = [(report.documents[p.a].student, report.documents[p.b].student) for p in report.pairs]
    return {"wall_s": round(wall, 2), "cpu_s": round(cpu, 2), "jobs": jobs, "pairs_reported": len(report.pairs),
            "settings": {"k": report.settings.k, "window": report.settings.window,
                         "common": report.settings.common},
            "top_score": round(report.pairs[0].score, 4) if report.pairs else None}, ranked


def ensure_copydetect():
    """Return copydetect's interpreter, creating ``.venv-copydetect``; raise RuntimeError why not."""
    python = CD_VENV / "bin" / "python"
    if not python.exists():
        subprocess.run([sys.executable, "-m", "venv", str(CD_VENV)], check=True)
    if subprocess.run([str(python), "-c", "import copydetect"], capture_output=True).returncode:
        pip = subprocess.run([str(python), "-m", "pip", "install", "-q", CD_SPEC], capture_output=True, text=True)
        if pip.returncode:
            raise RuntimeError(f"pip install {CD_SPEC} failed: {pip.stderr.strip()[-800:]}")
    return python


CD_SCRIPT = """
import json, sys, time
from pathlib import Path
from copydetect import CopyDetector
test, boiler, report = sys.argv[1:4]
t0, c0 = time.perf_counter(), time.process_time()
det = CopyDetector(test_dirs=[test], ref_dirs=[test], boilerplate_dirs=[boiler], extensions=["py"],
                   autoopen=False, silent=True, out_file=report, display_t=0.0)
det.run()
det.generate_html_report()
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
names = [Path(f).stem for f in det.test_files]
sim = det.similarity_matrix
pairs = []
for i in range(len(names)):
    for j in range(i + 1, len(names)):
        pairs.append((max(sim[i, j, 0], sim[i, j, 1]), names[i], names[j]))
pairs.sort(key=lambda p: -p[0])
print(json.dumps({"wall_s": wall, "cpu_s": cpu, "ranked": [[a, b] for _, a, b in pairs[:200]],
                  "top_score": pairs[0][0] if pairs else None}))
"""


def bench_copydetect(folder, work, count):
    python = ensure_copydetect()
    code, boiler = work / "cd-code", work / "cd-base"
    code.mkdir()
    boiler.mkdir()
    for path in sorted(folder.glob("*.ipynb"))[:count]:
        cells = code_cells(read_notebook(path.read_bytes(), where=str(path)))
        (code / f"{path.stem}.py").write_text("\n\n".join(s for _, s in cells), encoding="utf-8")
    handout = read_notebook((LAB / "submissions" / "untouched.ipynb").read_bytes(), where="handout")
    (boiler / "handout.py").write_text("\n\n".join(s for _, s in code_cells(handout)), encoding="utf-8")
    script = work / "cd_run.py"
    script.write_text(CD_SCRIPT)
    proc = subprocess.run([str(python), str(script), str(code), str(boiler), str(work / "cd-report.html")],
                          capture_output=True, text=True, timeout=3600)
    if proc.returncode:
        raise RuntimeError(f"copydetect failed: {proc.stderr.strip()[-800:]}")
    data = json.loads(proc.stdout.strip().split("\n")[-1])
    version = subprocess.run([str(python), "-m", "pip", "show", "copydetect"], capture_output=True,
                             text=True).stdout
    data["version"] = next((ln.split(":", 1)[1].strip() for ln in version.split("\n")
                            if ln.startswith("Version:")), "?")
    data["submissions"] = count
    return data


def _write(result):
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "similarity.json").write_text(json.dumps(result, indent=1) + "\n")
    (RESULTS / "similarity.md").write_text(_markdown(result))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=500)
    parser.add_argument("--planted", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--copydetect-count", type=int, default=200,
                        help="class size of the head-to-head run (copydetect compares every pair "
                             "in one process: on 500 notebooks it had not finished after 19 minutes here)")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="bench-similarity-"))
    pairs = make_class(work / "subs", args.count, args.planted)
    ours, ranked = bench_ours(work / "subs", work / "ours", args.jobs)
    ours["planted_in_top"] = _found(ranked, pairs)
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0],
                          "load_average_1min": round(os.getloadavg()[0], 1)},
              "submissions": args.count, "planted": args.planted, "ours": ours,
              "criterion_s": 60.0, "copydetect": {"error": "not run yet"}}
    _write(result)  # the criterion's run is on record even if the comparison is stopped
    n = args.copydetect_count
    small = make_class(work / "small", n, args.planted, seed=20261216)
    same, ranked = bench_ours(work / "small", work / "ours-small", args.jobs)
    same["planted_in_top"] = _found(ranked, small)
    result["head_to_head"] = {"submissions": n, "planted": args.planted, "ours": same}
    try:
        cd = bench_copydetect(work / "small", work, n)
        result["copydetect"] = {"version": cd["version"], "submissions": n, "wall_s": round(cd["wall_s"], 2),
                                "cpu_s": round(cd["cpu_s"], 2), "planted_in_top": _found(cd["ranked"], small),
                                "planted": args.planted, "top_score": round(cd["top_score"], 4)}
    except (RuntimeError, OSError, subprocess.SubprocessError, ValueError) as exc:
        result["copydetect"] = {"error": str(exc)}
    _write(result)
    print(json.dumps(result, indent=1))
    return 0


def _row(name, n, o, planted):
    return f"| {name} | {n} | {o['wall_s']} | {o['cpu_s']} | {o['planted_in_top']} of {planted} |"


def _markdown(r):
    o, c = r["ours"], r["copydetect"]
    ours_name = f"`grader similarity` (k {o['settings']['k']}, window {o['settings']['window']}, {o['jobs']} processes)"
    lines = ["# Similarity report", "",
             f"Synthetic submissions of lab 1 with {r['planted']} planted renamed copies each class, "
             f"{r['machine']['cpus']} CPUs shared with other work (load average "
             f"{r['machine']['load_average_1min']} at the start), Python {r['machine']['python']}. CPU time "
             "is the sum over processes, the fairer figure on a busy machine. Wall and CPU include loading "
             "the lab and writing the reports.", "",
             "| tool | submissions | wall [s] | CPU [s] | planted pairs in the top ranks |", "|---|---|---|---|---|",
             _row(ours_name, r["submissions"], o, r["planted"])]
    h = r.get("head_to_head")
    if h:
        lines.append(_row(ours_name, h["submissions"], h["ours"], h["planted"]))
    if "error" in c:
        lines += ["", f"copydetect: {c['error']}"]
    else:
        lines.append(_row(f"copydetect {c['version']} (defaults, handout as boilerplate)", c["submissions"], c,
                          c["planted"]))
    lines += ["", f"Criterion: {r['submissions']} submissions in under {r['criterion_s']:.0f} s on two cores: "
              f"{'met' if o['wall_s'] < r['criterion_s'] else 'NOT met'} ({o['wall_s']} s wall).", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
