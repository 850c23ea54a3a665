"""Basis families for learning neural functions, and their registry.

Every family implements the :class:`Basis` contract (see ``base.py``):
``n_basis``, ``fitted(x)``, ``is_fitted``, ``design_matrix(x)``,
``symbolic(x_symbol)``, ``derivative_matrix(x, order)``, ``penalty(order)``
and ``to_dict()``.  :data:`FAMILIES` is the one explicit list of families;
:func:`from_dict` rebuilds a basis from ``to_dict()``.

Examples
--------
>>> from funcnets import bases
>>> b = bases.BSpline(6, degree=3, domain=(0.0, 1.0))
>>> bases.from_dict(b.to_dict()) == b
True
>>> sorted(bases.FAMILIES)
['bspline', 'custom', 'exponential', 'fourier', 'polynomial']
"""

from ..errors import FileFormatError
from .base import Basis
from .bspline import BSpline
from .custom import Custom
from .exponential import Exponential
from .fourier import Fourier
from .polynomial import Polynomial

__all__ = ["Basis", "Polynomial", "Fourier", "Exponential", "BSpline", "Custom", "FAMILIES", "from_dict"]

#: Registry: family key (``Basis.family``) -> class.
FAMILIES = {
    Polynomial.family: Polynomial,
    Fourier.family: Fourier,
    Exponential.family: Exponential,
    BSpline.family: BSpline,
    Custom.family: Custom,
}


def from_dict(data):
    """Rebuild a basis from :meth:`Basis.to_dict` output (domain and knots included)."""
    family = data.get("family") if isinstance(data, dict) else None
    if not isinstance(family, str) or family not in FAMILIES:
        family = data.get("family") if isinstance(data, dict) else data
        known = ", ".join(repr(k) for k in FAMILIES)
        raise FileFormatError(
            f"Cannot rebuild a basis from {family!r}: the 'family' entry must be one of {known}."
        )
    try:
        return FAMILIES[data["family"]]._from_dict(data)
    except (TypeError, KeyError) as err:
        raise FileFormatError(f"The basis description {sorted(data)} is incomplete: {err}.") from None
