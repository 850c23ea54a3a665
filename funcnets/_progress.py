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
``"plane"`` fit and the combinations of :func:`funcnets.select`.

Examples
--------
>>> from funcnets._progress import progress
>>> [k for k in progress(range(3), desc="demo", enabled=False)]
[0, 1, 2]
"""

import os

__all__ = ["progress", "ENV_VARIABLE", "DELAY"]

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
