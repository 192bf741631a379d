r"""The one contract of every learning law (modelled on scikit-learn's estimators, done fully).

A learning law maps the last trial(s) to the next input,

.. math:: u_{k+1} = \mathcal{L}(u_k, e_k, e_{k-1}, \dots),

and, for the linear laws, :math:`u_{k+1} = u_k + L_0 e_k + L_1 e_{k-1}` with the lifted matrices that
:meth:`LearningOperator.lifted_matrices` returns. The contract:

* **Hyperparameters** go to the constructor, which stores each argument *as given* under its own name
  and validates it there (``NormOptimal(R=-1.0)`` raises). :meth:`~LearningOperator.get_params`,
  :meth:`~LearningOperator.set_params` and :meth:`~LearningOperator.clone` are derived from the
  constructor's signature (never from ``vars()``).
* :meth:`~LearningOperator.design` ``(lifted, reference=None) -> self`` is a template: it checks the
  trial (and the reference, when given) once, forgets any earlier design, calls the hook
  :meth:`~LearningOperator._design`, and records ``lifted_`` and ``reference_``. What a design computes
  lives in attributes whose names end in ``_``.
* :meth:`~LearningOperator.update` ``(u, e, history=None, experiment=None) -> u_next`` is a template
  too: it checks that the law is designed and that the signals have the trial's shapes, then calls the
  hook :meth:`~LearningOperator._update` (by default ``u + _increment(e, e_prev)``), and applies the
  law's robustness filter ``Q`` last. Subclasses implement hooks, never ``update`` itself.
* **The robustness filter.** Every law takes ``q_filter`` (keyword, last; a
  :class:`~workbench.filters.LearningFilter`, a python-control transfer function or a
  :class:`~workbench.filters.QFilterSpec`), and the template makes every update

  .. math:: u_{k+1} = Q\,\big(u_k + \Delta u_k\big)

  (Norrlöf and Gunnarsson, 2002; Bristow, Tharayil and Alleyne, 2006, eq. (8)), with ``Q`` built for the
  trial's period at design (``q_filter_``) and its lifted matrix :meth:`~LearningOperator.lifted_q`.
  The lifted matrices ``(L0, L1)`` stay those of the increment :math:`\Delta u_k`.
* **Extra plant runs.** A law tagged ``experiments > 0`` measures on the plant: ``update`` then needs
  ``experiment(u) -> y`` (one run of the plant from the trial's initial state; output ``(N, ny)`` on the
  paired grid), which the template checks and counts.
* **Capabilities are declared**, not probed: :meth:`~LearningOperator.tags` returns
  :class:`OperatorTags` (causal, a learning filter, linear, constrained, uses the reference, several
  inputs or outputs, two-trial, linear or nonlinear plant).

Every operator class is registered by kind in :mod:`workbench.operators.registry`; the conformance
suite (``tests/unit/test_conformance.py``) runs the same checks over every registered kind.
"""

from __future__ import annotations

import copy
import inspect
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np

from .._validation import as_trial_signal
from ..exceptions import ArgumentError, ArgumentTypeError, CapabilityError, DimensionError, NotDesignedError
from ..filters import apply_q, lifted_q, q_filter_is_causal
from ..filters import q_filter as build_q_filter
from ..lifted import LiftedSystem, unvec, vec

__all__ = ["FilterLaw", "LearningOperator", "OperatorTags"]


@dataclass(frozen=True)
class OperatorTags:
    """What a learning law can do and needs (declared by each class; see :meth:`LearningOperator.tags`).

    Attributes
    ----------
    linear : bool
        The update is :math:`u + L_0 e_k + L_1 e_{k-1}`: :meth:`~LearningOperator.lifted_matrices` exists
        and the lifted criteria (spectral radius, induced norm of the trial-to-trial map) apply.
    learning_filter : bool
        The law is a linear time-invariant filter :math:`H(z)` on the last error, available as
        ``filter_`` after design: Suzuki et al.'s criterion :math:`\\sup|1 - H G| < 1` applies.
    causal : bool
        :math:`u_{k+1}(i)` uses only :math:`e_k(j)` with :math:`j \\le i` in the lifted pairing
        (``e(j) = y_d(j + r) - y(j + r)``): :math:`L_0` is block lower triangular.
    constrained : bool
        The update is a constrained programme's optimum (not linear in the error).
    uses_reference : bool
        The design reads the reference (``design(lifted, reference)``), e.g. for output bounds.
    requires_reference : bool
        The design cannot run without the reference.
    multi_input, multi_output : bool
        The law accepts plants with several inputs / outputs.
    two_trial : bool
        The update uses :math:`e_{k-1}` too (``history[0]``).
    plant : {"linear", "nonlinear"}
        What ``design`` takes: a :class:`~workbench.lifted.LiftedSystem`, or a nonlinear trial model.
    experiments : int
        Extra runs of the plant per update (``update(..., experiment=...)``); a trial then costs
        ``1 + experiments`` plant runs.
    """

    linear: bool = True
    learning_filter: bool = False
    causal: bool = False
    constrained: bool = False
    uses_reference: bool = False
    requires_reference: bool = False
    multi_input: bool = True
    multi_output: bool = True
    two_trial: bool = False
    plant: str = "linear"
    experiments: int = 0


_TAG_NAMES = frozenset(f.name for f in fields(OperatorTags))


class LearningOperator(ABC):
    """Base class of every learning law: ``design(lifted, reference=None) -> self``,
    ``update(u, e, history=None) -> u_next``.

    Subclasses declare ``_tags`` (a dict of :class:`OperatorTags` fields that differ from the parent's),
    override :meth:`_more_tags` for tags that depend on the hyperparameters, implement
    :meth:`_design` and either :meth:`_increment` (linear laws) or :meth:`_update`.

    Attributes
    ----------
    lifted_ : LiftedSystem
        The trial the law was designed on (the model's trial).
    reference_ : ndarray or None
        The reference ``(N, ny)`` on the output grid, if one was given.
    q_filter_ : LearningFilter or None
        The robustness filter ``Q`` for the trial's period (``workbench.filters.q_filter``), or None.
    """

    #: Appended to the design's refusal of a plant with too many inputs or outputs (why the law takes one).
    _width_note: ClassVar[str] = ""

    #: The registry's name of the class (set by :func:`workbench.operators.registry.register`).
    kind: ClassVar[str] = ""
    #: Tags of this class that differ from its parent's (merged along the MRO by :meth:`tags`).
    _tags: ClassVar[dict[str, Any]] = {}

    # ------------------------------------------------------------------ hyperparameters
    @classmethod
    def _param_names(cls) -> list[str]:
        """The constructor's parameters, in order (scikit-learn's ``_get_param_names``)."""
        init = cls.__init__
        if init is object.__init__:
            return []
        names = []
        for p in inspect.signature(init).parameters.values():
            if p.name == "self":
                continue
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise ArgumentTypeError(
                    f"{cls.__name__}: a learning operator's constructor must name every parameter (no *args or"
                    f" **kwargs): get_params, set_params and clone are derived from its signature"
                )
            names.append(p.name)
        return names

    def get_params(self) -> dict[str, Any]:
        """The constructor's arguments, as given (``type(op)(**op.get_params())`` rebuilds the law)."""
        out = {}
        for name in self._param_names():
            try:
                out[name] = getattr(self, name)
            except AttributeError:
                raise AttributeError(
                    f"{type(self).__name__}: the constructor must store its argument {name!r} as self.{name}"
                ) from None
        return out

    def set_params(self, **params: Any) -> LearningOperator:
        """Change hyperparameters; the constructor validates the new set, and the design is forgotten.

        Raises
        ------
        ArgumentError
            A name that is not a constructor parameter (the message lists them), or a value the
            constructor refuses.
        """
        valid = self._param_names()
        unknown = sorted(set(params) - set(valid))
        if unknown:
            raise ArgumentError(
                f"{type(self).__name__}.set_params: unknown parameter(s) {unknown}; the parameters are {valid}"
            )
        fresh = type(self)(**{**self.get_params(), **params})  # validates
        self.__dict__.clear()
        self.__dict__.update(fresh.__dict__)
        return self

    def clone(self) -> LearningOperator:
        """A new, undesigned law with deep copies of the same hyperparameters."""
        return type(self)(**{k: copy.deepcopy(v) for k, v in self.get_params().items()})

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"

    # ------------------------------------------------------------------ capabilities
    def tags(self) -> OperatorTags:
        """The declared capabilities: ``_tags`` merged along the class hierarchy, then :meth:`_more_tags`."""
        merged: dict[str, Any] = {}
        for klass in reversed(type(self).__mro__):
            merged.update(vars(klass).get("_tags", {}))
        merged.update(self._more_tags())
        bad = set(merged) - _TAG_NAMES
        if bad:
            raise ArgumentError(f"{type(self).__name__}: unknown tag(s) {sorted(bad)}; tags are {sorted(_TAG_NAMES)}")
        if not q_filter_is_causal(self.__dict__.get("q_filter")):  # Q(u + du): a non-causal Q reads later samples
            merged["causal"] = False
        return replace(OperatorTags(), **merged)

    def _more_tags(self) -> dict[str, Any]:
        """Tags that depend on the hyperparameters (e.g. ``constrained`` when bounds are set)."""
        return {}

    @property
    def n_past(self) -> int:
        """How many past trials' errors the law uses (2 for a two-trial law)."""
        return 2 if self.tags().two_trial else 1

    # ------------------------------------------------------------------ design
    @property
    def is_designed(self) -> bool:
        """True once :meth:`design` has run."""
        return "lifted_" in self.__dict__

    def _check_designed(self, what: str) -> LiftedSystem:
        if not self.is_designed:
            raise NotDesignedError(f"{type(self).__name__}.{what}: call design(lifted) first")
        return self.lifted_

    def design(self, lifted: LiftedSystem, reference: Any = None) -> LearningOperator:
        """Design the law on a lifted trial (the model's); returns ``self``.

        Parameters
        ----------
        lifted : LiftedSystem
            The trial of the model the law is designed on (``workbench.lift``).
        reference : array_like ``(N, ny)`` or callable, optional
            :math:`y_d` on the output grid ``lifted.t_output`` (a callable is evaluated there). Needed
            by laws tagged ``requires_reference`` (e.g. output bounds); others ignore it.

        Raises
        ------
        ArgumentTypeError
            ``lifted`` is not a LiftedSystem (for a law on linear plants).
        DimensionError
            The plant has several inputs or outputs and the law takes one, or the reference has the
            wrong shape.
        """
        owner = f"{type(self).__name__}.design"
        tags = self.tags()
        if tags.plant == "linear":
            if not isinstance(lifted, LiftedSystem):
                raise ArgumentTypeError(
                    f"{owner}: needs a LiftedSystem (see workbench.lift); got {type(lifted).__name__}"
                )
            if lifted.nu > 1 and not tags.multi_input:
                raise DimensionError(f"{owner}: the law takes one input; the plant has {lifted.nu}{self._width_note}")
            if lifted.ny > 1 and not tags.multi_output:
                raise DimensionError(f"{owner}: the law takes one output; the plant has {lifted.ny}{self._width_note}")
        ref = None
        if reference is not None:
            ref = self._check_reference(owner, lifted, reference)
        elif tags.requires_reference:
            raise ArgumentError(f"{owner}: this design needs the reference: design(lifted, reference)")
        for name in [k for k in self.__dict__ if k.endswith("_") and not k.startswith("_")]:
            del self.__dict__[name]  # forget an earlier design
        self._cache: dict[str, Any] = {}  # memo of one design (e.g. a lifted matrix built on first use)
        q = self.__dict__.get("q_filter")
        self.q_filter_ = None if q is None else build_q_filter(q, lifted.dt)
        self._design(lifted, ref)
        self.reference_ = ref
        self.lifted_ = lifted
        return self

    @staticmethod
    def _check_reference(owner: str, lifted: Any, reference: Any) -> np.ndarray:
        ref = reference(lifted.t_output) if callable(reference) else reference
        return as_trial_signal(owner, "reference", ref, lifted.N, lifted.ny)

    @abstractmethod
    def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
        """The design hook: compute the fitted attributes (names ending in ``_``) for ``lifted``.

        ``reference`` is already checked, ``(N, ny)`` on the output grid, or None.
        """

    # ------------------------------------------------------------------ the update
    def update(self, u: Any, e: Any, history: Sequence[Any] | None = None,
               experiment: Callable[[np.ndarray], Any] | None = None) -> np.ndarray:
        r"""The next trial's input :math:`u_{k+1} = Q(u_k + \Delta u_k)`, an ``(N, nu)`` array (``Q = 1``
        without ``q_filter``).

        Parameters
        ----------
        u, e : array_like
            Input ``(N, nu)`` and error ``(N, ny)`` of trial ``k`` (the error sample ``i`` is
            ``y_d(i + r) - y(i + r)``, paired with ``u(i)``).
        history : sequence of arrays, optional
            Earlier errors, most recent first (``[e_{k-1}, e_{k-2}, ...]``). A two-trial law takes
            ``e_{k-1}`` as zero when it is missing (the first trial); other laws ignore it.
        experiment : callable, optional
            ``experiment(u) -> y``: one run of the plant from the trial's initial state with the input
            ``u`` ``(N, nu)``, returning its output ``(N, ny)`` on the paired grid (``y(i + r)``). Needed
            by a law tagged ``experiments > 0`` (it runs the plant that many times); others ignore it.

        Raises
        ------
        NotDesignedError
            Before :meth:`design`.
        DimensionError, NonFiniteError
            A signal of the wrong shape, or with NaN or infinity (the experiment's output too).
        ArgumentError
            A law that measures on the plant without ``experiment``.
        """
        lifted = self._check_designed("update")
        name = type(self).__name__ + ".update"
        u = as_trial_signal(name, "u", u, lifted.N, lifted.nu)
        e = as_trial_signal(name, "e", e, lifted.N, lifted.ny)
        past: list[np.ndarray] = []
        if history is not None:
            if isinstance(history, np.ndarray) or not isinstance(history, Sequence):
                raise ArgumentTypeError(
                    f"{name}: history must be a list of earlier errors, most recent first; got {type(history).__name__}"
                )
            past = [as_trial_signal(name, f"history[{j}]", h, lifted.N, lifted.ny)
                    for j, h in enumerate(history[: self.n_past - 1])]
        runs = self.tags().experiments
        if runs:
            if experiment is None:
                raise ArgumentError(
                    f"{name}: the law measures on the plant ({runs} extra run(s) per update): pass experiment=, a"
                    " function u -> y that runs the plant once from the trial's initial state and returns its"
                    f" ({lifted.N}, {lifted.ny}) output on the paired grid (run_trials does)")
            if not callable(experiment):
                raise ArgumentTypeError(f"{name}: experiment must be a function u -> y; got {type(experiment).__name__}")
            nxt = self._update(u, e, past, experiment=_CountedExperiment(name, experiment, lifted, runs))
        else:
            nxt = self._update(u, e, past)
        Q = self.__dict__.get("q_filter_")
        return nxt if Q is None else apply_q(Q, nxt)

    def lifted_q(self) -> np.ndarray | None:
        r"""The ``(N nu, N nu)`` matrix of the robustness filter on the trial, :math:`Q_N \otimes I_{n_u}`
        (:math:`F^T F` for a zero-phase ``Q``), or None without ``q_filter``: the update is
        :math:`u_{k+1} = Q (u_k + L_0 e_k + L_1 e_{k-1})`."""
        lifted = self._check_designed("lifted_q")
        Q = self.__dict__.get("q_filter_")
        if Q is None:
            return None
        if "Q" not in self._cache:
            self._cache["Q"] = lifted_q(Q, lifted.N, lifted.nu)
        return self._cache["Q"]

    def _update(self, u: np.ndarray, e: np.ndarray, history: list[np.ndarray]) -> np.ndarray:
        """The update hook (signals already checked): by default ``u + _increment(e, e_prev)``."""
        return u + self._increment(e, history[0] if history else None)

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        """``u_{k+1} - u_k`` of a linear law; the default multiplies by the lifted matrices."""
        L0, L1 = self.lifted_matrices()
        du = L0 @ vec(e)
        if L1 is not None and e_prev is not None:
            du = du + L1 @ vec(e_prev)
        return unvec(du, self.lifted_.nu)

    def lifted_matrices(self) -> tuple[np.ndarray, np.ndarray | None]:
        """``(L0, L1)``: the maps of ``e_k`` and ``e_{k-1}`` into ``u_{k+1} - u_k`` (``L1`` may be None).

        Raises
        ------
        CapabilityError
            The law is not linear (``tags().linear`` is False).
        """
        self._check_designed("lifted_matrices")
        raise CapabilityError(
            f"{type(self).__name__}: the update is not linear in the error (tags().linear is False): no lifted"
            " matrices; its theory is the monotone decrease that run_trials shows"
        )


class FilterLaw(LearningOperator):
    r"""A law that is one linear time-invariant learning filter on the last error (Suzuki et al., eq. (9)):

    .. math:: u_{k+1} = u_k + H(z)\, e_k,

    with ``filter_`` (a :class:`~workbench.filters.LearningFilter`, one channel per output) set by the
    subclass's ``_design``. In the lifted pairing ``e(i) = dy(i + r)`` the law is
    :math:`L_0 = ` ``filter_.lifted(N, shift=r)`` (applied in O(N) by ``filter_.apply``), and it is causal
    there iff the filter leads by at most ``r`` samples. Suzuki's criterion :math:`\sup|1 - H G|` applies.
    """

    _tags = {"learning_filter": True, "multi_input": False}

    def _more_tags(self) -> dict[str, Any]:
        if not self.is_designed:
            return {"causal": False}
        return {"causal": self.filter_.lead <= self.lifted_.r and not self.filter_.zero_phase}

    def lifted_matrices(self) -> tuple[np.ndarray, None]:
        """``(filter_.lifted(N, shift=r), None)`` (built on first use, kept until the next design)."""
        lifted = self._check_designed("lifted_matrices")
        if "L0" not in self._cache:
            self._cache["L0"] = self.filter_.lifted(lifted.N, shift=lifted.r)
        return self._cache["L0"], None

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        return self.filter_.apply(e, shift=self.lifted_.r)  # = L0 vec(e), in O(N)


class _CountedExperiment:
    """The ``experiment`` a law receives: checks each run's output and refuses more runs than the law declares."""

    def __init__(self, owner: str, run: Callable[[np.ndarray], Any], lifted: Any, allowed: int) -> None:
        self.owner, self.run, self.lifted, self.allowed, self.count = owner, run, lifted, allowed, 0

    def __call__(self, u: np.ndarray) -> np.ndarray:
        if self.count >= self.allowed:
            raise CapabilityError(f"{self.owner}: the law declares {self.allowed} plant run(s) per update"
                                  " (tags().experiments) and asked for one more")
        self.count += 1
        y = self.run(np.array(u, dtype=float))
        return as_trial_signal(self.owner, "experiment(u) (the plant's output)", y, self.lifted.N, self.lifted.ny)
