"""Which functions of ``ecool`` compute which thesis equation (Patil 2012).

A lab forbids the reference function of the equation a student must implement. The same
equation is often computed a second time inside the library, inlined for speed or
as a step of a larger model: ``Plant.opening`` is eq. (2.3) like ``thermostat.opening``,
``Plant._drive_derivatives`` holds eq. (2.14) like ``hydraulics.spool_acceleration``. This
table names every such implementation, so that forbidding one forbids them all.

:data:`IMPLEMENTATIONS` maps an equation label to the dotted names of the functions whose
result *is* that equation (or a state derivative made of it) for the caller's inputs.
:data:`CITING_ONLY` lists the functions that cite such an equation but compute something
else (its inverse, a correlation built on top of it, a caller), each with the reason;
``tests/test_equations.py`` fails when a function cites a listed equation and is in
neither table.

On import, each implementation gets an ``__equations__`` attribute (a tuple of labels):
the grader reads that attribute (it never imports this module), so any reference package
can mark its functions the same way.
"""

import importlib

__all__ = ["IMPLEMENTATIONS", "CITING_ONLY", "implementations", "tag_implementations"]

IMPLEMENTATIONS = {
    "2.3": ("ecool.thermostat.opening",
            "ecool.plant.Plant.opening",            # inlined scalar copy, used by the simulator
            "ecool.plant.Plant.valve_opening",      # returns Plant.opening of the play state
            "ecool.faults.FaultyPlant.valve_opening"),  # the same until a stuck valve's onset
    "2.4": ("ecool.radiator.heat_rate",),
    "2.5": ("ecool.radiator.heat_rate",),
    "2.6": ("ecool.radiator.effectiveness",
            "ecool.radiator.effectiveness_crossflow_unmixed"),   # what effectiveness dispatches to
    "2.7": ("ecool.nusselt.nusselt_laminar_flat_plate",),
    "2.8": ("ecool.nusselt.nusselt_sieder_tate",),
    "2.11": ("ecool.hydraulics.solenoid_force",),
    "2.14": ("ecool.hydraulics.spool_acceleration",
             "ecool.plant.Plant._drive_derivatives"),  # the spool row of the full drive
    "2.19": ("ecool.results.SimulationResult.mean_hydraulic_power",),
    # F1-F5: the fan-energy model of ecool.fan_energy (docs/model-reference.md, Fan energy),
    # not thesis equations; listed so that forbidding one forbids its copies too.
    "F1": ("ecool.fan_energy.fan_shaft_power",),
    "F2": ("ecool.fan_energy.drive_powers", "ecool.fan_energy.hydraulic_crank_power"),
    "F3": ("ecool.fan_energy.belt_crank_power",),
    "F4": ("ecool.fan_energy.cooling_fan_speed", "ecool.fan_energy.design_ratio"),
    "F5": ("ecool.fan_energy.fuel_mass",),
}
"""Equation label -> dotted names of the functions computing it."""

CITING_ONLY = {
    "ecool.linearize.operating_point": "calls thermostat.opening inside the thermal balance",
    "ecool.fastloop.held_plant": "the compiled kernel's parameter tuple; a stuck valve is "
                                 "eq. (2.3)'s band moved to -inf, evaluated in the kernel",
    "ecool.radiator.capacity_rates": "C = m_dot cp and C_r, the inputs of eq. (2.5)-(2.6)",
    "ecool.radiator.effectiveness_from_heat_rate": "the inverse of eq. (2.4)-(2.5): eps from q",
    "ecool.radiator.outlet_temperatures": "each stream's own energy balance, given q",
    "ecool.radiator.energy_imbalance": "a check of both streams' balances, given four temperatures",
    "ecool.hydraulics.hydraulic_power": "the instantaneous P_L Q_L, not eq. (2.19)'s time average",
    "ecool.validation.validation_targets": "lists the thesis's targets, eq. (2.19)'s among them",
    "ecool.radiator.ntu": "NTU = UA / C_min, the argument of eq. (2.6)",
    "ecool.radiator.overall_ua": "UA from film coefficients; cites eq. (2.6)-(2.8) as context",
    "ecool.nusselt.heat_transfer_coefficient": "h = Nu k / L from a Nusselt number it is given "
                                               "or that it gets by calling eq. (2.7)/(2.8)",
    "ecool.nusselt.reynolds_number": "Re, an input of eq. (2.7)",
    "ecool.nusselt.prandtl_number": "Pr, an input of eq. (2.7)",
    "ecool.hydraulics.flow_force_coefficients": "the flow-force terms that eq. (2.14) adds",
    "ecool.fan_energy.drive_powers": "the instantaneous P_L Q_L among its powers, not eq. (2.19)'s "
                                     "time average",
    "ecool.fan_energy.trapezoid_energy": "the integral of any sampled power trace, not "
                                         "eq. (2.19)'s mean of the solver's quadrature",
    "ecool.fan_energy.cooling_fan_speed": "calls thermostat.opening inside the steady balance",
    "ecool.batch.sweep": "eq. (2.19)'s mean power of whole simulated runs, not of a given signal",
    "ecool.fastloop._rhs": "compiled (numba) closed-loop derivative; eq. (2.3) is one term inside "
                           "dT_e/dt of the whole state vector. Compiled code cannot carry a "
                           "tripwire: named as a limit in the instructor guide",
    "ecool.fastloop._cell_rates": "compiled (numba) derivative of the test cell's plant with "
                                  "transport cells, eq. (2.3) one term inside; compiled code "
                                  "cannot carry a tripwire (as fastloop._rhs)",
    "ecool.rigloop.run": "compiled (numba) DAQ ticks of the test cell; eq. (2.3) gives the "
                         "opening the inlet probe and the flow meter see; compiled code "
                         "cannot carry a tripwire (as fastloop._rhs)",
    "ecool.fastloop_full._drive_rhs": "compiled (numba) drive derivative of the full-fidelity "
                                      "loop, eq. (2.14) one row of the drive's state vector; "
                                      "compiled code cannot carry a tripwire (as fastloop._rhs)",
    "ecool.fastloop._regime": "which side of eq. (2.3)'s corners the state is on (step control "
                              "of the compiled loop), not the opening",
}
"""Dotted name -> why a function that cites a listed equation does not compute it."""


def _resolve(dotted):
    """``ecool.<module>.<name>[.<method>]`` to its function (every entry names a module of ecool)."""
    package, module, *attrs = dotted.split(".")
    obj = importlib.import_module(f"{package}.{module}")
    for attr in attrs:
        obj = getattr(obj, attr)
    return obj


def implementations(label):
    """Return the functions computing equation ``label``.

    Parameters
    ----------
    label : str
        Thesis equation number, e.g. ``"2.3"``.

    Returns
    -------
    list of function

    Raises
    ------
    KeyError
        If ``label`` is not in :data:`IMPLEMENTATIONS`.
    """
    return [_resolve(dotted) for dotted in IMPLEMENTATIONS[label]]


def tag_implementations():
    """Set ``__equations__`` on every function of :data:`IMPLEMENTATIONS` (idempotent)."""
    for label, names in IMPLEMENTATIONS.items():
        for dotted in names:
            func = _resolve(dotted)
            labels = getattr(func, "__equations__", ())
            if label not in labels:
                func.__equations__ = tuple(labels) + (label,)
