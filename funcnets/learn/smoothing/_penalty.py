"""Roughness penalties of tensor-product models: the thin-plate energies, exactly.

For ``S(s, t) = sum_ij C_ij f_i(s) g_j(t)`` the thin-plate energy of order
``m`` over the parameter rectangle is a quadratic form in the coefficients ::

    J_m(S) = int int  sum_k binom(m, k) (d^m S / ds^k dt^(m-k))^2  ds dt  =  c^T P c,

    P = sum_k binom(m, k)  G(k)_s (x) G(m-k)_t,

with ``G(k)`` the Gram matrix of the k-th derivatives of a family
(:meth:`funcnets.bases.Basis.gram`, exact for B-splines) and ``c`` the
coefficients in natural order (``c[i * N + j] = C[i, j]``).  The binomial
weights make ``J_m`` the squared Frobenius norm of the m-th derivative tensor,
so it does not depend on how the axes are turned.  Its null space is the
polynomials of total degree below ``m``, which a penalized fit reproduces
exactly and which the data must determine:

- ``m = 2`` (``"thin-plate"``): the bending energy
  ``S_ss^2 + 2 S_st^2 + S_tt^2``; null space the planes ``a + b s + c t``
  (three points not on a line fix one).  Across a hole or beyond the data it
  continues the surface as flat as it can.
- ``m = 3`` (``"thin-plate-3"``): ``S_sss^2 + 3 S_sst^2 + 3 S_stt^2 +
  S_ttt^2``; null space the quadratics (six points not on a conic fix one);
  needs splines of degree >= 3.  It leaves curvature alone and charges only
  its change, so a smooth surface is fitted with less bias at the same
  noise; beyond the data it continues the curvature, so it extrapolates less
  tamely (docs/smoothing.md has the figures).

- ``"auto"`` (the default everywhere): with the weight chosen by GCV, both
  energies are tried, each at its own best weight, and the one with the
  lower GCV score is kept (:func:`funcnets.learn.smoothing.choose_roughness`):
  the same criterion that picks the weight, minimized over one more, discrete,
  choice.  Order 3 is a candidate only where both families have third
  derivatives, and only if the data determine its null space.  With a fixed
  weight (whose scale differs between the orders) ``"auto"`` is order 2.

This is the penalty that ``fit(penalty=...)`` puts on a tensor block and
``fit_surface(smoothing=...)`` puts on a surface (for a 3-D surface, on each
coordinate).

Examples
--------
>>> import numpy as np
>>> from funcnets.bases import BSpline
>>> f, g = BSpline(6, domain=(0, 1)), BSpline(5, domain=(0, 1))
>>> P = thin_plate_penalty(f, g)
>>> P.shape
(30, 30)

A plane costs nothing; a saddle ``s t`` costs ``2 * int int 1 = 2``:

>>> from scipy.interpolate import make_lsq_spline
>>> x = np.linspace(0, 1, 50)
>>> cs = make_lsq_spline(x, x, f.knots, 3).c       # coefficients of s
>>> ct = make_lsq_spline(x, x, g.knots, 3).c       # coefficients of t
>>> plane = (1 + 2 * cs[:, None] - ct[None, :]).ravel()
>>> saddle = (cs[:, None] * ct[None, :]).ravel()
>>> bool(abs(plane @ P @ plane) < 1e-9), bool(abs(saddle @ P @ saddle - 2) < 1e-9)
(True, True)

The third-order energy leaves the saddle alone too:

>>> P3 = thin_plate_penalty(f, g, order=3)
>>> bool(abs(saddle @ P3 @ saddle) < 1e-9)
True
"""

from collections import OrderedDict
from math import comb

import numpy as np
import scipy.sparse as sp

from ...errors import ParameterError

__all__ = ["penalty_matrix", "thin_plate_penalty", "tensor_penalties", "roughness_order",
           "check_tensor_roughness", "ROUGHNESS", "AUTO", "AUTO_ORDERS"]

#: The roughness penalties by name: the order ``m`` of the thin-plate energy.
ROUGHNESS = {"thin-plate": 2, "thin-plate-3": 3}

#: The name of the choice by GCV between the energies (module docstring), the default.
AUTO = "auto"

#: The orders ``"auto"`` chooses among, the fallback (and the fixed-weight energy) first.
AUTO_ORDERS = (2, 3)

_NAMES = {order: name for name, order in ROUGHNESS.items()}


def roughness_order(roughness, owner="fit_surface"):
    """The order ``m`` of a roughness penalty named in :data:`ROUGHNESS`; :data:`AUTO_ORDERS` for ``"auto"``.

    >>> roughness_order("thin-plate"), roughness_order("thin-plate-3"), roughness_order("auto")
    (2, 3, (2, 3))
    """
    if isinstance(roughness, str) and roughness == AUTO:
        return AUTO_ORDERS
    if isinstance(roughness, str) and roughness in ROUGHNESS:
        return ROUGHNESS[roughness]
    names = ", ".join(repr(name) for name in (AUTO, *ROUGHNESS))
    raise ParameterError(
        f"The 'roughness' parameter of {owner} must be one of {names}. Got {roughness!r} instead.")


def tensor_penalties(basis_s, basis_t, energy, weight="gcv"):
    """``{name: penalty matrix}``: the energies a tensor fit with this weight chooses among.

    ``energy`` is an order (one candidate) or :data:`AUTO_ORDERS`: then both
    orders when ``weight`` is ``"gcv"`` and both families have third
    derivatives, else order 2 alone.

    >>> from funcnets.bases import BSpline
    >>> cubic, quadratic = BSpline(6, domain=(0, 1)), BSpline(6, degree=2, domain=(0, 1))
    >>> list(tensor_penalties(cubic, cubic, AUTO_ORDERS))
    ['thin-plate', 'thin-plate-3']
    >>> list(tensor_penalties(cubic, cubic, AUTO_ORDERS, weight=0.1)), list(tensor_penalties(cubic, quadratic, AUTO_ORDERS))
    (['thin-plate'], ['thin-plate'])
    """
    if not isinstance(energy, tuple):
        return {_NAMES.get(energy, f"order {energy}"): thin_plate_penalty(basis_s, basis_t, energy)}
    first, *rest = energy
    out = {_NAMES[first]: thin_plate_penalty(basis_s, basis_t, first)}
    for m in rest if isinstance(weight, str) else ():
        try:
            out[_NAMES[m]] = thin_plate_penalty(basis_s, basis_t, m)
        except ParameterError:  # a family without m-th derivatives: not a candidate
            continue
    return out


def check_tensor_roughness(order, tensor_path, model):
    """Refuse a roughness other than the default where no tensor block takes the penalty.

    Only a tensor-product block's penalty is a thin-plate energy; the other
    models' penalties are their bases' own (:meth:`funcnets.bases.Basis.penalty`).

    >>> check_tensor_roughness(2, False, "additive")      # the default: nothing to check
    >>> try:
    ...     check_tensor_roughness(3, False, "additive")
    ... except ParameterError as err:
    ...     print(str(err).split(";")[0])
    The 'roughness' parameter of fit applies to tensor-product models fitted by least squares (method='lstsq')
    """
    if order not in (ROUGHNESS["thin-plate"], AUTO_ORDERS) and not tensor_path:
        raise ParameterError(
            "The 'roughness' parameter of fit applies to tensor-product models fitted by least "
            f"squares (method='lstsq'); '{model}' is not fitted that way here (its penalty, if "
            "any, is its bases' own). Leave roughness at 'auto' (or 'thin-plate').")


def thin_plate_penalty(basis_s, basis_t, order=2):
    """The ``(M N, M N)`` thin-plate energy matrix of order ``order`` (sparse CSR).

    Parameters
    ----------
    basis_s, basis_t : funcnets.bases.Basis
        The families in s (``M`` functions) and in t (``N``), with domains.
    order : int, 2 or more
        The order ``m`` of the derivatives in the energy (module docstring):
        2, the bending energy, or 3.  Both families must have nonzero
        ``order``-th derivatives (B-splines of degree >= ``order``).

    Raises
    ------
    ParameterError
        If ``order`` is below 2 or a family has no ``order``-th derivative.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 2:
        raise ParameterError(
            f"The 'order' parameter of thin_plate_penalty must be an integer >= 2. Got {order!r} instead.")
    key = _penalty_key(basis_s, basis_t, int(order))
    if key is None:
        return _build_thin_plate(basis_s, basis_t, int(order))
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    P = _CACHE[key] = _frozen(_build_thin_plate(basis_s, basis_t, int(order)))
    while len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return P


#: Penalties kept (the least recently used go first): a smoothing search, the foot-point
#: rounds of a surface fit and a size sweep ask for the same few knot vectors again and again.
_CACHE_SIZE = 32
_CACHE = OrderedDict()


def _penalty_key(basis_s, basis_t, order):
    """What the penalty depends on -- each family's kind, parameters, knots and domain -- or None.

    A family described by its :meth:`~funcnets.bases.Basis.to_dict` (B-splines: degree,
    knots, domain; polynomials: degree, domain) is keyed on it; one that holds
    expressions (:class:`~funcnets.bases.Custom`) or has no domain yet is not cached.
    """
    keys = []
    for basis in (basis_s, basis_t):
        if getattr(basis, "family", None) == "custom" or getattr(basis, "domain", None) is None:
            return None
        keys.append((type(basis).__qualname__, repr(basis.to_dict())))
    return (*keys, order)


def _frozen(P):
    """The cached matrix, read-only: a caller that changed it in place would change every later fit."""
    for array in (P.data, P.indices, P.indptr):
        array.flags.writeable = False
    return P


def _build_thin_plate(basis_s, basis_t, order):
    """:func:`thin_plate_penalty` without the cache."""
    G = [[sp.csr_array(_symmetric(b.gram(k))) for k in range(order + 1)] for b in (basis_s, basis_t)]
    for name, basis, grams in (("s", basis_s, G[0]), ("t", basis_t, G[1])):
        if grams[order].count_nonzero() == 0:
            raise ParameterError(
                f"The thin-plate energy of order {order} needs functions with a nonzero "
                f"derivative of order {order}; the {name}-direction family {basis!r} has none "
                f"(B-splines need degree >= {order}). Use a lower order (roughness='thin-plate') "
                "or a higher degree.")
    (gs, gt), m = G, order
    return sp.csr_array(sum(comb(m, k) * sp.kron(gs[k], gt[m - k]) for k in range(m + 1)))


def _symmetric(A):
    A = np.asarray(A, dtype=float)
    A = 0.5 * (A + A.T)
    A[np.abs(A) < 1e-15 * max(np.max(np.abs(A), initial=0.0), 1e-300)] = 0.0  # keep the band sparse
    return A


def penalty_matrix(blocks, n_columns, order=2):
    """Block-diagonal penalty of the function blocks of a linear form (constants unpenalized).

    For every learned function its basis' :meth:`~funcnets.bases.Basis.penalty`
    (the difference penalty of P-splines for B-splines, the integrated squared
    second derivative otherwise): the general learner's penalty.
    """
    P = np.zeros((n_columns, n_columns))
    for block in blocks:
        if block.basis is not None:
            P[block.columns, block.columns] = block.basis.penalty(order)
    return P
