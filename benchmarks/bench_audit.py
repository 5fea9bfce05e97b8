"""Benchmark: wall time of ``grader audit`` per lab, against grading mutants as submissions.

The audit scores each mutant of a master's solution in a forked child of one process that
already holds the master's namespace. The baseline is what an instructor would do without
it: write each wrong function into a copy of the correct example submission and grade the
batch with ``grader grade`` (a sandbox per submission, the notebook run in full). The
baseline runs on the first ``BASELINE_MUTANTS`` mutants of one question in the same run;
its per-mutant time is compared with the audit's per-mutant time on that question.
Results: ``benchmarks/results/audit.json`` and ``.md``.
"""

import json
import os
import pathlib
import tempfile
import time

from grader.audit import audit
from grader.grade import grade
from grader.labs import load_lab
from grader.mutate import mutants
from grader.notebook import cell_source, question_of_cell, strip_magics

ROOT = pathlib.Path(__file__).resolve().parents[1]
HERE = pathlib.Path(__file__).resolve().parent
JOBS = 2
BASELINE_LAB, BASELINE_QUESTION, BASELINE_MUTANTS = "02_radiator", "q4", 8


def _question_source(nb, name):
    return next(strip_magics(cell_source(c)) for c in nb["cells"]
                if c["cell_type"] == "code" and question_of_cell(cell_source(c)) == name)


def baseline(lab_dir, question, n, jobs):
    """Grade ``n`` mutants of ``question`` as submissions; return (seconds, mutants graded)."""
    loaded = load_lab(str(lab_dir))
    found = mutants(_question_source(loaded.master, question))[:n]
    correct = json.loads((lab_dir / "submissions" / "correct.ipynb").read_text())
    with tempfile.TemporaryDirectory() as tmp:
        subs = pathlib.Path(tmp) / "subs"
        subs.mkdir()
        for k, m in enumerate(found):
            nb = json.loads(json.dumps(correct))
            for cell in nb["cells"]:
                if cell["cell_type"] == "code" and question_of_cell(cell_source(cell)) == question:
                    cell["source"] = f"# QUESTION {question}\n" + m.source
            (subs / f"mutant{k:02d}.ipynb").write_text(json.dumps(nb))
        start = time.perf_counter()
        grade(str(lab_dir), [str(subs)], out=pathlib.Path(tmp) / "out", jobs=jobs, progress=False)
        return time.perf_counter() - start, len(found)


def main(out_dir=HERE / "results"):
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    for lab in sorted(p for p in (ROOT / "labs").glob("*") if (p / "exercises.py").is_file()):
        start = time.perf_counter()
        report = audit(str(lab), jobs=JOBS)
        wall = time.perf_counter() - start
        per_q = {q.name: {"mutants": q.mutants, "seconds": round(q.seconds, 2)} for q in report.questions}
        rows.append({"lab": lab.name, "wall_s": round(wall, 1), "passed": report.passed,
                     "mutants": sum(q.mutants for q in report.questions),
                     "survivors": sum(len(q.survivors) for q in report.questions),
                     "listed": sum(len(q.survivors) - len(q.unexplained) for q in report.questions),
                     "timeouts": sum(q.timeouts for q in report.questions), "questions": per_q})
        print(f"{lab.name}: {wall:.1f} s, {rows[-1]['mutants']} mutants", flush=True)
    lab_dir = ROOT / "labs" / BASELINE_LAB
    base_s, base_n = baseline(lab_dir, BASELINE_QUESTION, BASELINE_MUTANTS, JOBS)
    audited = next(r for r in rows if r["lab"] == BASELINE_LAB)["questions"][BASELINE_QUESTION]
    audit_per = audited["seconds"] / audited["mutants"]
    base = {"lab": BASELINE_LAB, "question": BASELINE_QUESTION, "mutants": base_n,
            "grade_s": round(base_s, 1), "grade_per_mutant_s": round(base_s / base_n, 2),
            "audit_per_mutant_s": round(audit_per, 3), "speedup": round(base_s / base_n / audit_per, 1)}
    (out_dir / "audit.json").write_text(json.dumps({"cores": os.cpu_count(), "jobs": JOBS,
                                                    "rows": rows, "baseline": base}, indent=2))
    lines = [f"# Mutation audit: wall time per lab ({JOBS} jobs, {os.cpu_count()} cores, shared machine)",
             "", "| lab | wall [s] | mutants | survivors | listed equivalent | timeouts | passes |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {r['lab']} | {r['wall_s']:.1f} | {r['mutants']} | {r['survivors']} | {r['listed']} "
              f"| {r['timeouts']} | {'yes' if r['passed'] else 'NO'} |" for r in rows]
    lines += ["", f"Baseline, same run: {base_n} mutants of {BASELINE_LAB} {BASELINE_QUESTION} written "
              f"into the correct example and graded with `grader grade` took {base_s:.1f} s, "
              f"{base['grade_per_mutant_s']:.2f} s per mutant; the audit spent "
              f"{audit_per:.3f} s per mutant on that question ({base['speedup']:.0f}x faster). "
              "Wall times include loading the lab and running its master once."]
    (out_dir / "audit.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
