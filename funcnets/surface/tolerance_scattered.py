"""Scattered points to a tolerance: FITPACK's knots for scattered data (``fpsurf``).

:func:`funcnets.surface.tolerance.refine` places the knots of scattered points
(heights, or a 3-D cloud's points at their parameters) as FITPACK's
``surfit`` does (Dierckx 1993, *Curve and Surface Fitting with Splines*,
Sec. 5.2.2; routine ``fpsurf``, which scipy's ``SmoothBivariateSpline`` runs):

1. the residual energy of each point (its weighted squared distance; for
   ``norm="max"`` its squared excess) is summed per knot span of each
   direction, over the points whose parameter in that direction lies in the
   span (``fpint``), and so is the energy times the parameter (``coord``);
2. the span of largest energy, of either direction, gets a knot at the
   energy's centre ``coord / fpint`` -- unless that splits the span more
   unevenly than 1 : :data:`SKEW` (then the next span is tried, as FITPACK
   does) or leaves one side without a data parameter;
3. FITPACK adds one knot a fit; here a round adds up to ``nplus`` (the
   count rule of :func:`funcnets.surface.tolerance.refine`), each in a
   different span, in the order of their energies, so that the rounds are
   few; the last round is cut to its shortest prefix that still meets the
   tolerance.

>>> import numpy as np
>>> s = np.linspace(0, 1, 11)
>>> knots = (np.r_[0, 0, 1, 1.0], np.r_[0, 0, 1, 1.0])
>>> PanelKnots((s, np.full(11, 0.5)))(knots, np.where(s > 0.6, 1.0, 0.0), 1, (5, 0))
[(0, 0.8)]
"""

import numpy as np

from ..bases.bspline_kernels import MIN_FIT_ROWS, SplineRows, kernels
from .curve_refine import distinct_knots, span_energies

__all__ = ["PanelKnots", "HeldRows", "SKEW"]

#: A knot splits its span at most this unevenly (FITPACK's factor 10).
SKEW = 10.0


class PanelKnots:
    """FITPACK's new knots for the points at ``params`` (a pair, one array per direction): calling it
    with the knot vectors, the energy per point, ``nplus`` and the room per direction returns up to
    ``nplus`` knots ``[(axis, x), ...]`` in their order (module docstring).

    A round sums the energy per span by ``np.bincount`` over each point's span
    index, which is kept between rounds; the sorted parameters (sorted once)
    tell which spans have data on either side of a new knot.
    """

    def __init__(self, params):
        self.params = [np.asarray(u, dtype=float) for u in params]
        self.sorted = [np.sort(u) for u in self.params]
        self._spans_of = [(np.empty(0), np.zeros(len(u), dtype=np.intp)) for u in self.params]

    def _span_index(self, axis, inner):
        """Each point's knot span in direction ``axis`` (``inner`` the distinct interior knots): the
        number of those at or below its parameter.  Kept between rounds; a round whose knots add to
        the last ones adds 1 past each new knot (no search per point)."""
        u, (known, span) = self.params[axis], self._spans_of[axis]
        at = np.searchsorted(inner, known)  # (both sorted: where each known knot is among the new ones)
        kept = len(known) <= len(inner) and bool(np.all(inner[np.minimum(at, len(inner) - 1)] == known))
        if not kept:  # a knot went away: search anew
            span = np.searchsorted(inner, u, "right")
        elif len(inner) > len(known):
            fresh = np.ones(len(inner), dtype=bool)  # (the new knots by a mask: np.delete costs as much as a shift)
            fresh[at] = False
            new, span = inner[fresh], span.copy()
            compiled = kernels(len(u), MIN_FIT_ROWS)
            if compiled is not None:  # (one pass for all the new knots)
                compiled.shift_spans(u, new, span)
            else:
                for x in new:
                    span += u >= x
        self._spans_of[axis] = (inner, span)
        return span

    def _spans(self, axis, knots, energy):
        """Per span of direction ``axis``: its ends, fpint and coord (:func:`~funcnets.surface.curve_refine.span_energies`
        as ``fpsurf``: a point on a knot belongs to the span above it, nothing shared)."""
        u, edges = self.params[axis], distinct_knots(knots)
        span = self._span_index(axis, edges[1:-1])
        return (edges, *span_energies(u, energy, edges, span, split=False, coord=True))

    def __call__(self, knots, energy, nplus, room):
        spans = []
        for axis in (0, 1):
            if room[axis] > 0:
                edges, fpint, coord = self._spans(axis, knots[axis], energy)
                j = np.flatnonzero(fpint > 0)
                spans += zip(fpint[j].tolist(), [axis] * len(j), j.tolist(), (coord[j] / fpint[j]).tolist(),
                             edges[j].tolist(), edges[j + 1].tolist(), (j == len(edges) - 2).tolist())
        top = max((span[0] for span in spans), default=1.0)
        spans.sort(key=lambda span: (-round(span[0] / top, 12), span[1], span[2]))  # ties: s first, as FITPACK
        new, taken = [], [0, 0]
        for _, axis, _, x, a, b, last in spans:
            if len(new) >= nplus:
                break
            if taken[axis] >= room[axis] or not a < x < b or (b - x) > SKEW * (x - a) or (x - a) > SKEW * (b - x):
                continue
            if not self._either_side(axis, a, x, b, last):
                continue
            new.append((axis, x))
            taken[axis] += 1
        return new

    def _either_side(self, axis, a, x, b, last):
        """Whether the span ``[a, b)`` (``[a, b]`` the ``last``) has data parameters in ``(a, x)`` and past ``x``."""
        srt = self.sorted[axis]
        after_a, after_x = np.searchsorted(srt, (a, x), "right")
        if last:
            before_x, before_b = np.searchsorted(srt, x, "left"), np.searchsorted(srt, b, "right")
        else:  # (one search for both: the common case)
            before_x, before_b = np.searchsorted(srt, (x, b), "left")
        return bool(before_x > after_a and before_b > after_x)


class HeldRows:
    """Each direction's B-spline rows at the points, held for the knot vector of the last round.

    ``rows(axis, knots)`` is a :class:`~funcnets.bases.bspline_kernels.SplineRows`
    whose rows the kernel computed once (:meth:`~funcnets.bases.bspline_kernels.SplineRows.hold_rows`):
    a round's solve reads them on both its passes (the normal equations and the
    residual), and a round that inserts knots in one direction only computes
    that direction's rows alone (the other's knots, and so its rows, stay).

    The normal equations of the last solve on the held rows are kept with their
    knots (:meth:`keep_normal`): knot removal after the rounds reads their ``G``
    (:meth:`normal_of`) instead of accumulating it again; removal keeps them
    carried into the spline space of the knots it leaves, which the learner's
    final fit solves (:meth:`normal_in`) instead of a pass over the points.
    """

    def __init__(self, params, degree):
        self.params, self.degree = params, degree
        self.held = [None, None]
        self._normal = None

    def keep_normal(self, knots, normal):
        """Keep ``normal``, the :class:`~funcnets.learn.tensor.TensorNormal` of the last solve on the rows
        of ``knots`` (a pair), or None."""
        self._normal = None if normal is None else ([np.array(k, dtype=float) for k in knots], normal)

    def normal_of(self, knots):
        """The kept normal matrix ``G`` where it is that of ``knots`` (the same vectors), else None."""
        normal = self.normal_in(knots)
        return None if normal is None else normal.G

    def normal_in(self, knots):
        """The kept :class:`~funcnets.learn.tensor.TensorNormal` where it is that of ``knots`` (the same
        vectors), else None."""
        if self._normal is None:
            return None
        kept, normal = self._normal
        same = all(np.array_equal(a, np.asarray(b, dtype=float)) for a, b in zip(kept, knots))
        return normal if same else None

    def rows(self, axis, knots):
        knots = np.asarray(knots, dtype=float)
        held = self.held[axis]
        if held is None or not np.array_equal(held.knots, knots):
            held = SplineRows(self.params[axis], knots, self.degree[axis])
            held.hold_rows()
            self.held[axis] = held
        return held

