"""The learners and their solvers: which learner runs, and how each solves its problem.

* :mod:`~funcnets.learn.solvers.problem`: the checked problem (arguments validated once);
* :mod:`~funcnets.learn.solvers.registry`: the one ordered registry that picks the learner;
* :mod:`~funcnets.learn.solvers.learners`, :mod:`~funcnets.learn.solvers.rank`,
  :mod:`~funcnets.learn.solvers.projection`: the learners;
* :mod:`~funcnets.learn.solvers.lstsq`, :mod:`~funcnets.learn.solvers.lp`: constrained least
  squares and linear programs; :mod:`~funcnets.learn.solvers.system`: a form's rows and checks;
* :mod:`~funcnets.learn.solvers.gauge`: which uniqueness constraints a fit keeps;
* :mod:`~funcnets.learn.solvers.streamed`: a learner's passes over a chunk source, and
  :mod:`~funcnets.learn.solvers.distributed` (``fit_distributed``) over Dask blocks;
* :mod:`~funcnets.learn.solvers.nonlinear`: the one nonlinear least-squares loop (the
  refinement in the outputs' own units after a known outer function was undone, and the
  variable projections of ``projection`` and ``rank``).

The old flat paths (``funcnets.learn.lstsq`` ...) name the same modules.
"""

__all__ = []  # the names live in the modules above
