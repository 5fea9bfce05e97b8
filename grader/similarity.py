"""Pairwise similarity of the students' code, with the code everyone was given removed.

Every code cell of every submission is normalised and fingerprinted (:mod:`grader.fingerprint`:
names and literals abstracted, winnowed k-gram hashes as in MOSS [1]_ and Dolos [2]_). Then:

1. **Base code is removed.** A fingerprint is dropped when its k-gram occurs anywhere in the
   code the students were handed (the student notebook :mod:`grader.assign` writes: the
   narrative cells, the stubs, the self-check cells), in the source files of the ``ecool``
   functions the lab forbids (read as text, never imported), or in extra base files the
   instructor names. Two students who kept the handout and wrote nothing share nothing.
2. **Common code is ignored.** A fingerprint found in more than ``common`` submissions is
   the natural way to write that line, not evidence that two students worked together
   (MOSS's ``-m`` option [1]_, default 10 there too).
3. **Each pair gets a score**, the share of their fingerprints they have in common
   (Dice's coefficient, as Dolos reports [2]_):

   .. math:: S(A, B) = \\frac{2\\,|F_A \\cap F_B|}{|F_A| + |F_B|}

   where :math:`F_A` is the set of A's remaining fingerprints. A copy with renamed variables,
   reformatted lines and rewritten comments has the same normalised tokens and scores 1.
4. **Matching regions** are runs of shared fingerprints at a constant offset in both texts
   (each within one cell), reported with their cells and lines for the side-by-side report
   (:mod:`grader.similarity_report`).

Submissions are found, and students identified, by :func:`grader.submissions.collect` exactly
as ``grader grade`` does; notebooks are read by :func:`grader.notebook.read_notebook`.
Student code is only tokenised: nothing of it is compiled or run.

References
----------
.. [1] S. Schleimer, D. S. Wilkerson and A. Aiken, "Winnowing: local algorithms for document
   fingerprinting", Proc. ACM SIGMOD 2003, pp. 76-85, doi:10.1145/872757.872770.
.. [2] R. Maertens et al., "Dolos: language-agnostic plagiarism detection in source code",
   J. Comput. Assist. Learn. 38(4), 2022, pp. 1046-1061, doi:10.1111/jcal.12662.
"""

import bisect
import importlib.util
import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from importlib.machinery import PathFinder
from pathlib import Path

import numpy as np

from .assign import DISTRIBUTION, install_cell, student_notebook
from .errors import GraderError, SubmissionError
from .fingerprint import kgram_hashes, normalise, winnow
from .labs import load_lab
from .notebook import code_cells, read_notebook
from .submissions import collect

__all__ = ["Settings", "Document", "Fragment", "Pair", "SimilarityReport", "similarity",
           "fingerprint_document", "base_hashes", "compare", "fragments", "forbidden_sources"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Settings:
    """Parameters of the comparison.

    Parameters
    ----------
    k : int
        Tokens per k-gram: matches shorter than this are never seen (noise threshold).
    window : int
        Winnowing window in k-grams: every match of ``window + k - 1`` tokens or more is
        found (guarantee threshold; 15 + 8 - 1 = 22 tokens, about three lines of Python).
    common : int
        A fingerprint in more than this many submissions is ignored.
    max_tokens : int
        Tokens read per submission at most (a lab notebook has a few thousand); the rest of
        a larger one is left out, and the report says so.
    """

    k: int = 15
    window: int = 8
    common: int = 10
    max_tokens: int = 200_000

    def __post_init__(self):
        for name, low in (("k", 1), ("window", 1), ("common", 2), ("max_tokens", 1)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")


@dataclass
class Document:
    """One submission's code as fingerprints.

    Attributes
    ----------
    student, source : str
    cells : list of (int, str)
        Notebook cell index and source of each code cell.
    lines : list of list of (int, int)
        Per cell, the first and last line of each normalised token.
    offsets : list of int
        Position of each cell's first token in the document's token numbering (cells are
        spaced apart by filler tokens).
    hashes, where : numpy.ndarray
        Fingerprints left after removing base code, and their token positions.
    truncated : bool
        Only the first ``Settings.max_tokens`` tokens were read.
    """

    student: str
    source: str
    cells: list
    lines: list
    offsets: list
    hashes: np.ndarray
    where: np.ndarray
    truncated: bool = False

    def locate(self, start, stop):
        """Return where tokens ``start .. stop - 1`` (one cell's) sit in the notebook.

        Parameters
        ----------
        start, stop : int
            Token positions in the document's numbering.

        Returns
        -------
        tuple of int
            Notebook cell index, first and last line (1-based) in that cell.
        """
        c = bisect.bisect_right(self.offsets, start) - 1
        spans = self.lines[c]
        first, last = start - self.offsets[c], min(stop - self.offsets[c], len(spans)) - 1
        return self.cells[c][0], spans[first][0], spans[last][1]


@dataclass
class Fragment:
    """A matching region: the same normalised tokens in both submissions.

    Attributes
    ----------
    tokens : int
        Length of the region in tokens.
    a, b : (int, int, int)
        Cell index, first and last line in submission A and in submission B.
    """

    tokens: int
    a: tuple
    b: tuple


@dataclass
class Pair:
    """Two submissions that share fingerprints.

    Attributes
    ----------
    a, b : int
        Indices into the documents (``a < b``).
    shared : int
        Distinct fingerprints both have.
    score : float
        Dice's coefficient of their fingerprint sets, in [0, 1].
    fragments : list of Fragment
        Longest first.
    """

    a: int
    b: int
    shared: int
    score: float
    fragments: list = field(default_factory=list)

    @property
    def longest(self):
        """Length of the longest matching region [tokens]."""
        return self.fragments[0].tokens if self.fragments else 0


@dataclass
class SimilarityReport:
    """Result of :func:`similarity`.

    Attributes
    ----------
    lab : str
    documents : list of Document
    sizes : list of int
        Fingerprints per document that count (base and common ones removed).
    pairs : list of Pair
        Every pair sharing at least one fingerprint, highest score first.
    problems : list of str
        Inputs and submissions left out, one line each.
    settings : Settings
    base : dict
        What was removed as base code: ``{"handout": cells, "forbidden": [files], "files": [files],
        "kgrams": distinct k-grams}``.
    ignored_common : int
        Distinct fingerprints ignored for being in more than ``settings.common`` submissions.
    """

    lab: str
    documents: list
    sizes: list
    pairs: list
    problems: list
    settings: Settings
    base: dict
    ignored_common: int


def base_hashes(sources, k):
    """Return the sorted distinct hashes of every k-gram of the base sources.

    Parameters
    ----------
    sources : list of str
        Handout cells, forbidden modules' files, extra base files.
    k : int

    Returns
    -------
    numpy.ndarray of uint64
    """
    parts = [kgram_hashes(normalise(s).tokens, k) for s in sources]
    return np.unique(np.concatenate(parts)) if parts else np.empty(0, dtype=np.uint64)


def _in_sorted(values, sorted_base):
    """Boolean mask: which ``values`` occur in the sorted array ``sorted_base``."""
    if len(sorted_base) == 0:
        return np.zeros(len(values), dtype=bool)
    at = np.minimum(np.searchsorted(sorted_base, values), len(sorted_base) - 1)
    return sorted_base[at] == values


def fingerprint_document(student, source, cells, base, settings, skip=frozenset()):
    """Fingerprint one submission's code cells and remove the base code.

    Parameters
    ----------
    student, source : str
        Identity and where it came from (for the report).
    cells : list of (int, str)
        Cell index and source of each code cell.
    base : numpy.ndarray of uint64
        Sorted base hashes (:func:`base_hashes`).
    settings : Settings
    skip : set of str
        Cell sources that are base code as they stand (the handout's unchanged cells): every
        k-gram of such a cell is a base k-gram, so it is not even tokenised.

    Returns
    -------
    Document
    """
    k, w = settings.k, settings.window
    tokens, lines, starts, valid = [], [], [], []
    budget, truncated = settings.max_tokens, False
    for _, src in cells:
        norm = None
        if src not in skip and budget <= 0:
            truncated = True
        elif src not in skip:
            norm = normalise(src, limit=budget)
            budget -= len(norm.tokens)
            truncated |= budget <= 0 and not norm.complete
        starts.append(len(tokens))
        lines.append(norm.lines if norm else [])
        if norm:
            tokens.extend(norm.tokens)
            if len(norm.tokens) >= k:
                valid.append((starts[-1], len(tokens) - k + 1))  # k-grams inside the cell
        # w - 1 filler tokens: no window holds k-grams of two cells, so each cell is winnowed
        # on its own (whatever its neighbours), and no run of matches spans two cells.
        tokens.extend([""] * (w - 1))
    h = kgram_hashes(tokens, k)
    ok = np.zeros(len(h), dtype=bool)
    for lo, hi in valid:
        ok[lo:hi] = True
    h[~ok] = np.iinfo(np.uint64).max  # never a window's minimum while a real k-gram is in it
    keep = winnow(h, w)
    keep = keep[ok[keep]]
    keep = keep[~_in_sorted(h[keep], base)]
    return Document(student, source, list(cells), lines, starts, h[keep], keep.astype(np.int64), truncated)


def _pair_counts(documents, common):
    """Shared-fingerprint counts per pair, sizes per document, and the common hashes."""
    uniq = [np.unique(d.hashes) for d in documents]
    if not uniq or not sum(len(u) for u in uniq):
        return {}, [0] * len(documents), np.empty(0, dtype=np.uint64)
    allh = np.concatenate(uniq)
    owner = np.repeat(np.arange(len(uniq)), [len(u) for u in uniq])
    order = np.argsort(allh, kind="stable")
    allh, owner = allh[order], owner[order]
    starts = np.flatnonzero(np.r_[True, allh[1:] != allh[:-1]])
    counts = np.diff(np.r_[starts, len(allh)])
    common_hashes = allh[starts[counts > common]]
    sizes = [int(len(u) - np.isin(u, common_hashes).sum()) for u in uniq]
    shared = {}
    for s, c in zip(starts[(counts >= 2) & (counts <= common)].tolist(),
                    counts[(counts >= 2) & (counts <= common)].tolist()):
        members = owner[s:s + c].tolist()
        for i in range(c):
            for j in range(i + 1, c):
                key = (members[i], members[j])
                shared[key] = shared.get(key, 0) + 1
    return shared, sizes, common_hashes


def fragments(doc_a, doc_b, common_hashes, settings, limit=8):
    """Return the matching regions of two documents, longest first.

    Parameters
    ----------
    doc_a, doc_b : Document
    common_hashes : numpy.ndarray of uint64
        Hashes to ignore.
    settings : Settings
    limit : int
        Occurrences of one hash per document taken into account (repeated code would
        otherwise multiply the candidate pairs).

    Returns
    -------
    list of Fragment
    """
    shared = np.intersect1d(doc_a.hashes, doc_b.hashes)
    shared = shared[~np.isin(shared, common_hashes)]
    in_b = {}
    mask_b = np.isin(doc_b.hashes, shared)
    for h, p in zip(doc_b.hashes[mask_b].tolist(), doc_b.where[mask_b].tolist()):
        spots = in_b.setdefault(h, [])
        if len(spots) < limit:
            spots.append(p)
    mask_a = np.isin(doc_a.hashes, shared)
    matches, seen = [], {}
    for h, p in zip(doc_a.hashes[mask_a].tolist(), doc_a.where[mask_a].tolist()):
        seen[h] = seen.get(h, 0) + 1
        if seen[h] <= limit:
            matches.extend((p - q, p, q) for q in in_b[h])
    matches.sort()
    k, w = settings.k, settings.window
    runs, current = [], None
    for d, p, q in matches:
        if current is not None and current[0] == d and p - current[2] <= w:
            current[2], current[4] = p, q
        else:
            current = [d, p, p, q, q]
            runs.append(current)
    out = []
    for _, a0, a1, b0, b1 in runs:
        out.append(Fragment(a1 - a0 + k, doc_a.locate(a0, a1 + k), doc_b.locate(b0, b1 + k)))
    out.sort(key=lambda f: (-f.tokens, f.a, f.b))
    return out


def compare(documents, settings):
    """Score every pair of documents that shares a fingerprint.

    Parameters
    ----------
    documents : list of Document
    settings : Settings

    Returns
    -------
    pairs : list of Pair
        Highest score first (then longest region, then the students' names).
    sizes : list of int
        Counted fingerprints per document.
    ignored_common : int
    """
    shared, sizes, common_hashes = _pair_counts(documents, settings.common)
    pairs = []
    for (a, b), n in shared.items():
        score = 2.0 * n / (sizes[a] + sizes[b])
        pair = Pair(a, b, n, score, fragments(documents[a], documents[b], common_hashes, settings))
        pairs.append(pair)
    pairs.sort(key=lambda p: (-p.score, -p.longest, documents[p.a].student, documents[p.b].student))
    return pairs, sizes, len(common_hashes)


def forbidden_sources(names, search_path=None):
    """Return the source files of the modules defining ``names``, found without importing them.

    Parameters
    ----------
    names : iterable of str
        Dotted names such as ``"ecool.thermostat.opening"``.
    search_path : list of str, optional
        Import folders of the top-level package; by default every installed finder (as
        ``import`` would look, without importing).

    Returns
    -------
    list of Path
        Sorted, distinct ``.py`` files (a name whose module is not found adds nothing).
    """
    files = set()
    for dotted in names:
        parts, locations, origin = dotted.split("."), search_path, None
        for i in range(len(parts)):
            name = ".".join(parts[:i + 1])
            # A top-level name goes through every installed finder (an editable install
            # is found by its own finder, not on sys.path); finding a spec imports nothing.
            spec = importlib.util.find_spec(name) if locations is None else PathFinder.find_spec(name, locations)
            if spec is None:
                break
            origin = spec.origin
            if not spec.submodule_search_locations:
                break
            locations = list(spec.submodule_search_locations)
        if origin and origin.endswith(".py"):
            files.add(Path(origin).resolve())
    return sorted(files)


def _read_base_file(path):
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GraderError(f"base file {path}: cannot be read ({exc.strerror})") from None
    if path.suffix.lower() == ".ipynb":
        return [src for _, src in code_cells(read_notebook(data, where=str(path)))]
    try:
        return [data.decode("utf-8")]
    except UnicodeDecodeError as exc:
        raise GraderError(f"base file {path}: not UTF-8 text (byte {exc.start})") from None


def _fingerprint_task(args):
    student, source, data, base, settings, skip = args
    try:
        cells = code_cells(read_notebook(data, where=source))
    except SubmissionError as exc:
        return str(exc)
    return fingerprint_document(student, source, cells, base, settings, skip)


def similarity(lab, submissions, *, settings=None, base_files=(), labs_dir=None, jobs=1):
    """Compare the code of every pair of submissions of ``lab``.

    Parameters
    ----------
    lab : str
        Lab folder or name (its handout and forbidden functions are the base code).
    submissions : list of str
        Notebooks, folders, zips (as for ``grader grade``).
    settings : Settings, optional
    base_files : list of str
        Extra base code (``.py`` or ``.ipynb``), e.g. starter code shared in class.
    labs_dir : str, optional
        Labs root for lab names.
    jobs : int
        Processes that fingerprint submissions.

    Returns
    -------
    SimilarityReport

    Raises
    ------
    LabNotFoundError, AuthoringError
        For the lab.
    GraderError
        For an unreadable base file or fewer than two readable submissions.
    ValueError
        For bad ``settings`` or ``jobs``.
    """
    settings = settings or Settings()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1; got {jobs!r}")
    loaded = load_lab(lab, labs_dir=labs_dir)
    # the exact handout; its install source is a string literal, abstracted by the tokens
    handout = [src for _, src in code_cells(student_notebook(loaded, install_cell(DISTRIBUTION)))]
    forbidden = forbidden_sources(sorted({n for names in loaded.forbid.values() for n in names}))
    extra = [src for f in base_files for src in _read_base_file(f)]
    sources = handout + [f.read_text(encoding="utf-8", errors="replace") for f in forbidden] + extra
    base = base_hashes(sources, settings.k)
    subs, problems = collect(submissions)
    problems = list(problems) + [s.problem for s in subs if s.problem]
    skip = frozenset(handout)
    tasks = [(s.student, s.source, s.data, base, settings, skip) for s in subs if not s.problem]
    if jobs > 1 and len(tasks) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            done = list(pool.map(_fingerprint_task, tasks, chunksize=max(1, len(tasks) // (4 * jobs))))
    else:
        done = [_fingerprint_task(t) for t in tasks]
    documents = [d for d in done if isinstance(d, Document)]
    problems += [d for d in done if isinstance(d, str)]
    problems += [f"{d.source}: more than {settings.max_tokens} tokens; only the first were compared"
                 for d in documents if d.truncated]
    for line in problems:
        log.warning("%s", line)
    if len(documents) < 2:
        raise GraderError(f"similarity needs at least two readable submissions; found {len(documents)}")
    pairs, sizes, ignored = compare(documents, settings)
    return SimilarityReport(loaded.lab.name, documents, sizes, pairs, problems, settings,
                            {"handout": len(handout), "forbidden": [str(f) for f in forbidden],
                             "files": [str(f) for f in base_files], "kgrams": int(len(base))},
                            ignored)
