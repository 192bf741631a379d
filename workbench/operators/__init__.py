"""Learning operators: one interface (``design``, ``update``, ``lifted_matrices``); Arimoto and
Kim-Bien laws; norm-optimal and inverse-based operators posed as convex programmes
(``norm_optimal``, ``inverse``, ``optimal_filter``); and the position + velocity designs of
Suzuki et al. (``bezout``), which return learning filters."""

from typing import TYPE_CHECKING

from .._lazy import attach as _attach

# Public name -> the submodule that defines it; each loads on first use (PEP 562, ``workbench._lazy``):
# ``optimal_filter`` and ``norm_optimal`` need cvxpy only when they solve, and nothing here is imported
# by ``import workbench.operators``.
_LAZY = {
    "Arimoto": "arimoto", "DType": "arimoto", "PDType": "arimoto", "PType": "arimoto",
    "LearningOperator": "base",
    "PositionVelocityDesign": "bezout", "bezout_operator": "bezout", "optimal_bezout_operator": "bezout",
    "pseudo_inverse_operator": "bezout",
    "KimBien": "higher_order",
    "ModelInverse": "inverse", "StableInverseLaw": "inverse",
    "NormOptimal": "norm_optimal",
    "OptimalFilter": "optimal_filter",
}

__getattr__, __dir__ = _attach(__name__, _LAZY)

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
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
