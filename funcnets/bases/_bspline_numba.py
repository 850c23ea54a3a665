"""The compiled loops behind :mod:`funcnets.bases.bspline_kernels` (numba, ``cache=True``).

Imported only by :func:`funcnets.bases.bspline_kernels.kernels`, never at
``import funcnets``.  Every function works one point at a time, with the
basis values in small preallocated buffers (no allocation per point), and
writes into arrays its caller allocated.  Knot spans follow scipy's
``BSpline``: ``knots[i] <= x < knots[i + 1]``, the right end of the domain
belonging to the last non-empty span; the caller checks that ``x`` lies in
the domain.

A row's support *cell* is the pair of spans ``(i, j)``; cells are numbered
``(i - p) * (N - q) + (j - q)`` (with ``ks = p + 1`` and ``kt = q + 1``
functions per row: ``first_s * (N - kt + 1) + first_t`` for the first
nonzero columns of a design matrix).  Per-cell blocks are ``(ks kt, ks kt)``
(stored flattened, ``(n_cells, (ks kt)^2)``) in the local order ``a * kt + b`` (s-function ``first_s + a``, t-function
``first_t + b``).
"""

import numpy as np

try:
    import numba
except ImportError:  # importable all the same (tools walk every module); bspline_kernels checks numba
    numba = None

__all__ = ["basis_rows", "evaluate", "accumulate_params", "accumulate_supports", "residuals_params",
           "residuals_supports", "moments_width", "cells_to_csr", "cells_to_dense", "span_sums",
           "shift_spans"]

if numba is None:
    def _jit(function):
        return function
else:
    _jit = numba.njit(cache=True, nogil=True, error_model="numpy")  # no ZeroDivisionError checks


@_jit
def _span_table(knots, degree, n_basis):
    """A guide to the spans: ``(table, lo, scale)`` with ``table[g]`` the span of ``lo + g / scale``.

    ``2 (n_basis - degree)`` equal bins over the domain: for uniform knots a
    point's span is its bin's, or the next; other knots take a few more steps.
    """
    lo, hi = knots[degree], knots[n_basis]
    n_bins = 2 * (n_basis - degree)
    table = np.empty(n_bins, dtype=np.int64)
    i = degree
    for g in range(n_bins):
        edge = lo + (hi - lo) * g / n_bins
        while i < n_basis - 1 and knots[i + 1] <= edge:
            i += 1
        table[g] = i
    return table, lo, n_bins / (hi - lo) if hi > lo else 0.0


@_jit
def _reciprocals(knots, degree, n_basis):
    """``inv[i, u]``: the reciprocals of the knot differences that :func:`_basis` divides by in span ``i``.

    ``u = j (j - 1) / 2 + r`` for the step ``j`` in ``1..degree`` and ``r < j``:
    ``1 / (knots[i + r + 1] - knots[i + 1 - j + r])`` (0 for an empty span's,
    which no point uses).  Multiplying by them instead of dividing makes the
    basis values of a point several times cheaper (they differ by rounding).
    """
    inv = np.zeros((n_basis, max(degree * (degree + 1) // 2, 1)))
    for i in range(degree, n_basis):
        u = 0
        for j in range(1, degree + 1):
            for r in range(j):
                gap = knots[i + r + 1] - knots[i + 1 - j + r]
                inv[i, u] = 1.0 / gap if gap > 0 else 0.0
                u += 1
    return inv


@_jit
def _span(knots, degree, n_basis, x, table, lo, scale):
    """The span ``i`` in ``[degree, n_basis - 1]`` with ``knots[i] <= x < knots[i + 1]``.

    ``(table, lo, scale)`` from :func:`_span_table`.  The right end of the
    domain belongs to the last non-empty span.  (:func:`_rows` guesses the
    spans of a chunk without branches and calls this only where a guess fails.)
    """
    if x >= knots[n_basis]:
        i = n_basis - 1
        while i > degree and knots[i] >= knots[i + 1]:  # the last non-empty span
            i -= 1
        return i
    g = min(max(int((x - lo) * scale), 0), table.shape[0] - 1)
    i = table[g]
    while i < n_basis - 1 and knots[i + 1] <= x:
        i += 1
    while i > degree and knots[i] > x:  # (a bin edge rounded past x)
        i -= 1
    return i


@_jit
def _basis(knots, degree, span, x, inv, out, row):
    """The ``degree + 1`` nonzero B-splines at ``x`` into ``out[row]`` (NURBS Book, A2.2).

    ``inv`` from :func:`_reciprocals`; :func:`_rows` takes :func:`_cubic` for cubics.
    """
    out[row, 0] = 1.0
    u = 0
    for j in range(1, degree + 1):
        saved = 0.0
        for r in range(j):
            temp = out[row, r] * inv[span, u]
            u += 1
            out[row, r] = saved + (knots[span + r + 1] - x) * temp
            saved = (x - knots[span + 1 - j + r]) * temp
        out[row, j] = saved


@_jit
def _cubic(knots, i, x, inv):
    """:func:`_basis` of degree 3 at ``x`` in span ``i``: the four values, the same steps unrolled in registers."""
    l1, l2, l3 = x - knots[i], x - knots[i - 1], x - knots[i - 2]
    r1, r2, r3 = knots[i + 1] - x, knots[i + 2] - x, knots[i + 3] - x
    temp = inv[i, 0]  # step 1: (1.0 * inv)
    a0, a1 = r1 * temp, l1 * temp
    temp = a0 * inv[i, 1]  # step 2
    b0, saved = r1 * temp, l2 * temp
    temp = a1 * inv[i, 2]
    b1, b2 = saved + r2 * temp, l1 * temp
    temp = b0 * inv[i, 3]  # step 3
    c0, saved = r1 * temp, l3 * temp
    temp = b1 * inv[i, 4]
    c1, saved = saved + r2 * temp, l2 * temp
    temp = b2 * inv[i, 5]
    return c0, c1, saved + r3 * temp, l1 * temp


@_jit
def _spans(x, knots, degree, n_basis, guide, start, stop, first):
    """The spans of ``x[start:stop]`` into ``first[:stop - start]`` (see :func:`_rows`)."""
    table, lo, scale = guide[0], guide[1], guide[2]
    last, wrong = table.shape[0] - 1, 0
    for r in range(start, stop):
        xr = x[r]
        i = table[min(max(int((xr - lo) * scale), 0), last)]
        i = min(i + np.int64(knots[i + 1] <= xr), n_basis - 1)
        wrong |= np.int64(knots[i] > xr) | np.int64(xr >= knots[i + 1])
        first[r - start] = i
    if wrong:
        for r in range(start, stop):
            first[r - start] = _span(knots, degree, n_basis, x[r], table, lo, scale)


@_jit
def _rows(x, knots, degree, n_basis, guide, start, stop, first, values):
    """Rows ``start:stop`` of the design matrix at ``x`` into ``first[:stop - start]``, ``values``.

    ``guide`` = ``(table, lo, scale, inv)`` (:func:`_guide`).  Each span is
    guessed from the table without a branch (its bin's span or the next) and
    the guesses checked together (:func:`_spans`); a chunk with a wrong guess
    (several knots in a bin, the right end of the domain) searches its spans
    one by one.  A branch per point that the predictor cannot learn cost more
    than the basis.
    """
    inv = guide[3]
    _spans(x, knots, degree, n_basis, guide, start, stop, first)
    if degree == 3:  # (the test outside the loop: inside, it costs the unrolled cubic its speed)
        for r in range(start, stop):
            i = first[r - start]
            values[r - start, 0], values[r - start, 1], values[r - start, 2], values[r - start, 3] = \
                _cubic(knots, i, x[r], inv)
            first[r - start] = i - degree
    else:
        for r in range(start, stop):
            i = first[r - start]
            _basis(knots, degree, i, x[r], inv, values, r - start)
            first[r - start] = i - degree


@_jit
def _guide(knots, degree, n_basis):
    """``(table, lo, scale, inv)``: what :func:`_rows` needs of a knot vector, once per call."""
    table, lo, scale = _span_table(knots, degree, n_basis)
    return table, lo, scale, _reciprocals(knots, degree, n_basis)


_CHUNK = 1024  # points whose basis values are computed before they are used


@_jit
def basis_rows(x, knots, degree, n_basis, first, values):
    """Each point's first nonzero function into ``first`` (n,) and the values into ``values`` (n, degree + 1)."""
    guide = _guide(knots, degree, n_basis)
    for start in range(0, x.shape[0], _CHUNK):
        stop = min(start + _CHUNK, x.shape[0])
        _rows(x, knots, degree, n_basis, guide, start, stop, first[start:stop], values[start:stop])


@_jit
def evaluate(s, t, U, p, V, q, P, out):
    """``out[r] = sum_ab Bs_a(s_r) Bt_b(t_r) P[i - p + a, j - q + b]`` for control points ``P`` (M, N, d)."""
    M, N, d = P.shape
    guide_s, guide_t = _guide(U, p, M), _guide(V, q, N)
    first_s, first_t = np.empty(_CHUNK, dtype=np.int64), np.empty(_CHUNK, dtype=np.int64)
    bs, bt = np.empty((_CHUNK, p + 1)), np.empty((_CHUNK, q + 1))
    for start in range(0, s.shape[0], _CHUNK):
        stop = min(start + _CHUNK, s.shape[0])
        _rows(s, U, p, M, guide_s, start, stop, first_s, bs)
        _rows(t, V, q, N, guide_t, start, stop, first_t, bt)
        for r in range(stop - start):
            i, j = first_s[r], first_t[r]
            for k in range(d):  # (a sum in a register per coordinate, the terms in the same order: 3x faster
                acc = 0.0       # than one array of sums per point, the same values bit for bit)
                for a in range(p + 1):
                    for b in range(q + 1):
                        acc += bs[r, a] * bt[r, b] * P[i + a, j + b, k]
                out[start + r, k] = acc


@_jit
def _row(first_s, val_s, first_t, val_t, n_cells_t, sw, start, r, v):
    """Row ``r`` of the face-splitting product, scaled by ``sw[start + r]``, into ``v``; its (cell, scale)."""
    scale = sw[start + r] if sw.shape[0] > 0 else 1.0
    kt = val_t.shape[1]
    for a in range(val_s.shape[1]):
        x = scale * val_s[r, a]
        for b in range(kt):
            v[a * kt + b] = x * val_t[r, b]
    return first_s[r] * n_cells_t + first_t[r], scale


@_jit
def _pair(a, b, k):
    """The position of the pair ``a <= b`` of ``0..k-1`` in row-wise order (``k (k + 1) / 2`` pairs)."""
    return a * k - a * (a - 1) // 2 + (b - a)


@_jit
def _accumulate_rows(first_s, val_s, first_t, val_t, n_cells_t, Z, w, start, mom, rhs, bb):
    """Add rows ``start + r`` (the design rows ``r`` of the two bases) to the cells' normal equations.

    A row adds ``w (bs bs^T) (x) (bt bt^T)`` to its cell's Gram block, whose
    entries are products of one entry of each symmetric factor: the block is
    kept as those ``ks (ks + 1) / 2 x kt (kt + 1) / 2`` sums (``mom``; 100
    for bicubics, against 256 entries), which :func:`cells_to_csr` expands.
    Fewer multiplications, and blocks small enough to stay in cache.
    Bicubic rows take :func:`_accumulate_bicubic` (the same sums, bit for bit).
    """
    if val_s.shape[1] == 4 and val_t.shape[1] == 4:
        _accumulate_bicubic(first_s, val_s, first_t, val_t, n_cells_t, Z, w, start, mom, rhs, bb)
    else:
        _accumulate_general(first_s, val_s, first_t, val_t, n_cells_t, Z, w, start, mom, rhs, bb)


@_jit
def _accumulate_bicubic(first_s, val_s, first_t, val_t, n_cells_t, Z, w, start, mom, rhs, bb):
    """:func:`_accumulate_general` for ``ks = kt = 4``, unrolled: the factors' entries computed at once and
    the 100 sums of a row written one by one into the flat sums at unsigned positions (a signed index
    is checked for wrapping around at every access; 1.2-2x faster than a loop over ``mom[cell, u * 10 + v]``,
    the same products added in the same order, so the same sums bit for bit)."""
    weighted = w.shape[0] > 0
    flat = mom.reshape(-1)
    for r in range(first_s.shape[0]):
        wr = w[start + r] if weighted else 1.0
        cell = first_s[r] * n_cells_t + first_t[r]
        s0, s1, s2, s3 = val_s[r, 0], val_s[r, 1], val_s[r, 2], val_s[r, 3]
        t0, t1, t2, t3 = val_t[r, 0], val_t[r, 1], val_t[r, 2], val_t[r, 3]
        w0, w1, w2, w3 = wr * s0, wr * s1, wr * s2, wr * s3
        S = (w0 * s0, w0 * s1, w0 * s2, w0 * s3, w1 * s1, w1 * s2, w1 * s3, w2 * s2, w2 * s3, w3 * s3)
        T0, T1, T2, T3, T4 = t0 * t0, t0 * t1, t0 * t2, t0 * t3, t1 * t1
        T5, T6, T7, T8, T9 = t1 * t2, t1 * t3, t2 * t2, t2 * t3, t3 * t3
        base = np.uint64(cell) * np.uint64(100)
        for u in range(10):
            su, b = S[u], base + np.uint64(10 * u)
            flat[b] += su * T0
            flat[b + np.uint64(1)] += su * T1
            flat[b + np.uint64(2)] += su * T2
            flat[b + np.uint64(3)] += su * T3
            flat[b + np.uint64(4)] += su * T4
            flat[b + np.uint64(5)] += su * T5
            flat[b + np.uint64(6)] += su * T6
            flat[b + np.uint64(7)] += su * T7
            flat[b + np.uint64(8)] += su * T8
            flat[b + np.uint64(9)] += su * T9
        for j in range(Z.shape[1]):
            wz = wr * Z[start + r, j]
            bb[j] += wz * Z[start + r, j]
            for a in range(4):
                x = wz * val_s[r, a]
                rhs[cell, 4 * a, j] += x * t0
                rhs[cell, 4 * a + 1, j] += x * t1
                rhs[cell, 4 * a + 2, j] += x * t2
                rhs[cell, 4 * a + 3, j] += x * t3


@_jit
def _accumulate_general(first_s, val_s, first_t, val_t, n_cells_t, Z, w, start, mom, rhs, bb):
    """:func:`_accumulate_rows` for any row supports."""
    ks, kt, d = val_s.shape[1], val_t.shape[1], Z.shape[1]
    ps, pt = ks * (ks + 1) // 2, kt * (kt + 1) // 2
    S, T = np.empty(ps), np.empty(pt)
    weighted = w.shape[0] > 0
    for r in range(first_s.shape[0]):
        wr = w[start + r] if weighted else 1.0
        cell = first_s[r] * n_cells_t + first_t[r]
        u = 0
        for a in range(ks):
            x = wr * val_s[r, a]
            for b in range(a, ks):
                S[u] = x * val_s[r, b]
                u += 1
        u = 0
        for a in range(kt):
            for b in range(a, kt):
                T[u] = val_t[r, a] * val_t[r, b]
                u += 1
        for u in range(ps):
            su, base = S[u], u * pt
            for v in range(pt):
                mom[cell, base + v] += su * T[v]
        for j in range(d):
            wz = wr * Z[start + r, j]
            bb[j] += wz * Z[start + r, j]
            for a in range(ks):
                x = wz * val_s[r, a]
                for b in range(kt):
                    rhs[cell, a * kt + b, j] += x * val_t[r, b]


@_jit
def _residual_rows(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, start, C, rss, R, corr):
    """Residuals of rows ``start + r`` (see :func:`residuals_params`); bicubic rows by
    :func:`_residual_bicubic` (the same sums, bit for bit)."""
    if val_s.shape[1] == 4 and val_t.shape[1] == 4:
        _residual_bicubic(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, start, C, rss, R, corr)
    else:
        _residual_general(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, start, C, rss, R, corr)


@_jit
def _residual_bicubic(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, start, C, rss, R, corr):
    """:func:`_residual_general` for ``ks = kt = 4``, the row's 16 products in registers."""
    d = Z.shape[1]
    for r in range(first_s.shape[0]):
        scale = sw[start + r] if sw.shape[0] > 0 else 1.0
        i, j = first_s[r], first_t[r]
        cell = i * n_cells_t + j
        x0, x1, x2, x3 = scale * val_s[r, 0], scale * val_s[r, 1], scale * val_s[r, 2], scale * val_s[r, 3]
        t0, t1, t2, t3 = val_t[r, 0], val_t[r, 1], val_t[r, 2], val_t[r, 3]
        v = (x0 * t0, x0 * t1, x0 * t2, x0 * t3, x1 * t0, x1 * t1, x1 * t2, x1 * t3,
             x2 * t0, x2 * t1, x2 * t2, x2 * t3, x3 * t0, x3 * t1, x3 * t2, x3 * t3)
        for k in range(d):
            acc = 0.0
            for a in range(4):
                ia = i + a
                inner = t0 * C[ia, j, k] + t1 * C[ia, j + 1, k] + t2 * C[ia, j + 2, k] + t3 * C[ia, j + 3, k]
                acc += scale * val_s[r, a] * inner
            res = scale * Z[start + r, k] - acc
            rss[k] += res * res
            if R.shape[0] > 0:
                R[start + r, k] = res
            if corr.shape[0] > 0:
                for a in range(16):
                    corr[cell, a, k] += v[a] * res


@_jit
def _residual_general(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, start, C, rss, R, corr):
    """:func:`_residual_rows` for any row supports."""
    kl, d = val_s.shape[1] * val_t.shape[1], Z.shape[1]
    v, res = np.empty(kl), np.empty(d)
    for r in range(first_s.shape[0]):
        cell, scale = _row(first_s, val_s, first_t, val_t, n_cells_t, sw, start, r, v)
        ks, kt = val_s.shape[1], val_t.shape[1]
        for k in range(d):
            acc = 0.0  # sum_a scale bs_a (sum_b bt_b c_ab): independent inner sums, fewer products
            for a in range(ks):
                inner = 0.0
                for b in range(kt):
                    inner += val_t[r, b] * C[first_s[r] + a, first_t[r] + b, k]
                acc += scale * val_s[r, a] * inner
            res[k] = scale * Z[start + r, k] - acc
            rss[k] += res[k] * res[k]
        if R.shape[0] > 0:
            for k in range(d):
                R[start + r, k] = res[k]
        if corr.shape[0] > 0:
            for a in range(kl):
                for k in range(d):
                    corr[cell, a, k] += v[a] * res[k]


@_jit
def _by_chunks(s, U, p, M, t, V, q, N, Z, weights, C, mom, rhs, bb, R, corr):
    """The rows of two B-spline bases computed chunk by chunk from the points, then accumulated
    (``C`` None; ``weights`` the weights) or their residuals taken for the coefficients ``C``
    (``weights`` their roots; ``mom`` and ``rhs`` unused)."""
    guide_s, guide_t = _guide(U, p, M), _guide(V, q, N)
    n = s.shape[0]
    first_s, first_t = np.empty(_CHUNK, dtype=np.int64), np.empty(_CHUNK, dtype=np.int64)
    val_s, val_t = np.empty((_CHUNK, p + 1)), np.empty((_CHUNK, q + 1))
    for start in range(0, n, _CHUNK):
        stop = min(start + _CHUNK, n)
        m = stop - start
        _rows(s, U, p, M, guide_s, start, stop, first_s, val_s)
        _rows(t, V, q, N, guide_t, start, stop, first_t, val_t)
        if C is None:  # (accumulating: numba compiles only this branch)
            _accumulate_rows(first_s[:m], val_s[:m], first_t[:m], val_t[:m], N - q, Z, weights, start,
                             mom, rhs, bb)
        else:
            _residual_rows(first_s[:m], val_s[:m], first_t[:m], val_t[:m], N - q, Z, weights, start,
                           C, bb, R, corr)


#: Bytes of per-cell sums above which the accumulation visits the points strip by strip (they no
#: longer stay in a core's cache: 1e6 points at 104 x 104, 9 MB of sums).
SORT_BYTES = 2 << 20


@_jit
def _by_strips(s, U, p, M, t, V, q, N, Z, w, mom, rhs, bb):
    """:func:`_by_chunks` accumulating the points strip by strip: the strips are the s-spans, whose
    cells' sums (one row of cells: 94 kB at 104 x 104) stay in cache while the strip is added up.

    The points are copied into their strips in one sequential pass (a stable counting sort: no
    random reads), so each cell still adds its points in their given order, and ``mom`` and
    ``rhs`` are :func:`_by_chunks`' sums bit for bit (``bb`` is summed in the strips' order).
    """
    guide_s = _guide(U, p, M)
    n, d, n_strips = s.shape[0], Z.shape[1], M - p
    weighted = w.shape[0] > 0
    first = np.empty(_CHUNK, dtype=np.int64)
    strip = np.empty(n, dtype=np.int32)
    begin = np.zeros(n_strips + 1, dtype=np.int64)
    for start in range(0, n, _CHUNK):
        stop = min(start + _CHUNK, n)
        _spans(s, U, p, M, guide_s, start, stop, first)
        for r in range(stop - start):
            strip[start + r] = first[r] - p
            begin[first[r] - p + 1] += 1
    for k in range(n_strips):
        begin[k + 1] += begin[k]
    xs, xt, zs, ws = np.empty(n), np.empty(n), np.empty((n, d)), np.empty(n if weighted else 0)
    if d == 1 and not weighted:  # (the common case without its inner loops: half the time of the copy)
        z, z_sorted = Z[:, 0], zs[:, 0]
        for r in range(n):
            b = strip[r]
            k = begin[b]
            begin[b] = k + 1
            xs[k], xt[k], z_sorted[k] = s[r], t[r], z[r]
    else:
        for r in range(n):
            k = begin[strip[r]]
            begin[strip[r]] = k + 1
            xs[k], xt[k] = s[r], t[r]
            for j in range(d):
                zs[k, j] = Z[r, j]
            if weighted:
                ws[k] = w[r]
    _by_chunks(xs, U, p, M, xt, V, q, N, zs, ws, None, mom, rhs, bb, None, None)


@_jit
def accumulate_params(s, U, p, M, t, V, q, N, Z, w, mom, rhs, bb):
    """Per-cell ``A^T W A`` and ``A^T W Z`` of a B-spline tensor basis, the basis from the points.

    ``w``: the weights, or an empty array (unweighted).  Adds to ``mom``
    (n_cells, :func:`moments_width`; see :func:`_accumulate_rows`), ``rhs``
    (n_cells, kl, d) and ``bb`` (d,).  Above :data:`SORT_BYTES` of sums, strip
    by strip (:func:`_by_strips`).
    """
    if (mom.shape[1] + rhs.shape[1] * rhs.shape[2]) * mom.shape[0] * 8 > SORT_BYTES:
        _by_strips(s, U, p, M, t, V, q, N, Z, w, mom, rhs, bb)
    else:
        _by_chunks(s, U, p, M, t, V, q, N, Z, w, None, mom, rhs, bb, None, None)


@_jit
def accumulate_supports(first_s, val_s, first_t, val_t, n_cells_t, Z, w, mom, rhs, bb):
    """:func:`accumulate_params` from design-matrix rows: first nonzero columns and their values."""
    _accumulate_rows(first_s, val_s, first_t, val_t, n_cells_t, Z, w, 0, mom, rhs, bb)


@_jit
def residuals_params(s, U, p, M, t, V, q, N, Z, sw, C, rss, R, corr):
    """Residuals ``sqrt(w) (z - A c)`` of the rows of :func:`accumulate_params`.

    ``C`` (M, N, d): the coefficients (a row reads its ``ks x kt`` block; the
    net is small enough to stay in cache where per-cell copies were not).  Adds the squared
    residuals to ``rss`` (d,); writes them to ``R`` (n, d) when ``R`` has rows;
    adds the per-cell ``A^T W r`` to ``corr`` (n_cells, kl, d) when it has cells.
    """
    none = np.empty((0, 0))
    _by_chunks(s, U, p, M, t, V, q, N, Z, sw, C, none, none[:, :, None], rss, R, corr)


@_jit
def residuals_supports(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, C, rss, R, corr):
    """:func:`residuals_params` from design-matrix rows (as :func:`accumulate_supports`)."""
    _residual_rows(first_s, val_s, first_t, val_t, n_cells_t, Z, sw, 0, C, rss, R, corr)


def moments_width(ks, kt):
    """The number of sums per cell of :func:`_accumulate_rows` for row supports ``ks``, ``kt``."""
    return ks * (ks + 1) // 2 * (kt * (kt + 1) // 2)


@_jit
def _cells_band(mom, M, N, ks, kt):
    """The cells' Gram blocks expanded and summed into ``G``'s band, ``(M, N, 2 ks - 1, 2 kt - 1)``:
    ``[i, j, di + ks - 1, dj + kt - 1] = G[(i, j), (i + di, j + dj)]`` (:func:`cells_to_csr`, :func:`cells_to_dense`)."""
    n_cells_t = N - kt + 1
    pt = kt * (kt + 1) // 2
    wi, wj = 2 * ks - 1, 2 * kt - 1
    band = np.zeros(M * N * wi * wj)  # flat
    # a cell's products, in the order the loops always took them: where each goes in the band (from
    # the cell's first entry) and which moment it is
    n_pairs = ks * kt * ks * kt
    into, moment = np.empty(n_pairs, dtype=np.int64), np.empty(n_pairs, dtype=np.int64)
    k = 0
    for a1 in range(ks):
        for a2 in range(ks):
            u = _pair(min(a1, a2), max(a1, a2), ks) * pt
            for b1 in range(kt):
                for b2 in range(kt):
                    into[k] = ((a1 * N + b1) * wi + a2 - a1 + ks - 1) * wj + b2 - b1 + kt - 1
                    moment[k] = u + _pair(min(b1, b2), max(b1, b2), kt)
                    k += 1
    for c in range(mom.shape[0]):
        first = ((c // n_cells_t) * N + c % n_cells_t) * wi * wj
        for k in range(n_pairs):
            band[first + into[k]] += mom[c, moment[k]]
    return band.reshape(M, N, wi, wj)


@_jit
def cells_to_csr(mom, M, N, ks, kt):
    """Expand and sum the cells' Gram blocks into ``G`` (M N, M N) in natural order ``i * N + j``, as CSR.

    ``mom`` (n_cells, :func:`moments_width`) from the accumulation.  Returns
    ``(data, indices, indptr)``: row ``(i, j)`` holds the columns
    ``(i + di, j + dj)`` with ``|di| < ks``, ``|dj| < kt`` inside the net, in
    increasing order (every pair that some cell couples).
    """
    band = _cells_band(mom, M, N, ks, kt)
    indptr = np.zeros(M * N + 1, dtype=np.int64)
    for i in range(M):
        ni = min(i + ks, M) - max(i - ks + 1, 0)
        for j in range(N):
            nj = min(j + kt, N) - max(j - kt + 1, 0)
            indptr[i * N + j + 1] = ni * nj
    for q in range(M * N):
        indptr[q + 1] += indptr[q]
    data = np.empty(indptr[M * N])
    indices = np.empty(indptr[M * N], dtype=np.int64)
    for i in range(M):
        for j in range(N):
            pos = indptr[i * N + j]
            for i2 in range(max(i - ks + 1, 0), min(i + ks, M)):
                for j2 in range(max(j - kt + 1, 0), min(j + kt, N)):
                    data[pos] = band[i, j, i2 - i + ks - 1, j2 - j + kt - 1]
                    indices[pos] = i2 * N + j2
                    pos += 1
    return data, indices, indptr


@_jit
def cells_to_dense(mom, M, N, ks, kt):
    """:func:`cells_to_csr`'s ``G`` as a dense ``(M N, M N)`` array (the same sums; 0 off the band)."""
    band = _cells_band(mom, M, N, ks, kt)
    G = np.zeros((M * N, M * N))
    for i in range(M):
        for j in range(N):
            for i2 in range(max(i - ks + 1, 0), min(i + ks, M)):
                for j2 in range(max(j - kt + 1, 0), min(j + kt, N)):
                    G[i * N + j, i2 * N + j2] = band[i, j, i2 - i + ks - 1, j2 - j + kt - 1]
    return G


@_jit
def span_sums(span, energy, u, fpint, coord):
    """Add each point's ``energy`` to ``fpint[span]`` and, where ``coord`` has entries, ``energy * u`` to
    ``coord[span]`` (``span`` each point's knot span, in range): ``np.bincount``'s weighted sums, in its
    order (point by point), so the same to the last bit; both in one pass over the points."""
    with_coord = coord.shape[0] > 0
    for i in range(span.shape[0]):
        j = span[i]
        fpint[j] += energy[i]
        if with_coord:
            coord[j] += energy[i] * u[i]


@_jit
def shift_spans(u, new, span):
    """Add to each point's ``span`` the number of the knots ``new`` at or below its parameter ``u``
    (in place): the spans after inserting ``new``, where ``span`` held them before."""
    for i in range(span.shape[0]):
        x, c = u[i], 0
        for k in range(new.shape[0]):
            if x >= new[k]:
                c += 1
        span[i] += c
