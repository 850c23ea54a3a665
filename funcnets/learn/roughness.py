"""Roughness penalties of tensor-product models: the thin-plate energy, exactly.

For ``S(s, t) = sum_ij C_ij f_i(s) g_j(t)`` the thin-plate bending energy over
the parameter rectangle is a quadratic form in the coefficients ::

    J(S) = int int  S_ss^2 + 2 S_st^2 + S_tt^2  ds dt  =  c^T P c,

    P = G2_s (x) G0_t  +  2 G1_s (x) G1_t  +  G0_s (x) G2_t,

with ``Gk`` the Gram matrices of the k-th derivatives of each family
(:meth:`funcnets.bases.Basis.gram`, exact for B-splines) and ``c`` the
coefficients in natural order (``c[i * N + j] = C[i, j]``).  Its null space
is the planes ``a + b s + c t`` (for degrees >= 1 in both directions), which a
penalized fit therefore reproduces exactly.  This is the penalty that
``fit(penalty=...)`` puts on a tensor block and ``fit_surface(smoothing=...)``
puts on a surface (for a 3-D surface, on each coordinate).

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
"""

import numpy as np
import scipy.sparse as sp

__all__ = ["thin_plate_penalty"]


def thin_plate_penalty(basis_s, basis_t):
    """The ``(M N, M N)`` thin-plate energy matrix of two fitted 1-D bases (sparse CSR).

    Parameters
    ----------
    basis_s, basis_t : funcnets.bases.Basis
        The families in s (``M`` functions) and in t (``N``), with domains.
    """
    G = [[sp.csr_array(_symmetric(b.gram(k))) for k in range(3)] for b in (basis_s, basis_t)]
    (s0, s1, s2), (t0, t1, t2) = G
    return sp.csr_array(sp.kron(s2, t0) + 2 * sp.kron(s1, t1) + sp.kron(s0, t2))


def _symmetric(A):
    A = np.asarray(A, dtype=float)
    A = 0.5 * (A + A.T)
    A[np.abs(A) < 1e-15 * max(np.max(np.abs(A), initial=0.0), 1e-300)] = 0.0  # keep the band sparse
    return A
