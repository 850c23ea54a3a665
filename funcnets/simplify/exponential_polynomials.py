"""The branches of the Levi-Civita equation: exponential polynomials of order at most n.

An exponential polynomial of order m is a sum of blocks: a real exponent
lambda with a polynomial factor of degree m_j - 1 (order m_j), or a complex
pair alpha +- i beta with polynomial factors of degree m_j - 1 in front of
exp(alpha u) cos(beta u) and exp(alpha u) sin(beta u) (order 2 m_j).  Each
*structure* (a multiset of blocks of total order at most n) is one branch of
the general solution of f(s + t) = a_1(s) b_1(t) + ... + a_n(s) b_n(t);
:func:`branch_solution` writes its f, and the factors a_k, b_k that the
addition formulas give:

- (p + q)^j exp(lambda (p + q)) = sum_i C(j, i) p^(j - i) exp(lambda p) q^i exp(lambda q);
- cos and sin of beta (p + q) by the addition theorems.

Pairs beyond the order are 0 (a_k = b_k = 0).

Examples
--------
>>> [name for name, _ in structures(2)]
['exp + exp', 'poly1*exp', 'exp*cos', 'exp']
>>> import sympy
>>> s, t = sympy.symbols("s t")
>>> name, f, pairs, constants = branch_solution((("R", 2),), (("a_1", "b_1"), ("a_2", "b_2")),
...                                             s, t, 1, 1, set())
>>> f
Lambda(u, c_1*exp(lambda_1*u) + c_2*u*exp(lambda_1*u))
>>> pairs["a_2"], pairs["b_2"]
(Lambda(s, c_2*exp(lambda_1*s)), Lambda(t, t*exp(lambda_1*t)))
"""

import itertools
from math import comb

import sympy

from .matching import fresh_name

__all__ = ["structures", "branch_solution"]

_u = sympy.Symbol("u")


def structures(n):
    """``(name, blocks)`` of every exponential polynomial of order 1 to n, by decreasing order,
    then fewer complex pairs, then more blocks (the n distinct real exponents first); a block
    is ("R", m) or ("C", m)."""
    blocks = [("R", m) for m in range(1, n + 1)] + [("C", m) for m in range(1, n // 2 + 1)]
    found = []
    for count in range(1, n + 1):
        for combo in itertools.combinations_with_replacement(blocks, count):
            order = sum(m if kind == "R" else 2 * m for kind, m in combo)
            if order <= n:
                found.append((order, combo))
    found.sort(key=lambda item: (-item[0], sum(kind == "C" for kind, _ in item[1]), -len(item[1])))
    return [(_name(combo), combo) for _, combo in found]


def _name(blocks):
    def one(kind, m):
        poly = f"poly{m - 1}*" if m > 1 else ""
        return poly + ("exp" if kind == "R" else "exp*cos")
    return " + ".join(one(kind, m) for kind, m in blocks)


def branch_solution(blocks, pairs, s, t, w1, w2, taken):
    """``(name, f, factors, constants)`` of the structure ``blocks``: f as a Lambda of u, the
    pairs' functions (name -> Lambda of s or t) and the new constants' names, fresh in ``taken``."""
    p, q = w1 * s, w2 * t
    terms, factors, constants = [], [], []

    def new(base):
        name = fresh_name(base, taken)
        constants.append(name)
        return sympy.Symbol(name)

    linear = [(kind, m) for kind, m in blocks]
    coefficients = [[new(f"c_{len(constants) + 1}") for _ in range(m if kind == "R" else 2 * m)]
                    for kind, m in linear]
    k_real = k_complex = 0
    for (kind, m), coef in zip(linear, coefficients):
        if kind == "R":
            k_real += 1
            lam = new(f"lambda_{k_real}")
            terms += [c * _u**j * sympy.exp(lam * _u) for j, c in enumerate(coef)]
            for i in range(m):
                a = sum(coef[j] * comb(j, i) * p ** (j - i) for j in range(i, m)) * sympy.exp(lam * p)
                factors.append((a, q**i * sympy.exp(lam * q)))
        else:
            k_complex += 1
            alpha, beta = new(f"alpha_{k_complex}"), new(f"beta_{k_complex}")
            c, d = coef[:m], coef[m:]
            terms += [_u**j * sympy.exp(alpha * _u) * (c[j] * sympy.cos(beta * _u) + d[j] * sympy.sin(beta * _u))
                      for j in range(m)]
            cp, sp = sympy.cos(beta * p), sympy.sin(beta * p)
            for i in range(m):
                near = [(comb(j, i) * p ** (j - i), j) for j in range(i, m)]
                a_cos = sum(w * (c[j] * cp + d[j] * sp) for w, j in near) * sympy.exp(alpha * p)
                a_sin = sum(w * (d[j] * cp - c[j] * sp) for w, j in near) * sympy.exp(alpha * p)
                base = q**i * sympy.exp(alpha * q)
                factors += [(a_cos, base * sympy.cos(beta * q)), (a_sin, base * sympy.sin(beta * q))]
    solution = {}
    for k, (a_name, b_name) in enumerate(pairs):
        a, b = factors[k] if k < len(factors) else (sympy.Integer(0), sympy.Integer(0))
        solution[a_name], solution[b_name] = sympy.Lambda(s, a), sympy.Lambda(t, b)
    return _name(blocks), sympy.Lambda(_u, sympy.Add(*terms)), solution, tuple(constants)
