"""Full and reduced fidelity agree on every engine test of Table A.2 (issue 10, item 1).

The two share every equation but the fan drive, dynamic (coil, spool, load pressure, fan
inertia: milliseconds) or quasi-steady (its steady state tabulated over the voltage; the two
steady states agree to 1e-6). Measured at rtol 1e-10, the integration error removed, the
engine temperatures differ by at most 8.1 mK on tests 1-10 under PID and P-only, except
test 5 under PID: 58 mK. There, while the fan drive still settles after the 2500 rpm and
ram-air step at 2910 s, the thermostat's play stops 1 mK apart in the two runs; with the fan
off from 3000 s nothing but the thermostat acts on T_e, and the different opening drifts
the two apart (docs/model-reference.md, "Fidelities"). At the default rtol the same.
"""

import numpy as np
import pytest

from ecool.controllers import TABLE_A1_P_ONLY, TABLE_A1_PID
from ecool.profiles import TABLE_A2, engine_test
from ecool.simulate import simulate

TOLERANCE = 0.02           # K, T_e full against reduced: 2.5 times the largest measured
TOLERANCE_TEST_5_PID = 0.1  # K, against 58 mK measured (see above)

CONTROLLERS = {"pid": TABLE_A1_PID, "p_only": TABLE_A1_P_ONLY}
FAST = [(5, "pid"), (5, "p_only")]     # the test that differed by 0.06-0.15 K before issue 10
ALL = [(n, c) for n in TABLE_A2 for c in CONTROLLERS]


def _check(test, controller):
    prof = engine_test(test)
    full = simulate(prof, CONTROLLERS[controller], fidelity="full")
    reduced = simulate(prof, CONTROLLERS[controller])
    tol = TOLERANCE_TEST_5_PID if (test, controller) == (5, "pid") else TOLERANCE
    assert np.max(np.abs(full["T_e_K"] - reduced["T_e_K"])) < tol
    # The fan follows the same map once the drive has settled (1 s samples).
    settled = np.abs(np.diff(reduced["V_f_V"], prepend=reduced["V_f_V"][0])) < 1e-3
    fan_gap = np.abs(full["omega_fan_rpm"] - reduced["omega_fan_rpm"])[settled]
    assert np.percentile(fan_gap, 99) < 20.0


@pytest.mark.parametrize("test, controller", FAST)
def test_full_and_reduced_agree(test, controller):
    _check(test, controller)


@pytest.mark.slow
@pytest.mark.parametrize("test, controller", [c for c in ALL if c not in FAST])
def test_full_and_reduced_agree_on_every_test(test, controller):
    _check(test, controller)
