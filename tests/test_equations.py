"""The table of which ``ecool`` functions compute which thesis equation (ecool.equations)."""

import ast
import re
from pathlib import Path

import numpy as np
import pytest

import ecool
from ecool import equations
from ecool.hydraulics import spool_acceleration
from ecool.parameters import PlantParameters
from ecool.plant import Plant
from ecool.radiator import effectiveness, effectiveness_crossflow_unmixed
from ecool.thermostat import opening

ROOT = Path(__file__).resolve().parents[1]
CITATION = re.compile(r"[Ee]q(?:uations?|s?\.)\s*((?:\(?\d+\.\d+\)?(?:\s*(?:,|and|-|to)\s*)?)+)")
NUMBER = re.compile(r"\d+\.\d+")


def _functions_citing():
    """``{dotted name: cited equation labels}`` from each function's source (docstring and
    comments), read with ast: every function and method of every ecool module."""
    out = {}
    for path in sorted((ROOT / "ecool").glob("*.py")):
        source = path.read_text(encoding="utf-8")
        lines = source.split("\n")
        tree = ast.parse(source)
        owners = {id(f): c.name for c in ast.walk(tree) if isinstance(c, ast.ClassDef)
                  for f in c.body if isinstance(f, ast.FunctionDef)}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef):
                text = "\n".join(lines[node.lineno - 1:node.end_lineno])
                cited = {n for m in CITATION.finditer(text) for n in NUMBER.findall(m.group(1))}
                owner = f"{owners[id(node)]}." if id(node) in owners else ""
                if cited:
                    out[f"ecool.{path.stem}.{owner}{node.name}"] = cited
    return out


def test_every_function_citing_a_listed_equation_is_classified():
    """A function that cites an equation of the table either computes it (listed in
    IMPLEMENTATIONS) or says why not (CITING_ONLY): a new copy cannot go unforbidden."""
    unclassified = []
    for dotted, cited in _functions_citing().items():
        for label in cited & set(equations.IMPLEMENTATIONS):
            if dotted not in equations.IMPLEMENTATIONS[label] and dotted not in equations.CITING_ONLY:
                unclassified.append((dotted, label))
    assert unclassified == []


def test_the_scan_finds_the_known_copies():
    """The scan above would have caught the copies the hostile review found."""
    citing = _functions_citing()
    assert "2.3" in citing["ecool.plant.Plant.opening"]
    assert "2.14" in citing["ecool.plant.Plant._drive_derivatives"]


def test_each_forbidden_reference_is_in_the_table_under_its_equation():
    """Every ecool function a lab forbids whose docstring summary names one equation is
    listed under it (read from the labs' exercises.py with ast, nothing imported)."""
    missing = []
    for path in sorted((ROOT / "labs").glob("*/exercises.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not (isinstance(node, ast.Constant) and isinstance(node.value, str)
                    and node.value.startswith("ecool.") and " " not in node.value):
                continue
            try:
                func = equations._resolve(node.value)
            except (ImportError, AttributeError):
                continue
            cited = NUMBER.findall(" ".join(m.group(1) for m in
                                            CITATION.finditer((func.__doc__ or "").split("\n")[0])))
            if callable(func) and len(cited) == 1 and node.value not in equations.IMPLEMENTATIONS.get(cited[0], ()):
                missing.append((path.parent.name, node.value, cited[0]))
    assert missing == []


def test_every_implementation_carries_its_label():
    for label, names in equations.IMPLEMENTATIONS.items():
        for func in equations.implementations(label):
            assert label in func.__equations__, func


def test_the_two_openings_are_one_equation():
    """Plant.opening and Plant.valve_opening give thermostat.opening's eq. (2.3) value, at
    a band of other parameters too (the route a student would take)."""
    p = PlantParameters(T_low=355.0, T_high=370.0, psi=0.8)
    plant = Plant(p)
    temps = np.linspace(350.0, 375.0, 51)
    y = plant.initial_state()
    for t in temps:
        y[3] = t
        assert plant.opening(t) == pytest.approx(opening(t, p), abs=1e-15)
        assert plant.valve_opening(y) == pytest.approx(opening(t, p), abs=1e-15)
    # hand value: mid-band gives psi / 2
    assert plant.opening(362.5) == pytest.approx(0.4, abs=1e-15)


def test_the_full_drive_holds_the_spool_equation():
    """Plant._drive_derivatives' spool row is eq. (2.14) (spool_acceleration), with the
    flow-force coefficients tabulated over the voltage: equal within the table's error."""
    plant = Plant(fidelity="full")
    p = plant.params
    d = plant._drive0
    y = plant.initial_state()
    for u, i, x, v in [(7.34, 1.5, 2e-4, 1e-3), (4.3, 0.9, 1e-4, -2e-3), (2.65, 0.6, 5e-5, 0.0)]:
        y[d:d + 3] = i, x, v
        dy = np.zeros(plant.n_states)
        plant._drive_derivatives(y, u, dy)
        assert dy[d + 2] == pytest.approx(spool_acceleration(x, v, i, u, p), rel=1e-3)


def test_effectiveness_dispatches_to_its_listed_copy():
    ntu, cr = np.linspace(0.1, 4.0, 9), 0.6
    assert np.array_equal(effectiveness(ntu, cr), effectiveness_crossflow_unmixed(ntu, cr))


def test_ecool_tags_on_import():
    assert ecool.plant.Plant.opening.__equations__ == ("2.3",)
