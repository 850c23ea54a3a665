"""The gauge point of a source: a quantile of values over its chunks, found exactly.

A gauge left to the learner puts the k-th of m pending points of a function at
the ``k / (m + 1)`` quantile of its training arguments (``np.quantile``'s
linear interpolation).  :func:`gauge_point` finds that quantile over the
chunks of any :class:`~funcnets.learn.sources.protocol.ChunkSource`: for each
of the (at most two) order statistics it needs, each pass counts the values
below a bracket and histograms those in it, and the bracket narrows to the bin
that holds the order statistic, until few enough values remain to be
gathered and sorted.  Arrays in memory are one
chunk, whose values are sorted at once; the in-memory and the streamed fits place
their gauge points by the same function, to the same value.

Examples
--------
>>> import operator
>>> import numpy as np
>>> from funcnets.learn.sources.arrays import ArraySource
>>> x = np.random.default_rng(0).random(10_001)
>>> source = ArraySource({"x": x}, chunk_rows=1000)
>>> bool(abs(gauge_point(source, operator.itemgetter("x"), 0.25) - np.quantile(x, 0.25)) < 1e-15)
True
"""

import numpy as np

from .protocol import Range, Sums

__all__ = ["gauge_point"]

#: Values gathered at most to finish a quantile; histogram bins per narrowing pass.
GATHER, BINS = 1 << 16, 4096


def gauge_point(source, values_of, q, bracket=None):
    """``np.quantile(values, q)`` (linear interpolation) of ``values_of(chunk)`` over every chunk.

    ``values_of``: chunk -> 1-D array (picklable, for Dask workers);
    ``bracket``: a :class:`~funcnets.learn.sources.protocol.Range` holding
    every value (a scan's), else found in one more pass.
    """
    if source.n_chunks == 1:  # in memory: every value is at hand, sorted once
        values = np.sort(source.reduce(_Gather(values_of, -np.inf, np.inf), desc="gauge quantile")["v"].values)
        return _between(values.__getitem__, len(values), q)
    if bracket is None:
        bracket = source.reduce(_RangeOf(values_of), desc="gauge range")
    part = source.reduce(_Histogram(values_of, bracket.lo, bracket.hi), desc="gauge quantile")
    return _between(lambda rank: _order_statistic(source, values_of, rank, bracket.lo, bracket.hi, part),
                    part["n"], q)


def _between(statistic, n, q):
    """The ``q`` quantile of ``n`` values from ``statistic(rank)`` (the rank-th smallest, from 0),
    interpolated linearly between the two order statistics around it, as ``np.quantile``."""
    h = (n - 1) * q
    k = int(np.floor(h))
    a = float(statistic(k))
    return a if h == k else float(a + (statistic(k + 1) - a) * (h - k))


def _order_statistic(source, values_of, rank, lo, hi, part):
    """The ``rank``-th smallest value (from 0); ``part``: the histogram pass over ``[lo, hi]``.

    Each pass narrows the bracket to the bin that holds the rank (``part["below"]``
    counts the values under the bracket), until its values can be gathered and sorted.
    """
    while True:
        r = rank - part["below"]
        if part["inside"].lo == part["inside"].hi:  # one value left in the bracket
            return part["inside"].lo
        if part["counts"].sum() <= GATHER:
            inside = source.reduce(_Gather(values_of, lo, hi), desc="gauge quantile")["v"].values
            return float(np.sort(inside)[r])
        b = int(np.searchsorted(np.cumsum(part["counts"]), r, side="right"))
        edges = np.linspace(lo, hi, BINS + 1)
        lo, hi = edges[b], edges[b + 1] if b + 1 < BINS else hi
        part = source.reduce(_Histogram(values_of, lo, hi), desc="gauge quantile")


def _in_bracket(v, lo, hi):
    return (v >= lo) & (v <= hi)


class _RangeOf:
    def __init__(self, values_of):
        self.values_of = values_of

    def __call__(self, chunk):
        return Range.of(self.values_of(chunk))


class _Histogram:
    def __init__(self, values_of, lo, hi):
        self.values_of, self.lo, self.hi = values_of, lo, hi

    def __call__(self, chunk):
        v = self.values_of(chunk)
        inside = v[_in_bracket(v, self.lo, self.hi)]
        edges = np.linspace(self.lo, self.hi, BINS + 1)
        bins = np.clip(np.searchsorted(edges, inside, side="right") - 1, 0, BINS - 1)
        return Sums(n=len(v), below=int(np.sum(v < self.lo)), inside=Range.of(inside) if len(inside)
                    else Range(np.inf, -np.inf), counts=np.bincount(bins, minlength=BINS))


class _Gather(_Histogram):
    def __call__(self, chunk):
        v = self.values_of(chunk)
        return Sums(v=_Values(v[_in_bracket(v, self.lo, self.hi)]))


class _Values:
    """A few values gathered from the chunks; ``+`` concatenates."""

    def __init__(self, values):
        self.values = np.asarray(values, dtype=float)

    def __add__(self, other):
        return _Values(np.concatenate([self.values, other.values]))
