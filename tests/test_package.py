"""``import ecool``: what every kernel, grader and fork server pays before its first line."""

import subprocess
import sys


def test_import_ecool_leaves_the_heavy_optional_parts_unloaded():
    # python-control (about 1.5 s of CPU with scipy.signal) is needed only to design an LQR,
    # numba only for the compiled loop; each is imported on first use.
    code = ("import sys, ecool\n"
            "run = ecool.simulate(ecool.engine_test(1), t_end=10.0)\n"
            "print(sorted(m for m in ('control', 'scipy.signal', 'numba') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

