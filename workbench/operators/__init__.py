"""Learning operators: one interface (``design``, ``update``, ``lifted_matrices``), and the
position + velocity designs of Suzuki et al. (``bezout``), which return learning filters."""

from .arimoto import Arimoto, DType, PDType, PType
from .base import LearningOperator
from .bezout import (
    PositionVelocityDesign,
    bezout_operator,
    optimal_bezout_operator,
    pseudo_inverse_operator,
)
from .higher_order import KimBien

__all__ = [
    "Arimoto", "DType", "KimBien", "LearningOperator", "PDType", "PType", "PositionVelocityDesign",
    "bezout_operator", "optimal_bezout_operator", "pseudo_inverse_operator",
]
