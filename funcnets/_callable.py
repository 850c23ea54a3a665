"""A module callable as its main function: ``funcnets.simplify`` and ``funcnets.draw``.

``fn.simplify(net)`` and ``fn.draw(net)`` call functions; ``funcnets.simplify`` (a stage
of the pipeline, with ``REGISTRY``, ``tensor``, ...) and ``funcnets.draw``
(``MAX_MEMBERS``, ``label``) are also modules.  One attribute of ``funcnets`` cannot be
both, so the module is the attribute, and calling it calls its function: then
``import funcnets.simplify.tensor as T`` and ``funcnets.simplify.REGISTRY`` work, and so
does ``fn.simplify(net)``.

Examples
--------
>>> import funcnets as fn
>>> fn.simplify.REGISTRY is fn.simplify.registry.REGISTRY
True
>>> fn.simplify(fn.models.associative()).network.name
'associative'
"""

import inspect
import sys
import types


class CallableModule(types.ModuleType):
    """A module whose call is its ``__function__``."""

    def __call__(self, *args, **kwargs):
        return self.__function__(*args, **kwargs)

    @property
    def __signature__(self):
        return inspect.signature(self.__function__)


def make_callable(name, function):
    """Make the imported module ``name`` callable as ``function``."""
    module = sys.modules[name]
    module.__function__ = function
    module.__class__ = CallableModule
