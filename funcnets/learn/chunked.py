"""The streamed fit's old home, split into :mod:`funcnets.learn.sources` (the chunk sources,
:mod:`~funcnets.learn.sources.arrays`) and :mod:`funcnets.learn.solvers.streamed` (a learner's
passes over them); :func:`fit_streamed` is :func:`funcnets.fit` on a source."""

from .solvers._fit import fit_streamed
from .solvers.streamed import *  # noqa: F401,F403
from .solvers.streamed import __all__ as _streamed

__all__ = ["fit_streamed", *_streamed]
