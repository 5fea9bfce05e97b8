"""Fingerprints of Python code: normalised tokens, k-gram hashes, winnowing.

A source is tokenised with ``tokenize`` (the student's code is only read, never
compiled or run); comments and blank lines are dropped; every identifier becomes ``N``,
every number ``0`` and every string ``S``, while keywords, operators and the statement
structure (``;`` for the end of a logical line, ``{`` and ``}`` for indentation) stay. So
renaming variables, reformatting, rewording comments or changing constants leaves the token
sequence unchanged.

Each run of ``k`` consecutive tokens (a k-gram) is hashed, and winnowing [1]_ keeps, in
every window of ``w`` consecutive k-gram hashes, the minimum (the rightmost one on a tie).
Two texts that share a run of at least ``w + k - 1`` tokens share at least one kept
fingerprint (the guarantee threshold of [1]_), and no match shorter than ``k`` tokens is
ever seen (the noise threshold).

References
----------
.. [1] S. Schleimer, D. S. Wilkerson and A. Aiken, "Winnowing: local algorithms for document
   fingerprinting", Proc. ACM SIGMOD 2003, pp. 76-85, doi:10.1145/872757.872770.

Examples
--------
>>> normalise("total = price * 2  # euros\\n").tokens
['N', '=', 'N', '*', '0', ';']
>>> normalise("cost = rate * 7\\n").tokens == normalise("total = price * 2\\n").tokens
True

The worked example of [1]_, Fig. 2 (hashes of 5-grams, windows of 4): the fingerprints sit
at positions 3, 6, 8, 11 and 15.

>>> winnow(np.array([77, 74, 42, 17, 98, 50, 17, 98, 8, 88, 67, 39, 77, 74, 42, 17, 98],
...                 dtype=np.uint64), 4).tolist()
[3, 6, 8, 11, 15]
"""

import io
import keyword
import tokenize
import zlib
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

__all__ = ["Normalised", "normalise", "kgram_hashes", "winnow"]

_STRUCTURE = {tokenize.NEWLINE: ";", tokenize.INDENT: "{", tokenize.DEDENT: "}"}
_DROPPED = {tokenize.COMMENT, tokenize.NL, tokenize.ENCODING, tokenize.ENDMARKER}
# Python 3.12 splits f-strings into start, middle and end tokens: one literal, one "S".
_FSTRING_START = getattr(tokenize, "FSTRING_START", None)
_FSTRING_REST = {getattr(tokenize, name) for name in ("FSTRING_MIDDLE", "FSTRING_END")
                 if hasattr(tokenize, name)}
_BASE = np.uint64(1_000_003)


@dataclass
class Normalised:
    """A source as normalised tokens with their line numbers.

    Attributes
    ----------
    tokens : list of str
    lines : list of (int, int)
        First and last line (1-based) of each token in the source.
    complete : bool
        False when the tokenizer stopped early (unbalanced brackets, bad indentation, the
        token limit): the tokens read up to that point are kept.
    """

    tokens: list
    lines: list
    complete: bool = True


def normalise(source, limit=None):
    """Tokenise ``source`` and abstract names and literals.

    Parameters
    ----------
    source : str
        Python code; need not be valid.
    limit : int, optional
        Stop after this many tokens (a hostile cell cannot fill the memory).

    Returns
    -------
    Normalised
    """
    tokens, lines, complete = [], [], True
    try:
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if limit is not None and len(tokens) >= limit:
                complete = False
                break
            kind = tok.type
            if kind in _DROPPED or kind in _FSTRING_REST:
                continue
            if kind == tokenize.NAME:
                text = tok.string if keyword.iskeyword(tok.string) else "N"
            elif kind == tokenize.NUMBER:
                text = "0"
            elif kind == tokenize.STRING or kind == _FSTRING_START:
                text = "S"
            else:
                text = _STRUCTURE.get(kind, tok.string)
            tokens.append(text)
            lines.append((tok.start[0], tok.end[0]))
    except (tokenize.TokenError, SyntaxError):
        complete = False
    return Normalised(tokens, lines, complete)


def _token_ids(tokens):
    return np.fromiter((zlib.crc32(t.encode("utf-8")) for t in tokens), dtype=np.uint64,
                       count=len(tokens))


def _mix(x):
    """splitmix64's finaliser: spreads the polynomial hash over all 64 bits (for winnowing's minima)."""
    x = x ^ (x >> np.uint64(30))
    x = x * np.uint64(0xBF58476D1CE4E5B9)
    x = x ^ (x >> np.uint64(27))
    x = x * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def kgram_hashes(tokens, k):
    """Return the 64-bit hash of every k-gram of ``tokens``.

    Parameters
    ----------
    tokens : list of str
    k : int
        Tokens per k-gram (>= 1).

    Returns
    -------
    numpy.ndarray of uint64
        ``len(tokens) - k + 1`` hashes (none when there are fewer than ``k`` tokens); hash
        ``i`` covers tokens ``i .. i + k - 1``. Equal k-grams have equal hashes in any run.

    Raises
    ------
    ValueError
        If ``k`` is not an integer >= 1.
    """
    if not (isinstance(k, int) and k >= 1):
        raise ValueError(f"k must be an integer >= 1; got {k!r}")
    m = len(tokens) - k + 1
    if m <= 0:
        return np.empty(0, dtype=np.uint64)
    ids = _token_ids(tokens)
    h = np.zeros(m, dtype=np.uint64)
    with np.errstate(over="ignore"):
        for j in range(k):  # polynomial hash modulo 2**64, all k-grams at once
            h = h * _BASE + ids[j:j + m]
        return _mix(h)


def winnow(hashes, w):
    """Return the positions of the fingerprints winnowing selects [1]_.

    Parameters
    ----------
    hashes : numpy.ndarray of uint64
        k-gram hashes in text order.
    w : int
        Window size in k-grams (>= 1).

    Returns
    -------
    numpy.ndarray of int
        Increasing positions into ``hashes``: in each window of ``w`` consecutive hashes the
        rightmost minimum, each position once. A text shorter than one window keeps its
        rightmost minimum.

    Raises
    ------
    ValueError
        If ``w`` is not an integer >= 1.
    """
    if not (isinstance(w, int) and w >= 1):
        raise ValueError(f"w must be an integer >= 1; got {w!r}")
    m = len(hashes)
    if m == 0:
        return np.empty(0, dtype=np.int64)
    width = min(w, m)
    windows = sliding_window_view(hashes, width)
    from_right = np.argmin(windows[:, ::-1], axis=1)
    pos = np.arange(len(windows)) + (width - 1 - from_right)
    keep = np.ones(len(pos), dtype=bool)
    keep[1:] = pos[1:] != pos[:-1]
    return pos[keep]
