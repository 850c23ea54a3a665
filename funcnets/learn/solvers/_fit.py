"""``fn.fit``: learn the neural functions of a functional network from data.

Steps 5 and 6 of Castillo's method, for any network built with the API:

1. the network is simplified (:func:`funcnets.simplify`) when it has
   coincident outputs, or taken as a :class:`~funcnets.simplify.Simplification`;
2. the outputs are turned into a residual linear in the coefficients
   (:mod:`funcnets.learn.linear_form`), and the Step 4 uniqueness constraints
   into rows ``C a = d``;
3. every learned function gets its basis (one for all, or a dict by name),
   whose domain / knots are learned from the training values;
4. the arguments are checked once into a :class:`~funcnets.learn.problem.Problem`,
   and the learner registry (:mod:`funcnets.learn.registry`) picks the
   learner that solves it: constrained least squares
   (:mod:`funcnets.learn.lstsq`, optionally penalized,
   :mod:`funcnets.learn.penalty`), linear programming for minimax / L1
   (:mod:`funcnets.learn.lp`).  A single tensor-product block
   ``sum_ij P_ij f_i(s) f*_j(t)`` (:class:`~funcnets.learn.tensor_block.TensorBlock`)
   goes to the structured solver :func:`funcnets.learn.tensor.solve_tensor_lstsq`,
   which never forms the ``n x (M N)`` design matrix -- with its equality
   constraints and with ``penalty=`` as the thin-plate energy of the surface
   (:mod:`funcnets.learn.roughness`).

Examples
--------
A user-built network ``z = g(x) * y + h(y)``:

>>> import numpy as np
>>> import funcnets as fn
>>> from funcnets.bases import Polynomial
>>> net = fn.Network("mine")
>>> x, y = net.inputs("x", "y")
>>> g, h = net.function("g"), net.function("h")
>>> z = net.output("z", net.neuron(fn.SUM, net.neuron(fn.PRODUCT, net.neuron(g, x), y), net.neuron(h, y)))
>>> rng = np.random.default_rng(1)
>>> data = {"x": rng.random(100), "y": rng.random(100)}
>>> data["z"] = (1 + data["x"] ** 2) * data["y"] + data["y"] ** 3

``g + c`` and ``h - c y`` fit equally well and no uniqueness theorem says so; the
general Step 4 (:mod:`funcnets.learn.form.step4`) fixes that gauge, or a constraint of yours:

>>> fit(net, data, bases=Polynomial(3))._form.general_constraints
(Eq(g(x_g0), 0),)
>>> fitted = fit(net, data, bases=Polynomial(3), constraints=["g(0) - 1"])
>>> fitted.training_errors["z"]["max"] < 1e-12
True
>>> fitted.diagnostics["solver"], fitted.diagnostics["rank"]
('qr', 7)
"""

import numpy as np

from ...errors import ParameterError
from ..sources.arrays import as_source, is_dask, is_streamed
from .lstsq import MAX_CONDITION
from .problem import METHODS, check_problem, with_uniqueness
from .registry import learn
from .system import FormSystem

__all__ = ["fit", "fit_streamed", "FormSystem", "METHODS", "with_uniqueness"]


def fit(network, data, bases, method="lstsq", penalty=None, constraints=None, weights=None,
        grid=False, max_condition=MAX_CONDITION, *, roughness="auto", chunk_rows=None):
    """Learn a network's unknown functions and constants from data.

    Parameters
    ----------
    network : Network, Simplification or ModelSpec
        The model.  A Network goes through Steps 3 and 4 first
        (:func:`funcnets.simplify`: its equations solved, its uniqueness
        constraints found), so it fits as its Simplification does.
    data : dict, list of chunk dicts, function or ChunkSource
        Input and output name -> array.  Streamed data (memory-mapped or dask
        arrays, chunks: :func:`~funcnets.learn.sources.arrays.is_streamed`)
        are read chunk by chunk (:func:`fit_streamed`).  Inputs are 1-D of one length ``n``;
        an explicit output may be ``(n, d)`` (e.g. the x, y, z of surface
        points; all columns share one factorization).  With ``grid=True``
        (tensor-product models only) the two inputs are the grid lines
        ``(n_s,)`` and ``(n_t,)`` and the output is ``(n_s, n_t)`` or
        ``(n_s, n_t, d)``.
    bases : Basis or dict
        One basis family for every learned function and given family, or a
        dict name -> Basis.  Keys are learned function names, given family
        names (``"f"``, ``"f*"``: the family's i-th member is the basis' i-th
        function) or names of the original network's functions (their basis
        then serves the functions that replace them).
    method : {"lstsq", "minimax", "l1"}
        Least squares, minimax (Chebyshev) or least absolute deviations.
    penalty : None, float >= 0 or "gcv"
        Smoothness penalty weight (least squares only); "gcv" chooses it.
        Learned functions get their basis' penalty
        (:meth:`~funcnets.bases.Basis.penalty`); a tensor-product block gets
        the thin-plate energy of its surface
        (:func:`~funcnets.learn.roughness.thin_plate_penalty`).
    roughness : {"auto", "thin-plate", "thin-plate-3"}
        Which thin-plate energy a tensor-product block's penalty is: order 2
        (the bending energy, null space the planes), 3 (null space the
        quadratics; B-splines of degree >= 3), or ``"auto"`` (the default):
        with ``penalty="gcv"`` the one with the lower GCV score, else order 2
        (:mod:`funcnets.learn.roughness`; ``diagnostics["roughness"]`` says
        which).  Other models take only the default.
    constraints : dict, list or CoefficientConstraints, optional
        A dict of gauge values overriding the simplification's suggestions
        (e.g. ``{"x0": 0.5}``), a list of extra sympy equations / strings
        (``["f(0)", "Eq(f(1), 1)"]``; a bare expression means ``expr = 0``),
        which always hold: a uniqueness constraint of Step 4 is added only
        where it fixes a direction that neither these, the bases nor the data
        fix (those left out are in ``diagnostics["dropped_constraints"]``),
        or :class:`~funcnets.learn.constraints.CoefficientConstraints` on the
        model's constants (tensor-product models).
    weights : array, optional
        Nonnegative per-sample weights (shape ``(n,)``, or ``(n_s, n_t)`` on a grid).
    grid : bool
        Data on a rectangular grid (tensor-product models).
    max_condition : float
        Largest acceptable condition number before SingularSystemError.
    chunk_rows : int, optional
        Rows per chunk of streamed array data (default
        :data:`~funcnets.learn.sources.arrays.CHUNK_ROWS`).

    Returns
    -------
    FittedNetwork
    """
    return _fit(network, data, bases, method, penalty, constraints, weights, grid, max_condition,
                roughness, chunk_rows, is_streamed(data))


def fit_streamed(network, data, bases, method="lstsq", penalty=None, constraints=None,
                 weights=None, grid=False, max_condition=MAX_CONDITION, *, chunk_rows=None,
                 roughness="auto"):
    """:func:`fit` on data read chunk by chunk (same arguments, same result).

    Parameters
    ----------
    network, bases, penalty, constraints, max_condition, roughness
        As for :func:`fit`.
    data : dict of arrays, list of chunk dicts, function or ChunkSource
        See :mod:`funcnets.learn.solvers.streamed`.  Every chunk maps every
        input and output name to an array of the chunk's samples.
    method : "lstsq"
        Only least squares streams.
    weights : array, list of arrays or None
        Per-sample weights: an array aligned with array data, or one array per
        chunk of chunked data.
    grid : False
        Gridded data are not streamed.
    chunk_rows : int, optional
        Rows per chunk of array data (default :data:`~funcnets.learn.sources.arrays.CHUNK_ROWS`).

    Returns
    -------
    FittedNetwork
        ``diagnostics`` also hold ``n_chunks`` and ``streamed: True``.
    """
    return _fit(network, data, bases, method, penalty, constraints, weights, grid, max_condition,
                roughness, chunk_rows, True)


def _fit(network, data, bases, method, penalty, constraints, weights, grid, max_condition, roughness,
         chunk_rows, streamed):
    """One fit: the problem checked once, its learner fed the data in memory or from a source."""
    if streamed and isinstance(data, dict) and not any(is_dask(v) for v in data.values()) and (
            grid or method != "lstsq"):  # memory-mapped arrays, for what only in-memory learners solve
        data, weights = {k: np.asarray(v) for k, v in data.items()}, (
            None if weights is None else np.asarray(weights))
        streamed = False
    if not streamed:
        return learn(check_problem(network, data, bases, method, penalty, constraints, weights, grid,
                                   max_condition, roughness))
    problem = check_problem(network, None, bases, method, penalty, constraints, None, grid,
                            max_condition, roughness, streamed=True)
    if grid:
        raise ParameterError(
            "The 'grid' parameter of fit must be False for streamed data: give gridded data as "
            "arrays in memory, or as scattered samples (s, t, value) in chunks. Got True instead.")
    return learn(problem, as_source(data, weights, chunk_rows))
