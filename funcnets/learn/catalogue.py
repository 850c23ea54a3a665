"""docs/catalogue.md: every registered theorem with what ``fn.fit`` learns after it.

One row per theorem of :data:`funcnets.simplify.REGISTRY`: its equation,
general solution, the branches its step states (:mod:`funcnets.simplify.branches`)
and conditions (from the class docstring) and its reference, the learner that
:func:`funcnets.learn.registry.learner_for` chooses for the simplified first
example (asked of the registry, so the table names the learner ``fn.fit``
runs), and what that learner solves, found by building the example's linear
form, not written by hand, so the table cannot drift from the code.  The test
suite checks that docs/catalogue.md is exactly :func:`render_catalogue`;
regenerate it with::

    python -m funcnets.learn.catalogue docs/catalogue.md

Examples
--------
>>> from funcnets.simplify import get
>>> learned(get("cauchy_exponential"))
'least squares on log(z) = c*x + c*y (the known outer function undone; nonlinear.refine fits in z)'
>>> learner_of(get("aczel_bilinear"))
'rank_limited'
"""

import argparse

import sympy

from ..errors import FitError
from .._io import atomic_write
from ..simplify import REGISTRY, simplify
from .form.linear_form import LinearForm
from .solvers.problem import check_problem
from .solvers.projection import lifted, projected_constants
from .solvers.registry import learner_for

__all__ = ["render_catalogue", "learned", "learner_of", "branches_of"]


def _one_line(text):
    return " ".join(text.split()).replace("|", "/")


def _learning(theorem):
    """``(learner, problem)`` for the simplified first example of ``theorem``; learner None if none
    matches, with the FitError that says why in place of the problem."""
    problem = check_problem(simplify(theorem.examples()[0]), None, None, streamed=True)
    try:
        return learner_for(problem), problem
    except FitError as err:  # no linear form, and no learner of its own for the model
        return None, err


def learner_of(theorem):
    """The name of the registered learner that ``fn.fit`` runs on the first example of ``theorem``."""
    learner, _ = _learning(theorem)
    return learner.name if learner is not None else "none"


def learned(theorem):
    """What fit learns from the simplified first example of ``theorem``, in words."""
    learner, problem = _learning(theorem)
    if learner is None:
        return f"not learned: {str(problem).split(': ', 1)[-1].split('.')[0]}"
    spec = problem.spec
    if learner.name == "variable_projection":  # the constants become data while the linear part is solved
        projected = projected_constants(spec)
        names = ", ".join(projected)
        spec = lifted(spec, projected)
        form = LinearForm(spec)
        inner = (_describe(form, spec) if form.functions or spec.constants else
                 "nothing linear is left: least_squares fits the residual itself")
        return (f"variable projection (funcnets.learn.projection): least_squares over {names}; "
                f"for fixed {names}, {inner}")
    if learner.name == "rank_limited":
        return ("rank-limited separable model (funcnets.learn.rank): full tensor fit, truncated SVD, "
                "alternating least squares")
    if learner.name == "tensor_block":
        return "linear least squares on the tensor-product constants (structured solver)"
    return _describe(problem.form, spec)


def branches_of(theorem):
    """The branches of the general solution that the first example's step states, in words.

    >>> from funcnets.simplify import get
    >>> branches_of(get("dalembert_equation"))
    'cos, cosh, one, zero (fn.fit fits each and keeps the one of smallest BIC)'
    >>> branches_of(get("cauchy_additive"))
    'one family'
    """
    names = list(simplify(theorem.examples()[0]).branches)
    if not names:
        return "one family"
    return f"{', '.join(names)} (fn.fit fits each and keeps the one of smallest BIC)"


def _describe(form, spec):
    """The linear problem of each output of ``form``, in words."""
    parts = []
    for output in form.outputs:
        inner = output.inner.sympy(spec.constants)
        if output.transform is not None and output.transform.scaled:
            d = output.transform.scaled
            inner = inner.xreplace({sympy.Symbol(d): sympy.Symbol(f"log(abs({d}))")})
        if output.transform is not None:
            parts.append(f"least squares on {output.transform.describe(output.name)} = {inner} (the known "
                         "outer function undone; nonlinear.refine fits in " f"{output.name})")
        elif output.outer is not None:
            parts.append(f"linear least squares on {inner} - {output.outer}({output.name}) = 0 "
                         f"(implicit in {output.outer})")
        else:
            parts.append(f"linear least squares: {output.name} = {inner}")
    return "; ".join(parts)


def render_catalogue():
    """The Markdown of docs/catalogue.md."""
    lines = [
        "# Catalogue: the theorems and what fit learns after them",
        "",
        "Generated from `funcnets.simplify.REGISTRY` by `python -m funcnets.learn.catalogue "
        "docs/catalogue.md`; the last two columns are the learner `fn.fit` runs on the "
        "simplified first example of each theorem (`funcnets.simplify.get(name).examples()[0]`), "
        "as `funcnets.learn.registry.learner_for` chooses it, and what that learner solves, found "
        "by building the example's linear form (for a theorem with branches, of its first branch). "
        "The branches are the families of the general solution the theorem states; `fn.fit` fits "
        "each and chooses by the data (`funcnets.learn.solvers.branches`). The conditions and "
        "references are the theorem's own (its docstring); each theorem has a worked page in "
        "[theory/](theory/index.md).",
        "",
        "| theorem | step | equation | general solution | branches | conditions | reference | learner | "
        "what fit learns |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for theorem in REGISTRY:
        equation = _one_line(theorem.section("Equation"))
        solution = _one_line(theorem.section("General solution").split("\n\n")[0])
        conditions = _one_line(theorem.section("Conditions"))
        lines.append(f"| [`{theorem.name}`](theory/{theorem.name}.md) | {theorem.step} | {equation} | "
                     f"{solution} | {branches_of(theorem)} | {conditions} | {_one_line(theorem.reference)} | "
                     f"`{learner_of(theorem)}` | {_one_line(learned(theorem))} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # pragma: no cover
    parser = argparse.ArgumentParser(prog="python -m funcnets.learn.catalogue",
                                     description="Write the theorem catalogue (docs/catalogue.md) as Markdown.")
    parser.add_argument("path", nargs="?", default="docs/catalogue.md", help="where to write it")
    atomic_write(parser.parse_args().path, render_catalogue())
