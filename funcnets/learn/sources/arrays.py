"""In-memory, memory-mapped and iterable chunk sources, and how fit recognizes streamed data.

:func:`as_source` turns the ``data`` of :func:`funcnets.fit` into a
:class:`~funcnets.learn.sources.protocol.ChunkSource`: arrays (memory-mapped
or not) are read :data:`CHUNK_ROWS` rows at a time, a list of chunk dicts or a
function returning a fresh iterable of them one chunk at a time, dask arrays
block by block (:class:`~funcnets.learn.sources.blocks.DaskSource`).  The
checked arrays of an in-memory fit are its one chunk: the linear-form learner
runs the same steps on them and keeps their rows
(:class:`~funcnets.learn.solvers.learners.InMemory`).
"""

import numpy as np

from ...errors import DataError, ParameterError
from .blocks import DaskSource, is_dask
from .protocol import WEIGHTS, ChunkSource, aligned_rows, float_array

__all__ = ["CHUNK_ROWS", "is_streamed", "as_source", "ArraySource", "IterableSource"]

#: Rows per chunk read from an array source (6 MB of x, y, z; a few hundred MB of work arrays).
CHUNK_ROWS = 1 << 18


# ------------------------------------------------------------------- recognizing input
def is_streamed(data):
    """True when ``data`` should be fitted chunk by chunk instead of in memory.

    A :class:`ChunkSource`, a list / tuple / function of chunks, or a dict
    holding a memory-mapped or dask array.

    >>> import numpy as np
    >>> is_streamed({"x": np.zeros(3)}), is_streamed([{"x": np.zeros(3)}])
    (False, True)
    """
    if isinstance(data, ChunkSource) or callable(data):
        return True
    if isinstance(data, (list, tuple)):
        return bool(data) and all(isinstance(c, dict) for c in data)
    if isinstance(data, dict):
        return any(isinstance(v, np.memmap) or is_dask(v) for v in data.values())
    return False


def as_source(data, weights=None, chunk_rows=None):
    """The :class:`ChunkSource` of streamed ``data`` (see the module docstring)."""
    if isinstance(data, ChunkSource):
        if weights is not None:
            raise ParameterError(
                "The 'weights' parameter of fit must be None for a ChunkSource: give every chunk "
                f"its weights under the key {WEIGHTS!r}.")
        return data
    if isinstance(data, dict) and any(is_dask(v) for v in data.values()):
        return DaskSource(data, weights, chunk_rows)
    if isinstance(data, dict):
        return ArraySource(data, weights, chunk_rows)
    if isinstance(data, (list, tuple)) or callable(data) or hasattr(data, "__next__"):
        return IterableSource(data, weights)
    raise DataError(
        "Streamed data must be a dict of (memory-mapped) arrays, a list of chunk dicts or a "
        f"function returning an iterable of chunk dicts. Got {type(data).__name__} instead.")


# ------------------------------------------------------------------------- sources
class ArraySource(ChunkSource):
    """Chunks of ``chunk_rows`` rows of a dict of equal-length arrays (memory-mapped or not).

    >>> import numpy as np
    >>> src = ArraySource({"x": np.arange(5.0)}, chunk_rows=2)
    >>> [c["x"].tolist() for c in src.chunks()]
    [[0.0, 1.0], [2.0, 3.0], [4.0]]
    """

    def __init__(self, columns, weights=None, chunk_rows=None):
        self.columns = dict(columns)
        if weights is not None:
            self.columns[WEIGHTS] = weights
        self.n_rows = aligned_rows(self.columns)
        self.chunk_rows = int(chunk_rows or CHUNK_ROWS)
        self.n_chunks = max(1, -(-self.n_rows // self.chunk_rows))

    def chunks(self):
        for lo in range(0, max(self.n_rows, 1), self.chunk_rows):
            yield {k: float_array(v[lo:lo + self.chunk_rows], k) for k, v in self.columns.items()}


class IterableSource(ChunkSource):
    """Chunks from a list of dicts or from a function returning a fresh iterable of them.

    ``weights``: None, or a list (or function) of weight arrays, one per chunk.
    """

    def __init__(self, chunks, weights=None):
        self.factory, self.weights = _factory(chunks, "data"), _factory(weights, "weights")
        self.n_chunks = len(chunks) if isinstance(chunks, (list, tuple)) else None

    def chunks(self):
        weights = iter(self.weights()) if self.weights is not None else None
        for k, chunk in enumerate(self.factory()):
            if not isinstance(chunk, dict):
                raise DataError(f"Chunk {k} of the streamed data must be a dict name -> array. "
                                f"Got {type(chunk).__name__} instead.")
            out = {name: float_array(v, name) for name, v in chunk.items()}
            if weights is not None:
                out[WEIGHTS] = float_array(next(weights), WEIGHTS)
            yield out


def _factory(chunks, what):
    if chunks is None:
        return None
    if isinstance(chunks, (list, tuple)):
        return lambda: chunks
    if callable(chunks):
        return chunks
    raise DataError(
        f"Streamed {what} must be a list of chunks or a function returning a fresh iterable of "
        f"chunks (every pass over the data reads them again; a generator can be read only once). "
        f"Got {type(chunks).__name__} instead.")
