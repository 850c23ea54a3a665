"""BLAS threads chosen for the size of the problem (threadpoolctl).

OpenBLAS splits every factorization over all cores.  On the systems of a
surface fit -- a few hundred unknowns, factorized hundreds of times in a
selection -- the threads cost more than they save, and on a machine whose
cores are busy each call waits for a descheduled thread: on a loaded 2-core
machine one Cholesky factorization of 144 unknowns took 7.6 ms with two
threads and 0.08 ms with one, and ``funcnets fit-surface --select 4:12`` on
5000 points 16 s instead of 3.4 s.  :func:`blas_threads` therefore runs
systems of at most :data:`SMALL_SYSTEM` unknowns on one BLAS thread, and
leaves larger ones to the library's default (``OPENBLAS_NUM_THREADS`` and its
kin, as the user set them) -- except banded systems (the tensor-product fits
above 400 unknowns and the factorizations of a banded GCV search), which run
on one thread at any size (:func:`one_thread`).

Examples
--------
>>> import numpy as np
>>> with blas_threads(100):
...     float(np.linalg.cholesky(np.eye(3) * 4.0)[0, 0])
2.0
"""

import contextlib
import os

import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS is loaded before the controller looks for libraries)

from threadpoolctl import ThreadpoolController

__all__ = ["blas_threads", "one_thread", "cores", "SMALL_SYSTEM"]

#: Unknowns up to which a solve runs on one BLAS thread.
SMALL_SYSTEM = 1000

_controller = []  # the ThreadpoolController, made on first use (it scans the loaded libraries: about 1 ms)


def blas_threads(n_unknowns, banded=False):
    """A context in which BLAS uses one thread if ``n_unknowns <= SMALL_SYSTEM`` (else its default).

    ``banded``: the large systems are banded (a tensor-product fit: dense up to
    400 unknowns, banded above), so one thread at any size (:func:`one_thread`).
    """
    if n_unknowns > SMALL_SYSTEM and not banded:
        return contextlib.nullcontext()
    return one_thread()


def one_thread():
    """A context in which BLAS uses one thread, whatever the size.

    The banded factorizations of a GCV search (LAPACK's ``pbtrf`` on blocks of
    the bandwidth) gain nothing from threads and lose much on a busy machine:
    the 80 x 80 GCV fit of the Jacksboro DEM took 111 s with OpenBLAS' two
    threads on the loaded 2-core machine and 7 s with one.
    """
    if not _controller:
        _controller.append(ThreadpoolController())
    return _controller[0].limit(limits=1, user_api="blas")


def cores():
    """The cores this process may run on (its affinity where the platform tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        return os.cpu_count() or 1
