"""Compile ecool's numba kernels into their disk cache before the test workers start.

In a fresh checkout nothing is compiled yet: each test worker (and each command a test runs)
compiled the kernels it met first, often the same ones at the same time, and the suite took
about 400 s on two cores instead of about 200 s. :func:`warm` runs a few small simulations,
one group per core, that reach the compiled kernels of the reduced and the full loop, the
batch sweep and the test cell (with a fault), so that the workers load them from the cache.
It runs once: with ecool's cache in place it does nothing (``tests/conftest.py`` calls it in
the xdist controller only).
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

GROUPS = [
    # the reduced loop and the parallel batch kernel (the longest compile)
    """
from ecool.batch import sweep
from ecool.controllers import TABLE_A1_PID, POnly
from ecool.profiles import engine_test
from ecool.simulate import simulate
p = engine_test(1)
sweep(p, [TABLE_A1_PID, POnly(0.5, bias=6.0)], window=(2203.0, 2545.0), workers=2)
simulate(p, TABLE_A1_PID, method="compiled")
""",
    # the full loop, then the test cell's loop with and without a fault
    """
import os, tempfile
from ecool.cli import main
from ecool.controllers import TABLE_A1_PID
from ecool.profiles import engine_test
from ecool.rig import TestCell
from ecool.simulate import simulate
simulate(engine_test(1), TABLE_A1_PID, fidelity="full", method="compiled")
cell = TestCell(seed=1)
for _ in cell.clock(5.0, 1.0):
    pass
folder = tempfile.mkdtemp()
profile = os.path.join(folder, "idle.csv")
with open(profile, "w") as handle:
    handle.write("t_s,omega_e_rpm\\n0,883\\n60,883\\n")
main(["simulate", "--profile", profile, "--rig", "--fault", "sensor_stuck@30", "--out",
      os.path.join(folder, "rig.csv")])
""",
]
"""Code of each warm-up process, run side by side."""


def cold():
    """Whether ecool's kernels have no disk cache yet (no numba index file beside them)."""
    return not any((ROOT / "ecool" / "__pycache__").glob("*.nbi"))


def warm(say=print):
    """Compile the kernels (one process per group, side by side) if none is cached.

    Parameters
    ----------
    say : callable, optional
        Where the two progress lines go.
    """
    if not cold():
        return
    try:
        import numba  # noqa: F401  (without numba, ecool runs its numpy fallback: nothing to do)
    except ImportError:
        return
    say("compiling ecool's numba kernels once for the workers (a fresh checkout) ...")
    start = time.monotonic()
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    logs = [tempfile.TemporaryFile("w+") for _ in GROUPS]     # (a pipe could fill and block)
    procs = [subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env,
                              stdout=subprocess.DEVNULL, stderr=log)
             for code, log in zip(GROUPS, logs)]
    # a warm-up that fails leaves the compiling to the tests, which then report the error
    for proc, log in zip(procs, logs):
        if proc.wait() != 0:
            log.seek(0)
            say("warm-up failed (the tests will compile): "
                + (log.read().strip().splitlines() or ["no message"])[-1])
        log.close()
    say(f"compiled in {time.monotonic() - start:.0f} s")
