"""B-spline basis on :class:`scipy.interpolate.BSpline` (sparse design matrices).

Terminology, stated once: ``degree`` is the polynomial degree of the pieces
(scipy's ``k``); the paper's "order" is ``degree + 1``.  A basis with
``n_basis`` functions of degree ``k`` has a knot vector ``t`` of length
``n_basis + k + 1``.

Knot placement (``knots=``):

- ``"uniform"`` (default): the clamped ("nonperiodic", in the paper's words)
  knot vector: ``k + 1`` copies of each end of the domain and
  ``n_basis - k - 1`` uniformly spaced interior knots;
- ``"quantile"``: clamped, with the interior knots at quantiles of the
  training values (every knot span then holds about the same number of data);
- an array: the full knot vector (length ``n_basis + degree + 1``) or only the
  interior knots (length ``n_basis - degree - 1``, clamped to the domain).

Beyond its domain ``[a, b]`` a B-spline function is continued by its tangent
line at the nearer end, ``f(x) = f(b) + (x - b) f'(b)`` (scikit-learn's
``SplineTransformer(extrapolation="linear")``): a model learned on training
values predicts points outside their range (a cross-validation fold's test
points) tamely, as a line.  The learned domain is the training values' range.

The design matrix is a ``scipy.sparse.csr_array`` with at most ``k + 1``
nonzeros per row (``BSpline.design_matrix``).  The roughness penalty is the
difference penalty of P-splines (Eilers & Marx 1996): ``D.T @ D`` with ``D``
the ``order``-th difference matrix of the coefficients.

Examples
--------
>>> import numpy as np
>>> from funcnets.bases import BSpline
>>> b = BSpline(6, degree=2, domain=(0.0, 1.0)).fitted(np.linspace(0, 1, 11))
>>> b.knots
array([0.  , 0.  , 0.  , 0.25, 0.5 , 0.75, 1.  , 1.  , 1.  ])
>>> m = b.design_matrix(np.array([0.0, 0.6]))
>>> type(m).__name__, m.shape
('csr_array', (2, 6))
>>> np.allclose(m.toarray().sum(axis=1), 1.0)      # partition of unity
True
"""

import numpy as np
import scipy.interpolate
import scipy.sparse
import sympy

from .._validation import MAX_BASIS, MAX_DEGREE, check_int
from ..errors import BasisError, DataError, NotFittedError, ParameterError
from .base import Basis

__all__ = ["BSpline"]

_SCIPY_ADVICE = (
    "Add data points in the unsupported knot intervals, remove or move knots, "
    "reduce the spline degree, or shrink the fitting domain."
)


class BSpline(Basis):
    """Clamped B-splines of a given degree.

    Parameters
    ----------
    n_basis : int >= degree + 1
        Number of basis functions (control points per direction in a surface).
    degree : int >= 0, default 3
        Polynomial degree of the pieces (cubic by default).
    knots : "uniform", "quantile" or array
        Knot placement, see the module docstring.
    domain : (a, b) or None
        Learned from the training values if None.
    """

    family = "bspline"
    requires_domain = True
    sparse_design = True
    extrapolates = False

    def __init__(self, n_basis, degree=3, knots="uniform", domain=None):
        self.degree = check_int(degree, "degree", "BSpline", minimum=0, limit=MAX_DEGREE)
        self._n_basis = check_int(n_basis, "n_basis", "BSpline", minimum=self.degree + 1, limit=MAX_BASIS)
        if isinstance(knots, str):
            if knots not in ("uniform", "quantile"):
                raise ParameterError(
                    "The 'knots' parameter of BSpline must be 'uniform', 'quantile' or an array "
                    f"of knots. Got {knots!r} instead."
                )
            self.knots_spec = knots
        else:
            self.knots_spec = self._check_knot_array(knots)
        super().__init__(domain)
        self.knots = None
        if isinstance(self.knots_spec, np.ndarray) and self.knots_spec.size == self.n_knots:
            self.knots = self.knots_spec.copy()
            self.domain = (float(self.knots[self.degree]), float(self.knots[self._n_basis]))
        elif self.domain is not None and not isinstance(self.knots_spec, str):
            self.knots = self._clamp(self.knots_spec)
        elif self.domain is not None and self.knots_spec == "uniform":
            self.knots = self._clamp(self._uniform_interior())

    @classmethod
    def example(cls):
        """A representative instance (used by the contract tests)."""
        return cls(7, degree=3)

    @property
    def n_basis(self):
        return self._n_basis

    @property
    def n_knots(self):
        """Length of the full knot vector, ``n_basis + degree + 1``."""
        return self._n_basis + self.degree + 1

    @property
    def is_fitted(self):
        return self.knots is not None

    def spline(self, coefficients):
        """Return the :class:`scipy.interpolate.BSpline` with these coefficients."""
        self._require_domain()
        return scipy.interpolate.BSpline(self.knots, np.asarray(coefficients, float), self.degree)

    def symbolic(self, x_symbol):
        self._require_domain()
        knots = [sympy.nsimplify(float(v)) for v in self.knots]
        return list(sympy.bspline_basis_set(self.degree, knots, x_symbol))

    def penalty(self, order=2):
        """Difference penalty ``D.T @ D`` (``D``: ``order``-th differences of the coefficients)."""
        order = check_int(order, "order", "BSpline", minimum=0)
        d = np.diff(np.eye(self._n_basis), n=order, axis=0)
        return d.T @ d

    def gram(self, order=0):
        """Exact Gram matrix of the ``order``-th derivatives, ``int B_j^(order) B_k^(order) dx``.

        Gauss-Legendre quadrature with ``degree + 1`` nodes on every knot span
        (exact: the integrand is a polynomial of degree ``2 (degree - order)``
        there).

        >>> import numpy as np
        >>> b = BSpline(4, degree=1, domain=(0, 3))     # hat functions on 0, 1, 2, 3
        >>> np.round(b.gram(0) * 6, 12)[1].tolist()     # the 1-D mass matrix of linear elements
        [1.0, 4.0, 1.0, 0.0]
        """
        order = check_int(order, "order", "BSpline", minimum=0)
        self._require_domain()
        if order > self.degree:
            return np.zeros((self._n_basis, self._n_basis))
        nodes, weights = np.polynomial.legendre.leggauss(self.degree + 1)
        breaks = np.unique(self.knots)
        lo, hi = breaks[:-1], breaks[1:]
        x = (0.5 * (hi - lo)[:, None] * nodes + 0.5 * (hi + lo)[:, None]).ravel()
        w = (0.5 * (hi - lo)[:, None] * weights).ravel()
        d = self.derivative_matrix(x, order)
        return (d.T * w) @ d

    def check_coverage(self, x):
        """Raise :class:`BasisError` if a basis function has no training value in its support.

        Such a function's column of the design matrix is zero, so its
        coefficient is not determined by the data (a smoothness penalty can
        still determine it).  The message names the empty knot spans.

        >>> import numpy as np
        >>> b = BSpline(5, degree=0, domain=(0.0, 1.0))
        >>> try:
        ...     b.check_coverage(np.array([0.0, 0.1, 0.3, 0.7, 0.9, 1.0]))
        ... except BasisError as err:
        ...     print(str(err).split(". ")[0])
        BSpline(n_basis=5, degree=0, knots='uniform') has no data in the knot spans [0.4, 0.6) of the domain [0, 1], so the coefficient of basis function 2 is not determined by the data
        """
        self.check_coverage_counts(self.coverage_counts(x))

    def coverage_counts(self, x):
        """The number of values of ``x`` in each knot span (index ``i``: ``[t_i, t_{i+1})``).

        >>> import numpy as np
        >>> BSpline(3, degree=1, domain=(0.0, 1.0)).coverage_counts(np.array([0.1, 0.2, 0.9]))
        array([0, 2, 1])
        """
        self._require_domain()
        x = np.asarray(x, dtype=float).ravel()
        t, k, n = self.knots, self.degree, self._n_basis
        inside = x[(x >= t[k]) & (x <= t[n])]
        spans = np.clip(np.searchsorted(t, inside, side="right") - 1, k, n - 1)
        return np.bincount(spans, minlength=n)

    def check_coverage_counts(self, counts):
        """:meth:`check_coverage` from the summed :meth:`coverage_counts` of the training values."""
        t, k, n = self.knots, self.degree, self._n_basis
        c = np.r_[0, np.cumsum(counts)]  # support of function j: spans max(j, k) .. min(j + k, n - 1)
        j = np.arange(n)
        support = c[np.minimum(j + k + 1, n)] - c[np.maximum(j, k)]
        missing = np.flatnonzero(support == 0)
        if missing.size == 0:
            return
        empty = [i for i in range(k, n) if counts[i] == 0 and t[i] < t[i + 1]]
        listed = ", ".join(f"[{t[i]:.4g}, {t[i + 1]:.4g})" for i in empty)
        which = ", ".join(str(j) for j in missing)
        plural = "s" if missing.size > 1 else ""
        raise BasisError(
            f"{self!r} has no data in the knot spans {listed} of the domain "
            f"[{t[k]:.4g}, {t[n]:.4g}], so the coefficient{plural} of basis function{plural} "
            f"{which} {'are' if plural else 'is'} not determined by the data. {_SCIPY_ADVICE} "
            "(A smoothness penalty, penalty='gcv', also determines them.)"
        )

    def to_dict(self):
        out = super().to_dict()
        if self.knots is not None:
            out["knots"] = [float(v) for v in self.knots]
        return out

    # -- hooks ------------------------------------------------------------------
    def _params(self):
        spec = self.knots_spec
        if isinstance(spec, np.ndarray):
            spec = [float(v) for v in spec]
        return {"n_basis": self._n_basis, "degree": self.degree, "knots": spec}

    def _learn(self, x):
        if self.knots is not None:
            return
        if isinstance(self.knots_spec, np.ndarray):
            self.knots = self._clamp(self.knots_spec)
        elif self.knots_spec == "uniform":
            self.knots = self._clamp(self._uniform_interior())
        else:
            self.knots = self._clamp(self._quantile_interior(x))

    def _design(self, x):
        x = np.require(x, dtype=float, requirements=["C", "A"])  # scipy needs aligned, contiguous x
        inner = self._clip(x)
        # extrapolate=True only skips scipy's own range test (done above, vectorized).
        matrix = scipy.interpolate.BSpline.design_matrix(inner, self.knots, self.degree, extrapolate=True)
        beyond = np.flatnonzero(inner != x)
        if beyond.size == 0:
            return matrix
        tangent = self._derivative(inner[beyond], 1) * (x - inner)[beyond, None]  # f(end) + (x - end) f'(end)
        rows, cols = np.nonzero(tangent)
        step = scipy.sparse.csr_array((tangent[rows, cols], (beyond[rows], cols)), shape=matrix.shape)
        return scipy.sparse.csr_array(matrix + step)

    def _derivative(self, x, order):
        inner = self._clip(x)
        eye = np.eye(self._n_basis)
        spline = scipy.interpolate.BSpline(self.knots, eye, self.degree, extrapolate=False)
        if order > self.degree:
            return np.zeros((x.size, self._n_basis))
        d = spline.derivative(order)(inner)
        if order > 1:
            d[inner != x] = 0.0  # the tangent line beyond the domain
        return d

    def _clip(self, x):
        """``x`` moved onto the domain: the ends, for values beyond them (see the tangent lines)."""
        return np.clip(x, self.knots[self.degree], self.knots[self._n_basis])

    def _require_domain(self):
        if self.knots is None:
            raise NotFittedError(
                f"{self!r} has no knots yet. Pass domain=(a, b) or call .fitted(x) with the "
                "training values first."
            )

    # -- knot vectors ------------------------------------------------------------
    def _uniform_interior(self):
        lo, hi = self.domain
        n_interior = self._n_basis - self.degree - 1
        return np.linspace(lo, hi, n_interior + 2)[1:-1]

    def _quantile_interior(self, x):
        lo, hi = self.domain
        x = np.asarray(x, float)
        x = x[(x >= lo) & (x <= hi)]
        n_interior = self._n_basis - self.degree - 1
        interior = np.quantile(x, np.linspace(0, 1, n_interior + 2)[1:-1])
        if n_interior and (np.any(np.diff(interior) <= 0) or interior[0] <= lo or interior[-1] >= hi):
            raise BasisError(
                f"{self!r} cannot place {n_interior} distinct interior knots at quantiles of "
                f"{x.size} training values (too many repeated values). Use knots='uniform' or "
                "fewer basis functions."
            )
        return interior

    def _clamp(self, interior):
        lo, hi = self.domain
        k = self.degree
        interior = np.asarray(interior, float)
        if interior.size and (interior[0] <= lo or interior[-1] >= hi):
            raise ParameterError(
                f"The 'knots' parameter of BSpline must hold interior knots strictly inside the "
                f"domain [{lo:g}, {hi:g}]. Got knots from {interior[0]:g} to {interior[-1]:g} instead."
            )
        return np.concatenate([np.full(k + 1, lo), interior, np.full(k + 1, hi)])

    def _check_knot_array(self, knots):
        try:
            arr = np.asarray(knots, dtype=float)
        except (TypeError, ValueError):
            arr = None
        full, interior = self.n_knots, self._n_basis - self.degree - 1
        if arr is None or arr.ndim != 1 or arr.size not in (full, interior):
            shape = None if arr is None else arr.shape
            raise ParameterError(
                f"The 'knots' parameter of BSpline must be 'uniform', 'quantile', a full knot "
                f"vector of length n_basis + degree + 1 = {full} or {interior} interior knots. "
                f"Got an array of shape {shape} instead."
            )
        if not np.all(np.isfinite(arr)) or np.any(np.diff(arr) < 0):
            raise ParameterError(
                "The 'knots' parameter of BSpline must be finite and non-decreasing. "
                "Got unsorted or non-finite knots instead."
            )
        if arr.size == full:
            k = self.degree
            if not arr[k] < arr[self._n_basis]:
                raise ParameterError(
                    "The 'knots' parameter of BSpline must span a non-empty domain "
                    f"t[degree] < t[n_basis]. Got t[{k}] = t[{self._n_basis}] = {arr[k]:g} instead."
                )
            mult = np.max(np.unique(arr[k + 1:self._n_basis], return_counts=True)[1], initial=0)
            if mult > k + 1:
                raise ParameterError(
                    f"The 'knots' parameter of BSpline must not repeat an interior knot more than "
                    f"degree + 1 = {k + 1} times. Got a knot repeated {mult} times instead."
                )
        return arr

    def _check_range(self, x):
        """DataError for values beyond the domain (the compiled kernels hold no tangent lines)."""
        lo, hi = float(self.knots[self.degree]), float(self.knots[self._n_basis])
        if x.size and (x.min() < lo or x.max() > hi):
            raise DataError(
                f"{self!r} is defined on [{lo:.6g}, {hi:.6g}] but got values in "
                f"[{x.min():.6g}, {x.max():.6g}]; a tensor-product fit takes no values beyond the "
                "domain: give the basis a wider domain=(a, b) when fitting."
            )

    @classmethod
    def _from_dict(cls, data):
        knots = data.get("knots", "uniform")
        return cls(data["n_basis"], data["degree"], knots=knots, domain=data.get("domain"))
