"""The general learner's penalty and penalized solve, moved to :mod:`funcnets.learn.smoothing`."""

from .smoothing import LAMBDA_GRID, choose_penalty, penalized_solve, penalty_matrix  # noqa: F401

__all__ = ["penalty_matrix", "choose_penalty", "penalized_solve", "LAMBDA_GRID"]
