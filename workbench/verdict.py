r"""Verdicts you can trust: converges, marginal or fails, each with its tolerance and its reason in words.

A learning law on a finite trial of :math:`N` samples maps the error of one trial to the next,
:math:`e_{k+1} = M e_k` with :math:`M = I - G L_0` (one-trial linear laws; the block companion of
:math:`e_{k+1} = (I - G L_0) e_k - G L_1 e_{k-1}` for two-trial laws). Two questions, two verdicts:

* **asymptotic convergence**, :math:`e_k \to 0` for every initial error: the spectral radius
  :math:`\rho(M) < 1` (Amann, Owens and Rogers; Bristow, Tharayil and Alleyne, "A survey of iterative
  learning control", IEEE Control Systems Magazine 26(3), 2006, eq. (9)). Suzuki et al.'s frequency
  criterion :math:`\sup_\omega |1 - H G| < 1` (eq. (15)) is the long-trial view (:math:`N \to \infty`):
  over the finite trial, the spectral radius decides.
* **monotone convergence**, :math:`\|e_{k+1}\|_2 < \|e_k\|_2` for every error: the induced 2-norm
  :math:`\|M\|_2 < 1` (the survey's eq. (11)). For a causal LTI law, :math:`M` is a finite section of a
  lower-triangular Toeplitz operator, so :math:`\|M\|_2 \le \sup_\omega |1 - H G|` at every trial length
  (the criterion bounds the induced norm, which approaches it as :math:`N` grows); for a non-causal law
  the trial's ends truncate the filter and :math:`\|M\|_2` can exceed the criterion, even above 1 while
  the law converges.

A value within ``tolerance`` of 1 is ``marginal`` (:data:`MARGIN` by default, relative to the
threshold 1): rounding in an eigenvalue or a norm of an :math:`N \times N` map is far larger than
``1e-15``, so a strict ``< 1`` at ``1 +- 1e-15`` would flip between machines and runs; and a mode that
contracts by less than the tolerance per trial does not converge in any number of trials one runs.

Examples
--------
Three values against the threshold 1 with the default tolerance :data:`MARGIN`, and a verdict with its
reason in words:

>>> from workbench.verdict import MARGIN, asymptotic_verdict, classify
>>> print(MARGIN, classify(0.95), classify(1 + 1e-9), classify(1.2))
1e-06 converges marginal fails
>>> v = asymptotic_verdict(spectral_radius=0.904837)
>>> print(v.state)
converges
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from .exceptions import ArgumentError, ArgumentTypeError, NonFiniteError, OutOfRangeError

__all__ = ["MARGIN", "STATES", "Verdict", "asymptotic_verdict", "classify", "combined_reason", "monotone_verdict"]

#: The default tolerance of a verdict: ``|value - 1| <= MARGIN`` is ``marginal`` (relative to the threshold 1).
MARGIN = 1e-6

#: The three states of a verdict.
STATES = ("converges", "marginal", "fails")

State = Literal["converges", "marginal", "fails"]


@dataclass(frozen=True)
class Verdict:
    """A verdict on one question (asymptotic or monotone convergence).

    Attributes
    ----------
    state : {"converges", "marginal", "fails"}
        ``marginal`` when ``|value - 1| <= tolerance``; else ``converges`` below 1, ``fails`` above.
    value : float
        The number that decided (a spectral radius, an induced norm, or the frequency criterion).
    tolerance : float
        The margin around 1 (relative to the threshold 1).
    criterion : str
        What ``value`` is: ``"spectral radius"``, ``"induced norm"`` or ``"frequency criterion"``.
    reason : str
        The verdict in words, with the other criterion's value and why it disagrees where it does.
    """

    state: State
    value: float
    tolerance: float
    criterion: str
    reason: str

    def _repr_html_(self) -> str:
        """A small escaped HTML table of the result for notebooks (:func:`workbench.plots.html`)."""
        from .plots import html

        return html(self)

    @property
    def converges(self) -> bool | None:
        """True (``converges``), False (``fails``) or None (``marginal``: undecided within the tolerance)."""
        return {"converges": True, "fails": False}.get(self.state)

    def __str__(self) -> str:
        return self.reason


def _tolerance(tolerance: float) -> float:
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)):
        raise ArgumentTypeError(f"verdict: tolerance must be a real number; got {type(tolerance).__name__}")
    tol = float(tolerance)
    if not math.isfinite(tol) or not 0.0 <= tol < 1.0:
        raise OutOfRangeError(f"verdict: tolerance must be a finite number in [0, 1); got {tolerance!r}")
    return tol


def _value(name: str, value: float | None) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ArgumentTypeError(f"verdict: {name} must be a real number; got {type(value).__name__}")
    v = float(value)
    if math.isnan(v):
        raise NonFiniteError(f"verdict: {name} is NaN; a verdict needs a number (or +inf for an unbounded map)")
    if v < 0:
        raise OutOfRangeError(f"verdict: {name} must be >= 0 (a radius or a norm); got {v!r}")
    return v


def classify(value: float, tolerance: float = MARGIN) -> State:
    """The state of ``value`` against the threshold 1: ``marginal`` if ``|value - 1| <= tolerance``,
    else ``converges`` (below) or ``fails`` (above).

    Examples
    --------
    A value within the tolerance of 1 is marginal; a wider tolerance widens the band:

    >>> from workbench.verdict import classify
    >>> classify(0.95), classify(1 - 1e-7), classify(1.0005), classify(1.0005, tolerance=1e-3)
    ('converges', 'marginal', 'fails', 'marginal')
    """
    tol = _tolerance(tolerance)
    v = _value("value", value)
    assert v is not None
    if abs(v - 1.0) <= tol:
        return "marginal"
    return "converges" if v < 1.0 else "fails"


def _fmt(v: float) -> str:
    """A number as the reason shows it: ``1 - 7.19e-09`` near 1 (where ``.6g`` would print ``1``)."""
    if math.isinf(v):
        return "inf"
    if v != 1.0 and abs(v - 1.0) < 1e-4:
        return f"1 {'-' if v < 1 else '+'} {abs(v - 1.0):.3g}"
    return f"{v:.6g}"


def _phrase(what: str, v: float, state: State, tol: float) -> str:
    if state == "marginal":
        return f"{what} {_fmt(v)} within {tol:g} of 1"
    return f"{what} {_fmt(v)} {'<' if state == 'converges' else '>'} 1 {'-' if state == 'converges' else '+'} {tol:g}"


def asymptotic_verdict(spectral_radius: float | None = None, criterion: float | None = None, *,
                       causal: bool | None = None, N: int | None = None, tolerance: float = MARGIN,
                       bound: bool = False) -> Verdict:
    r"""Asymptotic convergence: the finite trial's spectral radius decides, the frequency criterion is the
    long-trial view (see the module docstring).

    Parameters
    ----------
    spectral_radius : float, optional
        :math:`\rho(I - G L_0)` (or of the two-trial companion) over the trial.
    criterion : float, optional
        :math:`\sup_\omega |1 - H G|` (Suzuki et al., eq. (15)); decides only when there is no spectral
        radius (a law without lifted matrices).
    causal : bool, optional
        Whether the law is causal in the lifted pairing (words the reason when the criteria disagree).
    N : int, optional
        The trial length, named in the reason.
    tolerance : float
        The margin around 1 (:data:`MARGIN`).
    bound : bool
        ``spectral_radius`` is an upper bound on the radius (the induced norm's, ``LiftedCriteria.method ==
        "bound"``), not an eigenvalue: the reason says so.

    Raises
    ------
    ArgumentError
        Neither value given. ``OutOfRangeError``/``NonFiniteError`` for a negative or NaN value or a bad
        tolerance.
    """
    tol = _tolerance(tolerance)
    rho, crit = _value("spectral_radius", spectral_radius), _value("criterion", criterion)
    if rho is None and crit is None:
        raise ArgumentError("asymptotic_verdict: needs spectral_radius= or criterion=; got neither")
    if rho is None:
        assert crit is not None
        state = classify(crit, tol)
        words = {"converges": "converges for a long trial", "marginal": "marginal",
                 "fails": "fails for a long trial"}[state]
        reason = (f"{_phrase('frequency criterion', crit, state, tol)}: {words} (a long-trial condition; no lifted"
                  " matrices to decide the finite trial)")
        return Verdict(state, crit, tol, "frequency criterion", reason)
    state = classify(rho, tol)
    words = {"converges": "converges", "marginal": "marginal (the slowest error mode barely contracts: no"
             " verdict within the tolerance)", "fails": "fails (an error mode grows from trial to trial)"}[state]
    what = "spectral radius <= induced norm" if bound else "spectral radius"
    reason = f"{_phrase(what, rho, state, tol)}: {words}"
    if crit is not None:
        cstate = classify(crit, tol)
        trial = f"this {N}-sample trial" if N else "this finite trial"
        if cstate != state and "marginal" not in (cstate, state):
            if cstate == "fails":
                reason += (f"; the frequency criterion {_fmt(crit)} >= 1 is a long-trial condition (N -> infinity):"
                           f" over {trial} the spectral radius decides")
            elif causal:  # cannot happen for a causal stable law (maximum modulus): say so if it does
                reason += (f"; the frequency criterion {_fmt(crit)} < 1 disagrees although the law is causal (check"
                           " the model: a causal law's spectral radius is bounded by the criterion)")
            else:
                reason += (f"; the frequency criterion {_fmt(crit)} < 1 holds for a long trial, but over {trial}"
                           " the truncation of the non-causal filter at the trial's ends decides")
        else:
            reason += f"; the frequency criterion is {_fmt(crit)}"
    return Verdict(state, rho, tol, "spectral radius", reason)


def monotone_verdict(induced_norm: float | None = None, criterion: float | None = None, *,
                     causal: bool | None = None, N: int | None = None, tolerance: float = MARGIN) -> Verdict:
    r"""Monotone convergence: the induced 2-norm of the trial-to-trial map decides
    (:math:`\|e_{k+1}\|_2 \le \|M\|_2 \|e_k\|_2`).

    Parameters
    ----------
    induced_norm : float, optional
        :math:`\|I - G L_0\|_2` over the trial (a bound for two-trial laws: :class:`~workbench.stability.LiftedCriteria`).
    criterion : float, optional
        :math:`\sup_\omega |1 - H G|`; for a causal LTI law an upper bound of ``induced_norm`` at every
        trial length, so it decides (as a sufficient condition) when there is no induced norm.
    causal, N, tolerance
        As for :func:`asymptotic_verdict`.
    """
    tol = _tolerance(tolerance)
    norm, crit = _value("induced_norm", induced_norm), _value("criterion", criterion)
    if norm is None and crit is None:
        raise ArgumentError("monotone_verdict: needs induced_norm= or criterion=; got neither")
    trial = f"this {N}-sample trial" if N else "this finite trial"
    if norm is None:
        assert crit is not None
        state = classify(crit, tol)
        why = ("for a causal law it bounds the induced norm at every trial length" if causal else
               "a long-trial condition; no induced norm over the finite trial to decide")
        reason = f"{_phrase('frequency criterion', crit, state, tol)}: {'monotone' if state == 'converges' else state} ({why})"
        return Verdict(state, crit, tol, "frequency criterion", reason)
    state = classify(norm, tol)
    words = {"converges": "monotone", "marginal": "marginal (no verdict on monotonicity within the tolerance)",
             "fails": "not monotone, a transient grows first"}[state]
    reason = f"{_phrase('induced norm', norm, state, tol)}: {words}"
    if crit is not None:
        cstate = classify(crit, tol)
        if cstate != state and "marginal" not in (cstate, state):
            if causal and cstate == "fails":
                reason += (f"; the frequency criterion {_fmt(crit)} >= 1 bounds the induced norm of a causal law from"
                           f" above and is approached on long trials: monotone on {trial}, not on a long one")
            elif cstate == "converges" and not causal:
                reason += (f"; the frequency criterion {_fmt(crit)} < 1 does not bound the induced norm of a non-causal"
                           f" law: the filter truncated at the trial's ends makes it larger on {trial}")
            elif cstate == "fails":
                reason += (f"; the frequency criterion {_fmt(crit)} >= 1 is a long-trial condition: on {trial} the"
                           " induced norm decides")
            else:
                reason += f"; the frequency criterion {_fmt(crit)} < 1 disagrees although the law is causal (check the model)"
    return Verdict(state, norm, tol, "induced norm", reason)


def combined_reason(asymptotic: Verdict | None, monotone: Verdict | None) -> str:
    """One sentence for a table row: the asymptotic verdict, then the monotone one (and, when the first
    converges and the second fails, that the error grows before it shrinks)."""
    parts = [v.reason for v in (asymptotic, monotone) if v is not None]
    if asymptotic is not None and monotone is not None and asymptotic.state == "converges" \
            and monotone.state == "fails":
        parts.append("the error converges after a transient growth")
    return "; ".join(parts) if parts else ("no criterion applies: the law is neither linear in the error nor a"
                                           " learning filter (constrained, a step that depends on the error, or an"
                                           " update measured on the plant);"
                                           " run shows its trials")
