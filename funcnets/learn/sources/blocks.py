"""The Dask source: aligned row blocks of dask arrays, whose passes run as dask tasks.

Each pass of :meth:`DaskSource.reduce` is one task per block and a tree of
additions of the partial sums (:mod:`funcnets.learn.solvers.distributed`).
Dask is imported only when a dask array is fitted.
"""

import functools
import operator
import pickle

import numpy as np

from ..._progress import progress
from ...errors import DataError, ParameterError
from .protocol import WEIGHTS, ChunkSource, aligned_rows, is_dask

__all__ = ["DaskSource", "require_dask", "is_dask", "npy_array"]


def require_dask():
    """Import dask (and dask.array), or raise ParameterError saying which extra to install."""
    try:
        import dask
        import dask.array
    except ImportError:
        raise ParameterError(
            "Fitting on a Dask cluster needs dask: pip install 'funcnets[distributed]'.") from None
    return dask


class DaskSource(ChunkSource):
    """Aligned row blocks of dask arrays; passes run as dask tasks and tree reductions.

    Parameters
    ----------
    columns : dict name -> dask array or ndarray
        Equal first dimensions; numpy arrays are wrapped and chunked like the
        first dask array.
    weights : dask array or ndarray, optional
    chunk_rows : int, optional
        Rows per block (default: the first dask array's chunks).
    client : dask.distributed.Client, optional
    """

    def __init__(self, columns, weights=None, chunk_rows=None, client=None, *, blocks=None):
        self.client = client
        if blocks is not None:
            self.blocks = blocks
        else:
            self.blocks = _aligned_blocks(dict(columns), weights, chunk_rows)
        self.n_chunks = len(self.blocks)

    def chunks(self):
        for block in self.blocks:
            yield block.compute() if self.client is None else self.client.compute(block).result()

    def reduce(self, func, desc="pass"):
        """The sum of ``func(block)`` over the blocks: one task per block, a tree of additions.

        A progress bar counts the blocks done (on the cluster, or on dask's
        local scheduler), as the local passes of :mod:`funcnets.learn.chunked` do.
        """
        dask = require_dask()
        if not self.blocks:
            raise DataError("The streamed data hold no chunks.")
        shared = _shared(func)
        leaves = [dask.delayed(_call, pure=True)(shared, block) for block in self.blocks]
        client = self.client if self.client is not None else _default_client()
        if client is not None:
            futures = client.compute(leaves)
            root = _tree(futures, lambda a, b: client.submit(operator.add, a, b, pure=True))
            from distributed import as_completed

            for _ in progress(as_completed(futures), total=len(futures), desc=desc):
                pass
            return root.result()
        root = _tree(leaves, lambda a, b: dask.delayed(operator.add, pure=True)(a, b))
        with _LocalBar(len(leaves), desc):
            return root.compute()

    def mapped(self, func, persist=False):
        """A source of ``func(block)`` blocks; ``persist`` keeps them in the workers' memory."""
        dask = require_dask()
        shared = _shared(func)
        blocks = [dask.delayed(_call, pure=True)(shared, block) for block in self.blocks]
        if persist:
            blocks = list(self.client.persist(blocks) if self.client is not None else dask.persist(*blocks))
        return DaskSource(None, client=self.client, blocks=blocks)


def _tree(parts, add):
    """The pairwise tree of additions over ``parts`` (level by level), its root."""
    parts = list(parts)
    while len(parts) > 1:
        pairs = [add(a, b) for a, b in zip(parts[::2], parts[1::2])]
        parts = pairs + (parts[-1:] if len(parts) % 2 else [])
    return parts[0]


def _default_client():
    """The running ``dask.distributed`` client, or None (dask's local scheduler)."""
    try:
        from distributed import default_client
    except ImportError:
        return None
    try:
        return default_client()
    except ValueError:
        return None


class _LocalBar:
    """A progress bar over the per-block tasks of dask's local scheduler (a dask callback)."""

    def __init__(self, total, desc):
        self.bar = progress(range(total), total=total, desc=desc)
        self.callback = None

    def __enter__(self):
        update = getattr(self.bar, "update", None)
        if update is not None:
            from dask.callbacks import Callback

            def posttask(key, result, dsk, state, worker_id):
                if _key_name(key).startswith("_call"):
                    update(1)

            self.callback = Callback(posttask=posttask)
            self.callback.__enter__()
        return self

    def __exit__(self, *exc):
        if self.callback is not None:
            self.callback.__exit__(*exc)
            self.bar.close()
        return False


def _key_name(key):
    return str(key[0] if isinstance(key, tuple) else key)


def _shared(func):
    """The per-block function as one pickle in the graph (protocol 4: arrays come back aligned)."""
    dask = require_dask()
    return dask.delayed(pickle.dumps(func, protocol=4), pure=True, traverse=False)


@functools.lru_cache(maxsize=8)
def _loaded(payload):
    return pickle.loads(payload)


def _call(payload, block):
    return _loaded(payload)(_aligned(block))


def _aligned(block):
    """The block's arrays C-contiguous and aligned (scipy's B-spline kernels need both).

    Arrays that dask deserializes from a message may sit at unaligned offsets of its
    buffer; ``BSpline.design_matrix`` then fails with "Expected a 1-dim C contiguous
    array of dtype = 12".  (The functions travel as protocol-4 pickles, whose arrays
    are copied out of the message, for the same reason.)
    """
    return {k: np.require(v, dtype=np.float64, requirements=["C", "A"]) if isinstance(v, np.ndarray)
            else v for k, v in block.items()}


def _block(names, *arrays):
    return {name: np.asarray(a, dtype=float) for name, a in zip(names, arrays)}


def _aligned_blocks(columns, weights, chunk_rows):
    dask = require_dask()
    import dask.array as da

    if weights is not None:
        columns[WEIGHTS] = weights
    lead = next((v for v in columns.values() if is_dask(v)), None)
    if lead is None:
        raise DataError("A DaskSource needs at least one dask array.")
    rows = int(chunk_rows) if chunk_rows else lead.chunks[0]
    aligned_rows(columns)
    arrays = {}
    for name, value in columns.items():
        arr = value if is_dask(value) else da.from_array(np.asarray(value, dtype=float))
        arrays[name] = arr.rechunk((rows,) + (-1,) * (arr.ndim - 1))
    names = list(arrays)
    delayed = [arrays[n].to_delayed().ravel() for n in names]
    return [dask.delayed(_block, pure=True)(names, *parts) for parts in zip(*delayed)]


def npy_array(paths, chunk_rows=None):
    """A dask array of the rows of ``.npy`` files, read by the workers (memory-mapped).

    ``paths``: one file or a list of files of equal column counts, each
    split into blocks of ``chunk_rows`` rows (default: one block per file).
    Only the headers are read here; the workers open the files, so the files
    must lie on storage the workers see under the same paths.

    >>> import os, tempfile
    >>> import numpy as np
    >>> folder = tempfile.mkdtemp()
    >>> for k in range(3):
    ...     np.save(os.path.join(folder, f"part{k}.npy"), np.full((4, 3), float(k)))
    >>> arr = npy_array(sorted(os.path.join(folder, f) for f in os.listdir(folder)), chunk_rows=2)
    >>> arr.shape, arr.numblocks, float(arr.sum().compute())
    ((12, 3), (6, 1), 36.0)
    """
    dask = require_dask()
    import dask.array as da

    paths = [paths] if isinstance(paths, (str, bytes)) or hasattr(paths, "__fspath__") else list(paths)
    pieces = []
    for path in paths:
        header = np.load(path, mmap_mode="r")
        n, rest = header.shape[0], header.shape[1:]
        step = int(chunk_rows or max(n, 1))
        for lo in range(0, n, step):
            hi = min(n, lo + step)
            task = dask.delayed(_npy_rows, pure=True)(str(path), lo, hi)
            pieces.append(da.from_delayed(task, shape=(hi - lo, *rest), dtype=np.float64))
    if not pieces:
        raise DataError(f"The files {paths} hold no rows.")
    return da.concatenate(pieces, axis=0)


def _npy_rows(path, lo, hi):
    return np.array(np.load(path, mmap_mode="r")[lo:hi], dtype=np.float64)
