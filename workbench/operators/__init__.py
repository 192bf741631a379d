"""Learning operators: one contract (``design``, ``update``, ``lifted_matrices``, declared ``tags``) and one
registry of kinds (``registry``: ``register``, ``all_operators``, ``create``); Arimoto and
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
    "LearningOperator": "base", "OperatorTags": "base",
    "BasisFunctionILC": "basis",
    "BezoutOperator": "bezout", "OptimalBezoutOperator": "bezout", "PseudoInverseOperator": "bezout",
    "PositionVelocityDesign": "bezout", "bezout_operator": "bezout", "optimal_bezout_operator": "bezout",
    "pseudo_inverse_operator": "bezout",
    "FilterOperator": "filter",
    "Gradient": "gradient", "ModelFree": "gradient", "adjoint_experiment": "gradient",
    "GaussNewtonILC": "gauss_newton", "NonlinearTrial": "gauss_newton",
    "KimBien": "higher_order",
    "ModelInverse": "inverse", "StableInverseLaw": "inverse",
    "NormOptimal": "norm_optimal",
    "OptimalFilter": "optimal_filter",
    "FRFFilter": "frf_design", "optimal_frf_filter": "frf_design",
    "PointToPoint": "point_to_point",
    "PositionInverse": "position", "position_inverse_filter": "position",
    "all_operators": "registry", "create": "registry", "operator_class": "registry", "parameters": "registry",
    "register": "registry",
}

__getattr__, __dir__ = _attach(__name__, _LAZY)

if TYPE_CHECKING:  # the same names, eagerly, for type checkers and IDEs
    from .arimoto import Arimoto, DType, PDType, PType
    from .base import LearningOperator, OperatorTags
    from .basis import BasisFunctionILC
    from .bezout import (
        BezoutOperator,
        OptimalBezoutOperator,
        PositionVelocityDesign,
        PseudoInverseOperator,
        bezout_operator,
        optimal_bezout_operator,
        pseudo_inverse_operator,
    )
    from .filter import FilterOperator
    from .frf_design import FRFFilter, optimal_frf_filter
    from .gauss_newton import GaussNewtonILC, NonlinearTrial
    from .gradient import Gradient, ModelFree, adjoint_experiment
    from .higher_order import KimBien
    from .inverse import ModelInverse, StableInverseLaw
    from .norm_optimal import NormOptimal
    from .optimal_filter import OptimalFilter
    from .point_to_point import PointToPoint
    from .position import PositionInverse, position_inverse_filter
    from .registry import all_operators, create, operator_class, parameters, register

__all__ = [
    "Arimoto", "DType", "KimBien", "LearningOperator", "ModelInverse", "NormOptimal", "PDType", "PType", "PositionVelocityDesign",
    "OptimalFilter", "StableInverseLaw", "bezout_operator", "optimal_bezout_operator", "pseudo_inverse_operator",
    "BezoutOperator", "FilterOperator", "GaussNewtonILC", "NonlinearTrial", "OperatorTags", "OptimalBezoutOperator",
    "PositionInverse", "PseudoInverseOperator", "all_operators", "create", "operator_class", "parameters",
    "position_inverse_filter", "register",
    "Gradient", "ModelFree", "adjoint_experiment",
    "BasisFunctionILC",
    "PointToPoint",
    "FRFFilter", "optimal_frf_filter",
]
