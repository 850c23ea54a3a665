"""How a function's or a family's name is written in LaTeX (and matplotlib's mathtext).

One rule for the pictures (:func:`funcnets.draw.label`), the equations (the
LaTeX of a family member, :class:`funcnets.network.families.FamilyMember`)
and the conditions of a derivation (:class:`MathText`): Greek names become
their letters (``alpha`` -> ``\\alpha``), a trailing star a superscript
(``f*`` -> ``f^{*}``), the inverse's ``^-1`` a superscript, the parts after
``_`` subscripts, other names of several letters upright text.

>>> latex_head("alpha"), latex_head("f*"), latex_head("speed"), latex_head("F")
('\\\\alpha', 'f^{*}', '\\\\mathrm{speed}', 'F')
>>> latex_head("f*", "-1")
'f^{*-1}'
>>> latex_name("f*_k"), latex_name("f^-1"), latex_name("P_1_2")
('f^{*}_{k}', 'f^{-1}', 'P_{1,2}')
"""

import re

__all__ = ["latex_head", "latex_name", "latex_math", "MathText", "GREEK"]

GREEK = frozenset({
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
})

#: Elementary functions, written as LaTeX writes them (``\cos``), as sympy's printer does.
ELEMENTARY = frozenset({"sin", "cos", "tan", "sinh", "cosh", "tanh", "exp", "log"})

_INVERSE = "^-1"


def latex_head(head, sup=""):
    """The LaTeX of the name ``head`` (no subscripts), with the superscript ``sup`` after its star."""
    star = head.endswith("*")
    head = head.rstrip("*")
    if head in GREEK or head in ELEMENTARY:
        head = "\\" + head
    elif len(head) > 1 and not re.fullmatch(r"[A-Za-z]", head):
        head = r"\mathrm{" + head.replace("#", r"\#") + "}"
    sup = ("*" if star else "") + sup
    return head + (f"^{{{sup}}}" if sup else "")


def latex_name(name):
    """The LaTeX of a function, unit or constant name: its head, an inverse's ``^-1``, its subscripts."""
    inverse = name.endswith(_INVERSE)
    parts = name.removesuffix(_INVERSE).split("_")
    head, subs = parts[0], [p for p in parts[1:] if p]
    return latex_head(head, "-1" if inverse else "") + (f"_{{{','.join(subs)}}}" if subs else "")


# The tokens of a formula written in plain text (``f(x_0) = a``, ``a != 0``, ``{f_k : k = 0..79}``).
_TOKEN = re.compile(r"""
    (?P<name>[^\W\d](?:[^\W_]|[#'.](?!\.))*(?:\*(?![*(]|[^\W_]))?(?:_(?:[^\W_]|[#'.](?!\.))+)*(?:\^-1)?)
  | (?P<number>\d+(?:\.\d+)?)
  | (?P<power>\*\*|\^)
  | (?P<op>!=|<=|>=|\.\.|[-+=<>*,:;()\[\]{}/|])
  | (?P<space>\s+)
""", re.VERBOSE)

_OPERATORS = {"!=": r" \neq ", "<=": r" \leq ", ">=": r" \geq ", "..": r", \ldots, ", "*": " ",
              "{": r"\{", "}": r"\}", "=": " = ", "<": " < ", ">": " > ", "+": " + ", "-": " - ",
              ":": r" : ", ",": ", ", ";": "; "}


def latex_math(text):
    """The LaTeX of a formula written in plain text, names by :func:`latex_name`.

    ``!=`` becomes ``\\neq``, ``**`` and ``^`` a superscript, ``*`` a product
    (a space), ``..`` an ellipsis, braces a set.

    >>> print(latex_math("f(x_0) = a, a != 0"))
    f(x_{0}) = a, a \\neq 0
    >>> print(latex_math("{f*_k : k = 0..79}"))
    \\{f^{*}_{k} : k = 0, \\ldots, 79\\}
    >>> print(latex_math("a**2, a*b, B^T"))
    a^{2}, a b, B^{T}
    >>> print(latex_math("a = -sqrt(d)"))
    a = - \\sqrt{d}
    """
    tokens, pos = [], 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:
            raise ValueError(f"cannot write {text[pos:]!r} of the formula {text!r} in LaTeX")
        tokens.append((match.lastgroup, match.group()))
        pos = match.end()
    out, items, parens = [], [t for t in tokens if t[0] != "space"], []
    i = 0
    while i < len(items):
        kind, value = items[i]
        if kind == "name" and value == "sqrt" and i + 1 < len(items) and items[i + 1][1] == "(":
            out.append(r"\sqrt{")  # sqrt(d) as sympy writes it, \sqrt{d}
            parens.append("}")
            i += 2
            continue
        if value in "()" and kind == "op":
            if value == "(":
                parens.append(")")
            out.append(parens.pop() if value == ")" and parens else value)
        elif kind == "power":
            sign = ""
            if i + 1 < len(items) and items[i + 1][1] == "-":
                sign, i = "-", i + 1
            i += 1
            if i == len(items):
                raise ValueError(f"the formula {text!r} ends with a power without exponent")
            exponent = items[i][1] if items[i][0] == "number" else latex_name(items[i][1])
            out.append(f"^{{{sign}{exponent}}}")
        elif kind == "name":
            if i and (items[i - 1][0] in ("name", "number") or items[i - 1][1] == ")"):
                out.append(" ")  # "a t" is a product: keep the names apart
            out.append(latex_name(value))
        elif kind == "number":
            out.append(value)
        else:
            out.append(_OPERATORS.get(value, value))
        i += 1
    return re.sub(r" {2,}", " ", "".join(out)).strip()


class MathText(str):
    """Text with formulas between ``$`` signs; as a ``str``, the text without the signs.

    The plain text reads as before (``f^-1``, ``a != 0``); :meth:`latex`
    writes the prose escaped and each formula with :func:`latex_math`, and
    :meth:`pieces` gives both parts to other formats (Markdown).

    >>> cond = MathText("$f$ strictly monotone (so $f^-1$ exists), $a != 0$")
    >>> print(cond)
    f strictly monotone (so f^-1 exists), a != 0
    >>> print(cond.latex())
    $f$ strictly monotone (so $f^{-1}$ exists), $a \\neq 0$
    """

    def __new__(cls, marked):
        self = super().__new__(cls, marked.replace("$", ""))
        self.marked = marked
        return self

    def __getnewargs__(self):  # copies and pickles keep the formulas
        return (self.marked,)

    def pieces(self):
        """``(is_formula, text)`` pairs, in order (all prose when a name holds a ``$``)."""
        if self.marked.count("$") % 2:
            return [(False, str(self))]
        return [(i % 2 == 1, part) for i, part in enumerate(self.marked.split("$")) if part]

    def latex(self, escape=lambda text: text):
        """LaTeX: each formula in ``$...$``, the prose through ``escape``.

        A formula :func:`latex_math` cannot read (a name with characters it
        does not know) is written as prose.
        """
        out = []
        for formula, part in self.pieces():
            try:
                out.append(f"${latex_math(part)}$" if formula else escape(part))
            except ValueError:
                out.append(escape(part))
        return "".join(out)
