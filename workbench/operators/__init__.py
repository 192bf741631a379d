"""Learning operators: one interface (``design``, ``update``, ``lifted_matrices``); Arimoto and
Kim-Bien laws; norm-optimal and inverse-based operators posed as convex programmes
(``norm_optimal``, ``inverse``, ``optimal_filter``); and the position + velocity designs of
Suzuki et al. (``bezout``), which return learning filters."""

from .arimoto import Arimoto, DType, PDType, PType
from .base import LearningOperator
from .bezout import (
    PositionVelocityDesign,
    bezout_operator,
    optimal_bezout_operator,
    pseudo_inverse_operator,
)
from .higher_order import KimBien
from .inverse import ModelInverse, StableInverseLaw
from .norm_optimal import NormOptimal
from .optimal_filter import OptimalFilter

__all__ = [
    "Arimoto", "DType", "KimBien", "LearningOperator", "ModelInverse", "NormOptimal", "PDType", "PType", "PositionVelocityDesign",
    "OptimalFilter", "StableInverseLaw", "bezout_operator", "optimal_bezout_operator", "pseudo_inverse_operator",
]
