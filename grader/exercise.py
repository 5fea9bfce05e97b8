"""The exercise-definition format: what a lab's ``exercises.py`` declares.

A lab folder holds a master notebook and an ``exercises.py`` that assigns ``LAB``::

    from grader.exercise import Lab, Question, Case, Draw
    from grader.compare import Scalar

    LAB = Lab(
        name="example",
        master="master.ipynb",
        preload=["numpy"],
        questions=[
            Question("q1", function="heat_rate", points=1, compare=Scalar(rtol=1e-6),
                     reference="master",
                     public=[Case(0.5, 4180.0, 10.0)],
                     hidden=[Case(1.2, 3500.0, -4.0)],
                     draw=Draw(3, m_dot=(0.1, 2.0), cp=(3000.0, 4500.0), dT=(-20.0, 20.0)),
                     hint="Q = m_dot cp dT"),
        ],
    )

Cases hold inputs only: expected outputs are always computed from the reference at
grading (or assign) time.

Examples
--------
>>> c = Case(1.0, k=2)
>>> c.args, c.kwargs
((1.0,), {'k': 2})
>>> q = Question("q1", function="f", points=2, reference=abs, public=[c])
>>> q.points
2.0
"""

import math
import re
from dataclasses import dataclass, field

import numpy as np

from .compare import Comparison, Scalar
from .errors import AuthoringError
from .manual import Manual

__all__ = ["Case", "Draw", "Question", "Lab", "DEFAULT_PRELOAD", "NAME_PATTERN", "VISIBILITIES",
           "CREDIT_RULES", "score_cases", "check_draw_names"]

NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

DEFAULT_PRELOAD = (
    "math", "cmath", "statistics", "random", "itertools", "functools", "collections",
    "fractions", "decimal", "numbers", "operator", "copy", "dataclasses", "typing",
    "json", "re", "string", "textwrap", "csv", "io", "datetime", "time", "enum",
    "warnings", "bisect", "heapq", "contextlib", "inspect", "traceback", "pprint",
    "socket", "encodings.idna", "threading", "signal", "glob", "importlib", "gc",
    "numpy", "numpy.linalg", "numpy.fft", "numpy.random", "numpy.polynomial",
)
"""Modules every sandbox imports before dropping privileges (the lab adds its own)."""

VISIBILITIES = ("visible", "hidden", "after_due_date", "after_published")
"""Gradescope's visibility values of a test (when a student sees it)."""

CREDIT_RULES = ("share", "all")


def score_cases(points, credit, passed, n):
    """Points earned with ``passed`` of ``n`` cases right under ``credit`` (share or all).

    One function, so grading, the self-check and the audit score alike.

    Parameters
    ----------
    points : float
        The question's points.
    credit : {"share", "all"}
        Equal share per case, or all the points only when every case passes.
    passed, n : int
        Cases passed, cases run.

    Returns
    -------
    float
        Rounded to 4 decimals; 0 when ``n`` is 0.
    """
    if n <= 0:
        return 0.0
    if credit == "all":
        return float(points) if passed == n else 0.0
    return round(float(points) * passed / n, 4)


class Case:
    """One call of the student's function: positional and keyword inputs.

    Parameters
    ----------
    *args, **kwargs
        The inputs (numbers, strings, numpy arrays, lists).
    label : str, optional
        Shown in feedback for public cases (keyword ``label`` is reserved).
    """

    def __init__(self, *args, label=None, **kwargs):
        self.args = tuple(args)
        self.kwargs = dict(kwargs)
        self.label = label

    def __repr__(self):
        parts = [repr(a) for a in self.args] + [f"{k}={v!r}" for k, v in self.kwargs.items()]
        return f"Case({', '.join(parts)})"


class Draw:
    """Hidden cases drawn at grading time from declared ranges.

    Parameters
    ----------
    n : int
        Number of cases to draw per submission.
    **params
        One entry per function parameter, in call order: a ``(low, high)`` tuple of floats
        draws uniformly; a tuple of two ints draws an integer in ``[low, high]``; a list
        draws one of its items; anything else is passed as is (for example a time grid).

    Notes
    -----
    The generator is seeded per submission; the seed is stored with the result so the
    grade can be reproduced. Drawn inputs are passed positionally, in declaration order.
    """

    def __init__(self, n, **params):
        if not (isinstance(n, int) and 0 < n <= 1000):
            raise AuthoringError(f"Draw: n must be an integer in [1, 1000]; got {n!r}")
        if not params:
            raise AuthoringError("Draw: declare at least one parameter range")
        for name, spec in params.items():
            if isinstance(spec, tuple) and len(spec) == 2 and not spec[0] <= spec[1]:
                raise AuthoringError(f"Draw: range {name}={spec!r} must have low <= high")
        self.n = n
        self.params = params

    def cases(self, rng):
        """Draw ``n`` cases with the numpy generator ``rng``.

        Parameters
        ----------
        rng : numpy.random.Generator

        Returns
        -------
        list of Case
        """
        out = []
        for _ in range(self.n):
            args = [self._one(spec, rng) for spec in self.params.values()]
            out.append(Case(*args))
        return out

    @staticmethod
    def _one(spec, rng):
        if isinstance(spec, tuple) and len(spec) == 2:
            low, high = spec
            if isinstance(low, int) and isinstance(high, int):
                return int(rng.integers(low, high + 1))
            return float(rng.uniform(low, high))
        if isinstance(spec, list):
            return spec[int(rng.integers(len(spec)))]
        return spec


@dataclass
class Question:
    """One graded question: a function (or variable) the student writes.

    Parameters
    ----------
    name : str
        Identifier used in the master notebook (``# QUESTION q1``), gradebook and feedback.
    function : str
        Name the student must define in the notebook.
    points : float
        Credit for the question, shared among its cases by ``credit``.
    reference : callable, dotted name or "master"
        Computes expected outputs: a trusted function (``ecool`` or lab code), its dotted
        name (``"ecool.thermostat.opening"``, imported after ``python_path`` is set), or
        ``"master"`` for the function of the same name defined by the master notebook.
    compare : Comparison
        :class:`~grader.compare.Scalar`, :class:`~grader.compare.Array`,
        :class:`~grader.compare.Curve`, :class:`~grader.compare.Exact`, or
        :class:`~grader.figure_check.FigureCheck` for a matplotlib figure the function
        returns or draws (or, for a variable, holds).
    public : list of Case
        Shown to the student, with expected outputs, in the self-check.
    hidden : list of Case
        Used only at grading time; never in the student notebook or feedback.
    draw : Draw, optional
        Hidden cases drawn per submission from ranges.
    forbid : list of str
        Dotted names the student may not call (``"ecool.thermostat.opening"``). A reference
        function that lives in a preloaded module is forbidden automatically.
    hint : str
        Shown in feedback when a case fails.
    stub : str
        What the stub in the student notebook asks for.
    kind : {"function", "variable"}
        ``variable`` grades the value of a global instead of calls (cases are then ignored
        and one implicit case is used).
    params : tuple of str, optional
        Parameter names, for signature messages.
    visibility : {"visible", "hidden", "after_due_date", "after_published"}
        When a student sees the Gradescope test of the public cases (default: at once).
    hidden_visibility : {"visible", "hidden", "after_due_date", "after_published"}
        When a student sees the test of the hidden and drawn cases (default: once grades
        are published, so nobody reads "all tests passed" while hidden cases failed).
    credit : {"share", "all"}
        ``share``: each case carries an equal share of the points; ``all``: the points go
        only to a function that passes every case (for a question where most cases are
        right even for a wrong function, so a share would reward it).
    equivalent : dict of str to str
        Mutants of the master's solution that ``grader audit`` may let survive, by label
        (``"const: 900.0 -> 901.0"``), each with the reason it computes the same answer.
    no_public : str
        Why a function question has no public case (required then; the self-check shows it).
        A variable has none by design: its only case would print the answer in the handout.
    """

    name: str
    function: str
    points: float
    reference: object = "master"
    compare: Comparison = field(default_factory=Scalar)
    public: list = field(default_factory=list)
    hidden: list = field(default_factory=list)
    draw: object = None
    forbid: list = field(default_factory=list)
    hint: str = ""
    stub: str = ""
    kind: str = "function"
    params: tuple = ()
    visibility: str = "visible"
    hidden_visibility: str = "after_published"
    credit: str = "share"
    equivalent: dict = field(default_factory=dict)
    no_public: str = ""

    def __post_init__(self):
        where = f"question {self.name!r}"
        for attr in ("visibility", "hidden_visibility"):
            if getattr(self, attr) not in VISIBILITIES:
                raise AuthoringError(f"{where}: {attr} must be one of {', '.join(VISIBILITIES)}; "
                                     f"got {getattr(self, attr)!r}")
        if not (isinstance(self.name, str) and NAME_PATTERN.match(self.name)):
            raise AuthoringError(f"question name must be an identifier; got {self.name!r}")
        if not (isinstance(self.function, str) and NAME_PATTERN.match(self.function)):
            raise AuthoringError(f"{where}: function must be an identifier; got {self.function!r}")
        if isinstance(self.points, bool) or not isinstance(self.points, (int, float)) \
                or not math.isfinite(self.points) or self.points <= 0:
            raise AuthoringError(f"{where}: points must be a number > 0; got {self.points!r}")
        self.points = float(self.points)
        if self.credit not in CREDIT_RULES:
            raise AuthoringError(f"{where}: credit must be 'share' or 'all'; got {self.credit!r}")
        if not isinstance(self.equivalent, dict) or not all(
                isinstance(k, str) and k and isinstance(v, str) and v.strip()
                for k, v in self.equivalent.items()):
            raise AuthoringError(f"{where}: equivalent must map each mutant label to a "
                                 f"non-empty reason; got {self.equivalent!r}")
        if self.kind not in ("function", "variable"):
            raise AuthoringError(f"{where}: kind must be 'function' or 'variable'; got {self.kind!r}")
        if not isinstance(self.compare, Comparison):
            raise AuthoringError(f"{where}: compare must be Scalar, Array, Curve, Exact or FigureCheck; "
                                 f"got {self.compare!r}")
        if not (callable(self.reference) or (isinstance(self.reference, str) and (
                self.reference == "master" or all(NAME_PATTERN.match(p) for p in self.reference.split("."))))):
            raise AuthoringError(f"{where}: reference must be a callable, a dotted name or 'master'; "
                                 f"got {self.reference!r}")
        for group in ("public", "hidden"):
            for i, case in enumerate(getattr(self, group)):
                if not isinstance(case, Case):
                    raise AuthoringError(f"{where}: {group}[{i}] must be a Case; got {case!r}")
        if self.draw is not None and not isinstance(self.draw, Draw):
            raise AuthoringError(f"{where}: draw must be a Draw or None")
        if self.draw is not None and self.params:
            check_draw_names(where, self.draw, self.params)
        if self.kind == "function" and not (self.public or self.hidden or self.draw):
            raise AuthoringError(f"{where}: declare at least one case")
        if self.kind == "function" and not self.public and not str(self.no_public).strip():
            raise AuthoringError(f"{where}: no public case, so the self-check cannot check it; "
                                 "add one, or say why with no_public='...'")
        if self.kind == "variable":
            # One case, and a hidden one: a public case would print the expected value in
            # the handout's self-check file, which would give the answer away.
            self.public, self.hidden, self.draw = [], [Case()], None
            self.no_public = self.no_public or "its value would give the answer away"
        self.forbid = [str(f) for f in self.forbid]
        for name in self.forbid:
            if "." not in name or not all(NAME_PATTERN.match(p) for p in name.split(".")):
                raise AuthoringError(f"{where}: forbid entries must be dotted names like "
                                     f"'ecool.thermostat.opening'; got {name!r}")

    def score(self, passed, n):
        """Return the points earned with ``passed`` of ``n`` cases right, by the credit rule.

        Parameters
        ----------
        passed, n : int
            Cases passed, cases run.

        Returns
        -------
        float

        Examples
        --------
        >>> Question("q1", function="f", points=3, reference=abs, public=[Case(1)]).score(2, 3)
        2.0
        >>> Question("q1", function="f", points=3, reference=abs, public=[Case(1)],
        ...          credit="all").score(2, 3)
        0.0
        """
        return score_cases(self.points, self.credit, passed, n)


@dataclass
class Lab:
    """A lab: its master notebook, questions and sandbox needs.

    Parameters
    ----------
    name : str
        Short identifier (used in file names and notebook metadata).
    questions : list of Question
    master : str
        Master notebook file, relative to the lab folder.
    title : str
    preload : list of str
        Modules the sandbox imports before dropping privileges, added to
        :data:`DEFAULT_PRELOAD` (for example ``"scipy.integrate"``, ``"control"``,
        ``"matplotlib.pyplot"``, ``"ecool"``).
    python_path : list of str
        Extra import folders for the sandbox and the reference, relative to the lab folder.
    hide : list of str
        Extra paths to hide from the sandbox (relative to the lab folder), besides the lab
        folder, the grader package, the output folder and forbidden modules' sources.
    seed : int or str, optional
        Secret salt of the per-submission seeds; defaults to a hash of ``exercises.py``.
    manual : list of grader.manual.Manual
        Questions marked by hand (a written answer, a plot): not in ``questions``, not in
        :attr:`max_points`; their marks come from the marker (:mod:`grader.marking`).
    warm : str
        Python statements the fork server runs once after its preloads, before any sandbox
        starts: for example one short call of a numba-compiled function, which compiles it
        or loads it from numba's disk cache. Every sandbox is a fork of the server and
        inherits the machine code, so no sandbox compiles (numba takes seconds per process)
        and none needs the disk cache. They run in a namespace of their own that is dropped
        afterwards, where every sandbox's memory starts: no hidden case or solution belongs
        in them.
    """

    name: str
    questions: list
    master: str = "master.ipynb"
    title: str = ""
    preload: list = field(default_factory=list)
    python_path: list = field(default_factory=list)
    hide: list = field(default_factory=list)
    seed: object = None
    manual: list = field(default_factory=list)
    warm: str = ""

    def __post_init__(self):
        if not (isinstance(self.name, str) and re.match(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", self.name)):
            raise AuthoringError(f"lab name must be letters, digits, '_', '-', '.'; got {self.name!r}")
        if not self.questions:
            raise AuthoringError(f"lab {self.name!r}: declare at least one question")
        seen = set()
        for group, kind, items in (("questions", Question, self.questions), ("manual", Manual, self.manual)):
            for q in items:
                if not isinstance(q, kind):
                    raise AuthoringError(f"lab {self.name!r}: {group} must be {kind.__name__} objects; "
                                         f"got {q!r}")
                if q.name in seen:
                    raise AuthoringError(f"lab {self.name!r}: duplicate question name {q.name!r}")
                seen.add(q.name)
        if not isinstance(self.warm, str):
            raise AuthoringError(f"lab {self.name!r}: warm must be Python statements in a string; "
                                 f"got {type(self.warm).__name__}")
        try:
            compile(self.warm, f"lab {self.name} warm", "exec")
        except SyntaxError as exc:
            raise AuthoringError(f"lab {self.name!r}: warm, line {exc.lineno}: {exc.msg}") from None

    @property
    def max_points(self):
        """Autograded points of the lab (the questions marked by hand are not in it)."""
        return float(sum(q.points for q in self.questions))

    @property
    def total_points(self):
        """Autograded and hand-marked points together."""
        return round(self.max_points + sum(m.points for m in self.manual), 4)

    def question(self, name):
        """Return the question called ``name``.

        Raises
        ------
        KeyError
            With the valid names.
        """
        for q in self.questions:
            if q.name == name:
                return q
        raise KeyError(f"no question {name!r}; valid: {[q.name for q in self.questions]}")


def check_draw_names(where, draw, params):
    """Refuse a Draw whose names are not the first parameters, in order (values go by position).

    Parameters
    ----------
    where : str
        ``question 'q1'``, for the message.
    draw : Draw
    params : sequence of str
        The function's parameter names.

    Raises
    ------
    AuthoringError
        Naming both lists and the fix.
    """
    names, params = list(draw.params), list(params)
    if names != params[:len(names)]:
        raise AuthoringError(f"{where}: Draw names ({', '.join(names)}) are not the function's "
                             f"parameters in order ({', '.join(params)}): rename them; drawn "
                             "values are passed by position")


def rng_for(seed):
    """Return the numpy generator for an integer seed (one place, so draws are reproducible)."""
    return np.random.default_rng(seed)
