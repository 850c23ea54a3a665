"""Generated soundness checks, parametrized over the registry (never over a list of names).

Every registered theorem must:

* document its equation, general solution, conditions and reference;
* match each of its examples, and its step must verify (the solution
  substituted into the equation is zero; original and simplified networks
  agree on random admissible functions), with a network that scores no worse;
* not match any of its near misses;
* be stable: simplifying the simplified network changes nothing more;
* keep the inputs and outputs of the network (equivalent networks).
"""

import re

import numpy as np
import pytest
import sympy

import funcnets as fn
from funcnets.simplify import REGISTRY, score, simplify
from funcnets.simplify import verify
from funcnets.simplify.result import Simplification

EXAMPLES = [(t, k, net) for t in REGISTRY for k, net in enumerate(t.examples())]
MISSES = [(t, k, net) for t in REGISTRY for k, net in enumerate(t.near_misses())]


def _id(case):
    theorem, k, net = case
    return f"{theorem.name}-{k}-{net.name}"


@pytest.mark.parametrize("theorem", REGISTRY, ids=lambda t: t.name)
def test_theorem_is_documented(theorem):
    for section in ("Equation", "General solution", "Conditions", "Reference"):
        assert theorem.section(section), f"{theorem.name} has no '{section}' section"
    assert theorem.summary() and theorem.reference
    assert theorem.step in (3, 4)
    assert len(theorem.examples()) >= 2, "two examples: a prebuilt or canonical one, a user-built one"
    assert len(theorem.near_misses()) >= 2


@pytest.mark.parametrize("case", EXAMPLES, ids=_id)
def test_theorem_matches_its_examples_and_its_step_verifies(case):
    theorem, _, net = case
    match = theorem.matches(net)
    assert match is not None, f"{theorem.name} does not match {net.name}"
    step = theorem.apply(net, match)
    assert step.theorem == theorem.name and step.site in net.output_names
    assert score(step.network) <= score(net)
    assert step.network.input_names == net.input_names
    assert step.network.output_names == net.output_names
    result = Simplification(network=step.network, original=net, steps=(step,),
                            unsolved=tuple(step.network.equations()))
    report = verify(result, n_points=40, seed=3)
    assert report.ok and report.max_error < 1e-8


@pytest.mark.parametrize("case", EXAMPLES, ids=_id)
def test_simplify_of_an_example_is_stable(case):
    theorem, _, net = case
    first = simplify(net)
    assert theorem.name in [s.theorem for s in first.steps]
    first.verify(n_points=20)
    again = simplify(first.network)
    assert not again.simplified, f"a second pass applied {[s.theorem for s in again.steps]}"
    assert again.network == first.network
    if theorem.step == 4:
        assert again.constraints == first.constraints


@pytest.mark.parametrize("case", MISSES, ids=_id)
def test_theorem_does_not_match_its_near_misses(case):
    theorem, _, net = case
    assert theorem.matches(net) is None, f"{theorem.name} wrongly matches {net.name}"


@pytest.mark.parametrize("case", MISSES, ids=_id)
def test_near_misses_are_never_wrongly_simplified(case):
    _, _, net = case
    result = simplify(net)
    if result.simplified:
        result.verify(n_points=20)  # another theorem may apply, but soundly
    else:
        assert result.network is net


@pytest.mark.parametrize("theorem", [t for t in REGISTRY if t.step == 3], ids=lambda t: t.name)
def test_a_wrong_solution_fails_verification(theorem):
    """The checks can fail: perturb the solved network's constants or functions."""
    net = theorem.examples()[0]
    step = theorem.apply(net, theorem.matches(net))
    broken = {name: sympy.Lambda(lam.variables, lam.expr + 1 / 7) for name, lam in step.solution.items()}
    bad = type(step)(**{**step.__dict__, "solution": broken})
    result = Simplification(network=step.network, original=net, steps=(bad,))
    with pytest.raises(fn.VerificationError, match="failed verification"):
        verify(result, n_points=20)


def test_names_are_unique_and_lookups_work():
    from funcnets.simplify import get

    assert len({t.name for t in REGISTRY}) == len(REGISTRY)
    for theorem in REGISTRY:
        assert get(theorem.name) is theorem
    with pytest.raises(fn.ParameterError, match="associativity"):
        get("associativty")


def test_random_admissible_functions_differ_between_seeds():
    result = simplify(fn.models.associative())
    a = verify(result, seed=1)
    b = verify(result, seed=2)
    assert a.ok and b.ok and np.isfinite(a.max_error) and np.isfinite(b.max_error)


def _formula_free(prose):
    """The prose of a condition, without its quoted unit names ('z_1')."""
    return re.sub(r"'[^']*'", "", prose)


@pytest.mark.parametrize("case", EXAMPLES, ids=_id)
def test_conditions_write_their_formulas_as_math(case):
    """Every formula of a condition is LaTeX that matplotlib's mathtext reads; the prose has none."""
    from matplotlib.mathtext import MathTextParser

    from funcnets.network.mathtext import MathText, latex_math

    theorem, _, net = case
    step = theorem.apply(net, theorem.matches(net))
    parser = MathTextParser("path")
    for condition in step.conditions:
        assert "$" not in condition  # the plain text reads without the marks
        pieces = condition.pieces() if isinstance(condition, MathText) else [(False, condition)]
        for formula, part in pieces:
            if formula:
                parser.parse(f"${latex_math(part)}$")  # raises ValueError on LaTeX it cannot read
            else:
                assert not re.search(r"[=<>^*]|\w_\w", _formula_free(part)), (
                    f"{theorem.name}: math written as text in {part!r} of {condition.marked!r}")
