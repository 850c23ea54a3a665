"""The :class:`Basis` contract shared by every basis family.

A neural function learned by a functional network is written as a linear
combination of the functions of a chosen family (Castillo's Step 5),

    f(x) = sum_j a_j phi_j(x),    j = 0 .. n_basis - 1,

so that learning is linear in the coefficients ``a_j`` even when the network
is not.  A :class:`Basis` turns data into the columns ``phi_j(x)`` (its
*design matrix*), gives the same functions symbolically (sympy), their
derivatives and a smoothness penalty, and learns its domain (and, for
B-splines, its knots) from the training values so that prediction reuses
exactly the functions it was trained with.

The life cycle mirrors scikit-learn's estimators: a basis is built from
parameters only; :meth:`Basis.fitted` returns a *copy* whose domain is learned
from training values (idempotent when the domain is already set); the copy is
what is stored in a fitted network and used at prediction time.

Examples
--------
>>> import numpy as np
>>> from funcnets.bases import Polynomial
>>> basis = Polynomial(2).fitted(np.array([0.0, 0.5, 1.0]))
>>> basis.domain
(0.0, 1.0)
>>> basis.design_matrix(np.array([2.0]))
array([[1., 2., 4.]])
"""

import abc
import copy

import numpy as np

from ..errors import DataError, NotFittedError, ParameterError
from .._validation import check_int

__all__ = ["Basis"]

#: Gauss-Legendre nodes used to integrate derivative products for penalties.
_QUADRATURE_POINTS = 64


class Basis(abc.ABC):
    """Abstract family of basis functions ``phi_0 .. phi_{n_basis-1}`` of one variable.

    Subclasses implement :attr:`n_basis`, :meth:`_design`, :meth:`_derivative`,
    :meth:`symbolic` and :meth:`_params`; the base class provides validation,
    domain learning, :meth:`fitted`, :meth:`evaluate`, the generic
    second-derivative :meth:`penalty` and serialization.

    Parameters
    ----------
    domain : (float, float) or None
        The interval the basis is used on.  ``None`` means "learn it from the
        training values" (see :meth:`fitted`).
    """

    #: Registry key used by :func:`funcnets.bases.from_dict`.
    family = None
    #: Whether :meth:`design_matrix` needs a domain (Fourier, B-splines) or not.
    requires_domain = False
    #: Whether :meth:`design_matrix` returns a ``scipy.sparse.csr_array`` (B-splines: at most
    #: ``degree + 1`` nonzeros a row) rather than an ndarray.
    sparse_design = False
    #: Whether the basis functions continue their own form beyond the domain (polynomials,
    #: Fourier series, exponentials), rather than by their tangent lines at its ends (B-splines).
    extrapolates = True

    def __init__(self, domain=None):
        self.domain = _check_domain(domain, type(self).__name__)

    # -- contract -------------------------------------------------------
    @classmethod
    @abc.abstractmethod
    def example(cls):
        """A representative instance of the family (used by the contract tests)."""

    @property
    @abc.abstractmethod
    def n_basis(self):
        """Number of basis functions (columns of the design matrix)."""

    @property
    def is_fitted(self):
        """True once the domain is known (given or learned by :meth:`fitted`)."""
        return self.domain is not None

    def fitted(self, x):
        """Return a copy whose domain is learned from the training values ``x``.

        When the domain is already set the copy keeps it (idempotent), so a
        basis fitted once keeps its functions when refitted on other data.

        >>> import numpy as np
        >>> from funcnets.bases import Fourier
        >>> Fourier(1).fitted(np.array([2.0, 3.0, 5.0])).domain
        (2.0, 5.0)
        """
        new = copy.deepcopy(self)
        if new.domain is None:
            x = _as_values(x, type(self).__name__)
            lo, hi = float(np.min(x)), float(np.max(x))
            if not hi > lo:
                raise DataError(
                    f"{self!r} cannot learn its domain from training values that are all "
                    f"equal to {lo!r}. Give the basis a domain=(a, b) or use varied data."
                )
            new.domain = (lo, hi)
        elif not self.extrapolates:
            new._check_training_range(x)
        new._learn(x)
        return new

    def _check_training_range(self, x):
        """Training values beyond a given domain are refused where the basis continues by tangent lines.

        Those lines are for predicting a little beyond the training range (a
        cross-validation fold's test points); a fit whose own data lie beyond the
        domain it was given would be a fit of lines, not of the basis.
        """
        x = _as_values(x, type(self).__name__)
        lo, hi = self.domain
        if x.size and (np.min(x) < lo or np.max(x) > hi):
            raise DataError(
                f"{self!r} is defined on [{lo:.6g}, {hi:.6g}] but the training values reach "
                f"[{float(np.min(x)):.6g}, {float(np.max(x)):.6g}]. Give the basis a domain=(a, b) "
                "that holds the training data, or none (it is then learned from them).")

    def design_matrix(self, x):
        """Return the ``(len(x), n_basis)`` matrix ``phi_j(x_i)``.

        An ndarray, or a ``scipy.sparse.csr_array`` for the families with
        :attr:`sparse_design` (:class:`~funcnets.bases.BSpline`); see
        :meth:`dense_design_matrix`.
        """
        x = _as_values(x, type(self).__name__)
        self._require_domain()
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is checked just below
            matrix = self._design(x)
        values = matrix.data if hasattr(matrix, "toarray") else matrix
        if not np.all(np.isfinite(values)):
            raise DataError(
                f"{self!r} overflows on values in [{np.min(x):.3g}, {np.max(x):.3g}]: its design "
                f"matrix is not finite there. Rescale the data (e.g. to [0, 1] or [-1, 1])."
            )
        return matrix

    def dense_design_matrix(self, x):
        """:meth:`design_matrix` as an ndarray, whatever the family.

        >>> import numpy as np
        >>> from funcnets.bases import BSpline
        >>> BSpline(4, degree=1, domain=(0.0, 1.0)).dense_design_matrix(np.array([0.0]))
        array([[1., 0., 0., 0.]])
        """
        matrix = self.design_matrix(x)
        return matrix.toarray() if self.sparse_design else matrix

    def check_coverage(self, x):
        """Raise :class:`~funcnets.errors.BasisError` if a basis function has no training value where it is nonzero.

        Such a function's column of the design matrix is zero on the data, so
        the data do not determine its coefficient.  The default: the functions
        are nonzero almost everywhere, there is nothing to check (B-splines
        name their empty knot spans).  The same as
        ``check_coverage_counts(coverage_counts(x))``.
        """
        self.check_coverage_counts(self.coverage_counts(x))

    def coverage_counts(self, x):
        """What :meth:`check_coverage` counts of the values ``x``, summable over chunks of them.

        ``None`` (the default) when there is nothing to count; an int array
        for B-splines (the values in each knot span).  A streamed fit adds the
        counts of its chunks and calls :meth:`check_coverage_counts` once.
        """
        return None

    def check_coverage_counts(self, counts):
        """:meth:`check_coverage` from the (summed) :meth:`coverage_counts` of the training values."""
        return None

    def derivative_matrix(self, x, order=1):
        """Return the ``(len(x), n_basis)`` matrix of ``d^order phi_j / dx^order`` at ``x``."""
        order = _check_order(order, type(self).__name__)
        x = _as_values(x, type(self).__name__)
        self._require_domain()
        if order == 0:
            matrix = self._design(x)
            return matrix.toarray() if hasattr(matrix, "toarray") else matrix
        return self._derivative(x, order)

    def evaluate(self, coefficients, x):
        """Evaluate ``sum_j coefficients[j] phi_j(x)`` (coefficients may be ``(n_basis, d)``)."""
        coefficients = np.asarray(coefficients, dtype=float)
        if coefficients.shape[:1] != (self.n_basis,):
            raise ParameterError(
                f"The 'coefficients' parameter of {self!r} must have {self.n_basis} rows. "
                f"Got shape {coefficients.shape} instead."
            )
        return self.design_matrix(x) @ coefficients

    @abc.abstractmethod
    def symbolic(self, x_symbol):
        """Return the basis functions as a list of sympy expressions in ``x_symbol``."""

    def penalty(self, order=2):
        """Return the ``(n_basis, n_basis)`` roughness penalty matrix.

        The generic penalty is the Gram matrix of the ``order``-th derivatives
        (:meth:`gram`), so that ``a @ K @ a = int f^(order)(x)^2 dx``.
        B-splines override it with the difference penalty of P-splines.
        """
        return self.gram(order)

    def gram(self, order=0):
        """Return the Gram matrix of the ``order``-th derivatives over the domain.

        ``K_jk = int phi_j^(order)(x) phi_k^(order)(x) dx``, computed by
        Gauss-Legendre quadrature (exact for polynomials up to degree 127);
        B-splines integrate exactly span by span.  Thin-plate smoothing of
        tensor-product surfaces is built from these
        (:func:`funcnets.learn.roughness.thin_plate_penalty`).
        """
        order = _check_order(order, type(self).__name__)
        self._require_domain()
        nodes, weights = np.polynomial.legendre.leggauss(_QUADRATURE_POINTS)
        lo, hi = self.domain
        x = 0.5 * (hi - lo) * nodes + 0.5 * (hi + lo)
        d = self.derivative_matrix(x, order)
        return (d.T * (0.5 * (hi - lo) * weights)) @ d

    def to_dict(self):
        """Return a JSON-ready dict; :func:`funcnets.bases.from_dict` rebuilds the basis."""
        out = {"family": self.family, **self._params()}
        out["domain"] = None if self.domain is None else [float(v) for v in self.domain]
        return out

    @classmethod
    def _from_dict(cls, data):
        return cls(**{k: v for k, v in data.items() if k != "family"})

    # -- hooks for subclasses ---------------------------------------------
    @abc.abstractmethod
    def _params(self):
        """Constructor parameters (JSON-ready) other than ``domain``."""

    @abc.abstractmethod
    def _design(self, x):
        """Design matrix at validated 1-D values ``x``."""

    @abc.abstractmethod
    def _derivative(self, x, order):
        """Dense matrix of ``order``-th derivatives (order >= 1)."""

    def _learn(self, x):
        """Learn more state (knots) from training values; the domain is already set."""

    def _require_domain(self):
        if self.requires_domain and self.domain is None:
            raise NotFittedError(
                f"{self!r} has no domain yet. Pass domain=(a, b) or call .fitted(x) "
                "with the training values first."
            )

    def __repr__(self):
        params = ", ".join(f"{k}={v!r}" for k, v in self._params().items())
        return f"{type(self).__name__}({params})"

    def __eq__(self, other):
        return type(self) is type(other) and self.to_dict() == other.to_dict()

    __hash__ = None


def _check_domain(domain, owner):
    if domain is None:
        return None
    try:
        lo, hi = (float(v) for v in domain)
    except (TypeError, ValueError):
        raise ParameterError(
            f"The 'domain' parameter of {owner} must be a pair (a, b) of floats with a < b "
            f"or None. Got {domain!r} instead."
        ) from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ParameterError(
            f"The 'domain' parameter of {owner} must be a pair (a, b) of finite floats with "
            f"a < b or None. Got {domain!r} instead."
        )
    return (lo, hi)


def _check_order(order, owner):
    return check_int(order, "order", owner, minimum=0)


def _as_values(x, owner):
    """Return ``x`` as a finite 1-D float array, or raise DataError naming its shape."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1:
        raise DataError(
            f"{owner} evaluates a function of one variable and needs a 1-D array of "
            f"values. Got an array of shape {arr.shape} instead."
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise DataError(
            f"{owner} got {bad} non-finite value(s) (NaN or inf) among {arr.size}. "
            "Remove or impute them before fitting or predicting."
        )
    return arr
