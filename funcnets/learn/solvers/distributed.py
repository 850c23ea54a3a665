"""Fitting on a Dask cluster: per-chunk partial sums on the workers, one solve on the client.

The streamed fit (:mod:`funcnets.learn.chunked`) needs the data only through
sums over chunks of samples -- the scan (ranges, counts), the normal
equations, the refinement gradient and the error sums.  On dask arrays each
of those passes becomes one task per block, run on the workers next to the
data, and a tree reduction of the partial sums (pairs added level by level,
so no worker receives more than two partial results at a time).  The client
receives only the reduced sums (``p x p`` at most) and solves once; nothing
of size ``n`` is gathered.

Dask is an optional extra (``pip install 'funcnets[distributed]'``) and is
imported only when a dask array is fitted.  ``client=`` (a
``dask.distributed.Client``) picks the cluster; without it the current dask
scheduler is used (the default client when one is running, else dask's
local threads).

Examples
--------
>>> import numpy as np
>>> import dask.array as da
>>> import funcnets as fn
>>> from funcnets.bases import Polynomial
>>> rng = np.random.default_rng(0)
>>> x1, x2 = rng.random((2, 4000))
>>> z = np.exp(x1) + x2**2
>>> lazy = {"x_1": da.from_array(x1, chunks=1000), "x_2": da.from_array(x2, chunks=1000),
...         "z": da.from_array(z, chunks=1000)}
>>> model = fn.models.additive(2)
>>> fitted = fit_distributed(model, lazy, Polynomial(6), constraints=["f_2(0)"])
>>> direct = fn.fit(model, {"x_1": x1, "x_2": x2, "z": z}, Polynomial(6), constraints=["f_2(0)"])
>>> bool(np.allclose(fitted.coefficients("f_1"), direct.coefficients("f_1"), atol=1e-10))
True
>>> fitted.diagnostics["n_chunks"]
4
"""

from ._fit import fit_streamed
from ..sources.blocks import DaskSource, npy_array, require_dask  # noqa: F401  (npy_array: its old home)

__all__ = ["fit_distributed", "DaskSource", "npy_array", "require_dask"]


def fit_distributed(network, data, bases, *, client=None, chunk_rows=None, **options):
    """:func:`funcnets.fit` on dask arrays, computed on a Dask cluster.

    Parameters
    ----------
    network, bases
        As for :func:`funcnets.fit`.
    data : dict name -> dask array (or DaskSource)
        One row per sample; numpy arrays among them are chunked like the
        first dask array.  Blocks along the first axis are the chunks.
    client : dask.distributed.Client, optional
        The cluster; default: the current dask scheduler.
    chunk_rows : int, optional
        Rechunk the arrays to this many rows per block first.
    **options
        ``penalty``, ``constraints``, ``weights`` (a dask or numpy array),
        ``max_condition``: as for :func:`funcnets.fit` (least squares only).

    Returns
    -------
    FittedNetwork
    """
    weights = options.pop("weights", None)
    source = data if isinstance(data, DaskSource) else DaskSource(data, weights, chunk_rows, client)
    return fit_streamed(network, source, bases, **options)
