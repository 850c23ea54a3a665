"""The exceptions and warnings funcnets raises.

Every error funcnets raises on purpose is a :class:`FuncNetError`; the
subclasses say which stage refused the input.  Messages name the offending
unit, function, file or parameter and say how to fix it.

Examples
--------
>>> import funcnets as fn
>>> net = fn.Network("demo")
>>> x = net.input("x")
>>> try:
...     net.input("x")
... except fn.NetworkStructureError as err:
...     print(err)
The network 'demo' already has a unit named 'x'. Choose another name.
"""

__all__ = [
    "FuncNetError",
    "NetworkStructureError",
    "SimplificationError",
    "VerificationError",
    "DataError",
    "ParameterError",
    "BasisError",
    "FitError",
    "SingularSystemError",
    "ConstraintError",
    "NotFittedError",
    "NotMonotoneError",
    "FileFormatError",
    "FuncNetWarning",
    "UnusedInputWarning",
    "SmoothingWeightWarning",
    "SurfaceFitWarning",
    "ToleranceError",
    "ToleranceWarning",
]


class FuncNetError(Exception):
    """Base class of every error funcnets raises on purpose."""


class NetworkStructureError(FuncNetError, ValueError):
    """A network is malformed: a cycle, a dangling link, a wrong arity, a duplicate name."""


class SimplificationError(FuncNetError):
    """A theorem could not be applied to a network that it matched."""


class VerificationError(FuncNetError):
    """A simplification failed its symbolic or numeric check."""


class DataError(FuncNetError, ValueError):
    """Data are missing, non-finite, wrongly shaped or too few for the model."""


class ParameterError(FuncNetError, ValueError):
    """A parameter is out of range or of the wrong type.

    Messages follow one format: "The 'degree' parameter of BSpline must be an
    int >= 0. Got -1 instead."
    """


class BasisError(FuncNetError, ValueError):
    """A basis family cannot represent the data: knot spans without data, bad knots."""


class FitError(FuncNetError):
    """Learning failed."""


class ToleranceError(DataError):
    """A fit to a tolerance cannot meet it: the tolerance lies below the noise the data show, or
    meeting it would need more control points than the data determine
    (:mod:`funcnets.surface.tolerance`)."""


class SingularSystemError(FitError):
    """The learning system is singular or too ill-conditioned to trust."""


class ConstraintError(DataError, FitError):
    """Equality constraints on the coefficients cannot all hold (they contradict each other):
    bad data, and a fit that fails, so both a :class:`DataError` and a :class:`FitError`."""


class NotFittedError(FuncNetError, AttributeError):
    """A model was used for prediction before it was fitted."""


class NotMonotoneError(FitError, ValueError):
    """A learned function must be inverted but is not monotone on the requested range."""


class FileFormatError(FuncNetError, ValueError):
    """A file (network or model JSON, CSV, TXT, XYZ, NPY, PLY, LAS/LAZ) is malformed, truncated or of another kind."""


class FuncNetWarning(UserWarning):
    """Base class of funcnets' warnings.

    A warning that advises other arguments names them through ``advice``, a
    sequence of ``(argument, value)`` pairs filling the ``{0}``, ``{1}``, ...
    of ``message``: ``str(warning)`` writes them as Python arguments
    (``params='xy'``; a value None gives the bare name), :meth:`for_cli` as
    the ``funcnets`` command's options (``--params xy``), which are named
    after the arguments.

    >>> w = FuncNetWarning("Try {0} or a smaller {1}.", advice=[("smoothing", "gcv"), ("size", None)])
    >>> str(w), w.for_cli()
    ("Try smoothing='gcv' or a smaller size.", 'Try --smoothing gcv or a smaller --size.')
    """

    def __init__(self, message, advice=()):
        self.template, self.advice = message, tuple(advice)
        super().__init__(self._render(_as_argument) if self.advice else message)

    def for_cli(self):
        """The message with its advice written as command-line options."""
        return self._render(_as_option) if self.advice else str(self)

    def _render(self, write):
        return self.template.format(*(write(name, value) for name, value in self.advice))


def _as_argument(name, value):
    return name if value is None else f"{name}={value!r}"


def _as_option(name, value):
    flag = "--" + name.replace("_", "-")
    return flag if value is None else f"{flag} {value}"


def warn(warning):
    """Issue ``warning`` at the first frame outside the funcnets package: the user's call."""
    import os
    import sys
    import warnings

    root = os.path.dirname(os.path.abspath(__file__)) + os.sep
    frame, level = sys._getframe(1), 2
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(root):
        frame, level = frame.f_back, level + 1
    warnings.warn(warning, stacklevel=level)


class UnusedInputWarning(FuncNetWarning):
    """A network input feeds no neuron."""


class SmoothingWeightWarning(FuncNetWarning):
    """The weight GCV chose left the system too ill-conditioned; a larger searched weight was used."""


class SurfaceFitWarning(FuncNetWarning):
    """A fitted surface strays from its data: a control net far outside their bounding box, or errors
    of the order of their spread (:mod:`funcnets.surface.fit_check`)."""


class ToleranceWarning(FuncNetWarning):
    """A fit to a tolerance stopped at its limit of rounds or of size before meeting the tolerance;
    the best fit found is returned (:mod:`funcnets.surface.tolerance`)."""
