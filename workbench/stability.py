r"""Learning stability: will the error shrink from trial to trial?

Three families of criteria.

1. **The frequency-domain criterion of Suzuki et al.** For a sampled plant :math:`G(z)` and a
   learning filter :math:`H(z)`, the error obeys :math:`E_{k+1} = (I - G H) E_k` (eq. (7)), and by
   Parseval the :math:`L_2` norm of the error decreases for every error when

   .. math:: \sup_{0 \le \omega \le \pi/T} \bar\sigma\big(I - G(e^{j\omega T}) H(e^{j\omega T})\big) < 1
      \quad \text{(eqs. (9)-(10))}.

   With one input and several outputs :math:`I - G H` always has the eigenvalue 1, but the error
   stays parallel to :math:`G`, and the criterion becomes
   :math:`\| \lambda_1 \|_\infty = \sup_\omega |1 - H G| < 1` (eqs. (11)-(15)); with one output both
   forms coincide. :func:`learning_criterion` computes it exactly (an H-infinity norm, by SLICOT's
   ``AB13DD`` through python-control and slycot) or on a dense grid refined at the peak.

   With a robustness filter, :math:`u_{k+1} = Q(u_k + H e_k)`, the input obeys
   :math:`U_{k+1} = Q(1 - H G) U_k + Q H (R - D)` and the criterion becomes
   :math:`\sup_\omega |Q (1 - H G)| < 1` (Norrlöf and Gunnarsson, 2002; Bristow, Tharayil and Alleyne,
   2006, section III). The error then converges to a nonzero floor (:func:`q_floor`).

2. **Lifted criteria** over a finite trial, for any operator with lifted matrices
   :math:`u_{k+1} = Q(u_k + L_0 e_k + L_1 e_{k-1})`: the spectral radius of the trial-to-trial map
   (asymptotic convergence) and its induced 2-norm (monotone convergence); with ``Q`` those of the
   input map :math:`Q(I - L_0 G)`.

3. **Kim and Bien's conditions** :math:`\|I - \Gamma C B\| \le \rho < 1` (eqs. (9), (23)) with the
   two-trial recursion :math:`x_{k+2} \le r x_{k+1} + s x_k` in a :math:`\lambda`-norm
   (eqs. (17)-(19), (31)-(33)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._limits import check_dense, dense_bytes
from ._validation import as_trial_signal, positive_float, positive_int, real_gain
from .exceptions import (
    ArgumentTypeError,
    CapabilityError,
    ChoiceError,
    DimensionError,
    NonFiniteError,
    TimeDomainError,
    UnstableSystemError,
)
from .filters import LearningFilter
from .filters import q_filter as build_q_filter
from .lifted import unvec, vec
from .plants import Plant, as_plant
from .verdict import MARGIN, classify

__all__ = [
    "CriterionResult", "KimBienConditions", "LiftedCriteria", "criterion_response", "kim_bien_conditions",
    "learning_criterion", "lifted_criteria", "q_floor", "unstable_zero_bound",
]

# --------------------------------------------------------------------------- H-infinity criterion


@dataclass(frozen=True, eq=False)
class CriterionResult:
    r"""The learning criterion of Suzuki et al.

    Attributes
    ----------
    value : float
        :math:`\sup_{0\le\omega\le\pi/T}` of :math:`|1 - H G|` (one input) or
        :math:`\bar\sigma(I - G H)` (square MIMO).
    frequency : float
        Where the supremum is reached (rad/s).
    satisfied : bool
        ``value < 1 - MARGIN`` (:data:`workbench.verdict.MARGIN`): the :math:`L_2` norm of the error
        decreases at every trial. A value within the margin of 1 is not satisfied: see ``state``.
    form : str
        ``"siso"``, ``"simo"`` (the :math:`\lambda_1` of eqs. (11)-(15)) or ``"mimo"`` (eq. (9)).
    method : str
        ``"exact"`` (H-infinity norm) or ``"grid"``.
    q_filtered : bool
        The value is :math:`\sup |Q (1 - H G)|` (a robustness filter was given).
    """

    value: float
    frequency: float
    satisfied: bool
    form: str
    method: str
    q_filtered: bool = False

    def _repr_html_(self) -> str:
        """A small escaped HTML table of the result for notebooks (:func:`workbench.plots.html`)."""
        from .plots import html

        return html(self)

    def __repr__(self) -> str:
        verdict = "satisfied" if self.satisfied else "NOT satisfied"
        what = "sup |Q(1 - HG)|" if self.q_filtered else "sup"
        if self.state == "marginal":
            verdict = f"marginal (within {MARGIN:g} of 1)"
        return (
            f"<CriterionResult {self.form} {self.method}: {what} = {self.value:.6g} at"
            f" {self.frequency:.6g} rad/s, {verdict}>"
        )

    @property
    def state(self) -> str:
        """``"satisfied"`` (below ``1 - MARGIN``), ``"marginal"`` (``|value - 1| <= MARGIN``: rounding
        decides, so it is not satisfied) or ``"violated"`` (above ``1 + MARGIN``)."""
        return _state(self.value, "satisfied", "violated")


def _state(value: float, below: str, above: str) -> str:
    """``below``, ``"marginal"`` or ``above`` for ``value`` against the threshold 1 with
    :data:`workbench.verdict.MARGIN` (NaN counts as ``above``: no number proves convergence)."""
    v = float(value)
    if np.isnan(v):
        return above
    state = classify(v) if v >= 0 else "converges"
    return {"converges": below, "marginal": "marginal", "fails": above}[state]


def _below(value: float) -> bool:
    """``value < 1 - MARGIN``: below 1 by more than rounding (:data:`workbench.verdict.MARGIN`)."""
    return bool(float(value) < 1.0 - MARGIN)


def _as_rows(H) -> list[LearningFilter]:
    if isinstance(H, LearningFilter):
        return [H]
    if isinstance(H, Sequence) and H and all(isinstance(h, LearningFilter) for h in H):
        return list(H)
    raise ArgumentTypeError(
        "learning_criterion: H must be a LearningFilter (one row) or a list of LearningFilter"
        f" rows (square MIMO); got {type(H).__name__}"
    )


def _check_pair(plant: Plant, rows: list[LearningFilter]) -> str:
    dt = plant.require_discrete("learning_criterion")
    for k, h in enumerate(rows):
        if not np.isclose(h.dt, dt, rtol=1e-12, atol=0):
            raise TimeDomainError(
                f"learning_criterion: H row {k} has dt={h.dt}, the plant dt={dt}"
            )
        if h.channels != plant.ny:
            raise DimensionError(
                f"learning_criterion: H row {k} must have {plant.ny} channel(s) (one per plant"
                f" output); got {h.channels}"
            )
    if len(rows) != plant.nu:
        raise DimensionError(
            f"learning_criterion: H must have {plant.nu} row(s) (one per plant input); got"
            f" {len(rows)}"
        )
    if plant.nu == 1:
        form = "siso" if plant.ny == 1 else "simo"
    elif plant.nu == plant.ny:
        form = "mimo"
    else:
        raise DimensionError(
            f"learning_criterion: a plant with {plant.nu} inputs and {plant.ny} outputs is"
            " neither single-input nor square"
        )
    plant.require_stable("learning_criterion (the frequency-domain criterion needs a stable G)")
    for k, h in enumerate(rows):
        if not h.is_stable():
            bad = [p for ps in h.poles() for p in ps if abs(p) >= 1]
            raise UnstableSystemError(
                f"learning_criterion: the learning filter row {k} {h.name!r} is unstable"
                f" (poles {np.round(bad, 6).tolist()} on or outside the unit circle); 1 - H G has"
                " no finite H-infinity norm"
            )
    return form


def _q_of(plant: Plant, q_filter) -> LearningFilter | None:
    """The criterion's Q-filter for the plant's period (``workbench.filters.q_filter``), or None."""
    if q_filter is None:
        return None
    return build_q_filter(q_filter, plant.require_discrete("learning_criterion"))


def criterion_response(plant: Plant, H, w, q_filter=None) -> np.ndarray:
    r"""The criterion's frequency function at ``w`` (rad/s): :math:`|1 - HG|` or :math:`\bar\sigma(I - GH)`;
    with ``q_filter``, :math:`|Q|\,|1 - HG|` (square MIMO: :math:`|Q|\,\bar\sigma(I - HG)`, the input map).

    A zero-phase ``Q`` has the real response :math:`|F|^2` (``LearningFilter.frequency_response``)."""
    plant = as_plant(plant, owner="criterion_response")
    rows = _as_rows(H)
    form = _check_pair(plant, rows)
    Q = q_filter if isinstance(q_filter, LearningFilter) and q_filter.dt == plant.dt else _q_of(plant, q_filter)
    w = np.atleast_1d(np.asarray(w, dtype=float))
    G = plant.frequency_response(w)  # (n, ny, nu)
    Hm = np.concatenate([h.frequency_response(w) for h in rows], axis=1)  # (n, nu, ny)
    if form in ("siso", "simo"):
        f = np.abs(1.0 - (Hm @ G)[:, 0, 0])
    elif Q is None:
        f = np.linalg.svd(np.eye(plant.ny)[None] - G @ Hm, compute_uv=False)[:, 0]
    else:  # u_(k+1) = Q (I - H G) u_k: the input side
        f = np.linalg.svd(np.eye(plant.nu)[None] - Hm @ G, compute_uv=False)[:, 0]
    if Q is not None:
        f = f * np.abs(Q.frequency_response(w)[:, 0, 0])
    return f


def _criterion_system(plant: Plant, rows: list[LearningFilter], form: str, Q: LearningFilter | None = None):
    r"""The causal system :math:`z^{-\ell}(1 - H G)` (or :math:`z^{-\ell}(I - G H)`), python-control.

    With ``Q``: :math:`z^{-\ell - \ell_Q} Q (1 - H G)` (square MIMO: the input side :math:`I - HG`); a
    zero-phase :math:`Q = F(z) F(1/z)` enters as :math:`F^2`, which has the same magnitude on the unit
    circle (:math:`|F(1/z)| = |F(z)|` there, real coefficients)."""
    import control as ct

    dt = plant.dt
    lead = max(h.lead for h in rows)
    Hc = []
    for h in rows:
        c = h.causal_part()  # z^{-lead_h} H
        # delay rows with a smaller lead so that all share z^{-lead}
        extra = lead - h.lead
        sys = c.to_control()
        if extra:
            sys = ct.ss(ct.tf([1.0], [1.0] + [0.0] * extra, dt)) * sys
        Hc.append(sys)
    Hsys = Hc[0] if len(Hc) == 1 else _stack_rows(Hc)
    Gsys = plant.to_control()
    if form in ("siso", "simo"):
        loop = Hsys * Gsys  # 1 x 1
        n_out = 1
    elif Q is None:
        loop = Gsys * Hsys  # ny x ny
        n_out = plant.ny
    else:
        loop = Hsys * Gsys  # nu x nu: the input map Q (I - H G)
        n_out = plant.nu
    delay = ct.ss(ct.tf([1.0], [1.0] + [0.0] * lead, dt)) if lead else ct.ss([], [], [], 1.0, dt)
    if n_out > 1:
        delay = ct.append(*([delay] * n_out))
    sys = delay - loop
    if Q is not None:
        F = Q.forward().causal_part().to_control()  # z^{-lead_Q} Q (its forward pass when zero-phase)
        for _ in range(2 if Q.zero_phase else 1):
            sys = (ct.append(*([F] * n_out)) if n_out > 1 else F) * sys
    return sys, lead


def _stack_rows(systems):
    """Stack single-output systems with the same inputs into one multi-output system."""
    import control as ct

    A = _blkdiag([s.A for s in systems])
    B = np.vstack([s.B for s in systems])
    C = _blkdiag([s.C for s in systems])
    D = np.vstack([s.D for s in systems])
    return ct.ss(A, B, C, D, systems[0].dt)


def _blkdiag(mats):
    import scipy.linalg as sla

    return sla.block_diag(*mats)


def _criterion_exact(plant: Plant, rows: list[LearningFilter], form: str,
                     Q: LearningFilter | None = None) -> tuple[float, float]:
    import control as ct

    sys, _ = _criterion_system(plant, rows, form, Q)
    gpeak, fpeak = ct.linfnorm(sys, tol=1e-12)
    return float(gpeak), float(fpeak)


def _criterion_grid(
    plant: Plant, rows: list[LearningFilter], n_grid: int, refine: int = 5, Q: LearningFilter | None = None
) -> tuple[float, float]:
    """Dense grid on ``[0, pi/T]``, then bounded scalar maximisation around the highest peaks."""
    import scipy.optimize as opt  # on first use: ``import workbench`` does not load scipy.optimize

    w_n = np.pi / plant.dt
    w = np.linspace(0.0, w_n, n_grid)
    f = criterion_response(plant, rows, w, Q)
    # local maxima of the sampled function, including the end points
    interior = np.flatnonzero((f[1:-1] >= f[:-2]) & (f[1:-1] >= f[2:])) + 1
    cand = np.unique(np.concatenate([[0, n_grid - 1], interior]))
    cand = cand[np.argsort(-f[cand])][:refine]
    best_val, best_w = -np.inf, 0.0
    for k in cand:
        lo, hi = w[max(k - 1, 0)], w[min(k + 1, n_grid - 1)]
        res = opt.minimize_scalar(
            lambda x: -criterion_response(plant, rows, [x], Q)[0],
            bounds=(lo, hi),
            method="bounded",
            options={"xatol": 1e-12 * w_n, "maxiter": 500},
        )
        for val, at in ((-res.fun, res.x), (f[k], w[k])):
            if val > best_val:
                best_val, best_w = float(val), float(at)
    return best_val, best_w


def learning_criterion(
    plant: Plant, H, method: str = "exact", n_grid: int = 8192, q_filter=None
) -> CriterionResult:
    r"""Suzuki et al.'s learning stability criterion, eq. (15) (eq. (9) for square MIMO).

    .. math:: \| \lambda_1 \|_\infty = \sup_{0 \le \omega \le \pi/T} |1 - H(e^{j\omega T}) G(e^{j\omega T})| < 1

    and, with a robustness filter (:math:`u_{k+1} = Q(u_k + H e_k)`), :math:`\sup_\omega |Q (1 - H G)| < 1`
    (Norrlöf and Gunnarsson, 2002; see the module docstring).

    Parameters
    ----------
    plant : Plant
        A stable sampled plant with one input (one or two outputs) or a square MIMO plant.
    H : LearningFilter or list of LearningFilter
        The learning operator, one row per plant input, one channel per plant output. It may be
        non-causal (``lead > 0``): the exact method uses the causal :math:`z^{-\ell}(1 - HG)`,
        which has the same magnitude on the unit circle.
    method : {"exact", "grid"}
        ``"exact"``: the H-infinity norm by SLICOT ``AB13DD`` (slycot), which copes with the
        poles at the origin of the lead's delay. ``"grid"``: ``n_grid`` frequencies refined at
        the highest peaks by bounded scalar optimisation. A zero-phase ``H`` (no causal realisation) is
        always evaluated on the grid (``method`` of the result says so).
    q_filter : LearningFilter, QFilterSpec or python-control transfer function, optional
        The law's robustness filter ``Q`` (built for the plant's period by ``workbench.filters.q_filter``).
        The exact method multiplies the causal system by :math:`z^{-\ell_Q} Q` (by :math:`F^2` for a
        zero-phase :math:`Q = F(z) F(1/z)`: the same magnitude on the unit circle). Square MIMO with ``Q``:
        :math:`|Q|\,\bar\sigma(I - H G)`, the input map.

    Raises
    ------
    UnstableSystemError
        If the plant or ``H`` is unstable: then :math:`1 - HG` has no finite norm and the
        Parseval argument behind the criterion fails.
    """
    plant = as_plant(plant, owner="learning_criterion")
    rows = _as_rows(H)
    form = _check_pair(plant, rows)
    Q = _q_of(plant, q_filter)
    if method not in ("exact", "grid"):
        raise ChoiceError(f"learning_criterion: method must be 'exact' or 'grid'; got {method!r}")
    if method == "exact" and any(h.zero_phase for h in rows):
        method = "grid"  # F(z) F(1/z) has no causal realisation
    if method == "exact":
        value, freq = _criterion_exact(plant, rows, form, Q)
    else:
        value, freq = _criterion_grid(plant, rows, positive_int("learning_criterion", "n_grid", n_grid), Q=Q)
    return CriterionResult(value=value, frequency=freq, satisfied=_below(value), form=form, method=method,
                           q_filtered=Q is not None)


def unstable_zero_bound(plant: Plant) -> float:
    r"""Suzuki et al., eqs. (16)-(17): :math:`\max |1 - H(z_0) G(z_0)| = 1` at an unstable zero.

    Returns the largest modulus of the invariant zeros; when it is ``>= 1``, no stable ``H`` that
    leads the error by at most the relative degree can meet the criterion (maximum modulus principle
    on :math:`|z| \ge 1`: then :math:`1 - HG` is analytic there, infinity included). A filter with
    ``m`` more samples of lead can: the bound becomes :math:`|z_0|^{-m}`
    (:mod:`workbench.operators.optimal_filter`).
    """
    z = plant.zeros().invariant
    return float(np.max(np.abs(z))) if z.size else 0.0


# --------------------------------------------------------------------------- lifted criteria


@dataclass(frozen=True, eq=False)
class LiftedCriteria:
    r"""Convergence of a lifted learning law over one finite trial.

    Attributes
    ----------
    spectral_radius : float
        Of the trial-to-trial map :math:`M_0` (one-trial laws) or of the block companion
        :math:`\begin{pmatrix} M_0 & M_1 \\ I & 0 \end{pmatrix}` (two-trial laws): the error map
        :math:`M_0 = I - G L_0`, :math:`M_1 = -G L_1`, or with a Q-filter the input map
        :math:`M_0 = Q(I - L_0 G)`, :math:`M_1 = -Q L_1 G`. Below 1: the trials converge for every
        initial error.
    induced_norm : float
        :math:`\|M_0\|_2` for one-trial laws; :math:`\|M_0\|_2 + \|M_1\|_2` for two-trial laws,
        a bound under which :math:`\max(\|x_{k+1}\|, \|x_k\|)` decreases every trial (``x`` the error, or
        with ``Q`` the input's distance to its limit).
    asymptotic, monotone : bool
        ``spectral_radius < 1 - MARGIN`` and ``induced_norm < 1 - MARGIN`` (:data:`workbench.verdict.MARGIN`):
        a value within the margin of 1 is neither (see ``asymptotic_state`` and ``monotone_state``).
    method : str
        How the eigenvalues were found: ``"triangular"`` (exactly, from the diagonals, when the
        maps are lower triangular, i.e. causal) or ``"eig"`` (dense eigenvalues; for highly
        non-normal maps these carry rounding errors of the size of the pseudospectra).
    map : str
        ``"error"`` (:math:`I - G L_0`) or ``"input"`` (:math:`Q (I - L_0 G)`, with a Q-filter).
    """

    spectral_radius: float
    induced_norm: float
    asymptotic: bool
    monotone: bool
    method: str
    map: str = "error"

    @property
    def asymptotic_state(self) -> str:
        """``"converges"``, ``"marginal"`` (``|spectral_radius - 1| <= MARGIN``) or ``"fails"``."""
        return _state(self.spectral_radius, "converges", "fails")

    @property
    def monotone_state(self) -> str:
        """``"converges"``, ``"marginal"`` (``|induced_norm - 1| <= MARGIN``) or ``"fails"``."""
        return _state(self.induced_norm, "converges", "fails")


def _matrix(owner: str, name: str, M, shape: tuple[int, int]) -> np.ndarray:
    M = np.asarray(M, dtype=float)
    if M.shape != shape:
        raise DimensionError(f"{owner}: {name} must have shape {shape}; got {M.shape}")
    _finite(owner, name, M)
    return M


def _finite(owner: str, name: str, M: np.ndarray) -> None:
    if not np.all(np.isfinite(M)):
        raise NonFiniteError(f"{owner}: {name} holds NaN or inf; a spectral radius needs finite entries")


def lifted_criteria(G: np.ndarray, L0: np.ndarray, L1: np.ndarray | None = None,
                    Q: np.ndarray | None = None) -> LiftedCriteria:
    r"""Spectral radius and induced norm of the trial-to-trial map.

    With :math:`u_{k+1} = u_k + L_0 e_k + L_1 e_{k-1}` and :math:`e = r - G u - d`, the error map

    .. math:: e_{k+1} = (I - G L_0) e_k - G L_1 e_{k-1};

    with a Q-filter, :math:`u_{k+1} = Q(u_k + L_0 e_k + L_1 e_{k-1})` (``Q`` the ``(N nu, N nu)`` matrix of
    ``op.lifted_q()``), the input map

    .. math:: u_{k+1} = Q (I - L_0 G) u_k - Q L_1 G u_{k-1} + Q (L_0 + L_1)(r - d)

    (Norrlöf and Gunnarsson, 2002): the criteria are those of :math:`Q(I - L_0 G)` (and :math:`-Q L_1 G`).
    """
    owner = "lifted_criteria"
    G = np.asarray(G, dtype=float)
    if G.ndim != 2:
        raise DimensionError(f"{owner}: G must be a matrix; got shape {G.shape}")
    _finite(owner, "G", G)
    L0 = _matrix(owner, "L0", L0, G.shape[::-1])
    L1m = None if L1 is None else _matrix(owner, "L1", L1, G.shape[::-1])
    # dense work before allocating: M0, M1 and their products; a two-trial law's (2n, 2n) companion
    n_max = max(G.shape)
    check_dense(owner, f"the dense trial-to-trial map of a {n_max}-sample lifted trial",
                dense_bytes(n_max, n_max) * (3 if L1m is None else 2 * 4 + 3),
                "The frequency-domain criterion (learning_criterion) needs no lifted matrix.")
    if Q is None:
        n = G.shape[0]
        M0 = np.eye(n) - G @ L0
        M1 = None if L1m is None or not np.any(L1m) else -G @ L1m
    else:
        n = G.shape[1]
        Qm = _matrix(owner, "Q", Q, (n, n))
        M0 = Qm @ (np.eye(n) - L0 @ G)
        M1 = None if L1m is None or not np.any(L1m) else -Qm @ L1m @ G
    tri = not np.any(np.triu(M0, 1)) and (M1 is None or not np.any(np.triu(M1, 1)))
    if M1 is None:
        rho = float(np.max(np.abs(np.diag(M0)))) if tri else float(np.max(np.abs(np.linalg.eigvals(M0))))
        norm = float(np.linalg.norm(M0, 2))
    else:
        if tri:
            a, b = np.diag(M0), np.diag(M1)
            # per diagonal entry: lambda^2 - a lambda - b = 0
            disc = np.sqrt((a**2 + 4 * b).astype(complex))
            rho = float(np.max(np.maximum(np.abs((a + disc) / 2), np.abs((a - disc) / 2))))
        else:
            comp = np.block([[M0, M1], [np.eye(n), np.zeros((n, n))]])
            rho = float(np.max(np.abs(np.linalg.eigvals(comp))))
        norm = float(np.linalg.norm(M0, 2) + np.linalg.norm(M1, 2))
    return LiftedCriteria(
        spectral_radius=rho,
        induced_norm=norm,
        asymptotic=_below(rho),
        monotone=_below(norm),
        method="triangular" if tri else "eig",
        map="error" if Q is None else "input",
    )


def q_floor(lifted, op, reference) -> np.ndarray:
    r"""The limit error of a linear law with a Q-filter on a trial: the floor the error converges to.

    The fixed point of :math:`u_{k+1} = Q(u_k + L e_k)`, :math:`L = L_0 + L_1`, :math:`e = r - d - G u`:

    .. math:: u_\infty = \big(I - Q (I - L G)\big)^{-1} Q L (r - d), \qquad e_\infty = r - d - G u_\infty

    (Norrlöf and Gunnarsson, 2002). With ``Q = 1`` (no ``q_filter``) and an invertible :math:`L G` the floor
    is zero; with a low-pass ``Q`` it holds what ``Q`` removes from the inverse's input.

    Parameters
    ----------
    lifted : LiftedSystem
        The trial the law runs on (the true plant's, or the model's): its ``G`` and free response ``d``.
    op : LearningOperator
        A designed linear law (``tags().linear``) on a trial with the same ``N``, ``nu``, ``ny``.
    reference : array_like ``(N, ny)`` or callable
        :math:`r` on the output grid ``lifted.t_output`` (a callable is evaluated there).

    Returns
    -------
    ndarray ``(N, ny)``
        :math:`e_\infty`.

    Raises
    ------
    CapabilityError
        The law is not linear (no lifted matrices).
    DimensionError
        The law was designed on a trial of another size.
    UnstableSystemError
        The trial-to-trial map does not converge (spectral radius of :func:`lifted_criteria` >= 1): there
        is no limit.
    """
    owner = "q_floor"
    from .lifted import LiftedSystem

    if not isinstance(lifted, LiftedSystem):
        raise ArgumentTypeError(f"{owner}: lifted must be a LiftedSystem (workbench.lift); got {type(lifted).__name__}")
    if not op.tags().linear:
        raise CapabilityError(f"{owner}: {type(op).__name__} is not a linear law (tags().linear is False): its limit"
                              " has no closed form; run the trials")
    L0, L1 = op.lifted_matrices()
    model = op.lifted_
    if (model.N, model.nu, model.ny) != (lifted.N, lifted.nu, lifted.ny):
        raise DimensionError(
            f"{owner}: {type(op).__name__} was designed on the trial {model.name!r} (N={model.N}, nu={model.nu},"
            f" ny={model.ny}); the trial {lifted.name!r} has N={lifted.N}, nu={lifted.nu}, ny={lifted.ny}")
    ref = reference(lifted.t_output) if callable(reference) else reference
    r = vec(as_trial_signal(owner, "reference", ref, lifted.N, lifted.ny))
    Qm = op.lifted_q()
    G = lifted.G
    crit = lifted_criteria(G, L0, L1, Q=np.eye(G.shape[1]) if Qm is None else Qm)
    if not crit.asymptotic:
        raise UnstableSystemError(
            f"{owner}: {type(op).__name__} on {lifted.name!r} does not converge (spectral radius of the input map"
            f" {crit.spectral_radius:.6g}, {crit.asymptotic_state}: not below 1 - {MARGIN:g}): the error has no"
            " limit")
    L = L0 if L1 is None else L0 + L1
    n = G.shape[1]
    Qm = np.eye(n) if Qm is None else Qm
    target = r - lifted.d
    u_inf = np.linalg.solve(np.eye(n) - Qm @ (np.eye(n) - L @ G), Qm @ (L @ target))
    return unvec(target - G @ u_inf, lifted.ny)


# --------------------------------------------------------------------------- Kim and Bien


@dataclass(frozen=True, eq=False)
class KimBienConditions:
    r"""Kim and Bien's convergence conditions for the law of eq. (5) or eq. (21).

    Attributes
    ----------
    rho : float
        :math:`\|I - \Gamma C B\|` (eqs. (9), (23)). Theorems 1 and 2 need ``rho < 1``.
    h0, h1, a : float
        :math:`\|\Gamma(CA + \Lambda C + \Phi C)\|\,\|B\|`, :math:`\|\Gamma\Phi\Theta C\|\,\|B\|`,
        :math:`\|A\|` (eqs. (15), (30)).
    time : str
        ``"continuous"`` (eq. (17)) or ``"discrete"`` (eq. (32)).
    horizon : float
        The trial length ``T`` (s, continuous) or ``N`` (samples, discrete).
    lambda_bound : float
        The weight :math:`\lambda` of the :math:`\lambda`-norm at which ``r + s = 1`` (eqs. (19),
        (33)): the recursion contracts for every :math:`\lambda` beyond it, on the side given
        by ``lambda_side``. ``nan`` when ``rho >= 1 - MARGIN`` (no weight is certain to work) or, discrete, when
        ``a = 1`` (the weight :math:`a^{-\lambda i}` is then constant).
    lambda_side : str
        ``"above"`` (continuous, and discrete with ``a > 1``), ``"below"`` (discrete with
        ``a < 1``, where the paper takes :math:`\lambda < 0`), or ``"any"`` (``h0 = h1 = 0``).
    beta_bound : float
        Discrete only: :math:`\beta = a^{\lambda - 1}` at the bound; ``r + s < 1`` for every
        :math:`\beta` above it (``nan`` for a continuous plant).
    satisfied : bool
        ``rho < 1 - MARGIN`` (:data:`workbench.verdict.MARGIN`): then a large enough :math:`\lambda` always
        exists and the law converges. Within the margin of 1 it is not satisfied: see ``state``.
    """

    rho: float
    h0: float
    h1: float
    a: float
    time: str
    horizon: float
    lambda_bound: float
    lambda_side: str
    beta_bound: float
    satisfied: bool

    @property
    def state(self) -> str:
        """``"satisfied"`` (``rho < 1 - MARGIN``), ``"marginal"`` (``|rho - 1| <= MARGIN``) or ``"violated"``."""
        return _state(self.rho, "satisfied", "violated")

    def factor(self, lam: float) -> float:
        r"""The factor multiplying ``h0`` and ``h1`` in eq. (16) or (31) at weight ``lam``."""
        if self.time == "continuous":
            c = self.a - lam
            T = self.horizon
            return T if abs(c) < 1e-14 else float(np.expm1(c * T) / c)
        beta = self.a ** (lam - 1.0)
        return _geometric(beta, int(self.horizon))

    def recursion(self, lam: float) -> tuple[float, float, float]:
        r"""``(r, s, spectral radius)`` of :math:`x_{k+2} = r x_{k+1} + s x_k` at weight ``lam`` (eq. (18))."""
        f = self.factor(lam)
        r, s = self.rho + self.h0 * f, self.h1 * f
        roots = np.roots([1.0, -r, -s])
        return r, s, float(np.max(np.abs(roots)))


def _geometric(beta: float, N: int) -> float:
    r""":math:`(1 - \beta^{-N}) / (\beta - 1) = \sum_{m=1}^{N} \beta^{-m}` (eq. (31))."""
    if abs(beta - 1.0) < 1e-12:
        return float(N)
    with np.errstate(over="ignore"):  # beta << 1 over a long trial: the sum is +inf, on purpose
        return float(-np.expm1(-N * np.log(beta)) / (beta - 1.0))


def kim_bien_conditions(
    plant: Plant, gamma, lam, phi, theta, horizon: float
) -> KimBienConditions:
    r"""Evaluate Kim and Bien's conditions for a continuous (eq. (17)) or discrete (eq. (32)) plant.

    ``horizon`` is the trial length ``T`` in seconds for a continuous plant, or the number of
    samples ``N`` for a discrete one. Gains are scalars or ``ny x ny`` matrices (``ny = nu``).
    """
    if plant.nu != plant.ny:
        raise DimensionError(
            f"kim_bien_conditions: the law needs as many inputs as outputs; got {plant.nu} inputs"
            f" and {plant.ny} outputs"
        )
    m = plant.ny
    Gm, Lm, Pm, Tm = (real_gain("kim_bien_conditions", n, v, (m, m))
                      for n, v in (("gamma", gamma), ("lam", lam), ("phi", phi), ("theta", theta)))
    A, B, C = plant.A, plant.B, plant.C
    nB = np.linalg.norm(B, 2)
    rho = float(np.linalg.norm(np.eye(m) - Gm @ C @ B, 2))
    h0 = float(np.linalg.norm(Gm @ (C @ A + Lm @ C + Pm @ C), 2) * nB)
    h1 = float(np.linalg.norm(Gm @ Pm @ Tm @ C, 2) * nB)
    a = float(np.linalg.norm(A, 2))
    time = "discrete" if plant.is_discrete else "continuous"
    if time == "discrete":
        horizon = positive_int("kim_bien_conditions", "horizon (N)", horizon)
    else:
        horizon = positive_float("kim_bien_conditions", "horizon (T, s)", horizon)
    cond = KimBienConditions(rho, h0, h1, a, time, float(horizon), np.nan, "none", np.nan, _below(rho))
    if not cond.satisfied:  # rho >= 1 - MARGIN: no weight is certain to contract
        return cond
    if h0 + h1 == 0.0:
        return KimBienConditions(rho, h0, h1, a, time, float(horizon), np.nan, "any", np.nan, True)
    target = (1.0 - rho) / (h0 + h1)
    import scipy.optimize as opt  # on first use, as in _criterion_grid

    if time == "continuous":
        g = lambda x: cond.factor(x) - target  # noqa: E731 - decreasing in x
        lo, hi = a - 1.0, a + 1.0
        while g(lo) < 0:
            lo -= 2 * (hi - lo)
        while g(hi) > 0:
            hi += 2 * (hi - lo)
        lam_b = float(opt.brentq(g, lo, hi, xtol=1e-12))
        return KimBienConditions(rho, h0, h1, a, time, float(horizon), lam_b, "above", np.nan, True)
    N = int(horizon)
    gb = lambda b: _geometric(b, N) - target  # noqa: E731 - decreasing in beta
    lo, hi = 1e-3, 2.0
    while gb(lo) < 0:
        lo /= 10
    while gb(hi) > 0:
        hi *= 10
    beta = float(opt.brentq(gb, lo, hi, xtol=1e-14))
    if abs(np.log(a)) < 1e-14:
        return KimBienConditions(rho, h0, h1, a, time, float(horizon), np.nan, "none", beta, True)
    lam_b = 1.0 + np.log(beta) / np.log(a)
    side = "above" if a > 1 else "below"
    return KimBienConditions(rho, h0, h1, a, time, float(horizon), float(lam_b), side, beta, True)
