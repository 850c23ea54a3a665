"""Data sources: the chunks a learner reads its data through (:mod:`~funcnets.learn.sources.protocol`),
in memory, from files or iterables (:mod:`~funcnets.learn.sources.arrays`), or from Dask
blocks on a cluster (:mod:`~funcnets.learn.sources.blocks`; ``fit_distributed`` is in
:mod:`funcnets.learn.solvers.distributed`)."""

from .blocks import DaskSource, require_dask
from .protocol import WEIGHTS, ChunkSource, is_dask

__all__ = ["ChunkSource", "DaskSource", "WEIGHTS", "is_dask", "require_dask"]
