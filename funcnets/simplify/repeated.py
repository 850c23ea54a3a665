"""Pexider's equations with some functions repeated: f(x + y) = g(x) + g(y), f(x + y) = f(x) + g(y).

Pexider's general solution (:mod:`funcnets.simplify.cauchy`) gives every
function the same one-parameter shape with its own level; when two of the
functions are the same function their levels are equal, which fixes some of
the free constants.  ``f(x + y) = g(x) + g(y)`` gives ``g = c x + d/2`` and
``f = c x + d``; ``f(x + y) = f(x) + g(y)`` gives ``f = c x + d``, ``g = c x``.
Cauchy's equations (all functions equal) and Pexider's (all distinct) are
the other registered theorems; these classes take the patterns in between,
in two or more variables.

Examples
--------
>>> from funcnets.simplify import simplify
>>> net = PexiderAdditiveRepeated.examples()[0]
>>> net.equations()
[Eq(f(x + y), g(x) + g(y))]
>>> result = simplify(net)
>>> result.expressions["z"], result.solutions["g"]
(c*x + c*y + d, Lambda(t, c*t + d/2))
"""

from .cauchy import _OperationEquation

__all__ = ["PexiderAdditiveRepeated", "PexiderExponentialRepeated",
           "PexiderLogarithmicRepeated", "PexiderPowerRepeated"]

_REFERENCE = ("Pexider (1903); J. Aczel, Lectures on Functional Equations and Their "
              "Applications, Academic Press, 1966")


class PexiderAdditiveRepeated(_OperationEquation):
    """Pexider's additive equation with repeated functions (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1 + ... + x_n) = g_1(x_1) + ... + g_n(x_n), n >= 2, where some but not
    all of f, g_1, ..., g_n are the same function (f(x + y) = g(x) + g(y),
    f(x + y) = f(x) + g(y)).

    General solution
    ----------------
    Pexider's: f(x) = c x + d, g_i(x) = c x + a_i with a_1 + ... + a_n = d;
    equal functions have equal levels (f(x + y) = g(x) + g(y): g(x) = c x + d/2;
    f(x + y) = f(x) + g(y): g(x) = c x).  The output becomes
    z = c (x_1 + ... + x_n) + d.

    Conditions
    ----------
    One of the functions continuous at a point (or bounded on an interval);
    x_1, ..., x_n vary independently.  c and d are unique; levels left free
    by the identification are not identifiable from z.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14
    (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their
    Applications, Academic Press, 1966 (Pexider's equations), with the levels
    identified as above.
    """

    name = "pexider_additive_repeated"
    inner, outer, pattern = "+", "+", "repeated"
    reference = _REFERENCE


class PexiderExponentialRepeated(_OperationEquation):
    """Pexider's exponential equation with repeated functions (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1 + ... + x_n) = g_1(x_1) ... g_n(x_n), n >= 2, where some but not
    all of the functions are the same (f(x + y) = g(x) g(y), f(x + y) = f(x) g(y)).

    General solution
    ----------------
    Pexider's: f(x) = d exp(c x), g_i(x) = a_i exp(c x) with a_1 ... a_n = d;
    equal functions have equal levels (f(x + y) = g(x) g(y): g(x) =
    sqrt(d) exp(c x), the other solution -sqrt(d) exp(c x); f(x + y) = f(x) g(y):
    g(x) = exp(c x)).  The output becomes z = d exp(c (x_1 + ... + x_n)).

    Conditions
    ----------
    The functions on the right not identically zero, one of them continuous
    at a point; x_1, ..., x_n vary independently.  c and d are unique.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14
    (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their
    Applications, Academic Press, 1966 (Pexider's equations), with the levels
    identified as above.
    """

    name = "pexider_exponential_repeated"
    inner, outer, pattern = "+", "*", "repeated"
    reference = _REFERENCE
    extra_conditions = ("the functions on the right are not identically zero",)


class PexiderLogarithmicRepeated(_OperationEquation):
    """Pexider's logarithmic equation with repeated functions (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1 ... x_n) = g_1(x_1) + ... + g_n(x_n), n >= 2, where some but not all
    of the functions are the same (f(x y) = g(x) + g(y), f(x y) = f(x) + g(y)).

    General solution
    ----------------
    Pexider's: f(x) = c log(x) + d, g_i(x) = c log(x) + a_i with
    a_1 + ... + a_n = d; equal functions have equal levels.  The output
    becomes z = c log(x_1 ... x_n) + d.

    Conditions
    ----------
    x_1, ..., x_n > 0; one of the functions continuous at a point; the
    variables vary independently.  c and d are unique.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14
    (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their
    Applications, Academic Press, 1966 (Pexider's equations), with the levels
    identified as above.
    """

    name = "pexider_logarithmic_repeated"
    inner, outer, pattern, positive = "*", "+", "repeated", True
    reference = _REFERENCE


class PexiderPowerRepeated(_OperationEquation):
    """Pexider's power equation with repeated functions (Pexider 1903; Aczel 1966).

    Equation
    --------
    f(x_1 ... x_n) = g_1(x_1) ... g_n(x_n), n >= 2, where some but not all of
    the functions are the same (f(x y) = g(x) g(y), f(x y) = f(x) g(y)).

    General solution
    ----------------
    Pexider's: f(x) = d x^c, g_i(x) = a_i x^c with a_1 ... a_n = d; equal
    functions have equal levels (f(x y) = g(x) g(y): g(x) = sqrt(d) x^c, the
    other solution -sqrt(d) x^c).  The output becomes z = d (x_1 ... x_n)^c.

    Conditions
    ----------
    x_1, ..., x_n > 0; the functions on the right not identically zero, one
    of them continuous at a point; the variables vary independently.  c and
    d are unique.

    Reference
    ---------
    J. Pexider, Notiz ueber Funktionaltheoreme, Monatsh. Math. Phys. 14
    (1903) 293-301; J. Aczel, Lectures on Functional Equations and Their
    Applications, Academic Press, 1966 (Pexider's equations), with the levels
    identified as above.
    """

    name = "pexider_power_repeated"
    inner, outer, pattern, positive = "*", "*", "repeated", True
    reference = _REFERENCE
    extra_conditions = ("the functions on the right are not identically zero",)
