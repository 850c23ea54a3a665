"""Progress bars (tqdm) that can be turned off.

``progress(iterable, total=..., desc=..., enabled=True)`` wraps ``iterable``
in a tqdm bar on stderr.  It is silent when ``enabled`` is False, when the
environment variable ``FUNCNETS_PROGRESS`` is ``"0"``, or when stderr is not
a terminal (tqdm's own rule), so tests and logs stay clean.

Examples
--------
>>> from funcnets._progress import progress
>>> [k for k in progress(range(3), desc="demo", enabled=False)]
[0, 1, 2]
"""

import os

__all__ = ["progress", "ENV_VARIABLE"]

#: Set to "0" to silence every funcnets progress bar.
ENV_VARIABLE = "FUNCNETS_PROGRESS"


def progress(iterable, total=None, desc=None, enabled=True):
    """Return ``iterable`` wrapped in a progress bar, or unchanged when disabled."""
    if not enabled or os.environ.get(ENV_VARIABLE, "1") == "0":
        return iterable
    from tqdm.auto import tqdm  # imported on first use: in a notebook it inspects the widgets

    return tqdm(iterable, total=total, desc=desc, disable=None, leave=False)
