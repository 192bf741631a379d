r"""Robust convergence certificates: the learning criteria over a set of plants, with a stated bound.

A law designed on a model runs on a machine that is not the model. Given a **model set**
:math:`\mathcal{G}` (several models, frequency-response data with an uncertainty disc per frequency, or a
box of physical parameters), :func:`robust_criterion` returns the worst case over the set of

* the frequency criterion :math:`\sup_{G \in \mathcal{G}} \sup_\omega |Q (1 - H G)|` (Suzuki et al.,
  eq. (15); with a robustness filter Norrlöf and Gunnarsson, 2002): below 1, the error's (with ``Q``, the
  input's) :math:`L_2` distance to its limit contracts every trial on every member, for a long trial;
* with a designed :class:`~workbench.operators.base.LearningOperator`, the induced 2-norm of the lifted
  trial-to-trial map :math:`\sup_{G} \|I - G L_0\|_2` (with ``Q``, :math:`\|Q(I - L_0 G)\|_2`) over the
  finite trial of the design (Bristow, Tharayil and Alleyne, 2006, eq. (11)): below 1, monotone
  convergence on every member (:func:`workbench.stability.lifted_criteria` on each member's lifted trial).

How the worst case is found, and what the number is (``RobustCertificate.method``):

* ``"members"``: a finite set of plants. Each member's criterion is exact (an H-infinity norm by SLICOT,
  :func:`workbench.stability.learning_criterion`; the lifted maps dense or Lanczos with its stated error);
  the worst case is the largest. Exact for the set as given, nothing about plants between the members.
* ``"frf-discs"``: measured frequency responses, each point with a disc of radius :math:`r(\omega)`
  (:class:`workbench.frf.MeasuredFRF`). Each member's value is ``learning_criterion`` on the data: at every
  measured frequency the worst over the disc, :math:`|Q|(|1 - HG| + |H| r)` (exact: the disc's farthest
  point from 1 in the direction of :math:`H`), and between the points the bound that the FRF criterion
  states (its smoothness assumption); its largest measured value is the attained lower end.
* ``"sampling+lipschitz"``: a box of parameters (:class:`ParametricPlantSet`). The criterion is evaluated
  on a tensor grid of the box (vertices included), cells whose bound can exceed the best value found are
  split (branch and bound), and the best sample is refined by a bounded local search (Powell). For the
  unsampled points the bound is Lipschitz (Piyavskii's, averaged over the cell's corners: the mean of
  :math:`|p_i - c_i|` over the :math:`2^d` corners is exactly half the width :math:`w_i`),

  .. math:: f(p) \le f(c) + \sum_i L_i |p_i - c_i| \ \forall c
     \;\Rightarrow\; f(p) \le \frac{1}{2^d} \sum_{c \in \text{corners}} f(c) + \tfrac12 \sum_i L_i w_i

  with :math:`L_i` = ``safety`` times the largest slope between axis-neighbouring samples, raised where a sample
  inside a cell (the local search's, a neighbour's split point) changes faster against the cell's corners than
  these slopes allow (so that every sample lies below its cells' bounds). **Assumption**
  (not proven): the criterion's slope along each parameter never exceeds ``safety`` times the largest one
  sampled. The criterion is not claimed convex or affine in the parameters, so vertices alone are not
  claimed exact.

The state (:func:`workbench.verdict.classify`, tolerance ``MARGIN`` by default) reads both ends of the
bound: ``converges`` when the upper bound ``value`` is below :math:`1 - \text{tol}`; ``fails`` when a member
evaluated attains more than :math:`1 + \text{tol}` (``sampled_max``: a plant of the set that fails); else
``marginal`` (the bound's gap or the tolerance leaves it open). For ``"members"`` both ends coincide.
For ``"frf-discs"`` and ``"sampling+lipschitz"``, ``converges`` holds **under the assumption** stated in
``RobustCertificate.assumption`` (the smoothness / Lipschitz model between samples), not unconditionally;
``fails`` needs no assumption (a member reaches it). For square MIMO data the disc term is an upper bound
(:func:`workbench.stability.frf_criterion_response`), so the attained lower end is the nominal value.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    LimitError,
    NotDesignedError,
    OutOfRangeError,
    TimeDomainError,
    UnstableSystemError,
)
from .filters import LearningFilter
from .plants import Plant
from .verdict import MARGIN, classify

if TYPE_CHECKING:
    from .operators.base import LearningOperator
    from .problems import Problem

__all__ = ["ParametricPlantSet", "RobustCertificate", "certificates_from_rows", "robust_criterion"]

_OWNER = "robust_criterion"
_FREQ = "sup |Q(1 - HG)|"
_NORM = "induced norm"


# ---------------------------------------------------------------------------- the parametric set
@dataclass(frozen=True, eq=False)
class ParametricPlantSet:
    r"""A box of physical parameters and the plant each point gives.

    Parameters
    ----------
    build : callable
        ``build(**params) -> Plant``: a sampled, stable plant for one point of the box (e.g. the two-mass servo
        of a load inertia and a belt stiffness in its PID loop).
    ranges : mapping of str to (lo, hi)
        Each parameter's interval, ``lo <= hi`` (``lo == hi`` fixes it).
    n_samples : int
        Grid points per free axis, the two ends included (>= 2): :math:`n^d` evaluations first.
    safety : float
        The factor (>= 1) on the largest sampled slope that the Lipschitz bound assumes (see the module).
    gap : float
        Branch and bound stops when the bound is within ``gap`` of the largest value found.
    max_evaluations : int
        At most this many plants are built and evaluated (the bound reached is stated either way).
    local_evaluations : int
        The budget of the bounded local search (Powell) at the best sample of the first grid (0: no local search).
    name : str
        The set's name in reports.
    """

    build: Callable[..., Plant]
    ranges: Mapping[str, tuple[float, float]]
    n_samples: int = 5
    safety: float = 2.0
    gap: float = 2e-2
    max_evaluations: int = 400
    local_evaluations: int = 30
    name: str = "parametric set"
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        owner = "ParametricPlantSet"
        if not callable(self.build):
            raise ArgumentTypeError(f"{owner}: build must be a callable build(**params) -> Plant; got"
                                    f" {type(self.build).__name__}")
        if not isinstance(self.ranges, Mapping) or not self.ranges:
            raise ArgumentError(f"{owner}: ranges must be a non-empty mapping name -> (lo, hi); got {self.ranges!r}")
        clean = {}
        for k, v in self.ranges.items():
            if not isinstance(k, str) or not k.isidentifier():
                raise ArgumentError(f"{owner}: parameter names must be identifiers (keyword arguments of build);"
                                    f" got {k!r}")
            if isinstance(v, (str, bytes)) or not isinstance(v, Sequence) or len(v) != 2:
                raise ArgumentError(f"{owner}: ranges[{k!r}] must be a pair (lo, hi); got {v!r}")
            lo, hi = (_real(owner, f"ranges[{k!r}]", x) for x in v)
            if lo > hi:
                raise OutOfRangeError(f"{owner}: ranges[{k!r}] = ({lo:g}, {hi:g}) has lo > hi")
            clean[k] = (lo, hi)
        object.__setattr__(self, "ranges", clean)
        for what, v, low in (("n_samples", self.n_samples, 2), ("max_evaluations", self.max_evaluations, 1),
                             ("local_evaluations", self.local_evaluations, 0)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise OutOfRangeError(f"{owner}: {what} must be an integer >= {low}; got {v!r}")
        if _real(owner, "safety", self.safety) < 1.0:
            raise OutOfRangeError(f"{owner}: safety must be >= 1 (a factor on the sampled slopes); got {self.safety!r}")
        if not _real(owner, "gap", self.gap) > 0:
            raise OutOfRangeError(f"{owner}: gap must be > 0; got {self.gap!r}")
        n0 = self.n_samples ** len(self.free)
        if n0 > self.max_evaluations:
            raise LimitError(f"{owner}: the first grid has {self.n_samples}^{len(self.free)} = {n0} points, more than"
                             f" max_evaluations = {self.max_evaluations}")

    @property
    def free(self) -> list[str]:
        """The parameters with ``lo < hi`` (the axes of the box)."""
        return [k for k, (lo, hi) in self.ranges.items() if hi > lo]

    def params(self, x: Sequence[float]) -> dict[str, float]:
        """The parameters at the normalised point ``x`` in :math:`[0, 1]^d` of the free axes."""
        out = {k: lo for k, (lo, _) in self.ranges.items()}
        for k, xi in zip(self.free, x, strict=True):
            lo, hi = self.ranges[k]
            out[k] = lo + float(xi) * (hi - lo)
        return out

    def plant(self, **params: float) -> Plant:
        """``build(**params)``, named by its parameters, cached (a study checks several designs on one set)."""
        key = tuple(float(params[k]) for k in self.ranges)  # exact: rounding would merge small parameters
        if key not in self._cache:
            p = self.build(**params)
            if not isinstance(p, Plant):
                raise ArgumentTypeError(f"ParametricPlantSet: build({_label(params)}) returned {type(p).__name__},"
                                        " not a Plant")
            self._cache[key] = p.with_name(_label(params))
        return self._cache[key]


def _label(params: Mapping[str, float]) -> str:
    return ", ".join(f"{k} = {v:.6g}" for k, v in params.items())


def _real(owner: str, what: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        raise ArgumentTypeError(f"{owner}: {what} must be a real number; got {type(v).__name__}")
    if not math.isfinite(float(v)):
        raise OutOfRangeError(f"{owner}: {what} must be finite; got {v!r}")
    return float(v)


# ---------------------------------------------------------------------------- the certificate
@dataclass(frozen=True, eq=False)
class RobustCertificate:
    r"""The worst case of the learning criteria over a model set, with how it was found.

    Attributes
    ----------
    value : float
        The worst-case ``criterion`` over the set: exact for ``"members"``, an upper bound otherwise.
    sampled_max : float
        The largest value attained by a member evaluated (the lower end; ``value`` for ``"members"``; for
        square MIMO FRF data the nominal value, which the measured response itself reaches).
    criterion : str
        What ``value`` is: ``"sup |Q(1 - HG)|"`` (the frequency criterion), or ``"induced norm"`` for a law
        without a learning filter (e.g. norm-optimal ILC).
    method : str
        ``"members"``, ``"frf-discs"`` or ``"sampling+lipschitz"`` (the module docstring).
    worst : str or dict
        The member that attains ``sampled_max``: its name, or its parameters (a parametric set).
    state : {"converges", "marginal", "fails"}
        From both ends of the bound with ``tolerance`` (see the module).
    tolerance : float
    induced_norm, induced_norm_sampled : float or None
        With a designed operator: the worst induced norm of the lifted trial-to-trial map over the set (upper
        bound: the Lanczos error and the Lipschitz bound included) and the largest one attained; its state
        ``induced_norm_state`` and member ``induced_norm_worst``.
    per_member : tuple of dict
        One row per member evaluated (``plant``, the parameters if any, ``criterion``, ``induced_norm`` ...).
    assumption : str
        What the bound rests on, in words.
    N : int or None
        The trial length of the lifted maps.
    """

    value: float
    sampled_max: float
    criterion: str
    method: str
    worst: str | dict[str, float]
    state: str
    tolerance: float
    assumption: str
    per_member: tuple[dict[str, Any], ...] = ()
    induced_norm: float | None = None
    induced_norm_sampled: float | None = None
    induced_norm_state: str | None = None
    induced_norm_worst: str | dict[str, float] | None = None
    N: int | None = None
    design: str = ""

    @property
    def margin(self) -> float:
        """``1 - value``: how far the worst case is below the threshold (negative: above)."""
        return 1.0 - self.value

    @property
    def bound_error(self) -> float:
        """``value - sampled_max``: how far above the worst member found the bound may lie."""
        return self.value - self.sampled_max

    @property
    def converges(self) -> bool | None:
        """True / False / None (marginal), as :attr:`state` says."""
        return {"converges": True, "fails": False}.get(self.state)

    def as_row(self) -> dict[str, Any]:
        """The certificate as a flat row (``workbench check``, reports; JSON-able)."""
        return {"design": self.design, "members": len(self.per_member), "criterion": self.criterion,
                "value": self.value, "margin": self.margin, "sampled_max": self.sampled_max,
                "bound_error": self.bound_error, "method": self.method, "worst": _worst_text(self.worst),
                "state": self.state, "induced_norm": self.induced_norm, "induced_norm_state": self.induced_norm_state,
                "induced_norm_worst": None if self.induced_norm_worst is None else _worst_text(self.induced_norm_worst),
                "N": self.N, "tolerance": self.tolerance, "assumption": self.assumption}

    def __repr__(self) -> str:
        norm = "" if self.induced_norm is None else f", induced norm {self.induced_norm:.6g} ({self.induced_norm_state})"
        return (f"<RobustCertificate {self.method}: worst {self.criterion} = {self.value:.6g} (margin {self.margin:.3g},"
                f" {self.state}) at {_worst_text(self.worst)}{norm}>")


def _worst_text(w: str | Mapping[str, float]) -> str:
    return w if isinstance(w, str) else _label(w)


def _state(upper: float, lower: float, tolerance: float) -> str:
    """``converges`` if the upper bound is below 1 - tol, ``fails`` if a member attains above 1 + tol, else
    ``marginal`` (:func:`workbench.verdict.classify` on each end)."""
    if classify(upper, tolerance) == "converges":
        return "converges"
    if classify(lower, tolerance) == "fails":
        return "fails"
    return "marginal"


# ---------------------------------------------------------------------------- evaluating one member
def _is_operator(H: Any) -> bool:
    from .operators.base import LearningOperator

    return isinstance(H, LearningOperator)


def _is_frf(m: Any) -> bool:
    """Measured data (:class:`workbench.frf.MeasuredFRF` or python-control ``FrequencyResponseData``): the test of
    :func:`workbench.stability.learning_criterion`."""
    from .stability import _is_frf as is_frf

    return not isinstance(m, Plant) and is_frf(m)


def _name(m: Any, i: int) -> str:
    n = getattr(m, "name", None)
    if isinstance(n, str) and n and not n.startswith("sys["):  # python-control's generated names say nothing
        return n
    return f"member {i + 1}"


def _dt(m: Any) -> float | None:
    dt = getattr(m, "dt", None)
    if dt is None or dt is True or dt == 0:
        return None
    return float(dt)


def _laws(H: Any) -> tuple[Any, Any, Any]:
    """``(filter rows or None, q_filter or None, operator or None)`` of ``H``."""
    if isinstance(H, LearningFilter) or (isinstance(H, Sequence) and H and all(isinstance(h, LearningFilter) for h in H)):
        return H, None, None
    if _is_operator(H):
        if not H.is_designed:
            raise NotDesignedError(f"{_OWNER}: the {type(H).__name__} is not designed; call design(lifted) first")
        tags = H.tags()
        filt = H.filter_ if tags.learning_filter and not tags.two_trial else None
        if filt is None and not tags.linear:
            raise CapabilityError(f"{_OWNER}: {type(H).__name__} has neither a learning filter nor lifted matrices"
                                  " (constrained, or a step that depends on the error): no criterion to certify")
        return filt, getattr(H, "q_filter_", None), H
    raise ArgumentTypeError(f"{_OWNER}: H must be a LearningFilter, a list of LearningFilter rows or a designed"
                            f" LearningOperator; got {type(H).__name__}")


def _evaluate(member: Any, name: str, filt: Any, q: Any, op: Any) -> dict[str, Any]:
    """The criteria of one member: ``criterion`` (and ``criterion_lower`` for FRF data), ``induced_norm`` and
    ``induced_norm_error`` with an operator (through :func:`workbench.designs.check_case`, the pipeline's rules)."""
    from .stability import learning_criterion

    row: dict[str, Any] = {"plant": name}
    if _is_frf(member):
        row["criterion"] = row["criterion_lower"] = None
        if filt is not None:
            res = learning_criterion(member, filt, **({} if q is None else {"q_filter": q}))
            row["criterion"] = float(res.value)
            row["criterion_lower"] = _attained(res, member, filt, q)
            row["criterion_method"] = getattr(res, "method", "frf")
        return row
    if not member.is_stable():
        raise UnstableSystemError(f"{_OWNER}: member {name!r} is unstable (poles of modulus up to"
                                  f" {np.max(np.abs(member.poles())):.6g}); the criteria need every member stable"
                                  " (close its loop first)")
    if op is None:
        row["criterion"] = float(learning_criterion(member, filt, **({} if q is None else {"q_filter": q})).value)
        return row
    from .designs import DesignCase, check_case
    from .lifted import lift

    N = op.lifted_.N
    case = DesignCase(name, type(op).__name__, float(member.dt), member, lift(member, N), op,
                      np.zeros((N, member.ny)), role="set")
    r = check_case(case)
    if r.get("criterion_error"):
        raise CapabilityError(f"{_OWNER}: member {name!r}: no frequency criterion: {r['criterion_error']}")
    for k in ("criterion", "spectral_radius", "induced_norm", "induced_norm_error", "spectral_radius_error"):
        row[k] = r.get(k)
    return row


def _attained(res: Any, member: Any, filt: Any, q: Any) -> float:
    r"""A value of the FRF criterion that a plant of the disc set reaches (the certificate's lower end).

    SISO / SIMO: the worst case over each disc is attained (``sampled_max``). Square MIMO: the disc term
    :math:`\bar\sigma(H_k) r_k` makes ``sampled_max`` an upper bound, not a reached value; the nominal value
    (the measured response itself, a member of every disc) is reached. ``res.attained`` when the criterion
    result states it."""
    attained = getattr(res, "attained", None)
    if attained is not None:
        return float(attained)
    if res.form != "mimo":
        return float(res.sampled_max)
    from .stability import frf_criterion_response

    return float(np.max(frf_criterion_response(member, filt, q)[0]))


def _check_periods(members: Sequence[tuple[str, Any]]) -> None:
    first = None
    for name, m in members:
        dt = _dt(m)
        if dt is None:
            raise TimeDomainError(f"{_OWNER}: member {name!r} is continuous; the criteria need sampled plants"
                                  " (discretize first)")
        if first is None:
            first = (name, dt)
        elif abs(dt - first[1]) > 1e-12 * first[1]:
            raise TimeDomainError(f"{_OWNER}: member {name!r} has dt = {dt:g} s, member {first[0]!r} dt ="
                                  f" {first[1]:g} s: one set, one sampling period")


# ---------------------------------------------------------------------------- the public function
def robust_criterion(plants: Sequence[Any] | ParametricPlantSet | Problem,
                     H: LearningFilter | Sequence[LearningFilter] | LearningOperator, *, q_filter: Any = None,
                     T: float | None = None, tolerance: float = MARGIN, include_model: bool = True) -> RobustCertificate:
    r"""The worst case of the learning criteria over a model set, with its method and verdict (module docstring).

    Parameters
    ----------
    plants : sequence, ParametricPlantSet or Problem
        A sequence of sampled stable :class:`~workbench.plants.Plant` (a ``ClosedLoop`` too) and/or FRF data sets
        (:class:`workbench.frf.MeasuredFRF`, python-control ``FrequencyResponseData``); a
        :class:`ParametricPlantSet`; or a loaded :class:`~workbench.problems.Problem`, whose set is the model
        (``include_model``) and every plant it is verified on (``problem.verification_plants(T)``: the
        ``[true_plant]`` and the ``[[plant_set]]`` members, in the ``[controller]``'s loop).
    H : LearningFilter, list of LearningFilter, or a designed LearningOperator
        A filter (rows): the frequency criterion (``q_filter`` its robustness filter). An operator (designed on
        the model): its ``filter_`` and ``q_filter_`` for the frequency criterion when it is a filter law, and
        the induced norm of its lifted map on each member's trial of the design's length ``N``.
    T : float, optional
        The period of a problem's set (default: the problem's only period).
    tolerance : float
        The verdict's margin around 1 (:data:`workbench.verdict.MARGIN`).
    include_model : bool
        For a problem: the model is a member (the law must converge on the plant it was designed on too).

    Raises
    ------
    ArgumentError
        An empty set. ``TimeDomainError``: a continuous member, or members of different periods.
        ``UnstableSystemError``: an unstable member (named). ``NotDesignedError``, ``CapabilityError``: an
        operator not designed, or with no criterion. ``OutOfRangeError``: bad ranges (:class:`ParametricPlantSet`).

    Examples
    --------
    The P-type filter :math:`H(z) = z` on the lag with a gain of 0.8, 1 or 1.2: each member's criterion is
    :math:`1 - k b / (1 + a)` at the Nyquist frequency, so the lowest gain is the worst:

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> plants = [wb.Plant.from_tf([k], [1.0, 1.0], name=f"k={k}").discretize(0.1) for k in (0.8, 1.0, 1.2)]
    >>> cert = wb.robust_criterion(plants, wb.LearningFilter.from_fir([1.0], lead=1, dt=0.1))
    >>> a = np.exp(-0.1)
    >>> print(cert.method, cert.worst, cert.state, f"{cert.value:.6f} {1 - 0.8 * (1 - a) / (1 + a):.6f}")
    members k=0.8 converges 0.960033 0.960033
    """
    classify(0.0, tolerance)  # validates the tolerance (ArgumentTypeError / OutOfRangeError)
    filt, q, op = _laws(H)
    if op is None:
        q = q_filter
    elif q_filter is not None:
        raise ArgumentError(f"{_OWNER}: q_filter= is for a filter H; the operator's own q_filter_ is used")
    if isinstance(plants, ParametricPlantSet):
        return _parametric(plants, filt, q, op, tolerance)
    members = _members(plants, T, include_model)
    _check_periods(members)
    rows = [_evaluate(m, name, filt, q, op) for name, m in members]
    frf = [_is_frf(m) for _, m in members]
    method = "frf-discs" if all(frf) else ("members" if not any(frf) else "members + frf-discs")
    note = ""
    if op is not None and op.tags().linear and any(frf):  # FRF data have no lifted trial: no induced norm on them
        note = ("; no induced norm is certified over this set: the FRF members have no lifted trial matrices (only"
                " the frequency criterion covers them)")
    return _from_rows(rows, method, tolerance, N=None if op is None else op.lifted_.N,
                      design=type(op).__name__ if op is not None else getattr(filt, "name", "") or "", note=note)


def _members(plants: Any, T: float | None, include_model: bool) -> list[tuple[str, Any]]:
    from .problems import Problem

    if isinstance(plants, Problem):
        periods = plants.periods
        if T is None:
            if len(periods) != 1:
                raise ArgumentError(f"{_OWNER}: {plants.path}: give T=, one of the problem's periods {periods}")
            T = periods[0]
        out = [("model", plants.sampled_plant(T))] if include_model else []
        out += [(v.name, v.plant) for v in plants.verification_plants(T)]
        if not out:
            raise ArgumentError(f"{_OWNER}: {plants.path} declares no [true_plant] or [[plant_set]]: an empty set")
        return out
    if isinstance(plants, (Plant, str, bytes)) or not isinstance(plants, Sequence):
        raise ArgumentTypeError(f"{_OWNER}: plants must be a sequence of plants / FRF data, a ParametricPlantSet or a"
                                f" Problem; got {type(plants).__name__}")
    if not plants:
        raise ArgumentError(f"{_OWNER}: the model set is empty; give at least one plant")
    out = []
    for i, m in enumerate(plants):
        if not (isinstance(m, Plant) or _is_frf(m)):
            raise ArgumentTypeError(f"{_OWNER}: member {i + 1} is a {type(m).__name__}, not a Plant or FRF data")
        out.append((_name(m, i), m))
    names = [n for n, _ in out]
    if len(set(names)) != len(names):  # the worst member must be identifiable
        out = [(f"{n} #{i + 1}" if names.count(n) > 1 else n, m) for i, (n, m) in enumerate(out)]
    return out


def _from_rows(rows: list[dict[str, Any]], method: str, tolerance: float, N: int | None, design: str = "",
               assumption: str | None = None, note: str = "") -> RobustCertificate:
    """The certificate of a finite set from its members' rows (exact per member: the worst is the largest)."""
    have_crit = all(r.get("criterion") is not None for r in rows)
    have_norm = all(r.get("induced_norm") is not None for r in rows)
    if not have_crit and not have_norm:
        raise CapabilityError(f"{_OWNER}: no criterion applies on every member ({', '.join(r['plant'] for r in rows)})")
    norm = None
    if have_norm:
        upper = max(rows, key=lambda r: r["induced_norm"] + (r.get("induced_norm_error") or 0.0))
        lower = max(rows, key=lambda r: r["induced_norm"])
        nu, nl = upper["induced_norm"] + (upper.get("induced_norm_error") or 0.0), lower["induced_norm"]
        norm = (nu, nl, _state(nu, nl, tolerance), lower["plant"])
    if have_crit:
        lo = max(rows, key=lambda r: r.get("criterion_lower", r["criterion"]))
        value, sampled = max(r["criterion"] for r in rows), lo.get("criterion_lower", lo["criterion"])
        what, worst = _FREQ, lo["plant"]
    else:
        assert norm is not None
        value, sampled, what, worst = norm[0], norm[1], _NORM, norm[3]
    if assumption is None:
        assumption = {"members": "the set is the members given: exact per member, nothing claimed between them",
                      "frf-discs": "each member's true response lies in its disc at the measured frequencies; between"
                                   " them, the smoothness bound of the FRF criterion (learning_criterion on the data)",
                      }.get(method, "members exact; FRF data within their discs and the FRF criterion's smoothness bound")
        if have_norm:
            assumption += "; induced norms on each member's trial of N samples (Lanczos values include their error bound)"
    assumption += note
    return RobustCertificate(
        value=float(value), sampled_max=float(sampled), criterion=what, method=method, worst=worst,
        state=_state(float(value), float(sampled), tolerance), tolerance=float(tolerance), assumption=assumption,
        per_member=tuple(rows), induced_norm=None if norm is None else float(norm[0]),
        induced_norm_sampled=None if norm is None else float(norm[1]),
        induced_norm_state=None if norm is None else norm[2], induced_norm_worst=None if norm is None else norm[3],
        N=N, design=design)


def certificates_from_rows(rows: Sequence[Mapping[str, Any]], tolerance: float = MARGIN) -> list[RobustCertificate]:
    """The ``"members"`` certificate of each design and period of a ``workbench check`` table
    (:func:`workbench.designs.check_problem` rows: the model, the true plant, the set's members; the
    ``worst of the set`` rows left out), for the designs checked on more than one plant whose criteria apply
    on every plant. The model is a member (the design must converge on it too)."""
    groups: dict[tuple[str, float], list[dict[str, Any]]] = {}
    for r in rows:
        if str(r.get("plant", "")).startswith("worst of the set"):
            continue
        groups.setdefault((str(r["design"]), float(r["T"])), []).append(dict(r))
    out = []
    for (design, _), members in groups.items():
        if len(members) < 2:
            continue
        if not (all(m.get("criterion") is not None for m in members)
                or all(m.get("induced_norm") is not None for m in members)):
            continue  # no criterion applies (a constrained law, ModelFree, ...): nothing to certify
        norm_rows = all(m.get("induced_norm") is not None for m in members)
        rows_ = [{"plant": m["plant"], "criterion": m.get("criterion"),
                  **({"induced_norm": m["induced_norm"], "induced_norm_error": m.get("induced_norm_error")}
                     if norm_rows else {})} for m in members]
        out.append(_from_rows(rows_, "members", tolerance, N=members[0].get("N"), design=design))
    return out


# ---------------------------------------------------------------------------- the parametric box
def _parametric(pset: ParametricPlantSet, filt: Any, q: Any, op: Any, tolerance: float) -> RobustCertificate:
    """Grid, branch and bound on the Lipschitz cell bounds, bounded local search at the best sample."""
    import scipy.optimize as opt  # on first use

    free = pset.free
    d = len(free)
    evals: dict[tuple[float, ...], dict[str, Any]] = {}
    first_dt: list[float] = []

    def f(x: Sequence[float]) -> dict[str, Any]:
        key = tuple(round(float(v), 12) for v in x)
        if key not in evals:
            if len(evals) >= pset.max_evaluations:
                raise _Budget
            params = pset.params(key)
            p = pset.plant(**params)
            dt = _dt(p)
            if dt is None:
                raise TimeDomainError(f"{_OWNER}: member {p.name!r} is continuous; the criteria need sampled plants")
            if not first_dt:
                first_dt.append(dt)
            elif abs(dt - first_dt[0]) > 1e-12 * first_dt[0]:
                raise TimeDomainError(f"{_OWNER}: member {p.name!r} has dt = {dt:g} s, the first member"
                                      f" {first_dt[0]:g} s: one set, one sampling period")
            row = _evaluate(p, p.name, filt, q, op)
            row.update(params)
            evals[key] = row
        return evals[key]

    keys = ["criterion"] if filt is not None else []
    if op is not None and op.tags().linear:
        keys.append("induced_norm")

    def val(row: dict[str, Any], k: str) -> float:
        v = row.get(k)
        if v is None:
            raise CapabilityError(f"{_OWNER}: no {k} on member {row['plant']!r}")
        return float(v) + (float(row.get("induced_norm_error") or 0.0) if k == "induced_norm" else 0.0)

    # the first grid (the vertices are its corners)
    n = pset.n_samples
    axis = np.linspace(0.0, 1.0, n)
    for x in itertools.product(axis, repeat=d):
        f(x)
    cells = [(tuple(axis[list(i)]), 1.0 / (n - 1)) for i in itertools.product(range(n - 1), repeat=d)] if d else []
    slopes = {k: np.zeros(d) for k in keys}

    def corners(cell: tuple[tuple[float, ...], float]) -> list[tuple[float, ...]]:
        lo, w = cell
        return [tuple(lo[i] + w * b[i] for i in range(d)) for b in itertools.product((0, 1), repeat=d)]

    def record_slopes(cell: tuple[tuple[float, ...], float]) -> None:
        lo, w = cell
        for c in corners(cell):
            for i in range(d):
                if c[i] == lo[i]:
                    o = tuple(c[j] + (w if j == i else 0.0) for j in range(d))
                    a, b = f(c), f(o)
                    for k in keys:
                        slopes[k][i] = max(slopes[k][i], abs(val(a, k) - val(b, k)) / w)

    for c in cells:
        record_slopes(c)

    def bound(cell: tuple[tuple[float, ...], float], k: str) -> float:
        # f(p) <= f(c) + sum_i L_i |p_i - c_i| at every corner c; averaged over the 2^d corners, whose mean of
        # |p_i - c_i| is w / 2 exactly: f(p) <= mean_c f(c) + sum_i L_i w / 2 (the 1-D (f0 + f1 + L w) / 2)
        vals = [val(f(c), k) for c in corners(cell)]
        return float(np.mean(vals)) + 0.5 * pset.safety * float(np.sum(slopes[k])) * cell[1]

    def best(k: str) -> float:
        return max(val(r, k) for r in evals.values())  # O(evaluations): called once per split

    def local_search() -> None:
        """A bounded Powell search (no derivatives) around the best sample: raises the attained worst case, so
        that fewer cells stay above it."""
        if not d or pset.local_evaluations == 0:  # scipy's Powell cannot run with maxfev = 0
            return
        k0 = keys[0]
        xbest = max(evals, key=lambda key: val(evals[key], k0))
        w = min(c[1] for c in cells)
        box = [(max(0.0, xi - w), min(1.0, xi + w)) for xi in xbest]
        opt.minimize(lambda x: -val(f(np.clip(x, 0.0, 1.0)), k0), np.asarray(xbest), method="Powell",
                     bounds=box, options={"maxfev": pset.local_evaluations, "xtol": 1e-3})

    # Samples that are not corners of a cell containing them (the local search's, a hanging corner of a split
    # neighbour, a budget cut mid-split) are slopes too: the Lipschitz model f(p) <= f(c) + sum_i s_i |p_i - c_i|
    # must hold between p and each corner c of such a cell, else that cell's bound may lie below f(p). A violated
    # pair raises the sampled slopes s by a common amount on the axes where p and c differ (exactly the needed
    # slope in 1-D); with it, the averaged bound covers p (its mean over the corners is the bound with safety 1).
    def rk(x: Sequence[float]) -> tuple[float, ...]:
        return tuple(round(float(v), 12) for v in x)

    def contains(cell: tuple[tuple[float, ...], float], p: tuple[float, ...]) -> bool:
        lo, w = cell
        return all(lo[i] - 1e-12 <= p[i] <= lo[i] + w + 1e-12 for i in range(d))

    raised = [False]

    def cover(p: tuple[float, ...], cell: tuple[tuple[float, ...], float]) -> bool:
        """Raise the slopes so that the Lipschitz model holds between ``p`` and the cell's corners; False if
        ``p`` is a corner (nothing to check)."""
        cs = [rk(c) for c in corners(cell)]
        if p in cs:
            return False
        for c in cs:
            dx = np.abs(np.subtract(p, c))
            for k in keys:
                need, have = abs(val(evals[p], k) - val(evals[c], k)), float(slopes[k] @ dx)
                if need > have * (1 + 1e-12) + 1e-15:
                    slopes[k] += (need - have) / float(dx.sum()) * (dx > 0)
                    raised[0] = True
        return True

    inside: list[list[tuple[float, ...]]] = [[] for _ in cells]  # each cell's samples that are not its corners
    seen = {rk(c) for cell in cells for c in corners(cell)}

    def sync() -> None:
        """Every sample not yet checked, against every cell containing it (evaluated samples only, no budget)."""
        for p in [p for p in evals if p not in seen]:
            seen.add(p)
            for j, cell in enumerate(cells):
                if contains(cell, p) and cover(p, cell):
                    inside[j].append(p)

    exhausted = False
    try:
        local_search()
        sync()
        # branch and bound: split the cell whose bound is farthest above the best value found (the cells' corner
        # means cached; the bounds recomputed from them as the sampled slopes grow)
        means = [{k: float(np.mean([val(f(c), k) for c in corners(cell)])) for k in keys} for cell in cells]
        while cells:
            tops = {k: best(k) for k in keys}
            excess = {k: 0.5 * pset.safety * float(np.sum(slopes[k])) for k in keys}
            g, j = max((max(m[k] + excess[k] * cell[1] - tops[k] for k in keys), j)
                       for j, (cell, m) in enumerate(zip(cells, means, strict=True)))
            if g <= pset.gap:
                break
            lo, w = cells[j]
            children = [(tuple(lo[i] + 0.5 * w * b[i] for i in range(d)), 0.5 * w)
                        for b in itertools.product((0, 1), repeat=d)]
            for ch in children:  # evaluated before the cell leaves the list: a budget cut keeps it there
                for c in corners(ch):
                    f(c)
            cells.pop(j)
            means.pop(j)
            parent_inside = inside.pop(j)
            for ch in children:
                record_slopes(ch)
                cells.append(ch)
                means.append({k: float(np.mean([val(f(c), k) for c in corners(ch)])) for k in keys})
                inside.append([p for p in parent_inside if contains(ch, p) and cover(p, ch)])
            sync()
    except _Budget:
        exhausted = True
    sync()
    results = {}
    for k in keys:
        upper = max([best(k)] + [bound(c, k) for c in cells])
        row = max(evals.values(), key=lambda r, k=k: val(r, k))
        results[k] = (upper, best(k), {p: row[p] for p in pset.ranges})
    rows = tuple(evals.values())
    what = _FREQ if filt is not None else _NORM
    k0 = "criterion" if filt is not None else "induced_norm"
    value, sampled, worst = results[k0]
    norm = results.get("induced_norm")
    ranges = "; ".join(f"{k} in [{lo:.6g}, {hi:.6g}]" for k, (lo, hi) in pset.ranges.items())
    assumption = (f"the set is the box {ranges}; {len(rows)} members evaluated (a {n}-point grid per axis, vertices"
                  f" included, a bounded Powell search at the best, then cells split while their bound exceeded"
                  f" the best value by more than {pset.gap:g}); between samples the slope along each parameter is assumed"
                  f" at most {pset.safety:g} x the largest sampled one (Lipschitz, not proven)"
                  + ("; samples off the grid changed faster than the grid's edges showed: the sampled slopes were"
                     " raised to cover them" if raised[0] else "")
                  + ("; the evaluation budget ran out: the bound is the one reached" if exhausted else ""))
    if op is not None and filt is None and "induced_norm" not in keys:  # pragma: no cover - _laws refuses it
        raise CapabilityError(f"{_OWNER}: no criterion to certify")
    return RobustCertificate(
        value=float(value), sampled_max=float(sampled), criterion=what, method="sampling+lipschitz", worst=worst,
        state=_state(float(value), float(sampled), tolerance), tolerance=float(tolerance), assumption=assumption,
        per_member=rows, induced_norm=None if norm is None else float(norm[0]),
        induced_norm_sampled=None if norm is None else float(norm[1]),
        induced_norm_state=None if norm is None else _state(norm[0], norm[1], tolerance),
        induced_norm_worst=None if norm is None else norm[2], N=None if op is None else op.lifted_.N,
        design=type(op).__name__ if op is not None else "")


class _Budget(Exception):
    """The evaluation budget of a :class:`ParametricPlantSet` is spent (caught: the bound reached is stated)."""

