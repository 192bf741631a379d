"""The one registry of learning laws: ``{kind: class}`` (scikit-learn's ``all_estimators`` idea).

A law is registered where it is defined::

    @register                      # kind = the class name
    class MyLaw(LearningOperator): ...

    @register(kind="Filter")       # a kind other than the class name (a problem file's ``kind``)
    class FilterOperator(LearningOperator): ...

Everything that lists laws reads this registry: the problem schema and its defaults (the constructor's
parameters of each class), ``workbench schema``, the design builder of problem files, the docs and the
conformance suite. Every module of :mod:`workbench.operators` is imported on the first query, so a new
law is one module in ``workbench/operators/`` with one ``@register`` (and its tests).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, TypeVar, overload

from ..exceptions import ArgumentError, ArgumentTypeError, UnknownKindError
from .base import LearningOperator

__all__ = ["OPERATORS", "OperatorParameter", "all_operators", "create", "operator_class", "parameters", "register"]

_REGISTRY: dict[str, type[LearningOperator]] = {}
#: The registry, read-only: kind -> class (complete only after :func:`all_operators` or any query).
OPERATORS: Mapping[str, type[LearningOperator]] = MappingProxyType(_REGISTRY)
_LOADED = False

_T = TypeVar("_T", bound=type[LearningOperator])


@overload
def register(cls: _T, *, kind: str | None = None) -> _T: ...
@overload
def register(cls: None = None, *, kind: str | None = None) -> Callable[[_T], _T]: ...


def register(cls: Any = None, *, kind: str | None = None) -> Any:
    """Register a :class:`~workbench.operators.base.LearningOperator` subclass under ``kind``
    (default: its class name); sets ``cls.kind``. A kind registered twice raises ``ArgumentError``."""

    def deco(klass: _T) -> _T:
        if not (isinstance(klass, type) and issubclass(klass, LearningOperator)):
            raise ArgumentTypeError(f"register: {klass!r} is not a LearningOperator subclass")
        name = kind or klass.__name__
        if not name.isidentifier():
            raise ArgumentError(f"register: the kind {name!r} must be an identifier")
        old = _REGISTRY.get(name)
        if old is not None and old is not klass and (old.__module__, old.__qualname__) != (klass.__module__,
                                                                                            klass.__qualname__):
            raise ArgumentError(f"register: the kind {name!r} is taken by {old.__module__}.{old.__qualname__}")
        _REGISTRY[name] = klass
        if "kind" not in vars(klass) or not vars(klass)["kind"]:
            klass.kind = name
        return klass

    return deco(cls) if cls is not None else deco


def _load() -> None:
    """Import every module of :mod:`workbench.operators` (their ``@register`` lines fill the registry)."""
    global _LOADED
    if _LOADED:
        return
    package = importlib.import_module("workbench.operators")
    for info in pkgutil.iter_modules(package.__path__):
        if not info.name.startswith("_") and info.name not in ("base", "registry"):
            importlib.import_module(f"workbench.operators.{info.name}")
    _LOADED = True


def all_operators() -> list[tuple[str, type[LearningOperator]]]:
    """Every registered ``(kind, class)``, sorted by kind."""
    _load()
    return sorted(_REGISTRY.items())


def operator_class(kind: str) -> type[LearningOperator]:
    """The class registered as ``kind``; ``UnknownKindError`` lists the kinds there are."""
    _load()
    try:
        return _REGISTRY[kind]
    except (KeyError, TypeError):
        raise UnknownKindError(
            f"unknown learning-law kind {kind!r}; the registered kinds are {', '.join(sorted(_REGISTRY))}"
        ) from None


def create(kind: str, **params: Any) -> LearningOperator:
    """A new law of ``kind`` with the given hyperparameters (validated by its constructor)."""
    return operator_class(kind)(**params)


@dataclass(frozen=True)
class OperatorParameter:
    """One constructor parameter of a registered law: its name, default (``inspect.Parameter.empty`` when
    required) and annotation (resolved, or the annotation string when it cannot be resolved)."""

    name: str
    default: Any
    annotation: Any

    @property
    def required(self) -> bool:
        """True when the constructor has no default for it."""
        return self.default is inspect.Parameter.empty


def parameters(kind_or_class: str | type[LearningOperator]) -> list[OperatorParameter]:
    """The constructor parameters of a law, in order, with resolved type hints (for the schema)."""
    import typing

    cls = operator_class(kind_or_class) if isinstance(kind_or_class, str) else kind_or_class
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:  # noqa: BLE001 - an unresolvable hint falls back to the raw annotation
        hints = {}
    sig = inspect.signature(cls.__init__)
    return [OperatorParameter(p.name, p.default, hints.get(p.name, p.annotation))
            for p in sig.parameters.values() if p.name != "self"]
