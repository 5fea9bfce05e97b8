"""Fixtures shared by the lab tests (a test module names its lab folder in ``LAB``), and the
numba warm-up of a fresh checkout."""

import pytest

import numba_warmup
from grader.labs import load_lab


def pytest_configure(config):
    """Under xdist, the controller compiles ecool's kernels once before the workers start
    (see ``numba_warmup``): in a fresh checkout the workers compiled them each."""
    if hasattr(config, "workerinput") or not config.getoption("numprocesses", None):
        return
    numba_warmup.warm(say=lambda line: print(line, flush=True))


@pytest.fixture(scope="module")
def loaded(request):
    """The lab in the requesting module's ``LAB`` folder, loaded as the grader loads it."""
    return load_lab(str(request.module.LAB))


@pytest.fixture(scope="module")
def master(loaded):
    """Namespace of the master notebook's code, as the grader builds it."""
    return loaded.master_namespace()


@pytest.fixture(scope="module")
def exercises(loaded):
    """The lab's ``exercises.py`` module."""
    return loaded.definition


@pytest.fixture(scope="module")
def questions(loaded):
    """The lab's questions by name."""
    return {q.name: q for q in loaded.lab.questions}
