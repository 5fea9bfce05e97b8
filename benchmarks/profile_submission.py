"""Where the CPU time of grading one real lab submission goes, phase by phase.

The machine is shared, so every number is CPU time (user + system), not wall time:

- parent phases (``time.thread_time`` of the threads that run and judge a submission):
  reading the notebook, the expected outputs of its cases (references of drawn cases;
  fixed cases come from the batch cache), the forbidden-name scan, judging, writing the
  result file;
- sandbox phases, read from ``/proc/<pid>/stat`` of the student process and of its
  supervisor: set-up (namespaces, mounts, chroot tree; the supervisor's CPU), the notebook's
  cells, the questions' cases;
- the fork server's start (its own CPU once preloaded and warmed; its wall from its start,
  which overlaps the lab's loading, to ready) and the lab's loading (the master's run
  included, which overlaps the first sandboxes but under ``rlimits``), paid once per batch.

Usage::

    python benchmarks/profile_submission.py [LAB ...] [--tier full] [--copies 3]

Prints one table per lab (median over the copies after the first) and writes
``benchmarks/results/profile_submission.json``.
"""

import argparse
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO)]

from grader import forkserver, isolation, labs, runner  # noqa: E402
from grader.exports import atomic_write, dumps  # noqa: E402
from grader.grade import grade  # noqa: E402

RESULTS = REPO / "benchmarks" / "results"
TICK = os.sysconf("SC_CLK_TCK")


def proc_cpu(pid):
    """CPU seconds (user + system) of a live process, or None once it is gone."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICK


def parent_pid(pid):
    """Parent process id of ``pid`` (the supervisor of a student process)."""
    with open(f"/proc/{pid}/stat") as fh:
        return int(fh.read().rsplit(")", 1)[1].split()[1])


class Probe:
    """Wraps the grader's phases and adds their CPU time up, per submission."""

    def __init__(self):
        self.rows, self.local = [], threading.local()

    def row(self):
        return self.local.row

    def add(self, key, seconds):
        row = self.row()
        row[key] = row.get(key, 0.0) + seconds

    def timed(self, key, func):
        def wrapper(*args, **kwargs):
            t0 = time.thread_time()
            try:
                return func(*args, **kwargs)
            finally:
                self.add(key, time.thread_time() - t0)
        return wrapper

    def install(self, patches):
        """Patch the grader's functions; return a callable that undoes it."""
        saved = []

        def patch(owner, name, value):
            saved.append((owner, name, getattr(owner, name)))
            setattr(owner, name, value)

        original_run, original_judge = runner._run_submission, runner._judge

        def run_half(*args, **kwargs):      # a submission's row starts in its run thread
            self.local.row = {}
            self.rows.append(self.local.row)
            t0 = time.thread_time()
            try:
                ran = original_run(*args, **kwargs)
                ran.profile_row = self.local.row
                return ran
            finally:
                self.add("parent_total", time.thread_time() - t0)

        def judge_half(ran):                # ... and goes on in the judging thread
            self.local.row = ran.profile_row
            t0 = time.thread_time()
            try:
                return original_judge(ran)
            finally:
                self.add("parent_total", time.thread_time() - t0)

        patch(runner, "_run_submission", run_half)
        patch(runner, "_judge", judge_half)
        for owner, name, key in patches:
            patch(owner, name, self.timed(key, getattr(owner, name)))

        spawn, run_cells, ask, close = (forkserver.ForkServer.spawn, runner._Run.run_cells,
                                        runner._Run.ask, forkserver.Sandbox.close)
        probe = self

        def spawn_(server, **kwargs):
            t0 = time.monotonic()
            sb = spawn(server, **kwargs)
            probe.add("spawn_wall", time.monotonic() - t0)
            sb.supervisor = parent_pid(sb.pid)
            sb.cpu_seen = proc_cpu(sb.pid) or 0.0
            probe.add("sandbox_student_setup", sb.cpu_seen)
            return sb

        def sandbox_phase(key, func):
            def wrapper(run, sb, *args):
                try:
                    return func(run, sb, *args)
                finally:
                    now = proc_cpu(sb.pid)
                    if now is not None:
                        probe.add(key, now - sb.cpu_seen)
                        sb.cpu_seen = now
            return wrapper

        def close_(sb):
            sup = proc_cpu(sb.supervisor)
            if sup is not None:
                probe.add("sandbox_supervisor", sup)
            return close(sb)

        patch(forkserver.ForkServer, "spawn", spawn_)
        patch(runner._Run, "run_cells", sandbox_phase("sandbox_cells", run_cells))
        patch(runner._Run, "ask", sandbox_phase("sandbox_cases", ask))
        patch(forkserver.Sandbox, "close", close_)

        def undo():
            for owner, name, value in reversed(saved):
                setattr(owner, name, value)
        return undo


def profile_lab(lab, tier, copies, work):
    """Grade ``copies`` copies of the lab's correct submission one at a time, instrumented."""
    from grader import grade as grade_module
    notebook = lab / "submissions" / "correct.ipynb"
    subs = work / lab.name
    subs.mkdir(parents=True)
    for i in range(copies):
        (subs / f"s{i}.ipynb").write_bytes(notebook.read_bytes())
    probe = Probe()
    server_cpu = {}
    server_init, server_ready = forkserver.ForkServer.__init__, forkserver.ForkServer.ready

    def init_(server, **kwargs):
        server.profile_started = time.monotonic()
        server_init(server, **kwargs)

    def ready_(server, *args):
        # the server starts before the lab is loaded and is ready after: its wall overlaps
        # the loading, its CPU is its own
        starting = not server._ready
        out = server_ready(server, *args)
        if starting:
            server_cpu["wall"] = time.monotonic() - server.profile_started
            server_cpu["cpu"] = proc_cpu(server.proc.pid)
        return out

    undo = probe.install([(runner, "read_notebook", "parent_read"),
                          (runner, "fill_expected", "parent_cases"),
                          (runner, "scan_cells", "parent_scan"),
                          (runner, "_judge_question", "parent_judge")])
    original_write = grade_module.atomic_write
    grade_module.atomic_write = probe_write(probe, original_write)
    forkserver.ForkServer.__init__, forkserver.ForkServer.ready = init_, ready_
    load_cpu = {"cpu": 0.0}
    original_load, original_master = grade_module.load_lab, labs._MasterJob.run

    def load_(*args, **kwargs):
        load_cpu["thread"] = threading.get_ident()
        t0 = time.thread_time()
        loaded = original_load(*args, **kwargs)
        load_cpu["cpu"] += time.thread_time() - t0
        return loaded

    def master_(job):                   # in a thread of its own, beside the first sandboxes
        t0 = time.thread_time()
        try:
            return original_master(job)
        finally:
            if threading.get_ident() != load_cpu["thread"]:   # else (rlimits) counted by load_
                load_cpu["cpu"] += time.thread_time() - t0
    grade_module.load_lab, labs._MasterJob.run = load_, master_
    try:
        t0 = time.monotonic()
        cpu0 = time.process_time()
        report = grade(str(lab), [str(subs)], out=work / f"{lab.name}-out", jobs=1, force=True,
                       progress=False, tier=tier)
        wall = time.monotonic() - t0
        parent_cpu = time.process_time() - cpu0
    finally:
        undo()
        grade_module.atomic_write = original_write
        forkserver.ForkServer.__init__, forkserver.ForkServer.ready = server_init, server_ready
        grade_module.load_lab, labs._MasterJob.run = original_load, original_master
    keys = sorted({k for r in probe.rows for k in r})
    steady = probe.rows[1:] or probe.rows
    median = {k: round(statistics.median(r.get(k, 0.0) for r in steady), 3) for k in keys}
    return {"lab": lab.name, "tier": tier, "copies": copies, "wall_s": round(wall, 3),
            "parent_cpu_s": round(parent_cpu, 3), "load_lab_cpu_s": round(load_cpu["cpu"], 3),
            "fork_server_start_wall_s": round(server_cpu["wall"], 3),
            "fork_server_cpu_s": server_cpu["cpu"], "per_submission_cpu_s": median,
            "first_submission_cpu_s": {k: round(v, 3) for k, v in probe.rows[0].items()},
            "scores": sorted({r["score"] for r in report.results})}


def probe_write(probe, write):
    """``atomic_write`` timed as ``parent_write`` when called from a grading thread."""
    def wrapper(path, text):
        t0 = time.thread_time()
        try:
            return write(path, text)
        finally:
            if getattr(probe.local, "row", None) is not None and "results" in Path(path).parts:
                probe.add("parent_write", time.thread_time() - t0)
    return wrapper


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("labs", nargs="*", help="lab folders (default: every lab with submissions)")
    parser.add_argument("--tier", default=None, help="isolation tier (default: the strongest)")
    parser.add_argument("--copies", type=int, default=3)
    args = parser.parse_args(argv)
    labs = [Path(p).resolve() for p in args.labs] or sorted(
        p for p in (REPO / "labs").glob("[0-9]*") if (p / "submissions" / "correct.ipynb").is_file())
    tier = isolation.choose(args.tier)
    work = Path(tempfile.mkdtemp(prefix="profile-grader-"))
    rows = [profile_lab(lab, tier, args.copies, work) for lab in labs]
    for r in rows:
        print(f"\n{r['lab']} ({r['tier']}): load lab {r['load_lab_cpu_s']} s CPU, fork server "
              f"{r['fork_server_cpu_s']} s CPU ({r['fork_server_start_wall_s']} s wall); per submission:")
        for k, v in r["per_submission_cpu_s"].items():
            print(f"  {k:24s} {v:8.3f}")
    result = {"load_average_1min_at_end": round(os.getloadavg()[0], 1), "rows": rows}
    RESULTS.mkdir(parents=True, exist_ok=True)
    atomic_write(RESULTS / "profile_submission.json", dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
