"""Learning operators: one interface (``design``, ``update``, ``lifted_matrices``)."""

from .arimoto import Arimoto, DType, PDType, PType
from .base import LearningOperator
from .higher_order import KimBien

__all__ = ["Arimoto", "DType", "KimBien", "LearningOperator", "PDType", "PType"]
