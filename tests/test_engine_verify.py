"""verify() checks the steps taken, reports what is left unsolved, raises only for a wrong step
(issue 13, item 4)."""

from dataclasses import replace

import pytest
import sympy

import funcnets as fn
from funcnets.errors import VerificationError
from funcnets.simplify import simplify
from funcnets.simplify.result import Simplification


def two_outputs():
    """One associative output (solved) and one permuted near miss (left unsolved)."""
    net = fn.Network("half solved")
    w, y, x = net.inputs("w", "y", "x")
    A = net.function("A", arity=2)
    B = net.function("B", arity=2)
    net.output("v", net.neuron(B, net.neuron(B, x, y), w), net.neuron(B, w, net.neuron(B, y, x)))
    net.output("u", net.neuron(A, x, net.neuron(A, y, w)), net.neuron(A, net.neuron(A, x, y), w))
    return net


def test_a_partly_solved_network_verifies_and_lists_what_is_left():
    result = simplify(two_outputs())
    assert [s.theorem for s in result.steps][:1] == ["associativity"] and result.unsolved
    report = result.verify()
    assert report.ok and not report.complete
    assert report.unsolved == ["B(B(x, y), w) = B(w, B(y, x))"]
    assert report.unsolved_sites == ["v"]
    assert report.max_error < 1e-10 and report.max_disagreement < 1e-10
    assert "unsolved: B(B(x, y), w) = B(w, B(y, x))" in str(report)


def test_nothing_applied_is_reported_not_raised():
    net = fn.Network("nothing")
    x, y = net.inputs("x", "y")
    F = net.function("F", arity=2)
    net.output("z", net.neuron(F, x, y), net.neuron(F, y, net.neuron(F, x, x)))
    result = simplify(net)
    assert not result.applied
    report = result.verify()
    assert report.ok and not report.complete and report.symbolic == []
    assert "no step was taken" in str(report)


def test_a_wrong_step_still_raises():
    result = simplify(two_outputs())
    step = result.steps[0]
    wrong = {name: sympy.Lambda(lam.variables, lam.expr + 1) for name, lam in step.solution.items()}
    bad = Simplification(network=result.network, original=result.original,
                         steps=(replace(step, solution=wrong),) + result.steps[1:],
                         unsolved=result.unsolved)
    with pytest.raises(VerificationError, match="symbolic checks failed"):
        bad.verify()


def test_a_complete_simplification_is_complete():
    report = simplify(fn.models.associative()).verify()
    assert report.ok and report.complete and report.unsolved == []
