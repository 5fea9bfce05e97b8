"""Concrete cases of a question for one submission, expected outputs from the reference.

Examples
--------
>>> submission_seed("salt", "alice", "00ff") == submission_seed("salt", "alice", "00ff")
True
>>> canonical((1, 2.5))
array([1. , 2.5])
"""

import hashlib
import threading
from dataclasses import dataclass, field

import numpy as np

from .errors import AuthoringError, MasterError, ProtocolError
from .exercise import rng_for
from .protocol import decode_value, encode_value

__all__ = ["CaseSpec", "submission_seed", "case_inputs", "fill_expected", "build_cases", "canonical", "FixedCaseReference"]


@dataclass
class CaseSpec:
    """One case ready to send: inputs, and the expected output kept in the parent.

    Attributes
    ----------
    group : {"public", "hidden"}
    index : int
        Position within its group.
    args : tuple
    kwargs : dict
    expected : object
        Canonical expected output (never sent to the sandbox).
    label : str or None
    """

    group: str
    index: int
    args: tuple
    kwargs: dict = field(default_factory=dict)
    expected: object = None
    label: str = None

    @property
    def name(self):
        """``public 1`` / ``hidden 3`` (1-based), as shown in feedback."""
        return f"{self.group} {self.index + 1}"


def submission_seed(salt, student, digest):
    """Return the 63-bit seed of one submission's drawn cases.

    Parameters
    ----------
    salt : str
        The lab's secret salt.
    student : str
        Student identity.
    digest : str
        SHA-256 of the submission file.

    Returns
    -------
    int
    """
    h = hashlib.sha256(f"{salt}\0{student}\0{digest}".encode()).digest()
    return int.from_bytes(h[:8], "big") >> 1


def canonical(value):
    """Return ``value`` as the parent would see it after the wire (arrays for sequences).

    Raises
    ------
    ProtocolError
        For a type the wire format cannot carry.
    """
    if isinstance(value, (list, tuple)):
        try:
            arr = np.asarray(value)
        except ValueError:
            arr = None
        if arr is not None and arr.dtype.kind in "biuf":
            value = arr
    return decode_value(encode_value(value))


def _expected(question, reference, case, where):
    try:
        out = reference(*case.args, **case.kwargs)
    except MasterError:
        raise                      # the master's own failure, not this case's: the batch stops
    except Exception as exc:
        raise AuthoringError(f"question {question.name!r}, {where}: the reference raised "
                             f"{type(exc).__name__}: {exc}") from exc
    try:
        return canonical(out)
    except ProtocolError as exc:
        raise AuthoringError(f"question {question.name!r}, {where}: reference output: {exc}") from None


def case_inputs(question, *, seed, position, public_only=False):
    """Return the public, hidden and drawn cases of ``question``, their expected outputs not yet computed.

    The sandbox needs only the inputs: the grader sends them while the expected outputs are
    computed beside it (:func:`fill_expected`), which the sandbox never sees.

    Parameters
    ----------
    question : Question
    seed : int
        The submission's seed.
    position : int
        Index of the question in the lab (decorrelates the draws of questions).
    public_only : bool
        Only the public cases (self-check, assign).

    Returns
    -------
    list of CaseSpec
        ``expected`` is None.
    """
    specs = []
    for i, case in enumerate(question.public):
        specs.append(CaseSpec("public", i, case.args, case.kwargs, None, case.label))
    if not public_only:
        hidden = list(question.hidden)
        if question.draw is not None:
            hidden.extend(question.draw.cases(rng_for([seed, position])))
        for i, case in enumerate(hidden):
            specs.append(CaseSpec("hidden", i, case.args, case.kwargs, None, None))
    return specs


def fill_expected(question, reference, specs):
    """Set every spec's expected output from the trusted ``reference``; return ``specs``.

    Raises
    ------
    AuthoringError
        If the reference fails on a case (naming question and case).
    """
    for spec in specs:
        spec.expected = _expected(question, reference, spec, spec.name)
    return specs


def build_cases(question, reference, *, seed, position, public_only=False):
    """Return the public, hidden and drawn cases of ``question`` with expected outputs.

    :func:`case_inputs` then :func:`fill_expected`, in one call.

    Parameters
    ----------
    question, seed, position, public_only
        As for :func:`case_inputs`.
    reference : callable
        The trusted reference.

    Returns
    -------
    list of CaseSpec

    Raises
    ------
    AuthoringError
        If the reference fails on a case (naming question and case).
    """
    return fill_expected(question, reference,
                         case_inputs(question, seed=seed, position=position, public_only=public_only))


class FixedCaseReference:
    """A reference that computes the expected output of each *fixed* case once per batch.

    The public and hidden cases written in ``exercises.py`` are the same for every
    submission, so their expected outputs are computed at the first call and reused;
    drawn cases (other inputs for each submission) always call the reference. A call is
    recognised as a fixed case when it passes that case's very input objects.

    Parameters
    ----------
    question : Question
    reference : callable
        The trusted reference (deterministic: same inputs, same output).

    Examples
    --------
    >>> from grader.exercise import Case, Question
    >>> calls = []
    >>> ref = lambda x: calls.append(x) or 2 * x
    >>> q = Question("q1", function="f", points=1, reference=ref, public=[Case(1.0)])
    >>> cached = FixedCaseReference(q, ref)
    >>> [float(cached(*q.public[0].args)) for _ in range(3)], calls
    ([2.0, 2.0, 2.0], [1.0])
    >>> float(cached(1.0)), calls            # equal but not the same object: computed
    (2.0, [1.0, 1.0])
    """

    def __init__(self, question, reference):
        self.question, self.reference = question, reference
        self._fixed = list(question.public) + list(question.hidden)
        self._done = {}
        self._lock = threading.Lock()

    def _which(self, args, kwargs):
        for i, case in enumerate(self._fixed):
            if len(case.args) == len(args) and all(a is b for a, b in zip(case.args, args)) \
                    and case.kwargs.keys() == kwargs.keys() \
                    and all(case.kwargs[k] is kwargs[k] for k in kwargs):
                return i
        return None

    def __call__(self, *args, **kwargs):
        i = self._which(args, kwargs)
        if i is None:
            return self.reference(*args, **kwargs)
        with self._lock:
            if i not in self._done:
                self._done[i] = self.reference(*args, **kwargs)
            return self._done[i]

