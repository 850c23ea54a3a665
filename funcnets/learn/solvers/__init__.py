"""The learners and their solvers: which learner runs, and how each solves its problem.

* :mod:`~funcnets.learn.solvers.problem`: the checked problem (arguments validated once);
* :mod:`~funcnets.learn.solvers.registry`: the one ordered registry that picks the learner;
* :mod:`~funcnets.learn.solvers.learners`, :mod:`~funcnets.learn.solvers.rank`,
  :mod:`~funcnets.learn.solvers.projection`: the learners;
* :mod:`~funcnets.learn.solvers.lstsq`, :mod:`~funcnets.learn.solvers.lp`: constrained least
  squares and linear programs; :mod:`~funcnets.learn.solvers.system`: a form's rows and checks;
* :mod:`~funcnets.learn.solvers.streamed`: a learner's passes over a chunk source;
* :mod:`~funcnets.learn.solvers.outer`, :mod:`~funcnets.learn.solvers.invert`,
  :mod:`~funcnets.learn.solvers.nonlinear`: known outer functions, their inverses and the
  refinement in the outputs' own units.

The old flat paths (``funcnets.learn.lstsq`` ...) name the same modules.
"""

__all__ = []  # the names live in the modules above
