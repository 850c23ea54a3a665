"""Progress bars (tqdm) that can be turned off.

``progress(iterable, total=..., desc=..., enabled=True)`` wraps ``iterable``
in a tqdm bar on stderr.  The bar appears once the run has taken
:data:`DELAY` seconds (a quick fit shows none).  It is silent when
``enabled`` is False, when the environment variable ``FUNCNETS_PROGRESS`` is
``"0"`` (the command's ``funcnets --no-progress`` sets it), or when stderr is
not a terminal (tqdm's own rule), so tests, pipes and logs stay clean.

The bars: the passes over streamed points (:mod:`funcnets.surface.stream`,
:mod:`funcnets.learn.sources`), the sizes of a surface selection
(:func:`funcnets.surface.select_surface`), the foot-point rounds of a
``"plane"`` fit, the combinations of :func:`funcnets.select`, and the
factorizations of a banded GCV search (:func:`counter`: a count without a
total, :func:`funcnets.learn.smoothing.choose_weight`).

Examples
--------
>>> from funcnets._progress import progress
>>> [k for k in progress(range(3), desc="demo", enabled=False)]
[0, 1, 2]
"""

import contextlib
import os

__all__ = ["progress", "counter", "ENV_VARIABLE", "DELAY"]

#: Set to "0" to silence every funcnets progress bar.
ENV_VARIABLE = "FUNCNETS_PROGRESS"
#: Seconds a run takes before its bar appears.
DELAY = 1.0


def progress(iterable, total=None, desc=None, enabled=True):
    """Return ``iterable`` wrapped in a progress bar, or unchanged when disabled."""
    if not enabled or os.environ.get(ENV_VARIABLE, "1") == "0":
        return iterable
    from tqdm.auto import tqdm  # imported on first use: in a notebook it inspects the widgets

    return tqdm(iterable, total=total, desc=desc, disable=None, leave=False, delay=DELAY)


@contextlib.contextmanager
def counter(desc, enabled=True):
    """A context giving ``tick()``, which advances a bar without a total by one step.

    For loops whose length is not known in advance (the trial weights of a
    search).  The same rules as :func:`progress`: after :data:`DELAY` seconds,
    silent when disabled, under ``FUNCNETS_PROGRESS=0`` or off a terminal.

    >>> with counter("demo", enabled=False) as tick:
    ...     tick()
    """
    if not enabled or os.environ.get(ENV_VARIABLE, "1") == "0":
        yield lambda: None
        return
    from tqdm.auto import tqdm

    bar = tqdm(total=None, desc=desc, disable=None, leave=False, delay=DELAY)
    try:
        yield lambda: bar.update(1)
    finally:
        bar.close()
