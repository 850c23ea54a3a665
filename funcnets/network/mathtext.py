"""How a function's or a family's name is written in LaTeX (and matplotlib's mathtext).

One rule for the pictures (:func:`funcnets.draw.label`) and the equations
(the LaTeX of a family member, :class:`funcnets.network.families.FamilyMember`):
Greek names become their letters (``alpha`` -> ``\\alpha``), a trailing star a
superscript (``f*`` -> ``f^{*}``), other names of several letters upright text.

>>> latex_head("alpha"), latex_head("f*"), latex_head("speed"), latex_head("F")
('\\\\alpha', 'f^{*}', '\\\\mathrm{speed}', 'F')
>>> latex_head("f*", "-1")
'f^{*-1}'
"""

import re

__all__ = ["latex_head", "GREEK"]

GREEK = frozenset({
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "upsilon", "phi", "chi", "psi",
    "omega", "Gamma", "Delta", "Theta", "Lambda", "Xi", "Pi", "Sigma", "Phi", "Psi", "Omega",
})


def latex_head(head, sup=""):
    """The LaTeX of the name ``head`` (no subscripts), with the superscript ``sup`` after its star."""
    star = head.endswith("*")
    head = head.rstrip("*")
    if head in GREEK:
        head = "\\" + head
    elif len(head) > 1 and not re.fullmatch(r"[A-Za-z]", head):
        head = r"\mathrm{" + head.replace("#", r"\#") + "}"
    sup = ("*" if star else "") + sup
    return head + (f"^{{{sup}}}" if sup else "")
