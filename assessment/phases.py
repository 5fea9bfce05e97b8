"""Put survey phases in time order by what their names mean, never by the order of the file.

Known names, in any case and with any separators (space, ``-``, ``_``, ``.``):

* words: ``pre``/``before``/``baseline``/``start`` < ``mid``/``middle``/``midterm`` <
  ``post``/``after``/``end`` < ``delayed``/``follow-up``/``retention``; ``pre`` and ``post`` may
  carry a suffix (``pre-test``, ``Post survey``, ``precourse``, ``post-assessment``);
* numbered: ``t1`` … ``tn``, ``time 1``, ``wave 2``, ``week 3``, ``session 4``, ``round 5``
  (one prefix for all phases), ordered by the number.

Anything else (or two names of the same rank, such as ``pre`` and ``before``) is an
:class:`~assessment.errors.InputError` that lists the names found and the ``--phases`` option
to pass: a wrong order would turn every gain into a loss without a warning.
"""

import re

from .errors import InputError, where

__all__ = ["order_phases", "phase_rank"]

_WORD_RANK = {
    "pre": 0, "before": 0, "baseline": 0, "start": 0, "beginning": 0,
    "mid": 1, "middle": 1, "midterm": 1, "midpoint": 1, "midsemester": 1,
    "post": 2, "after": 2, "end": 2,
    "delayed": 3, "delayedpost": 3, "followup": 3, "retention": 3,
}
_SUFFIX = r"(?:test|survey|course|assessment|questionnaire|semester|term|instruction|class)*"
_PREFIXED = re.compile(rf"^(pre|post|mid){_SUFFIX}$")
_NUMBERED = re.compile(r"^(t|time|wave|week|session|round|phase|survey)0*(\d+)$")


def _normalise(name):
    """Lower case without separators: ``"Post-Test"`` -> ``"posttest"``."""
    return re.sub(r"[\s_\-.]+", "", str(name).lower())


def phase_rank(name):
    """The time rank of a known phase name, or ``None`` if its place in time is not known.

    Parameters
    ----------
    name : str
        A phase name as written in the survey.

    Returns
    -------
    tuple or None
        ``("word", rank)`` for the words of the module notes, ``("<prefix>", number)`` for a
        numbered phase, ``None`` for any other name.

    Examples
    --------
    >>> phase_rank("Pre-test"), phase_rank("POST survey"), phase_rank("Follow-up")
    (('word', 0), ('word', 2), ('word', 3))
    >>> phase_rank("Week 12"), phase_rank("t2"), phase_rank("spring")
    (('week', 12), ('t', 2), None)
    """
    key = _normalise(name)
    if key in _WORD_RANK:
        return "word", _WORD_RANK[key]
    match = _PREFIXED.match(key)
    if match:
        return "word", _WORD_RANK[match.group(1)]
    match = _NUMBERED.match(key)
    if match:
        return match.group(1), int(match.group(2))
    return None


def order_phases(names, phases=None, *, path="<survey>"):
    """Return the phases in time order.

    Parameters
    ----------
    names : sequence of str
        The distinct phase names found, in order of first appearance.
    phases : sequence of str, optional
        The order given by the user (``--phases``); it wins, and must list every name found.
    path : str, optional
        Survey file name, for messages.

    Returns
    -------
    list of str
        The names in time order.

    Raises
    ------
    InputError
        If ``phases`` misses a name found, or (without ``phases``) a name's place in time is
        not known, two names have the same place, or the names mix families (``pre`` and
        ``week 2``). The message lists the names and the option to pass.

    Examples
    --------
    >>> order_phases(["Post-test", "Pre-test"])
    ['Pre-test', 'Post-test']
    >>> order_phases(["post", "pre", "delayed"])
    ['pre', 'post', 'delayed']
    >>> order_phases(["week 10", "week 2"])
    ['week 2', 'week 10']
    >>> order_phases(["fall", "spring"], path="s.csv")
    Traceback (most recent call last):
    ...
    assessment.errors.InputError: s.csv, column phase: the order in time of phases 'fall', \
'spring' is not known from their names; give it with --phases (e.g. --phases "fall,spring")
    """
    names = list(names)
    if phases is not None:
        phases = list(phases)
        missing = [n for n in names if n not in phases]
        if missing:
            raise InputError(where(path, column="phase") + f"phase {missing[0]!r} is not one "
                             f"of --phases {', '.join(phases)}")
        return [p for p in phases if p in names]
    ranks = {name: phase_rank(name) for name in names}
    unknown = [n for n, r in ranks.items() if r is None]
    families = {r[0] for r in ranks.values() if r is not None}
    listed = ", ".join(repr(n) for n in names)
    hint = f'; give it with --phases (e.g. --phases "{",".join(names)}")'
    if unknown:
        raise InputError(where(path, column="phase") + f"the order in time of phases {listed} "
                         f"is not known from their names{hint}")
    if len(families) > 1:
        raise InputError(where(path, column="phase") + f"phases {listed} mix kinds of names "
                         f"({', '.join(sorted(families))}), so their order is not known{hint}")
    seen = {}
    for name, rank in ranks.items():
        if rank in seen:
            raise InputError(where(path, column="phase") + f"phases {seen[rank]!r} and "
                             f"{name!r} have the same place in time{hint}")
        seen[rank] = name
    return sorted(names, key=lambda n: ranks[n][1])
