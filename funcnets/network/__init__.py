"""Stage 1: the functional network as a graph, its equations, evaluation and files."""

from ._evaluate import Evaluation, evaluate
from .functions import PRODUCT, SUM, TENSOR, InverseFunction, NeuralFunction, Operator, inverse_name
from .graph import Network, Neuron, Unit

__all__ = [
    "Network",
    "Unit",
    "Neuron",
    "NeuralFunction",
    "InverseFunction",
    "Operator",
    "SUM",
    "PRODUCT",
    "TENSOR",
    "inverse_name",
    "Evaluation",
    "evaluate",
]
