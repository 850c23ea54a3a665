"""Chunk sources: the protocol every learner reads its data through, and the partial sums of a pass.

:class:`ChunkSource` yields row chunks of named columns (dicts name -> float
array, a chunk's weights under :data:`WEIGHTS`) and sums a function over them
in one pass (:meth:`ChunkSource.reduce`); the sums are numbers, arrays or the
``+``-able records here (:class:`Sums`, :class:`Range`, :class:`StreamErrors`).
The array and iterable sources are in :mod:`funcnets.learn.sources.arrays`;
:class:`~funcnets.learn.sources.blocks.DaskSource` is the source of dask
arrays, whose passes run as dask tasks and tree reductions
(:mod:`funcnets.learn.solvers.distributed`).  Dask is imported only when a
dask array is fitted.
"""

import abc
import collections
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from ..._blas import cores, one_thread
from ..._progress import progress
from ..._validation import WeightTally, is_complex
from ...errors import DataError
from ..tensor import ErrorStats

__all__ = ["ChunkSource", "WEIGHTS", "is_dask", "float_array", "aligned_rows", "chunk_weights", "Sums", "Range", "StreamErrors"]

#: The key under which a chunk carries its samples' weights.
WEIGHTS = "(weights)"
_EMPTY = object()


def is_dask(value):
    """True for a dask array (checked without importing dask when it is not loaded)."""
    module = sys.modules.get("dask.array")
    return module is not None and isinstance(value, module.Array)


def float_array(value, name, copy=True):
    """The data entry ``name`` as a float array (a copy unless ``copy=False``), or a DataError."""
    if is_complex(value):
        raise DataError(f"The data entry '{name}' is complex; funcnets fits real data. Pass its real "
                        "part (.real) if the imaginary part is rounding noise.")
    try:
        return np.array(value, dtype=float, copy=copy or None)
    except (TypeError, ValueError) as err:
        raise DataError(f"The data entry '{name}' must be a numeric array of equal-length rows "
                        f"({err}).") from None


def aligned_rows(columns):
    """The number of rows that the arrays of ``columns`` (numpy or dask) share, else a DataError."""
    lengths = {np.shape(v)[0] if np.ndim(v) else None for v in columns.values()}
    if len(lengths) != 1 or None in lengths:
        shapes = {k: np.shape(v) for k, v in columns.items()}
        raise DataError(f"Streamed arrays must share their first axis (one row per sample). Got shapes {shapes}.")
    return lengths.pop()


def chunk_weights(chunk, n, owner, per):
    """The :class:`~funcnets._validation.WeightTally` of a chunk's weights, one for each of its
    ``n`` samples (else a DataError): the scans of ``fit`` and ``fit_surface`` check them so."""
    w = chunk[WEIGHTS]
    if w.shape != (n,):
        raise DataError(f"The 'weights' parameter of {owner} must be one number per {per}: a chunk of {n} "
                        f"{per}s got weights of shape {w.shape}.")
    return WeightTally.of(w)


class ChunkSource(abc.ABC):
    """Row chunks of named columns, read once per pass.

    Subclasses give :meth:`chunks` (an iterator of dicts name -> float
    array, fresh on every call) and may know ``n_chunks``.  :meth:`reduce`
    runs one pass: the sum of ``func(chunk)`` over the chunks, with a
    progress bar; :meth:`mapped` derives a source whose chunks are
    ``func(chunk)`` (computed as they are read).
    """

    n_chunks = None

    @abc.abstractmethod
    def chunks(self):
        """An iterator of chunk dicts (name -> float array), fresh on every call."""

    def reduce(self, func, desc="pass"):
        """``func(chunk_1) + func(chunk_2) + ...`` over one pass (a bar unless there is one chunk:
        arrays in memory).

        A ``func`` whose ``threadsafe`` attribute is true runs on the chunks in
        threads, one a core (:func:`in_order`); the parts are added in the
        chunks' order all the same, so the sum is the serial one bit for bit.
        """
        total = _EMPTY
        chunks = progress(self.chunks(), total=self.n_chunks, desc=desc, enabled=self.n_chunks != 1)
        for part in in_order(func, chunks, self.n_chunks != 1 and getattr(func, "threadsafe", False)):
            total = part if total is _EMPTY else total + part
        if total is _EMPTY:
            raise DataError("The streamed data hold no chunks.")
        return total

    def mapped(self, func):
        """A source whose chunks are ``func(chunk)``."""
        return _MappedSource(self, func)


def in_order(func, chunks, threads=True):
    """``func(chunk)`` for each of ``chunks``, in their order: in threads, one a core, when
    ``threads`` and there is more than one core.

    At most two chunks a thread are read ahead (a pass over a file stays within
    a few chunks' memory), and BLAS runs on one thread meanwhile: the chunks are
    the parallel work.  ``func`` must be safe to call from several threads at
    once (the compiled kernels and numpy release the GIL, so it pays).
    """
    workers = cores() if threads else 1
    if workers == 1:
        yield from map(func, chunks)
        return
    with one_thread(), ThreadPoolExecutor(workers) as pool:
        window = collections.deque()
        for chunk in chunks:
            window.append(pool.submit(func, chunk))
            if len(window) >= 2 * workers:
                yield window.popleft().result()
        while window:
            yield window.popleft().result()


class _MappedSource(ChunkSource):
    def __init__(self, base, func):
        self.base, self.func = base, func
        self.n_chunks = base.n_chunks

    def chunks(self):
        return map(self.func, self.base.chunks())


# ---------------------------------------------------------------- partial sums
class Sums(dict):
    """Named partial results of one chunk; ``a + b`` adds them key by key.

    Values are anything with ``+`` (numbers, arrays, :class:`Range`,
    :class:`StreamErrors`, nested Sums); a key present on one side is kept.

    >>> (Sums(n=2, r=Range(0.0, 1.0)) + Sums(n=3, r=Range(-1.0, 0.5)))["r"]
    Range(lo=-1.0, hi=1.0)
    """

    def __add__(self, other):
        out = Sums(self)
        for key, value in other.items():
            out[key] = out[key] + value if key in out else value
        return out


class Range:
    """Smallest and largest value seen; ``+`` widens."""

    def __init__(self, lo, hi):
        self.lo, self.hi = float(lo), float(hi)

    @classmethod
    def of(cls, values):
        values = np.asarray(values, dtype=float)
        return cls(np.min(values, initial=np.inf), np.max(values, initial=-np.inf))

    def __add__(self, other):
        return Range(min(self.lo, other.lo), max(self.hi, other.hi))

    def __repr__(self):
        return f"Range(lo={self.lo!r}, hi={self.hi!r})"


class _Trailing:
    """The shape of a column after its first axis; ``+`` checks that the chunks agree."""

    def __init__(self, name, shape):
        self.name, self.shape = name, tuple(shape)

    def __add__(self, other):
        if other.shape != self.shape:
            raise DataError(f"The chunks of the data entry '{self.name}' disagree in shape: rows of "
                            f"shape {self.shape} and {other.shape}. Give every chunk the same columns.")
        return self


class StreamErrors(ErrorStats):
    """:class:`~funcnets.learn.tensor.ErrorStats` that add up over chunks (``a + b``)."""

    def __add__(self, other):
        out = StreamErrors()
        for key in ("sq", "ab", "dist", "n", "k"):
            setattr(out, key, getattr(self, key) + getattr(other, key))
        out.mx, out.dist_max = max(self.mx, other.mx), max(self.dist_max, other.dist_max)
        return out
