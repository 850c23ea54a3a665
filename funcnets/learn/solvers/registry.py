"""The one explicit, ordered registry of learners: the one place that decides which learner runs.

:func:`funcnets.fit` checks its arguments once into a
:class:`~funcnets.learn.problem.Problem` and hands it to :func:`learn`, which
runs the first learner of :data:`REGISTRY` that matches it.  More specific
learners come first:

1. ``rank_limited`` (:class:`~funcnets.learn.rank.RankLimited`): least
   squares without a penalty on Aczel's ``sum_k p_k(s) q_k(t)`` of unknown
   functions -- a product of unknowns, which has no linear form;
2. ``variable_projection`` (:class:`~funcnets.learn.projection.VariableProjection`):
   constants that multiply unknown functions (bisymmetry, weighted Pexider);
3. ``tensor_block`` (:class:`~funcnets.learn.learners.TensorBlockLeastSquares`):
   least squares on a single tensor-product block;
4. ``homogeneous_tensor`` (:class:`~funcnets.learn.solvers.homogeneous.HomogeneousTensor`):
   homogeneous least squares ``x_k W - N_k = 0`` on tensor-product blocks with
   a scale gauge (the simplified rational network), by normal equations;
5. ``linear_program`` (:class:`~funcnets.learn.learners.LinearProgram`):
   minimax and L1 on any linear form;
6. ``general_least_squares`` (:class:`~funcnets.learn.learners.GeneralLeastSquares`):
   least squares on any linear form.

A fit of streamed data is the same call with a chunk source
(:mod:`funcnets.learn.sources`): the least-squares learners read it pass by
pass, the others say why they need their data in memory
(:meth:`~funcnets.learn.learners.Learner.refuse_streamed`).

To add a learner, write its class (see :class:`~funcnets.learn.learners.Learner`)
and add an instance here, before the learners whose problems it takes over.

Examples
--------
>>> [learner.name for learner in REGISTRY]
['rank_limited', 'variable_projection', 'tensor_block', 'homogeneous_tensor', 'linear_program',
 'general_least_squares']
"""

from .branches import fit_branches
from .homogeneous import HomogeneousTensor
from .learners import GeneralLeastSquares, LinearProgram, TensorBlockLeastSquares
from .projection import VariableProjection
from .rank import RankLimited
from ..smoothing._penalty import check_tensor_roughness

__all__ = ["REGISTRY", "learner_for", "learn"]

REGISTRY = (
    RankLimited(),
    VariableProjection(),
    TensorBlockLeastSquares(),
    HomogeneousTensor(),
    LinearProgram(),
    GeneralLeastSquares(),
)
"""Every learner funcnets knows, in the order :func:`learner_for` tries them."""


def learner_for(problem):
    """The first learner of :data:`REGISTRY` that matches ``problem``.

    A ``roughness=`` other than the default is refused here unless that
    learner takes a thin-plate energy (a tensor block).
    """
    learner = next(learner for learner in REGISTRY if learner.matches(problem))
    check_tensor_roughness(problem.energy, learner.thin_plate, problem.name)
    return learner


def learn(problem, source=None):
    """Fit a checked problem with the learner :func:`learner_for` chooses.

    ``source``: None for the problem's arrays in memory, or the chunk source
    of streamed data, which a learner that needs its rows refuses.  A model
    whose general solution has several branches (``spec.branches``:
    d'Alembert's cos, cosh, 1, 0) has each fitted here and the data choose
    one (:func:`~funcnets.learn.solvers.branches.fit_branches`, by BIC).
    """
    if len(problem.spec.branches) > 1:
        return fit_branches(problem, learn, source)
    learner = learner_for(problem)
    if source is not None:
        learner.refuse_streamed(problem)
    return learner.fit(problem, source)
