"""Goal scores per student and phase, paired across phases (listwise deletion, counted).

A student's goal score in a phase is the mean of that goal's items. A student is in a goal's
analysis only if he or she has a row in every phase and answered every item of the goal in each
(listwise deletion); the others are counted, never dropped silently. Students are identified by
term and ``student_id`` together.
"""

import logging
from dataclasses import dataclass

import numpy as np

from .counted import PairCounts, pair_counts

__all__ = ["GoalScores", "goal_scores", "POOLED", "as_slice", "block_rows", "block_totals",
           "answer_matrix", "column_sums"]

log = logging.getLogger(__name__)

POOLED = "pooled"
"""Term label of the analysis that stacks all terms (told apart from a term of that name by
``GoalScores.pooled``, never by the label)."""


class _Later:
    """A value of a :class:`_Deferred` attribute not made yet.

    Parameters
    ----------
    make : callable
        ``make()`` makes it.
    length : int, optional
        Its length, if known before it is made.
    rows : callable, optional
        ``rows(index)`` makes ``value[index]`` without making the rest.
    """

    def __init__(self, make, length=None, rows=None):
        self.make, self.length, self.rows = make, length, rows


class _Deferred:
    """An attribute that may be set to a :class:`_Later` and is made on its first read (then
    kept): what a report never reads is never written (the students' ids and goal scores,
    88 MB on 2 M rows, of which its figures read 500 scores a group)."""

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, obj, owner=None):
        if obj is None:             # no default (a dataclass asks the class)
            raise AttributeError(self.name)
        value = obj.__dict__[self.name]
        if isinstance(value, _Later):
            value = obj.__dict__[self.name] = value.make()
        return value

    def __set__(self, obj, value):
        obj.__dict__[self.name] = value


class _Stacked:
    """Parts of all terms written into one array on its first read: a term's part is a view
    of it, the pooled term's all of it. Subclasses say how long a part is and how it is
    written."""

    def __init__(self):
        self.parts, self.bounds, self._all = [], [0], None

    def add(self, part):
        """Add the next term's part; returns its number."""
        self.parts.append(part)
        self.bounds.append(self.bounds[-1] + self._length(part))
        return len(self.parts) - 1

    def all(self):
        """Every term's part, terms in order (the same array at every call, once every term
        is added)."""
        if self._all is None:
            self._all = self._empty(self.bounds[-1])
            for p, part in enumerate(self.parts):
                self._write(part, self._all[self.bounds[p]:self.bounds[p + 1]])
        return self._all

    def term(self, p, keep=None):
        """Part ``p`` (a view of :meth:`all`), or its rows ``keep``."""
        out = self.all()[self.bounds[p]:self.bounds[p + 1]]
        return out if keep is None else out[keep]


class _TermIds(_Stacked):
    """The students' ids of all terms; a part is the term's student codes in group order, or
    ``None`` for a term of every student (codes 0, 1, … in order).

    Parameters
    ----------
    names : numpy.ndarray of str
        The id of each student code.
    """

    def __init__(self, names):
        super().__init__()
        self.names = names

    def _length(self, who):
        return self.names.size if who is None else who.size

    def _empty(self, size):
        return np.empty(size, dtype=self.names.dtype)

    def _write(self, who, out):
        if who is None:         # copied, not gathered
            out[...] = self.names
        else:
            np.take(self.names, who, out=out)

    def latest(self):
        """The ids of the term added last, before every term is (not kept)."""
        who = self.parts[-1]
        return self.names if who is None else self.names[who]


class _GoalStack(_Stacked):
    """One goal's scores of all terms, column-major, each phase's scores contiguous (a
    reduction over the students of a C-ordered (n, k) array is an order of magnitude
    slower); a part is the (k, n) answer sums of a term's kept students (of any numeric
    type).

    Parameters
    ----------
    k : int
        Phases.
    m : int
        The goal's items (a score is the sum / m).
    """

    def __init__(self, k, m):
        super().__init__()
        self.k, self.m = k, m

    def _length(self, sums):
        return sums.shape[1]

    def _empty(self, size):
        return np.empty((self.k, size)).T

    def _write(self, sums, out):
        np.divide(sums.T, self.m, out=out, dtype=float)      # float64, as s / m

    def rows(self, index, p=None):
        """The scores ``all()[index]`` (of part ``p``'s, if given), made from the parts."""
        index = np.asarray(index, dtype=np.intp) + (0 if p is None else self.bounds[p])
        which = np.searchsorted(self.bounds, index, side="right") - 1
        out = np.empty((index.size, self.k))
        # each part's rows (not np.unique of the parts: its first call costs 25 ms)
        for q in range(int(which.min(initial=0)), int(which.max(initial=-1)) + 1):
            at = which == q
            out[at] = np.divide(self.parts[q][:, index[at] - self.bounds[q]].T, self.m,
                                dtype=float)
        return out

    def later(self, p=None):
        """The :class:`_Later` of part ``p``'s scores, or of all of them."""
        return _Later(self.all if p is None else lambda: self.term(p),
                      self.bounds[-1] if p is None else self.bounds[p + 1] - self.bounds[p],
                      lambda index: self.rows(index, p))


@dataclass
class GoalScores:
    """Paired scores of one goal in one term (or pooled over terms).

    Attributes
    ----------
    term, goal : str
        What the scores are of.
    phases : list of str
        Column order of ``values``.
    values : numpy.ndarray, shape (n, k)
        Goal scores ``[points]`` of the *n* complete students in the *k* phases; each phase's
        scores contiguous (a reduction over the students of a C-ordered (n, 2) array is an
        order of magnitude slower); from :func:`goal_scores`, made on first read, rows of
        one column-major array of the goal's scores in all terms, which is the pooled
        term's (:attr:`n` and :meth:`rows` do not make it).
    items : numpy.ndarray, shape (n, k, m), or None
        The same students' answers to the goal's *m* items, if kept (see ``item_sums``).
    students : numpy.ndarray of str, shape (n,)
        Their ``student_id`` (pooled: each within its own term, terms in order); from
        :func:`goal_scores`, made on first read, views of one array of all terms' ids where
        a goal kept every student of a term.
    n_incomplete : int
        Students without a row in every phase (excluded).
    n_missing : int
        Students with rows in every phase but a missing answer to this goal (excluded).
    item_sums : tuple of numpy.ndarray, optional
        ``(sum, sum of squares)`` of each item over the *n* students, each of shape (k, m):
        what Cronbach's α needs, so that :func:`goal_scores` need not keep ``items``.
    excluded : list of tuple of str, optional
        ``(student_id, reason)`` of every excluded student (empty for the pooled term, whose
        exclusions are the terms').
    pooled : bool, optional
        These are all terms stacked (default False).
    pairs : PairCounts, optional
        The counts of each (first, last phase) pair of scores, when the scores are integer
        answer sums over the goal's items and there are two phases
        (:mod:`assessment.counted`), else ``None``.
    """

    term: str
    goal: str
    phases: list
    values: np.ndarray = _Deferred()
    items: np.ndarray
    students: np.ndarray = _Deferred()
    n_incomplete: int
    n_missing: int
    item_sums: tuple = None
    excluded: list = None
    pooled: bool = False
    pairs: PairCounts = None

    @property
    def n(self):
        """Number of complete students, ``values.shape[0]`` (without making ``values``)."""
        value = self.__dict__["values"]
        return value.length if isinstance(value, _Later) else value.shape[0]

    def rows(self, index):
        """Some students' scores, ``values[index]``, without making the others'.

        Parameters
        ----------
        index : numpy.ndarray of int
            Rows of ``values``.

        Returns
        -------
        numpy.ndarray, shape (len(index), k)
            Their scores ``[points]``.
        """
        value = self.__dict__["values"]
        return value.rows(index) if isinstance(value, _Later) else value[index]


def _reasons(ids, present, answered, complete, phases, goal):
    """``(student_id, reason)`` of the students left out of one goal of one term."""
    out = []
    for i in np.flatnonzero(~complete).tolist():
        absent = [p for p, here in zip(phases, present[i]) if not here]
        out.append((str(ids[i]), f"no answers in phase {', '.join(absent)}"))
    for i in np.flatnonzero(complete & ~answered.all(1)).tolist():
        gaps = [p for p, ok in zip(phases, answered[i]) if not ok]
        out.append((str(ids[i]), f"goal {goal!r}: missing answer in phase {', '.join(gaps)}"))
    return out


def _groups(survey):
    """Group (term × student) of each row and the term of each group, groups term-major.

    Students are numbered by the survey's student codes, so within a term the groups are in
    the order of ``np.unique`` of the ids, as the term's students always were.
    """
    n_rows = survey.codes["student"].shape[0]
    n_ids = int(survey.codes["student"].max()) + 1 if n_rows else 0
    # in place where it can be: each temporary is as long as the file (16 MB on 2 M rows)
    key = np.multiply(survey.codes["term"], n_ids, dtype=np.int64)
    key += survey.codes["student"]
    size = len(survey.terms) * n_ids
    if size <= 16 * n_rows + 1024:            # direct addressing: no sort
        used = np.zeros(size, dtype=bool)
        used[key] = True
        keys = np.flatnonzero(used)
        if keys.size == size:                 # every term has every student: no numbering
            return key, keys // max(n_ids, 1)
        number = np.cumsum(used, dtype=np.int64)
        number -= 1
        group = number[key]
    else:
        keys, group = np.unique(key, return_inverse=True)
        group = group.ravel()
    return group, keys // max(n_ids, 1)


def _inverse(loc):
    """The inverse of ``loc`` (values in ``range(loc.size)``) if it is a permutation, that is
    ``inverse[loc[i]] == i``, else ``None`` (a value repeated)."""
    inverse = np.full(loc.size, -1, dtype=np.intp)
    inverse[loc] = np.arange(loc.size)
    return inverse if inverse.min(initial=0) >= 0 else None


_EXACT = 2 ** 24
"""Integers up to this are exact in float32, and so is every partial sum of them below it."""


def _float32_rows(X, bound, layers=1):
    """Consecutive row chunks of an integer matrix as float32, one reused buffer.

    A chunk has at most 8192 rows (a buffer that stays in cache) and so few that a column
    sum of values up to ``bound`` stays below :data:`_EXACT`: a float32 BLAS product over a
    chunk is then the exact integer, in whatever order it adds (8192 rows of one-digit
    squares, 81 each, sum to 663,552). The buffer holds ``layers`` chunks of rows, each
    contiguous: the first is X's, the others are left to the caller (the squares of the
    answers, see :func:`_row_goal_sums`).

    Yields
    ------
    tuple
        ``(first row, chunk)``, the chunk of shape (layers, rows, columns); it is
        overwritten by the next one.
    """
    rows = max(1, min(8192, _EXACT // max(int(bound), 1)))
    buffer = np.empty((layers, min(rows, X.shape[0]), X.shape[1]), dtype=np.float32)
    for a in range(0, X.shape[0], rows):
        chunk = buffer[:, :min(rows, X.shape[0] - a)]
        chunk[0] = X[a:a + rows]
        yield a, chunk


def _row_goal_sums(scores, goal_columns, blocks=None, top=1):
    """Each row's sum over each goal's items, shape (goals, rows); ``nan`` if one is missing.

    Integer answers (``uint8``): the sums of all goals at once from float32 products of each
    chunk of rows with the 0/1 matrix item → goal (exact, :func:`_float32_rows`), kept in
    the narrowest unsigned type that holds them (``uint8`` while a goal's sums stay below
    256, e.g. up to 51 answers of 1–5: a quarter of float32's memory), none missing. Float
    scores (``nan`` would spread through a product): one ``np.add.reduceat`` over the item
    columns (put goal by goal first if a goal's items are not adjacent).
    Divided by the goal's number of items, either gives the goal scores: the same floats, as
    a float sum of small integers is exact too.

    Returns the sums and ``{block: (sum, sum of squares)}`` of each item over the rows of
    each of ``blocks`` (``{block: rows}``, term × phase blocks whose rows are slices; integer
    answers only, up to ``top``): what :func:`column_sums` gives, taken from the same
    float32 chunks instead of converting every answer again (empty without ``blocks``).
    """
    if scores.dtype == np.uint8:
        q = scores.shape[1]
        weights = np.zeros((q, len(goal_columns)), dtype=np.float32)
        for g, cols in enumerate(goal_columns):
            weights[cols, g] = 1.0
        most = max((len(cols) for cols in goal_columns), default=0) * int(top)
        sums = np.empty((len(goal_columns), scores.shape[0]), dtype=np.min_scalar_type(most))
        meets = _BlocksMet(blocks or {}, scores.shape[0])
        totals = {b: (np.zeros(q), np.zeros(q)) for b in meets.labels}
        ones = np.ones(8192, dtype=np.float32)
        products = np.empty((8192, len(goal_columns)), dtype=np.float32)
        # each chunk with its squares (a second layer): one product with ones sums both
        # for every block the chunk holds
        for a, both in _float32_rows(scores, top * top if totals else 1, 2 if totals else 1):
            chunk = both[0]
            m = chunk.shape[0]
            product = np.matmul(chunk, weights, out=products[:m])
            sums[:, a:a + m] = product.T          # exact integers
            parts = meets.parts(a, m)
            if not parts:
                continue
            np.square(chunk, out=both[1])
            step = parts[0][1].step
            if m % step == 0 and len(parts) == step and all(
                    part.step == step and len(range(m)[part]) == m // step for _, part in parts):
                # the chunk is the step interleaved blocks of one term (each student's pre
                # row, then his post row): rows of one block are one column range of the
                # chunk seen as m / step rows of step answer rows each
                every = ones[:m // step] @ both.reshape(2, m // step, step * q)
                columns = [every[:, q * part.start:q * (part.start + 1)] for _, part in parts]
            else:
                columns = [ones[:len(range(m)[part])] @ both[:, part] for _, part in parts]
            for (b, _), column in zip(parts, columns):
                total, squares = totals[b]
                total += column[0]
                squares += column[1]
        return sums, totals
    flat = [c for cols in goal_columns for c in cols]
    if flat != list(range(flat[0], flat[0] + len(flat))):
        scores = scores[:, flat]
        flat = list(range(len(flat)))
    sizes = [len(cols) for cols in goal_columns]
    starts = flat[0] + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    view = scores[:, flat[0]:flat[-1] + 1]
    return np.add.reduceat(view, starts - flat[0], axis=1).T, {}


class _BlocksMet:
    """The blocks of rows (``{block: slice}``) that a chunk of rows meets, and their rows in
    it: the bounds of every block are compared at once, so that a chunk costs the few
    blocks it meets (those of the one or two terms it spans), not a test of every block.

    Parameters
    ----------
    blocks : dict
        ``{block: slice}`` of rows with a positive step.
    n : int
        Rows in all.
    """

    def __init__(self, blocks, n):
        ranges = {b: range(n)[rows] for b, rows in blocks.items()}
        self.labels = list(ranges)
        self._met = [(b, r) for b, r in ranges.items() if len(r)]
        self._first = np.array([r.start for _, r in self._met], dtype=np.int64)
        self._after = np.array([r[-1] + 1 for _, r in self._met], dtype=np.int64)

    def parts(self, a, m):
        """The blocks met by rows ``a`` to ``a + m`` and their rows of the chunk.

        Parameters
        ----------
        a, m : int
            First row of the chunk and its number of rows.

        Returns
        -------
        list of tuple
            ``(block, slice)``: the block's rows in the chunk (row ``a`` is its row 0).
        """
        out = []
        for i in np.flatnonzero((self._first < a + m) & (self._after > a)).tolist():
            b, rows = self._met[i]
            part = _within(rows, a, a + m)
            if part is not None:
                out.append((b, part))
        return out


def _within(rows, a, b):
    """The rows of ``rows`` (a range with a positive step) from ``a`` up to ``b``, as a slice
    of a chunk whose first row is ``a``, or ``None`` if there are none."""
    first = max(0, -(-(a - rows.start) // rows.step))
    last = min(len(rows), -(-(b - rows.start) // rows.step))
    if first >= last:
        return None
    return slice(rows[first] - a, rows[last - 1] - a + 1, rows.step)


def block_rows(survey):
    """The rows of every term × phase block of a survey.

    Parameters
    ----------
    survey : Survey
        The answers; the result is kept in ``survey.block_rows`` (computed once for the goal
        scores and the item table alike).

    Returns
    -------
    rows : list of slice or numpy.ndarray
        Block ``b = term * k + phase`` (codes of ``survey.codes``, k phases) holds the rows
        ``rows[b]``, in file order: a slice when they are evenly spaced (a file sorted by
        term and student), else their row numbers.
    sizes : list of int
        Rows of each block.
    """
    if survey.block_rows is None:
        survey.block_rows = _interleaved_blocks(survey) or _sorted_blocks(survey)
    return survey.block_rows


def _interleaved_blocks(survey):
    """The blocks of a file sorted by term whose every term repeats one order of the k
    phases (each student's pre row, then his post row): slices, found by comparing each
    row's phase with the term's pattern instead of sorting; ``None`` for another file."""
    term, phase = survey.codes["term"], survey.codes["phase"]
    k, n_terms, n = len(survey.phases), len(survey.terms), term.size
    ends = np.flatnonzero(term[1:] != term[:-1]) + 1
    if n == 0 or ends.size != n_terms - 1:         # a term in two runs (or none)
        return None
    rows, sizes = [None] * (n_terms * k), [0] * (n_terms * k)
    for a, b in zip([0, *ends.tolist()], [*ends.tolist(), n]):
        pattern = phase[a:a + k]
        if (b - a) % k or sorted(pattern.tolist()) != list(range(k)) or not (
                phase[a:b].reshape(-1, k) == pattern).all():
            return None
        for offset, j in enumerate(pattern.tolist()):
            block = int(term[a]) * k + j
            rows[block], sizes[block] = slice(a + offset, b, k), (b - a) // k
    return rows, sizes


def _sorted_blocks(survey):
    """The blocks of any survey, by a stable sort of the rows' block labels."""
    k, n_terms = len(survey.phases), len(survey.terms)
    # in the label's own type: the codes may be int8 (see factorize_rows)
    label = np.multiply(survey.codes["term"], k,
                        dtype=np.int16 if n_terms * k < 2**15 else np.int64)
    label += survey.codes["phase"]
    order = np.argsort(label, kind="stable")          # radix sort for small ints
    sizes = np.bincount(label, minlength=n_terms * k)
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    return ([as_slice(order[bounds[b]:bounds[b + 1]]) for b in range(n_terms * k)],
            sizes.tolist())


def block_totals(survey, rows, block):
    """Sum and sum of squares of every item over the rows of one term × phase block.

    Parameters
    ----------
    survey : Survey
        The answers; the result is kept in ``survey.block_sums`` (computed once for the goal
        scores and the item table alike).
    rows : slice or numpy.ndarray
        The block's rows of ``survey.scores``.
    block : int
        Its label, ``term * k + phase`` (codes of ``survey.codes``).

    Returns
    -------
    tuple of numpy.ndarray
        ``(sum, sum of squares)`` per item, ``nan`` for an item with a missing answer there.
    """
    totals = survey.block_sums.get(block)
    if totals is None:
        totals = survey.block_sums[block] = column_sums(answer_matrix(survey)[rows])
    return totals


def answer_matrix(survey):
    """The survey's integer answers if it holds them (see ``Survey.answers``), else its
    float scores.

    Parameters
    ----------
    survey : Survey
        The answers.

    Returns
    -------
    numpy.ndarray, shape (rows, items)
        ``uint8`` or float.
    """
    return survey.answers if survey.answers is not None else survey.scores


def column_sums(X):
    """Sum and sum of squares of each column, as floats.

    Parameters
    ----------
    X : numpy.ndarray, shape (rows, columns)
        Float scores, or ``uint8`` answers (summed exactly: the same floats as a float sum
        of the same small integers).

    Returns
    -------
    tuple of numpy.ndarray of float
        ``(sum, sum of squares)`` per column, ``nan`` where a column holds one.
    """
    if X.dtype == np.uint8:
        # float32 products with a vector of ones, a chunk of rows at a time: exact (see
        # _float32_rows), several times faster than integer reductions
        total, squares = np.zeros(X.shape[1]), np.zeros(X.shape[1])
        top = int(X.max(initial=0))
        ones = None
        for _, (chunk,) in _float32_rows(X, top * top):
            if ones is None or ones.size != chunk.shape[0]:
                ones = np.ones(chunk.shape[0], dtype=np.float32)
            total += ones @ chunk
            np.square(chunk, out=chunk)
            squares += ones @ chunk
        return total, squares
    return X.sum(0), np.einsum("ij,ij->j", X, X)


def as_slice(index):
    """``index`` as a slice if it is an arithmetic progression (then no copy is needed).

    Parameters
    ----------
    index : numpy.ndarray of int
        Increasing row numbers (e.g. the rows of one term × phase block).

    Returns
    -------
    slice or numpy.ndarray
        A slice selecting the same rows (a file sorted by term and student gives evenly
        spaced blocks), else ``index`` itself.

    Examples
    --------
    >>> as_slice(np.array([1, 3, 5]))
    slice(1, 6, 2)
    >>> as_slice(np.array([1, 2, 5]))
    array([1, 2, 5])
    """
    if index.size == 0:
        return slice(0, 0)
    if index.size == 1:
        return slice(int(index[0]), int(index[0]) + 1)
    step = int(index[1] - index[0])
    if step > 0 and int(index[-1] - index[0]) == step * (index.size - 1) and \
            (np.diff(index) == step).all():
        return slice(int(index[0]), int(index[-1]) + 1, step)
    return index


def goal_scores(survey, *, pooled=True, keep_items=False, item_sums=True):
    """Paired goal scores of every term and goal, and of all terms pooled.

    Parameters
    ----------
    survey : Survey
        Validated answers (see :func:`assessment.survey.load_survey`).
    pooled : bool, optional
        Also stack the terms (default True).
    keep_items : bool, optional
        Keep every answer in ``GoalScores.items`` (default False: only the per-item sums
        that Cronbach's α needs, ``GoalScores.item_sums``).
    item_sums : bool, optional
        Compute ``GoalScores.item_sums`` (default True; False when only the goal scores
        are wanted, e.g. for the ANOVA alone: :func:`assessment.analysis.analyze_scores`
        then needs ``keep_items=True`` for Cronbach's α).

    Returns
    -------
    list of GoalScores
        Term by term (goals in map order), then the pooled term labelled :data:`POOLED`
        (only when there are two or more terms). Goals without any item in the survey are
        left out with a logged warning.

    Notes
    -----
    Vectorised: rows are numbered by term × student without sorting (direct addressing, or
    one ``np.unique`` when the ids are too sparse), goal scores of every row come from one
    pass over the answers (``_row_goal_sums``; exact float32 products for integer
    answers), rows are put in term × phase blocks (slices of a file sorted by term and
    student, found without sorting; else a radix sort of the small block label), and the
    item sums per block are taken once for all items, on a view when the block's rows are
    evenly spaced.
    ``tests/test_assessment_paired.py`` compares the result with a per-student loop.

    Examples
    --------
    >>> from assessment.survey import survey_from_arrays
    >>> s = survey_from_arrays(["a", "a", "b", "b", "c"], ["T"] * 5,
    ...                        ["pre", "post", "pre", "post", "pre"], ["Q1", "Q2"],
    ...                        [[3, 4], [5, 5], [2, float("nan")], [4, 4], [1, 1]],
    ...                        {"G": ["Q1", "Q2"]})
    >>> g = goal_scores(s)[0]
    >>> g.values.tolist(), g.n_incomplete, g.n_missing
    ([[3.5, 5.0]], 1, 1)
    """
    column = {item: j for j, item in enumerate(survey.items)}
    goals = {}
    for goal, items in survey.item_map.goals.items():
        present = [column[item] for item in items if item in column]
        if present:
            goals[goal] = present
        else:
            log.info("goal %r has no item in %s: left out", goal, survey.path)
    spans = [slice(c[0], c[-1] + 1) if c == list(range(c[0], c[-1] + 1)) else c
             for c in goals.values()]
    k, n_terms = len(survey.phases), len(survey.terms)
    scores = answer_matrix(survey)
    group, group_term = _groups(survey)
    block_of, _ = block_rows(survey)
    top = int(scores.max(initial=0)) if scores.dtype == np.uint8 else None
    # the item sums of the blocks that are slices from the goal sums' own pass
    fused = {b: rows for b, rows in enumerate(block_of) if isinstance(rows, slice)
             and b not in survey.block_sums} if item_sums and top is not None else {}
    row_sums, totals = _row_goal_sums(scores, list(goals.values()), fused, top)
    survey.block_sums.update(totals)
    term_bounds = np.searchsorted(group_term, np.arange(n_terms + 1))
    integer = top is not None                 # uint8 answers: none missing
    # integer answers, two phases: the statistics from the counts of each pair of scores
    levels = top if k == 2 else None
    # each goal's scores of all terms in one column-major array, a term's students after the
    # previous term's: a term's values are a view of it and the pooled term's all of it, not
    # a copy of the terms' (16 MB a goal on 2 M rows), made when read
    stacked = [_GoalStack(k, len(cols)) for cols in goals.values()]
    # the same for the students' ids (made when read)
    all_ids = _TermIds(survey.student_names)
    every_kept = [True] * len(goals)          # a goal kept every student of each term
    out = []
    for t, term in enumerate(survey.terms):
        g0, n = int(term_bounds[t]), int(term_bounds[t + 1] - term_bounds[t])
        # goal x phase x student sums: a goal's (n, k) values are cube[g].T / m; integer
        # sums are never missing (who is present says whose are there)
        shape = (len(goals), k, n)
        cube = np.zeros(shape, row_sums.dtype) if integer else np.full(shape, np.nan,
                                                                        row_sums.dtype)
        present = np.zeros((k, n), dtype=bool)
        # a term of every student: its groups are the student codes 0, 1, … in order, its
        # ids all the names (copied, not gathered)
        who = None if n == survey.student_names.size else np.empty(n, dtype=np.intp)
        blocks, inverse, inverted = [], None, None
        for j in range(k):
            b = t * k + j
            # evenly spaced rows (a file sorted by term and student) are read as views
            rows = block_of[b]
            loc = group[rows] - g0
            whole = loc.size == n             # every student of the term, if each once
            if whole and (inverted is None or not np.array_equal(loc, inverted)):
                inverse, inverted = _inverse(loc), loc
            if whole and inverse is not None:
                # every student of the term once: the sums gathered in student order (2.5
                # times faster than scattering them), one inverse for the phases whose rows
                # list the students alike (each student's rows one after the other)
                present[j] = True
                for g in range(len(goals)):
                    np.take(row_sums[g, rows], inverse, out=cube[g, j])
            else:
                present[j, loc] = True
                for g in range(len(goals)):       # 1-D scatters: twice as fast as one 2-D
                    cube[g, j, loc] = row_sums[g, rows]
            if who is not None:                 # student codes: ids made once, below
                who[loc] = survey.codes["student"][rows]
            blocks.append((rows, loc))
        complete = present.all(0)
        all_ids.add(who)
        for g, (goal, span) in enumerate(zip(goals, spans)):
            answered_each = present if integer else ~np.isnan(cube[g])
            answered = complete if integer else answered_each.all(0)
            keep = complete & answered
            every = bool(keep.all())
            every_kept[g] &= every
            m = len(goals[goal])
            answer_sums = cube[g] if every else cube[g][:, keep]
            # kept for the scores, made when read (integer sums: the same floats when
            # divided)
            part = stacked[g].add(answer_sums)
            sums, squares, items = [], [], []
            for b, (rows, loc) in enumerate(blocks if item_sums or keep_items else []):
                # rows of X in the order of ``loc``: the sums do not care (gathered only
                # when the block's sums for all items cannot serve)
                X = None if every and not keep_items else (
                    scores[rows][:, span] if every else scores[rows][keep[loc]][:, span])
                if not item_sums:
                    pass
                elif every:
                    # once per block for all items of every goal (and the item table)
                    total, total_sq = block_totals(survey, rows, t * k + b)
                    sums.append(total[span])
                    squares.append(total_sq[span])
                else:
                    total, total_sq = column_sums(X)
                    sums.append(total)
                    squares.append(total_sq)
                if keep_items:
                    Z = np.empty((n, X.shape[1]))
                    Z[loc[keep[loc]] if not every else loc] = X
                    items.append(Z[keep] if not every else Z)
            out.append(GoalScores(
                term, goal, list(survey.phases), stacked[g].later(part),
                np.stack(items, 1) if keep_items else None,
                _Later(lambda t=t, keep=None if every else keep: all_ids.term(t, keep)),
                int((~complete).sum()), int((complete & ~answered).sum()),
                (np.array(sums), np.array(squares)) if item_sums else None,
                [] if every else _reasons(all_ids.latest(), present.T, answered_each.T, complete,
                                          survey.phases, goal),
                pairs=None if levels is None else pair_counts(answer_sums, m,
                                                                  m * levels + 1)))
    if pooled and n_terms > 1:
        out.extend(_pool(out, goals, survey.phases, [s.later() for s in stacked], all_ids,
                         every_kept))
    return out


def _pool(per_term, goals, phases, scores, ids, every_kept):
    """Stack the terms' scores goal by goal (item sums add up); ``scores`` are each goal's
    scores of all terms, stacked already (:class:`_Later`), ``ids`` all terms' student ids
    (:class:`_TermIds`) and ``every_kept`` whether each goal kept every student of each
    term."""
    pooled = []
    for goal, values, whole in zip(goals, scores, every_kept):
        parts = [g for g in per_term if g.goal == goal]
        items = (np.concatenate([g.items for g in parts])
                 if all(g.items is not None for g in parts) else None)
        # a goal that kept every student of each term shares the terms' ids: all of them
        students = _Later(ids.all if whole else
                          lambda parts=parts: np.concatenate([g.students for g in parts]))
        pooled.append(GoalScores(
            POOLED, goal, list(phases), values, items, students,
            sum(g.n_incomplete for g in parts), sum(g.n_missing for g in parts),
            (sum(g.item_sums[0] for g in parts), sum(g.item_sums[1] for g in parts))
            if all(g.item_sums is not None for g in parts) else None, [], True,
            PairCounts(parts[0].pairs.m, sum(g.pairs.counts for g in parts)) if all(
                g.pairs is not None for g in parts) else None))
    return pooled
