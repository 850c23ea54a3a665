"""Choose a branch of a general solution by the data: fit every one, score by BIC.

Where the last step of a simplification states several families of solutions
(:mod:`funcnets.simplify.branches`: d'Alembert's cos(a x), cosh(b x), 1 and 0;
Levi-Civita's exponential polynomials; the GEV and Gumbel distributions of
max-stability), :func:`fit_branches` fits each branch's model with the
learner that takes it (variable projection, the linear path), on the same
checked data, weights and constraints, and scores each fit by the Bayesian
information criterion (Schwarz 1978)

    BIC = n log(max(RSS / n, (FLOOR * rms(z))^2)) + k log(n),

with RSS the (weighted) residual sum of squares of the predictions in the
outputs' own units, n the number of rows that carry weight (rows of weight
0 are no data), k the number of constants the branch learns (the rank of
its linear unknowns plus its projected constants).  The floor makes fits
exact to rounding tie (below ``FLOOR`` of the data's size no branch is
better than another), so that the parameters decide.  A branch with more
constants must earn each by lowering n log(RSS / n) by log(n).

Near-tie rule: among the branches whose BIC is within :data:`TIE` of the
smallest (a difference below 2 is "not worth more than a bare mention",
Kass and Raftery 1995), the one with the fewest constants is chosen, then
the one stated first.  A branch that cannot be fitted (the data do not
determine its constants, as cos(a x) on data from f = 1) is reported with
its reason and takes no part; when none can, the fit is refused with every
reason.

The chosen fit comes back as it is (its model is that branch's: a saved file
reloads as that branch), with ``diagnostics["branch"]``: the chosen name,
the rule, and every branch's score (``bic``, ``rss``, ``parameters``,
``n``) or ``error``; ``summary()`` shows them.

Examples
--------
>>> import numpy as np, funcnets as fn
>>> from funcnets.bases import Polynomial
>>> result = fn.simplify("f(x + y) + f(x - y) = 2*f(x)*f(y)")
>>> x, y = np.random.default_rng(0).uniform(-1, 1, (2, 200))
>>> fitted = fn.fit(result, {"x": x, "y": y, "z": np.cosh(0.8 * (x + y)) + np.cosh(0.8 * (x - y))},
...                 bases=Polynomial(1))
>>> fitted.diagnostics["branch"]["chosen"], round(float(fitted.coefficients("b")), 10)
('cosh', 0.8)
>>> fitted.diagnostics["branch"]["scores"]["cos"]["error"][:40]
'The data do not determine the constants '
"""

import numpy as np

from ...errors import DataError, FitError
from ..form.spec import ModelSpec

__all__ = ["fit_branches", "score", "choose", "FLOOR", "TIE"]

#: Relative size of the residual below which fits count as exact (they tie; the parameters decide).
FLOOR = 1e-10
#: BIC difference within which the branch with fewer constants is preferred (Kass and Raftery 1995).
TIE = 2.0


def fit_branches(problem, fit_branch, source=None):
    """Fit every branch of ``problem``'s model with ``fit_branch`` (the registry's
    :func:`~funcnets.learn.solvers.registry.learn`) and keep the one the data choose.

    Each branch is a problem of its own (:meth:`Problem.derive` with the
    branch's model: the same checked data, weights, bases, constraints and
    method); the choice is made after its learner, as model selection, and
    needs the rows in memory (a chunk ``source`` is refused, naming how to
    stream one branch).
    """
    names = list(problem.spec.branches)
    if source is not None:
        raise DataError(
            f"'{problem.name}' states {len(names)} branches of its general solution ({', '.join(names)}); "
            "choosing among them fits each on the rows in memory. Pass a dict of numpy arrays, or "
            f"stream one branch: fn.fit(result.branches[{names[0]!r}], source, ...).")
    fits, scores = {}, {}
    for name, simplification in problem.spec.branches.items():
        try:
            fitted = fit_branch(problem.derive(spec=ModelSpec.coerce(simplification)))
        except (FitError, DataError) as err:
            scores[name] = {"error": str(err)}
            continue
        fits[name] = fitted
        scores[name] = score(fitted, problem.data, problem.weights)
    if not fits:
        reasons = " ".join(f"[{name}] {s['error']}" for name, s in scores.items())
        raise FitError(f"No branch of the general solution of '{problem.name}' could be fitted to "
                       f"the data ({', '.join(names)}); check that the data follow the network. {reasons}")
    chosen = choose(scores)
    fitted = fits[chosen]
    fitted.diagnostics["branch"] = {
        "chosen": chosen,
        "rule": f"smallest BIC; within {TIE:g} of it, the fewest constants, then the first stated",
        "scores": scores,
    }
    return fitted


def score(fitted, data, weights=None):
    """``{"bic", "rss", "parameters", "n"}`` of a fit on its training ``data`` (module docstring)."""
    predicted = fitted.predict(**{name: data[name] for name in fitted.spec.inputs})
    if len(fitted.spec.outputs) == 1:
        predicted = {fitted.spec.outputs[0]: predicted}
    w = np.ones(len(data[fitted.spec.inputs[0]])) if weights is None else np.asarray(weights, dtype=float)
    kept = w > 0
    w = w / np.mean(w[kept])
    rss, size, n = 0.0, 0.0, 0
    for name, value in predicted.items():
        z = np.asarray(data[name], dtype=float)
        ww = w.reshape((-1,) + (1,) * (z.ndim - 1))
        rss += float(np.sum(ww * (np.asarray(value) - z) ** 2))
        size += float(np.sum(ww * z**2))
        n += int(np.count_nonzero(kept)) * (z.size // len(z))
    k = int(fitted.diagnostics.get("rank", 0)) + len(getattr(fitted, "projected", {}))
    floor = FLOOR**2 * size / n + np.finfo(float).tiny
    bic = n * float(np.log(max(rss / n, floor))) + k * float(np.log(n))
    return {"bic": bic, "rss": rss, "parameters": k, "n": n}


def choose(scores):
    """The branch :func:`fit_branches` keeps, from ``scores`` (name -> :func:`score` or ``error``).

    >>> choose({"a": {"bic": -10.0, "parameters": 2}, "b": {"bic": -9.0, "parameters": 1},
    ...         "c": {"error": "not determined"}})
    'b'
    >>> choose({"a": {"bic": -20.0, "parameters": 2}, "b": {"bic": -9.0, "parameters": 1}})
    'a'
    """
    fitted = {name: s for name, s in scores.items() if "bic" in s}
    best = min(s["bic"] for s in fitted.values())
    near = [name for name, s in fitted.items() if s["bic"] <= best + TIE]
    return min(near, key=lambda name: (fitted[name]["parameters"], list(scores).index(name)))
