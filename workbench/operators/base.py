r"""The one interface of every learning operator (modelled on scikit-learn's estimators).

Hyperparameters go to the constructor and are validated there; :meth:`LearningOperator.design`
takes a :class:`~workbench.lifted.LiftedSystem` and stores what it computes in attributes with a
trailing underscore; :meth:`LearningOperator.update` maps the last trial to the next input,

.. math:: u_{k+1} = u_k + L_0 e_k + L_1 e_{k-1},

for the linear laws here, whose lifted matrices :meth:`lifted_matrices` returns. Calling
``update`` before ``design`` raises :class:`~workbench.exceptions.NotDesignedError`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._validation import as_trial_signal
from ..exceptions import NotDesignedError
from ..lifted import LiftedSystem, unvec, vec


class LearningOperator(ABC):
    """Base class: ``design(lifted) -> self``, ``update(u, e, history) -> u_next``.

    Attributes set by ``design``
    ----------------------------
    lifted_ : LiftedSystem
        The trial the operator was designed for.
    """

    #: How many past trials' errors the law uses (1 for first-order laws, 2 for Kim-Bien).
    n_past: int = 1

    def get_params(self) -> dict[str, Any]:
        """The constructor's hyperparameters (for reports and reproducibility)."""
        return {k: v for k, v in vars(self).items() if not k.endswith("_") and not k.startswith("_")}

    def __repr__(self) -> str:
        params = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({params})"

    @property
    def is_designed(self) -> bool:
        """True once :meth:`design` has run."""
        return hasattr(self, "lifted_")

    def _check_designed(self, what: str) -> LiftedSystem:
        if not self.is_designed:
            raise NotDesignedError(f"{type(self).__name__}.{what}: call design(lifted) first")
        return self.lifted_

    @abstractmethod
    def design(self, lifted: LiftedSystem) -> LearningOperator:
        """Design the operator for a lifted trial; returns ``self``."""

    @abstractmethod
    def lifted_matrices(self) -> tuple[np.ndarray, np.ndarray | None]:
        """``(L0, L1)``: the maps of ``e_k`` and ``e_{k-1}`` into ``u_{k+1} - u_k`` (``L1`` may be None)."""

    def update(self, u, e, history: Sequence[np.ndarray] | None = None) -> np.ndarray:
        """The next trial's input ``u_{k+1}``, an ``(N, nu)`` array.

        Parameters
        ----------
        u, e : array_like
            Input ``(N, nu)`` and error ``(N, ny)`` of trial ``k`` (the error sample ``i`` is
            ``y_d(i + r) - y(i + r)``, paired with ``u(i)``).
        history : sequence of arrays, optional
            Earlier errors, most recent first (``[e_{k-1}, e_{k-2}, ...]``). Laws that use
            ``e_{k-1}`` take it as zero when it is missing (the first trial).
        """
        lifted = self._check_designed("update")
        name = type(self).__name__ + ".update"
        u = as_trial_signal(name, "u", u, lifted.N, lifted.nu)
        e = as_trial_signal(name, "e", e, lifted.N, lifted.ny)
        prev = None
        if self.n_past > 1 and history:
            prev = as_trial_signal(name, "history[0]", history[0], lifted.N, lifted.ny)
        return u + self._increment(e, prev)

    def _increment(self, e: np.ndarray, e_prev: np.ndarray | None) -> np.ndarray:
        """``u_{k+1} - u_k``; the default multiplies by the lifted matrices."""
        L0, L1 = self.lifted_matrices()
        du = L0 @ vec(e)
        if L1 is not None and e_prev is not None:
            du = du + L1 @ vec(e_prev)
        return unvec(du, self.lifted_.nu)
