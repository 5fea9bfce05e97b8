"""ecool: the reference plant of the hydraulic-fan engine cooling system (Patil, 2012).

Modules, one concept each: ``parameters`` (every value with unit and source), ``units``,
``thermostat`` (eq. 2.3, lag, hysteresis), ``radiator`` and ``nusselt`` (eq. 2.4-2.9),
``hydraulics`` (eq. 2.10-2.19), ``engine`` (Q_in and coolant flow maps), ``derivations``
(values the thesis does not give), ``plant`` (the ODE right-hand side), ``controllers`` (PID,
P-only), ``linearize`` (state-space model and LQR), ``five_node`` (Appendix G network),
``future`` (hydraulic coolant pump and electric valve), ``profiles`` (Table A.2), ``simulate``,
``results``, ``rig`` (the test cell through its measurement chain), ``identification``
(cleaning and fitting rig logs), ``validation``, ``plotting``, ``equations`` (which functions
compute which thesis equation, so that a lab forbidding one forbids them all), ``fastloop``
(the compiled closed loop), ``batch`` (``sweep``: many controllers in one call), ``fan_energy``
(the fan's parasitic power against an engine-driven fan, and its fuel), ``widgets`` (sliders in
Jupyter), ``faults`` (failure modes from an onset on) and ``diagnosis`` (what a fault does to the
temperatures, and detectors that notice it).

Examples
--------
>>> from ecool import simulate, engine_test, TABLE_A1_PID
>>> run = simulate(engine_test(1), TABLE_A1_PID, t_end=100.0)
>>> bool(run["T_e_K"][-1] > run["T_e_K"][0])
True
"""

from .controllers import PID, POnly, TABLE_A1_P_ONLY, TABLE_A1_PID
from .parameters import ParameterError, PlantParameters
from .plant import Plant
from .profiles import Profile, ProfileError, engine_test, read_profile_csv
from .simulate import SimulationError, simulate
from .equations import tag_implementations as _tag_implementations

_tag_implementations()   # mark each implementation of a thesis equation (ecool.equations)

__all__ = ["PID", "POnly", "TABLE_A1_PID", "TABLE_A1_P_ONLY", "ParameterError",
           "PlantParameters", "Plant", "Profile", "ProfileError", "engine_test",
           "read_profile_csv", "SimulationError", "simulate", "sweep"]


def __getattr__(name):
    # ``ecool.sweep`` imports numba on first use only: ``import ecool`` stays light.
    if name == "sweep":
        from .batch import sweep
        return sweep
    raise AttributeError(f"module 'ecool' has no attribute {name!r}")
