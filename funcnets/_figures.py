"""The one saver of every picture funcnets draws (networks, surfaces, error tables), and the
one heat map of a table (:func:`heat_map`: surface selections and ``Selection.plot``).

:func:`save_figure` takes the format from the file name's suffix (no suffix:
PNG), refuses formats matplotlib cannot write with a
:class:`~funcnets.errors.ParameterError` that lists the ones it can, and
writes the file atomically (:func:`funcnets.files.atomic_open`, from ``funcnets._io``): an
interrupted save leaves the previous file, never a truncated picture.

Examples
--------
>>> picture_format("fig1.PNG"), picture_format("surface"), picture_format("out/table.svg")
('png', 'png', 'svg')
>>> picture_format("surface.bmpx")
Traceback (most recent call last):
...
funcnets.errors.ParameterError: Cannot write a picture in the format 'bmpx' (surface.bmpx). Use one of: ..., png, ... (as the file name's suffix; a name without a suffix is written as PNG).
"""

from pathlib import Path

import numpy as np

from .errors import ParameterError
from ._io import atomic_open

__all__ = ["picture_format", "save_figure", "supported_formats", "heat_map"]


def heat_map(ax, shown, rows, cols, texts, colours, *, cmap, fontsize, norm=None, aspect=None,
             colorbar=None):
    """Draw the table ``shown`` on ``ax``, one coloured cell an entry with its text written on it.

    ``rows`` and ``cols`` label the ticks; ``texts[i, j]`` (None: no text) is written in
    ``colours[i, j]``; ``colorbar`` holds the keywords of the colour bar beside it.  Returns
    the image.

    Examples
    --------
    >>> import numpy as np
    >>> from matplotlib.figure import Figure
    >>> ax = Figure().subplots()
    >>> values = np.array([[1.0, 2.0], [3.0, 4.0]])
    >>> texts = np.array([["1", "2"], ["3", None]], dtype=object)
    >>> image = heat_map(ax, values, [5, 6], [7, 8], texts, np.full((2, 2), "white"), cmap="viridis",
    ...                  fontsize=8)
    >>> len(ax.texts), len(ax.figure.axes)
    (3, 2)
    """
    image = ax.imshow(shown, cmap=cmap, norm=norm, aspect=aspect)
    ax.set_xticks(range(len(cols)), [str(v) for v in cols])
    ax.set_yticks(range(len(rows)), [str(v) for v in rows])
    for (i, j), text in np.ndenumerate(texts):
        if text is not None:
            ax.text(j, i, text, ha="center", va="center", fontsize=fontsize, color=colours[i, j])
    ax.figure.colorbar(image, ax=ax, **(colorbar or {}))
    return image


def supported_formats():
    """The picture formats (file-name suffixes without the dot) matplotlib can write, sorted."""
    from matplotlib.backend_bases import FigureCanvasBase

    return sorted(FigureCanvasBase.get_supported_filetypes())


def picture_format(path):
    """The format of the picture file ``path``: its suffix, lower case, or ``"png"`` when it has none.

    Parameters
    ----------
    path : str or os.PathLike
        The picture file to write.

    Returns
    -------
    str
        A format matplotlib can write (``"png"``, ``"svg"``, ``"pdf"``, ...).

    Raises
    ------
    ParameterError
        If the suffix names a format matplotlib cannot write; the message
        lists the formats it can.
    """
    path = Path(path)
    fmt = path.suffix[1:].lower() or "png"
    supported = supported_formats()
    if fmt not in supported:
        raise ParameterError(
            f"Cannot write a picture in the format {fmt!r} ({path.name}). Use one of: "
            f"{', '.join(supported)} (as the file name's suffix; a name without a suffix is "
            f"written as PNG)."
        )
    return fmt


def save_figure(fig, path, dpi, metadata=None):
    """Save the matplotlib figure ``fig`` to ``path`` atomically, in the format of its suffix.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The picture.
    path : str or os.PathLike
        Where to write it; the file is written under exactly this name (a
        name without a suffix holds a PNG picture).
    dpi : float
        Resolution of raster formats.
    metadata : dict of str, optional
        Text the file keeps beside the picture (matplotlib's ``savefig(metadata=)``:
        a PNG's text chunks, such as ``"Description"``).

    Raises
    ------
    ParameterError
        If the suffix names a format matplotlib cannot write (nothing is written).
    """
    fmt = picture_format(path)
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format=fmt, dpi=dpi, bbox_inches="tight", metadata=metadata)
