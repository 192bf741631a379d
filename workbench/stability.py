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
   ``AB13DD`` through slycot, on state-space matrices built with numpy) or on a dense grid refined at the peak.

   With a robustness filter, :math:`u_{k+1} = Q(u_k + H e_k)`, the input obeys
   :math:`U_{k+1} = Q(1 - H G) U_k + Q H (R - D)` and the criterion becomes
   :math:`\sup_\omega |Q (1 - H G)| < 1` (Norrlöf and Gunnarsson, 2002; Bristow, Tharayil and Alleyne,
   2006, section III). The error then converges to a nonzero floor (:func:`q_floor`).

2. **Lifted criteria** over a finite trial, for any operator with lifted matrices
   :math:`u_{k+1} = Q(u_k + L_0 e_k + L_1 e_{k-1})`: the spectral radius of the trial-to-trial map
   (asymptotic convergence) and its induced 2-norm (monotone convergence); with ``Q`` those of the
   input map :math:`Q(I - L_0 G)`. Long trials need no :math:`O(N^3)` work for causal laws: the radius from
   the diagonal blocks, the norm by Golub-Kahan-Lanczos with FFT products, its accuracy stated
   (:func:`lifted_criteria`).

3. **Kim and Bien's conditions** :math:`\|I - \Gamma C B\| \le \rho < 1` (eqs. (9), (23)) with the
   two-trial recursion :math:`x_{k+2} \le r x_{k+1} + s x_k` in a :math:`\lambda`-norm
   (eqs. (17)-(19), (31)-(33)).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._limits import check_dense, dense_bytes
from ._validation import as_trial_signal, positive_float, positive_int, real_gain
from .exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    ChoiceError,
    DimensionError,
    NonFiniteError,
    OutOfRangeError,
    TimeDomainError,
    UnstableSystemError,
)
from .filters import LearningFilter
from .filters import q_filter as build_q_filter
from .frf import MeasuredFRF
from .lifted import unvec, vec
from .plants import Plant, as_plant
from .verdict import MARGIN, classify

__all__ = [
    "CriterionResult", "KimBienConditions", "LiftedCriteria", "criterion_response", "frf_criterion_response",
    "kim_bien_conditions",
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
    sampled_max, between_points_bound, lipschitz : float or None
        Measured data only (``method="frf"``, :func:`learning_criterion` on a :class:`~workbench.frf.MeasuredFRF`):
        the maximum over the measured points (disc term included), the bound over the whole band
        :math:`[0, \pi/T]` under the stated smoothness (``value`` is this bound) and the Lipschitz constant used
        (rad/s)\ :sup:`-1`; None for a model. For measured data ``frequency`` is where the bound ``value`` peaks
        (a measured point, the peak of the Lipschitz cone between two points, or a band edge).
    attained : float or None
        Measured data only: a value that some plant inside the data's discs actually reaches at a measured point
        (the lower end of what the data prove). One input: the disc worst case :math:`|1-H_kG_k| + \|H_k\| r_k`,
        attained (so ``attained == sampled_max``, exact). Square MIMO with a radius: ``sampled_max`` adds the disc
        term by the triangle inequality, an upper bound; ``attained`` is
        :math:`\max_k \bar\sigma(I - (G_k + \Delta_k) H_k)` over rank-one :math:`\Delta_k = -r_k u v^*` with
        :math:`x` the top right-singular vector of :math:`M_k = I - G_k H_k` or of :math:`H_k`,
        :math:`u = M_k x / \|M_k x\|`, :math:`v = H_k x / \|H_k x\|`: then
        :math:`(M_k - \Delta_k H_k) x = (\|M_k x\| + r_k \|H_k x\|) u`, so that plant (with
        :math:`\bar\sigma(\Delta_k) = r_k`) reaches at least :math:`\|M_k x\| + r_k\|H_k x\|` (and at least the
        nominal value, :math:`\Delta = 0`). With ``Q`` (the input map :math:`I - H G`) the same rank-one candidates
        are evaluated as they stand (each a plant inside the disc). None for a model.
    sampled_frequency : float or None
        Measured data only: where ``sampled_max`` is (rad/s).
    assumption : str
        What the value rests on, in one sentence (measured data only; empty for a model).
    """

    value: float
    frequency: float
    satisfied: bool
    form: str
    method: str
    q_filtered: bool = False
    sampled_max: float | None = None
    between_points_bound: float | None = None
    lipschitz: float | None = None
    assumption: str = ""
    attained: float | None = None
    sampled_frequency: float | None = None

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


def _state(value: float, below: str, above: str, error: float = 0.0) -> str:
    """``below``, ``"marginal"`` or ``above`` for ``value`` against the threshold 1 with
    :data:`workbench.verdict.MARGIN` widened by the value's stated ``error`` (NaN counts as ``above``: no number
    proves convergence)."""
    v = float(value)
    if np.isnan(v):
        return above
    tol = MARGIN + float(error)
    if tol >= 1.0:  # an error this large decides nothing
        return "marginal"
    state = classify(v, tol) if v >= 0 else "converges"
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
        if not abs(h.dt - dt) <= 1e-12 * abs(dt):  # np.isclose(h.dt, dt, rtol=1e-12, atol=0), without its overhead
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


#: A state-space realisation ``(A, B, C, D)`` as numpy arrays (the exact criterion's systems).
_SS = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _ss_series(first: _SS, second: _SS) -> _SS:
    r"""``second * first`` (``first`` acts first): :math:`A = \begin{pmatrix} A_1 & 0 \\ B_2 C_1 & A_2 \end{pmatrix}`,
    :math:`B = (B_1; B_2 D_1)`, :math:`C = (D_2 C_1, C_2)`, :math:`D = D_2 D_1`."""
    A1, B1, C1, D1 = first
    A2, B2, C2, D2 = second
    n1, n2 = A1.shape[0], A2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1], A[n1:, :n1], A[n1:, n1:] = A1, B2 @ C1, A2
    return A, np.vstack([B1, B2 @ D1]), np.hstack([D2 @ C1, C2]), D2 @ D1


def _block_diag(mats: list[np.ndarray]) -> np.ndarray:
    """``scipy.linalg.block_diag`` for 2-D arrays, without its per-call overhead (it is called per system here)."""
    rows, cols = sum(m.shape[0] for m in mats), sum(m.shape[1] for m in mats)
    out = np.zeros((rows, cols))
    i = j = 0
    for m in mats:
        out[i:i + m.shape[0], j:j + m.shape[1]] = m
        i, j = i + m.shape[0], j + m.shape[1]
    return out


def _ss_diag(systems: list[_SS]) -> _SS:
    """Block-diagonal (``append``): inputs and outputs of the systems side by side."""
    return tuple(_block_diag([s[k] for s in systems]) for k in range(4))  # type: ignore[return-value]


def _ss_filter_row(h: LearningFilter) -> _SS:
    r"""The causal :math:`z^{-\ell} H` of one filter row (``channels`` inputs, one output), each channel
    :math:`b(z^{-1}) / a(z^{-1})` in the companion (controllable canonical) form: :math:`A` with first row
    :math:`-a_{1..n}` and ones below the diagonal, :math:`B = e_1`, :math:`C = b_{1..n} - b_0 a_{1..n}`,
    :math:`D = b_0` (the realisation ``LearningFilter.causal_part`` builds through ``Plant.from_tf``, up to the
    order of the states)."""
    parts = []
    for b, a in h._causal_coefficients():  # powers of z^-1, a[0] = 1, equal lengths
        n = a.size - 1
        A = np.zeros((n, n))
        if n:
            A[0] = -a[1:]
            A[1:, :-1] = np.eye(n - 1)
        B = np.zeros((n, 1))
        if n:
            B[0, 0] = 1.0
        parts.append((A, B, (b[1:] - b[0] * a[1:]).reshape(1, n), np.array([[b[0]]])))
    if len(parts) == 1:
        return parts[0]
    A, B, C, D = _ss_diag(parts)
    return A, B, C.sum(axis=0, keepdims=True), D.sum(axis=0, keepdims=True)  # one output: the channels summed


def _ss_delay(lead: int, width: int) -> _SS:
    r""":math:`z^{-\ell} I_{width}`: a shift register of ``lead`` samples per channel (a static identity at 0)."""
    if lead == 0:
        return np.zeros((0, 0)), np.zeros((0, width)), np.zeros((width, 0)), np.eye(width)
    A = np.eye(lead, k=-1)
    B = np.zeros((lead, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, lead))
    C[0, -1] = 1.0
    one = (A, B, C, np.zeros((1, 1)))
    return one if width == 1 else _ss_diag([one] * width)


def _ss_of(p: Plant) -> _SS:
    return (np.asarray(p.A, float).reshape(p.nx, p.nx), np.asarray(p.B, float).reshape(p.nx, p.nu),
            np.asarray(p.C, float).reshape(p.ny, p.nx), np.asarray(p.D, float).reshape(p.ny, p.nu))


def _criterion_matrices(plant: Plant, rows: list[LearningFilter], form: str, Q: LearningFilter | None = None) -> _SS:
    r"""The state-space matrices of the causal :math:`z^{-\ell}(1 - H G)` (or :math:`z^{-\ell}(I - G H)`, with ``Q``
    the causal :math:`z^{-\ell - \ell_Q} Q (1 - H G)`), built with numpy: the same system as
    :func:`_criterion_system` (python-control's interconnections), realised the same way up to the order of the
    states, which leaves the H-infinity norm unchanged."""
    lead = max(h.lead for h in rows)
    Hs = []
    for h in rows:  # z^{-lead_h} H, delayed further so that every row shares z^{-lead}
        c = _ss_filter_row(h)
        extra = lead - h.lead
        Hs.append(_ss_series(c, _ss_delay(extra, 1)) if extra else c)
    if len(Hs) == 1:
        Hsys = Hs[0]
    else:  # rows with the same inputs (the plant's outputs) stacked into one multi-output system
        A, _, C, _ = _ss_diag(Hs)
        Hsys = A, np.vstack([s[1] for s in Hs]), C, np.vstack([s[3] for s in Hs])
    Gsys = _ss_of(plant)
    if form in ("siso", "simo"):
        loop, n_out = _ss_series(Gsys, Hsys), 1
    elif Q is None:
        loop, n_out = _ss_series(Hsys, Gsys), plant.ny
    else:  # the input map Q (I - H G)
        loop, n_out = _ss_series(Gsys, Hsys), plant.nu
    Ad, Bd, Cd, Dd = _ss_delay(lead, n_out)
    Al, Bl, Cl, Dl = loop
    A = _block_diag([Ad, Al])
    sys = (A, np.vstack([Bd, Bl]), np.hstack([Cd, -Cl]), Dd - Dl)  # delay - loop
    if Q is not None:
        F = _ss_filter_row(Q.forward())  # z^{-lead_Q} Q (its forward pass when zero-phase)
        Fn = F if n_out == 1 else _ss_diag([F] * n_out)
        for _ in range(2 if Q.zero_phase else 1):
            sys = _ss_series(sys, Fn)
    return sys


def _hinf_slycot(sys: _SS, dt: float, tol: float = 1e-12) -> tuple[float, float]:
    """The H-infinity (L-infinity) norm of a discrete system and its peak frequency (rad/s) by SLICOT ``AB13DD``
    (Bruinsma and Steinbuch's algorithm, with the scaling ``equil='S'`` python-control's ``linfnorm`` uses)."""
    A, B, C, D = sys
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if n == 0:  # a static gain (AB13DD takes no empty A)
        return float(np.linalg.svd(D, compute_uv=False)[0]), 0.0
    from slycot import ab13dd

    jobd = "Z" if not np.any(D) else "D"
    gpeak, fpeak = ab13dd("D", "I", "S", jobd, n, m, p, np.asfortranarray(A), np.eye(n, order="F"),
                          np.asfortranarray(B), np.asfortranarray(C), np.asfortranarray(D), tol)
    return float(gpeak), float(fpeak) / dt


def _criterion_exact(plant: Plant, rows: list[LearningFilter], form: str,
                     Q: LearningFilter | None = None) -> tuple[float, float]:
    """``sup`` and its frequency by ``AB13DD`` on the numpy-built :func:`_criterion_matrices` (slycot directly:
    python-control's objects cost more than the norm itself)."""
    return _hinf_slycot(_criterion_matrices(plant, rows, form, Q), float(plant.dt))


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


def _is_frf(obj: object) -> bool:
    """A :class:`~workbench.frf.MeasuredFRF` or a python-control ``FrequencyResponseData`` (control not imported
    for the check)."""
    if isinstance(obj, MeasuredFRF):
        return True
    ct = sys.modules.get("control")
    return ct is not None and isinstance(obj, ct.FrequencyResponseData)


def _frf_pair(owner: str, G, H, q_filter) -> tuple[MeasuredFRF, list[LearningFilter], str, LearningFilter | None]:
    """The data, the filter rows, the form and ``Q``, checked against each other as :func:`_check_pair` does for a
    model (the plant's stability cannot be checked on data: it is an assumption)."""
    frf = G if isinstance(G, MeasuredFRF) else MeasuredFRF.from_control(G)
    rows = _as_rows(H)
    for k, h in enumerate(rows):
        if not abs(h.dt - frf.dt) <= 1e-12 * frf.dt:
            raise TimeDomainError(f"{owner}: H row {k} has dt={h.dt}, the measured FRF dt={frf.dt}")
        if h.channels != frf.ny:
            raise DimensionError(f"{owner}: H row {k} must have {frf.ny} channel(s) (one per measured output);"
                                 f" got {h.channels}")
        if not h.is_stable():
            raise UnstableSystemError(f"{owner}: the learning filter row {k} {h.name!r} is unstable; 1 - H G has no"
                                      " finite H-infinity norm")
    if len(rows) != frf.nu:
        raise DimensionError(f"{owner}: H must have {frf.nu} row(s) (one per measured input); got {len(rows)}")
    if frf.nu == 1:
        form = "siso" if frf.ny == 1 else "simo"
    elif frf.nu == frf.ny:
        form = "mimo"
    else:
        raise DimensionError(f"{owner}: measured data with {frf.nu} inputs and {frf.ny} outputs are neither"
                             " single-input nor square")
    Q = None if q_filter is None else build_q_filter(q_filter, frf.dt)
    return frf, rows, form, Q


def frf_criterion_response(G, H, q_filter=None) -> tuple[np.ndarray, np.ndarray]:
    r"""The criterion's function at the measured points of ``G`` (a :class:`~workbench.frf.MeasuredFRF` or a
    python-control ``FrequencyResponseData``): ``(nominal, worst)``.

    ``nominal`` is :math:`|Q_k|\,|1 - H_k G_k|` (SISO, SIMO), :math:`\bar\sigma(I - G_k H_k)` (square MIMO) or
    with ``Q`` :math:`|Q_k|\,\bar\sigma(I - H_k G_k)` (the input map), as :func:`criterion_response`.
    ``worst`` adds the disc: over every :math:`G` with :math:`\bar\sigma(G - G_k) \le r_k`,

    .. math:: \bar\sigma(I - H G) \le \bar\sigma(I - H G_k) + \|H_k\|\, r_k

    (the triangle inequality and :math:`\|H \Delta\| \le \|H\| \|\Delta\|`). With one input it is attained:
    :math:`\Delta = -r_k\, e^{j\varphi} H_k^* / \|H_k\|`, :math:`\varphi` the phase of :math:`1 - H_k G_k`, so
    the value is the exact worst case over the disc; for square MIMO it is an upper bound. Without a radius
    ``worst`` equals ``nominal``.
    """
    frf, rows, form, Q = _frf_pair("frf_criterion_response", G, H, q_filter)
    w = frf.omega
    Gm = frf.response  # (nw, ny, nu)
    Hm = np.concatenate([h.frequency_response(w) for h in rows], axis=1)  # (nw, nu, ny)
    if form in ("siso", "simo"):
        nominal = np.abs(1.0 - (Hm @ Gm)[:, 0, 0])
    elif Q is None:
        nominal = np.linalg.svd(np.eye(frf.ny)[None] - Gm @ Hm, compute_uv=False)[:, 0]
    else:
        nominal = np.linalg.svd(np.eye(frf.nu)[None] - Hm @ Gm, compute_uv=False)[:, 0]
    worst = nominal.copy()
    if frf.radius is not None:
        worst = worst + np.linalg.svd(Hm, compute_uv=False)[:, 0] * frf.radius
    if Q is not None:
        q = np.abs(Q.frequency_response(w)[:, 0, 0])
        nominal, worst = nominal * q, worst * q
    return nominal, worst


#: Fewest measured points from which the Lipschitz constant is estimated (``lipschitz=None``): with two points one
#: slope is all the data say about the shape between them and beyond.
MIN_POINTS_FOR_SLOPE = 3


def _frf_attained(frf: MeasuredFRF, rows: list[LearningFilter], form: str, Q: LearningFilter | None,
                  worst: np.ndarray) -> np.ndarray:
    r"""Per measured point, a value of the criterion reached by a plant inside the disc (see
    :class:`CriterionResult`, ``attained``): the disc worst case for one input (exact); for square MIMO the
    largest of the nominal value and of the rank-one perturbations :math:`\Delta = -r u v^*` (output map
    :math:`I - GH`) or :math:`\Delta = -r\, w x^*` (input map :math:`I - HG` with ``Q``, :math:`w` the top
    right-singular vector of :math:`H_k` phased to add to :math:`M_k x`), each evaluated as it stands."""
    if form != "mimo" or frf.radius is None:  # one input: exact; no radius: the nominal value itself
        return worst
    w = frf.omega
    Gm = frf.response
    Hm = np.concatenate([h.frequency_response(w) for h in rows], axis=1)  # (nw, nu, ny)
    n = frf.ny
    eye = np.eye(n)
    out = np.empty(frf.nw)
    for k in range(frf.nw):
        G, H, r = Gm[k], Hm[k], float(frf.radius[k])
        M = eye - (G @ H if Q is None else H @ G)
        best = float(np.linalg.norm(M, 2))
        if r > 0:
            vM = np.linalg.svd(M)[2][0].conj()
            vH = np.linalg.svd(H)[2][0].conj()
            cands = []
            if Q is None:  # I - (G + D) H = M - D H; D = -r u v^*
                for x in (vM, vH):
                    Mx, Hx = M @ x, H @ x
                    nH = np.linalg.norm(Hx)
                    if nH == 0.0:
                        continue
                    nM = np.linalg.norm(Mx)
                    u = Mx / nM if nM > 0 else eye[:, 0].astype(complex)
                    cands.append(-r * np.outer(u, (Hx / nH).conj()))
                perturbed = [M - D @ H for D in cands]
            else:  # I - H (G + D) = M - H D; D = -r w x^*
                Hw = H @ vH
                ph = np.vdot(Hw, M @ vM)
                wv = vH * (ph / abs(ph) if abs(ph) > 0 else 1.0)
                perturbed = [M + r * np.outer(H @ wv, vM.conj())]
            for P in perturbed:
                best = max(best, float(np.linalg.norm(P, 2)))
        out[k] = best
    if Q is not None:
        out = out * np.abs(Q.frequency_response(w)[:, 0, 0])
    return out


def _learning_criterion_frf(G, H, method: str, q_filter, safety: float, lipschitz: float | None) -> CriterionResult:
    r""":func:`learning_criterion` on measured data: the worst case over the discs at the points, and a bound
    between them (see the docstring there)."""
    owner = "learning_criterion"
    if method not in ("exact", "frf"):
        raise ChoiceError(f"{owner}: on measured data the method is 'frf' (the default 'exact' is taken for it);"
                          f" got {method!r} (no grid can be chosen: the data fix the points)")
    frf, rows, form, Q = _frf_pair(owner, G, H, q_filter)
    if lipschitz is not None and safety != 2.0:
        raise ArgumentError(f"{owner}: safety={safety!r} multiplies the data's slope, which is not used when"
                            f" lipschitz={lipschitz!r} is given; pass one of them")
    safety = positive_float(owner, "safety", safety)
    if safety < 1.0:
        raise OutOfRangeError(f"{owner}: safety must be >= 1 (a Lipschitz constant below the data's own slope"
                              f" contradicts them); got {safety:g}")
    _, f = frf_criterion_response(frf, H, q_filter)
    w = frf.omega
    dw = np.diff(w)
    slope = float(np.max(np.abs(np.diff(f)) / dw)) if frf.nw > 1 else 0.0
    if lipschitz is None:
        if frf.nw < MIN_POINTS_FOR_SLOPE:
            raise ArgumentError(f"{owner}: {frf.nw} measured point(s) are too few to estimate the Lipschitz"
                                " constant from (at least"
                                f" {MIN_POINTS_FOR_SLOPE} are needed); pass lipschitz= (the assumed constant)")
        if slope == 0.0:
            raise ArgumentError(f"{owner}: the criterion is the same ({f[0]:.6g}) at all {frf.nw} measured points,"
                                " so the data's largest slope is 0 and gives no Lipschitz constant (the bound would"
                                " claim that value over the whole band); pass lipschitz= (the assumed constant)")
        L, how = safety * slope, f"{safety:g} x the largest slope between neighbouring measured points"
    else:
        if isinstance(lipschitz, bool):
            raise ArgumentTypeError(f"{owner}: lipschitz must be a real number (s/rad); got a bool")
        L = float(lipschitz)
        if not np.isfinite(L) or L < slope:
            raise OutOfRangeError(f"{owner}: lipschitz must be finite and at least the data's largest slope"
                                  f" {slope:.6g} (else the data contradict it); got {lipschitz!r}")
        how = "given"
    # a function with Lipschitz constant L through f_k and f_(k+1) stays below min(f_k + L x, f_(k+1) + L (dw - x)),
    # whose peak is (f_k + f_(k+1))/2 + L dw/2 at x = (f_(k+1) - f_k + L dw) / (2 L); beyond the end points only
    # one value is known: f_0 + L w_0 (at omega = 0) and f_last + L (pi/T - w_last) (at pi/T)
    values = [f, np.array([f[0] + L * w[0], f[-1] + L * (frf.nyquist - w[-1])])]
    where = [w, np.array([0.0, frf.nyquist])]
    if frf.nw > 1:
        values.append(0.5 * (f[:-1] + f[1:]) + 0.5 * L * dw)
        x = np.clip((f[1:] - f[:-1] + L * dw) / (2 * L), 0.0, dw) if L > 0 else np.zeros_like(dw)
        where.append(w[:-1] + x)
    vals, at = np.concatenate(values), np.concatenate(where)
    j = int(np.argmax(vals))
    bound = float(vals[j])
    k = int(np.argmax(f))
    attained = float(np.max(_frf_attained(frf, rows, form, Q, f)))
    disc = "within the measured disc of radius r at each point" if frf.radius is not None else \
        "equal to the data at each point (no radius given)"
    what = "|Q(1 - HG)|" if Q is not None else ("|1 - HG|" if form != "mimo" else "sigma_max(I - GH)")
    worst = f"the worst case of {what} over the discs" if frf.radius is not None else what
    assumption = (f"the plant is stable, its response is {disc}, and {worst} is Lipschitz in omega on [0, pi/T]"
                  f" with constant L = {L:.6g} s/rad ({how}), also below the first and above the last measured"
                  " frequency")
    if form == "mimo" and frf.radius is not None:
        assumption += ("; at the points the disc term is a triangle-inequality upper bound (a plant inside the"
                       f" discs attains {attained:.6g})")
    return CriterionResult(value=bound, frequency=float(at[j]), satisfied=_below(bound), form=form, method="frf",
                           q_filtered=Q is not None, sampled_max=float(f[k]), between_points_bound=bound,
                           lipschitz=L, assumption=assumption, attained=attained, sampled_frequency=float(w[k]))


def learning_criterion(
    plant: Plant, H, method: str = "exact", n_grid: int = 8192, q_filter=None, *, safety: float = 2.0,
    lipschitz: float | None = None,
) -> CriterionResult:
    r"""Suzuki et al.'s learning stability criterion, eq. (15) (eq. (9) for square MIMO).

    .. math:: \| \lambda_1 \|_\infty = \sup_{0 \le \omega \le \pi/T} |1 - H(e^{j\omega T}) G(e^{j\omega T})| < 1

    and, with a robustness filter (:math:`u_{k+1} = Q(u_k + H e_k)`), :math:`\sup_\omega |Q (1 - H G)| < 1`
    (Norrlöf and Gunnarsson, 2002; see the module docstring).

    Parameters
    ----------
    plant : Plant, MeasuredFRF or control.FrequencyResponseData
        A stable sampled plant with one input (one or two outputs) or a square MIMO plant; or measured
        data of one (see Notes).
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
    safety : float, keyword
        Measured data: the factor ``>= 1`` on the data's largest slope (default 2, an assumption).
    lipschitz : float, keyword, optional
        Measured data: the assumed Lipschitz constant (s/rad), at least the data's largest slope.

    Raises
    ------
    UnstableSystemError
        If the plant or ``H`` is unstable: then :math:`1 - HG` has no finite norm and the
        Parseval argument behind the criterion fails.

    Notes
    -----
    **Measured data.** ``plant`` may be a :class:`~workbench.frf.MeasuredFRF` or a python-control
    ``FrequencyResponseData`` (its ``dt`` must be a sampling period; no radius). The criterion is then evaluated
    at the measured points :math:`\omega_k`, over the uncertainty disc of each (:func:`frf_criterion_response`):
    :math:`f_k = |Q_k| (|1 - H_k G_k| + |H_k| r_k)`, the exact worst case for one input. Between the points it is
    bounded under a stated assumption: the worst case :math:`f` is Lipschitz in :math:`\omega` with constant
    :math:`L` = ``safety`` times the largest slope :math:`|f_{k+1} - f_k| / (\omega_{k+1} - \omega_k)` of the data
    (or ``lipschitz``, given). A function with constant :math:`L` through :math:`f_k` and :math:`f_{k+1}` stays
    below :math:`(f_k + f_{k+1})/2 + L (\omega_{k+1} - \omega_k)/2` on the interval; below :math:`\omega_0` it
    stays below :math:`f_0 + L \omega_0`, above the last point below :math:`f_{n-1} + L (\pi/T - \omega_{n-1})`
    (the band is covered, not left out: a sparse grid gives an honest large bound). The result has
    ``method="frf"``, ``value = between_points_bound`` (the largest of these), ``frequency`` (where it peaks),
    ``sampled_max`` (the largest :math:`f_k`) and ``sampled_frequency`` (where that is), ``attained`` (a value
    a plant inside the discs reaches, see :class:`CriterionResult`), ``lipschitz`` and ``assumption``. The
    constant is estimated only from at least :data:`MIN_POINTS_FOR_SLOPE` points whose largest slope is not 0
    (flat data would make the bound the sampled maximum over the whole band); else pass ``lipschitz``. A
    ``safety`` other than the default together with ``lipschitz`` is refused (it would be ignored); ``method``
    must be ``"frf"`` or the default; ``n_grid`` does not apply and is not checked (its default cannot be told
    from a value passed). The stability of the measured plant cannot be checked on data: it is part of the
    assumption.

    Examples
    --------
    The P-type filter :math:`H(z) = z` (gain 1, one sample of lead for the relative degree 1) on the lag
    :math:`1/(s + 1)` at :math:`T = 0.1` s, :math:`G(z) = b / (z - a)` with :math:`a = e^{-T}`, :math:`b = 1 - a`:
    :math:`|1 - H G|` peaks at the Nyquist frequency :math:`\pi / T` with the value :math:`1 - b / (1 + a)`, which
    a dense numpy grid confirms.

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> H = wb.LearningFilter.from_fir([1.0], lead=1, dt=0.1)
    >>> crit = wb.learning_criterion(plant, H)
    >>> a = np.exp(-0.1)
    >>> print(f"{crit.value:.6f} {1 - (1 - a) / (1 + a):.6f} {crit.frequency:.4f}", crit.satisfied)
    0.950042 0.950042 31.4159 True
    >>> w = np.linspace(0, np.pi / 0.1, 4001)
    >>> dense = np.abs(1 - H.frequency_response(w)[:, 0, 0] * plant.frequency_response(w)[:, 0, 0]).max()
    >>> print(f"{dense:.6f}")
    0.950042
    """
    if _is_frf(plant):
        return _learning_criterion_frf(plant, H, method, q_filter, safety, lipschitz)
    if lipschitz is not None or safety != 2.0:
        raise ArgumentError("learning_criterion: safety and lipschitz apply to measured data (a MeasuredFRF or a"
                            f" FrequencyResponseData); the plant is a model ({type(plant).__name__})")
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
        with ``Q`` the input's distance to its limit). Found iteratively on long trials (``norm_method``):
        then it is a lower bound, and ``induced_norm_error`` bounds how far below it may lie.
    asymptotic, monotone : bool
        ``spectral_radius < 1 - MARGIN`` and ``induced_norm < 1 - MARGIN`` (:data:`workbench.verdict.MARGIN`),
        the margin widened by the stated error of the value: a value within the margin of 1 is neither (see
        ``asymptotic_state`` and ``monotone_state``).
    method : str
        How the eigenvalues were found: ``"triangular"`` (exactly, from the diagonal blocks, when the
        maps are block lower triangular, i.e. causal), ``"symmetric"`` (a symmetric map, e.g. norm-optimal
        ILC's :math:`I - G (G^T G + R)^{-1} G^T`: its spectral radius is its induced norm), ``"bound"`` (a long
        non-causal map whose induced norm certifies convergence: ``spectral_radius`` is then the upper bound
        :math:`\rho \le \|M_0\|_2` (two-trial laws: :math:`(a + \sqrt{a^2 + 4b})/2` with :math:`a, b` the two
        norms), not an eigenvalue) or ``"eig"`` (dense eigenvalues; for highly non-normal maps these carry
        rounding errors of the size of the pseudospectra).
    map : str
        ``"error"`` (:math:`I - G L_0`) or ``"input"`` (:math:`Q (I - L_0 G)`, with a Q-filter).
    norm_method : str
        ``"dense"`` (LAPACK's SVD of the formed map) or ``"lanczos"`` (Golub-Kahan-Lanczos with matrix-free
        products, by FFT for block Toeplitz factors: no :math:`O(N^3)` work).
    induced_norm_error, spectral_radius_error : float
        The stated accuracy of each value (0 for the dense and triangular paths, exact to rounding): the
        Lanczos residual bound (see :func:`_golub_kahan`), and for ``"symmetric"`` also twice the estimated
        asymmetry of the map (Bauer-Fike).
    """

    spectral_radius: float
    induced_norm: float
    asymptotic: bool
    monotone: bool
    method: str
    map: str = "error"
    norm_method: str = "dense"
    induced_norm_error: float = 0.0
    spectral_radius_error: float = 0.0

    @property
    def induced_norm_bounds(self) -> tuple[float, float]:
        """``(lower, upper)``: the Lanczos value is a lower bound of the norm (up to rounding); the upper end adds
        the residual bound (a singular value lies there; the largest one, unless the start vector missed it)."""
        return self.induced_norm, self.induced_norm + self.induced_norm_error

    @property
    def asymptotic_state(self) -> str:
        """``"converges"``, ``"marginal"`` (``|spectral_radius - 1| <= MARGIN + spectral_radius_error``) or
        ``"fails"``."""
        return _state(self.spectral_radius, "converges", "fails", self.spectral_radius_error)

    @property
    def monotone_state(self) -> str:
        """``"converges"``, ``"marginal"`` (``|induced_norm - 1| <= MARGIN + induced_norm_error``) or ``"fails"``."""
        return _state(self.induced_norm, "converges", "fails", self.induced_norm_error)


def _matrix(owner: str, name: str, M, shape: tuple[int, int]) -> np.ndarray:
    M = np.asarray(M, dtype=float)
    if M.shape != shape:
        raise DimensionError(f"{owner}: {name} must have shape {shape}; got {M.shape}")
    _finite(owner, name, M)
    return M


def _finite(owner: str, name: str, M: np.ndarray) -> None:
    if np.isfinite(np.sum(M)):  # a finite sum has finite terms (an overflowing sum takes the entrywise test)
        return
    if not np.all(np.isfinite(M)):
        raise NonFiniteError(f"{owner}: {name} holds NaN or inf; a spectral radius needs finite entries")


#: Up to this many rows the trial-to-trial map is formed and decomposed densely (cheaper than any iteration).
DENSE_SIZE = 256
#: Relative accuracy the Golub-Kahan-Lanczos iteration aims at for the induced norm (1 % of ``MARGIN``).
NORM_RTOL = 1e-8
#: Beyond this many rows Golub-Kahan-Lanczos re-orthogonalises one basis only.
ONE_SIDED_SIZE = 4000
#: At most this many Golub-Kahan-Lanczos steps (the accuracy reached is stated in the result either way).
NORM_MAX_STEPS = 500
#: Relative asymmetry below which a trial-to-trial map counts as symmetric (its spectral radius is its norm).
SYMMETRY_RTOL = 1e-9
#: Up to this many rows a symmetric map's eigenvalues are dense (``eigvalsh``); Lanczos beyond.
SYMMETRIC_DENSE_SIZE = 3000
#: Block Toeplitz factors with at least this many samples are applied by FFT (dense products below).
FFT_SAMPLES = 64


def lifted_criteria(G: np.ndarray, L0: np.ndarray, L1: np.ndarray | None = None,
                    Q: np.ndarray | None = None, *, N: int | None = None, method: str = "auto") -> LiftedCriteria:
    r"""Spectral radius and induced norm of the trial-to-trial map.

    With :math:`u_{k+1} = u_k + L_0 e_k + L_1 e_{k-1}` and :math:`e = r - G u - d`, the error map

    .. math:: e_{k+1} = (I - G L_0) e_k - G L_1 e_{k-1};

    with a Q-filter, :math:`u_{k+1} = Q(u_k + L_0 e_k + L_1 e_{k-1})` (``Q`` the ``(N nu, N nu)`` matrix of
    ``op.lifted_q()``), the input map

    .. math:: u_{k+1} = Q (I - L_0 G) u_k - Q L_1 G u_{k-1} + Q (L_0 + L_1)(r - d)

    (Norrlöf and Gunnarsson, 2002): the criteria are those of :math:`Q(I - L_0 G)` (and :math:`-Q L_1 G`).

    **Without** :math:`O(N^3)` **work** (``method="auto"``, maps with more than :data:`DENSE_SIZE` rows):

    * a causal law's factors are block lower triangular (sample-major, ``(ny, nu)`` blocks of ``G``), so the map is
      too, and its eigenvalues are those of its ``N`` diagonal blocks, :math:`I - G_{ii} L_{0,ii}` (the union over
      the samples; a two-trial law: of the ``2m x 2m`` companions of the diagonal blocks);
    * a symmetric map (norm-optimal ILC) has spectral radius = induced norm;
    * the induced norm by Golub-Kahan-Lanczos (:func:`_golub_kahan`) with matrix-free products, by FFT for block
      Toeplitz factors (an LTI plant's ``G``, a filter's ``L0``: :math:`O(N \log N)` each), to the relative
      accuracy :data:`NORM_RTOL`, stated in ``induced_norm_error``;
    * a non-causal, non-symmetric map whose induced norm certifies convergence reports the norm's bound on its
      spectral radius (``"bound"``); only where that bound does not decide does it take dense eigenvalues
      (``"eig"``).

    ``method="dense"`` forms the map and takes LAPACK's eigenvalues and SVD (the reference). ``N``: the trial
    length (default: inferred from the shapes, which suits one input and one output; give it for MIMO, whose
    blocks are then ``(ny, nu)``).

    Examples
    --------
    The P-type law on the sampled lag: the spectral radius and the induced norm of :math:`M = I - G L_0` agree
    with numpy's dense eigenvalues and 2-norm, and the induced norm stays below the frequency criterion
    :math:`1 - b / (1 + a)` (a causal LTI law: see :mod:`workbench.verdict`).

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> L0, _ = wb.PType(gain=1.0).design(trial).lifted_matrices()
    >>> crit = wb.lifted_criteria(trial.G, L0)
    >>> M = np.eye(50) - trial.G @ L0
    >>> print(f"{crit.spectral_radius:.6f} {max(abs(np.linalg.eigvals(M))):.6f}")
    0.904837 0.904837
    >>> a = np.exp(-0.1)
    >>> print(f"{crit.induced_norm:.6f} {np.linalg.norm(M, 2):.6f}", crit.induced_norm < 1 - (1 - a) / (1 + a))
    0.950040 0.950040 True
    """
    owner = "lifted_criteria"
    if method not in ("auto", "dense"):
        raise ChoiceError(f"{owner}: method must be 'auto' or 'dense'; got {method!r}")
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
    n = G.shape[0] if Q is None else G.shape[1]
    Qm = None if Q is None else _matrix(owner, "Q", Q, (n, n))
    if L1m is not None and not np.any(L1m):
        L1m = None
    if method == "dense" or n <= DENSE_SIZE:
        return _dense_criteria(G, L0, L1m, Qm)
    if N is None:
        N = int(np.gcd(*G.shape))
    N = positive_int(owner, "N", N)
    if G.shape[0] % N or G.shape[1] % N:
        raise DimensionError(f"{owner}: N = {N} does not divide the shape {G.shape} of G into (ny, nu) blocks")
    return _structured_criteria(G, L0, L1m, Qm, N)


def _dense_criteria(G: np.ndarray, L0: np.ndarray, L1: np.ndarray | None, Q: np.ndarray | None,
                    norm: bool = True) -> LiftedCriteria:
    """The reference: the formed maps, their eigenvalues (diagonals when triangular) and LAPACK's SVD (without
    ``norm``, the eigenvalues only: ``induced_norm`` is then NaN)."""
    if Q is None:
        n = G.shape[0]
        M0 = np.eye(n) - G @ L0
        M1 = None if L1 is None else -G @ L1
    else:
        n = G.shape[1]
        M0 = Q @ (np.eye(n) - L0 @ G)
        M1 = None if L1 is None else -Q @ L1 @ G
    tri = not np.any(np.triu(M0, 1)) and (M1 is None or not np.any(np.triu(M1, 1)))
    if M1 is None:
        rho = float(np.max(np.abs(np.diag(M0)))) if tri else float(np.max(np.abs(np.linalg.eigvals(M0))))
        value = float(np.linalg.norm(M0, 2)) if norm else np.nan
    else:
        if tri:
            rho = _two_trial_radius(np.diag(M0), np.diag(M1))
        else:
            comp = np.block([[M0, M1], [np.eye(n), np.zeros((n, n))]])
            rho = float(np.max(np.abs(np.linalg.eigvals(comp))))
        value = float(np.linalg.norm(M0, 2) + np.linalg.norm(M1, 2)) if norm else np.nan
    return _result(rho, 0.0, value, 0.0, "triangular" if tri else "eig", Q, "dense")


def _two_trial_radius(a: np.ndarray, b: np.ndarray) -> float:
    r"""Per diagonal entry of triangular maps: the roots of :math:`\lambda^2 - a \lambda - b = 0`."""
    disc = np.sqrt((a**2 + 4 * b).astype(complex))
    return float(np.max(np.maximum(np.abs((a + disc) / 2), np.abs((a - disc) / 2))))


def _result(rho: float, rho_err: float, norm: float, norm_err: float, method: str, Q, norm_method: str):
    return LiftedCriteria(
        spectral_radius=rho, induced_norm=norm, asymptotic=_state(rho, "y", "n", rho_err) == "y",
        monotone=_state(norm, "y", "n", norm_err) == "y", method=method, map="error" if Q is None else "input",
        norm_method=norm_method, induced_norm_error=norm_err, spectral_radius_error=rho_err,
    )


def _structured_criteria(G: np.ndarray, L0: np.ndarray, L1: np.ndarray | None, Q: np.ndarray | None,
                         N: int) -> LiftedCriteria:
    """The criteria without forming the maps (see :func:`lifted_criteria`)."""
    ny, nu = G.shape[0] // N, G.shape[1] // N
    fG, fL0 = _Factor(G, ny, nu), _Factor(L0, nu, ny)
    fL1 = None if L1 is None else _Factor(L1, nu, ny)
    fQ = None if Q is None else _Factor(Q, nu, nu)
    if fQ is None:  # the error map
        m0 = (lambda x: x - fG.mv(fL0.mv(x)), lambda y: y - fL0.rmv(fG.rmv(y)))
        m1 = None if fL1 is None else (lambda x: -fG.mv(fL1.mv(x)), lambda y: -fL1.rmv(fG.rmv(y)))
    else:  # the input map
        m0 = (lambda x: fQ.mv(x - fL0.mv(fG.mv(x))), lambda y: (lambda z: z - fG.rmv(fL0.rmv(z)))(fQ.rmv(y)))
        m1 = None if fL1 is None else (lambda x: -fQ.mv(fL1.mv(fG.mv(x))), lambda y: -fG.rmv(fL1.rmv(fQ.rmv(y))))
    n = G.shape[0] if Q is None else G.shape[1]
    factors = [f for f in (fG, fL0, fL1, fQ) if f is not None]
    starts: list[np.ndarray | None] = [None, None]
    if all(f.lower and f.toeplitz for f in factors):  # a causal LTI law: the maps are block Toeplitz themselves
        m = ny if fQ is None else nu
        eye = np.zeros((N, m, m))
        eye[0] = np.eye(m)
        if fQ is None:
            t0 = eye - _bconv(fG.column(), fL0.column())
            t1 = None if fL1 is None else -_bconv(fG.column(), fL1.column())
        else:
            t0 = _bconv(fQ.column(), eye - _bconv(fL0.column(), fG.column()))
            t1 = None if fL1 is None else -_bconv(fQ.column(), _bconv(fL1.column(), fG.column()))
        T0 = _LowerToeplitz(t0)
        m0, starts[0] = (T0.mv, T0.rmv), T0.peak_start()
        if t1 is not None:
            T1 = _LowerToeplitz(t1)
            m1, starts[1] = (T1.mv, T1.rmv), T1.peak_start()
    causal = all(f.lower for f in factors)
    asym, scale = np.inf, 1.0
    if m1 is None and not causal:  # (a causal map takes its diagonal blocks, symmetric or not)
        asym = _asymmetry(*m0, n)
        scale = np.linalg.norm(m0[0](np.ones(n))) / np.sqrt(n) + 1.0
        if asym <= SYMMETRY_RTOL * scale and n <= SYMMETRIC_DENSE_SIZE:
            # symmetric to rounding (norm-optimal ILC): the radius is the norm; dense symmetric eigenvalues, because
            # their top end clusters at 1 (the small singular values of G) where Lanczos converges slowly
            M0 = np.eye(n) - G @ L0 if Q is None else Q @ (np.eye(n) - L0 @ G)
            rho = float(np.max(np.abs(np.linalg.eigvalsh(0.5 * (M0 + M0.T)))))
            return _result(rho, asym, rho, asym, "symmetric", Q, "dense")
    norm, norm_err, _ = _golub_kahan(*m0, n, start=starts[0])
    n0, e0 = norm, norm_err
    if m1 is not None:
        n1, e1, _ = _golub_kahan(*m1, n, start=starts[1])
        norm, norm_err = norm + n1, norm_err + e1
    if causal:  # block lower triangular: the eigenvalues of the diagonal blocks
        dG, dL0 = fG.diagonal(), fL0.diagonal()
        if fQ is None:
            D0 = np.eye(ny) - dG @ dL0
            D1 = None if fL1 is None else -dG @ fL1.diagonal()
        else:
            dQ = fQ.diagonal()
            D0 = dQ @ (np.eye(nu) - dL0 @ dG)
            D1 = None if fL1 is None else -dQ @ fL1.diagonal() @ dG
        m = D0.shape[1]
        if D1 is None:
            rho = float(np.max(np.abs(D0[:, 0, 0] if m == 1 else np.linalg.eigvals(D0))))
        elif m == 1:
            rho = _two_trial_radius(D0[:, 0, 0], D1[:, 0, 0])
        else:
            comp = np.block([[D0, D1], [np.broadcast_to(np.eye(m), D0.shape), np.zeros_like(D0)]])
            rho = float(np.max(np.abs(np.linalg.eigvals(comp))))
        return _result(rho, 0.0, norm, norm_err, "triangular", Q, "lanczos")
    if asym <= SYMMETRY_RTOL * scale:  # a long symmetric map: rho = ||M|| (Bauer-Fike: within 2 ||K||)
        return _result(norm, norm_err + 2 * asym, norm, norm_err, "symmetric", Q, "lanczos")
    # a non-causal, non-symmetric map. Its norm bounds its spectral radius: rho(M0) <= ||M0||, and a two-trial
    # eigenvalue obeys |l|^2 <= a |l| + b (a, b the two norms), so |l| <= (a + sqrt(a^2 + 4 b)) / 2. When that bound
    # already certifies convergence, it is the answer; the dense eigenvalues (O(N^3)) of such a highly non-normal
    # map carry rounding errors of the size of its pseudospectra anyway (a map and its transpose can differ by
    # orders of magnitude). Otherwise (the bound does not decide): dense eigenvalues.
    a = norm + norm_err if m1 is None else n0 + e0
    b = 0.0 if m1 is None else n1 + e1
    bound = 0.5 * (a + np.sqrt(a * a + 4.0 * b))
    if _state(bound, "y", "n") == "y":
        return _result(bound, 0.0, norm, norm_err, "bound", Q, "lanczos")
    dense = _dense_criteria(G, L0, L1, Q, norm=False)
    return _result(dense.spectral_radius, 0.0, norm, norm_err, dense.method, Q, "lanczos")


def _top_singular(alpha: np.ndarray, beta: np.ndarray) -> tuple[float, float]:
    r"""The largest singular value of the upper bidiagonal :math:`B` (diagonal ``alpha``, super-diagonal ``beta``)
    and the last entry of its left singular vector, from the tridiagonal :math:`B B^T` (:math:`O(k)` per step)."""
    import scipy.linalg as sla

    k = alpha.size
    if k == 1:
        return float(abs(alpha[0])), 1.0
    d = alpha**2 + np.r_[beta**2, 0.0]
    e = alpha[1:] * beta
    w, v = sla.eigh_tridiagonal(d, e, select="i", select_range=(k - 1, k - 1))
    return float(np.sqrt(max(w[0], 0.0))), float(v[-1, 0])


def _asymmetry(mv, rmv, n: int, seed: int = 1, steps: int = 4) -> float:
    r"""An estimate of :math:`\|K\|_2`, :math:`K = (M - M^T)/2`, by a few power steps on :math:`K^T K = -K^2`."""
    x = np.random.default_rng(seed).standard_normal(n)
    x /= np.linalg.norm(x)
    est = 0.0
    for _ in range(steps):
        y = 0.5 * (mv(x) - rmv(x))
        est = float(np.linalg.norm(y))
        if est == 0.0:
            return 0.0
        x = y / est
    return est


class _Factor:
    r"""One lifted factor (``G``, ``L_0``, ``L_1`` or ``Q``), sample-major with ``(p, q)`` blocks: its products
    :math:`A x`, :math:`A^T y` (by FFT when it is block Toeplitz, else dense) and its structure."""

    def __init__(self, A: np.ndarray, p: int, q: int) -> None:
        self.A, self.p, self.q, self.N = A, p, q, A.shape[0] // p
        self.toeplitz = _is_block_toeplitz(A, p, q)
        if self.toeplitz:
            col = A[:, :q].reshape(self.N, p, q)  # t_k, k >= 0
            row = A[:p, :].reshape(p, self.N, q).transpose(1, 0, 2)  # t_{-k}
            self.lower = not np.any(row[1:])
            self._t = np.concatenate([row[:0:-1], col])  # t_{-(N-1)} .. t_{N-1}
            self._fft = None
        else:
            self.lower = _is_block_lower(A, p, q)

    def column(self) -> np.ndarray:
        """The ``(N, p, q)`` first block column (of a block Toeplitz factor)."""
        return self.A[:, :self.q].reshape(self.N, self.p, self.q)

    def diagonal(self) -> np.ndarray:
        """The ``(N, p, q)`` diagonal blocks."""
        idx = np.arange(self.N)
        return self.A.reshape(self.N, self.p, self.N, self.q)[idx, :, idx, :]

    def _spectra(self) -> tuple[int, np.ndarray, np.ndarray]:
        if self._fft is None:
            L = _fast_len(3 * self.N - 2)
            self._fft = (L, np.fft.rfft(self._t, n=L, axis=0), np.fft.rfft(self._t[::-1].transpose(0, 2, 1), n=L, axis=0))
        return self._fft

    def _conv(self, spec: np.ndarray, L: int, x: np.ndarray, width: int) -> np.ndarray:
        X = np.fft.rfft(x.reshape(self.N, -1), n=L, axis=0)
        y = np.fft.irfft(np.einsum("kab,kb->ka", spec, X), n=L, axis=0)
        return y[self.N - 1:2 * self.N - 1].reshape(-1)

    def mv(self, x: np.ndarray) -> np.ndarray:
        if not self.toeplitz or self.N < 64:
            return self.A @ x
        L, fwd, _ = self._spectra()
        return self._conv(fwd, L, x, self.q)

    def rmv(self, y: np.ndarray) -> np.ndarray:
        if not self.toeplitz or self.N < 64:
            return self.A.T @ y
        L, _, adj = self._spectra()
        return self._conv(adj, L, y, self.p)


class _LowerToeplitz:
    r"""A block lower-triangular Toeplitz map from its first block column ``t`` ``(N, p, q)``: products by FFT of
    length :math:`\ge 2N - 1` (the finite section of a causal LTI map: :math:`y_i = \sum_{l \le i} t_{i-l} x_l`)."""

    def __init__(self, t: np.ndarray) -> None:
        self.t, (self.N, self.p, self.q) = t, t.shape
        self.L = _fast_len(2 * self.N - 1)
        self.T = np.fft.rfft(t, n=self.L, axis=0)  # (L/2 + 1, p, q)

    def mv(self, x: np.ndarray) -> np.ndarray:
        X = np.fft.rfft(x.reshape(self.N, self.q), n=self.L, axis=0)
        return np.fft.irfft(np.einsum("kab,kb->ka", self.T, X), n=self.L, axis=0)[:self.N].reshape(-1)

    def rmv(self, y: np.ndarray) -> np.ndarray:
        # (T^T y)_l = sum_{i >= l} t_{i-l}^T y_i: the correlation, by the time-reversed product
        Y = np.fft.rfft(y.reshape(self.N, self.p)[::-1], n=self.L, axis=0)
        return np.fft.irfft(np.einsum("kba,kb->ka", self.T, Y), n=self.L, axis=0)[:self.N][::-1].reshape(-1)

    def peak_start(self) -> np.ndarray:
        """A start vector for Lanczos near the top singular vector: a windowed sinusoid at the peak frequency of
        the symbol (the top singular vectors of a long Toeplitz section concentrate there)."""
        K = _fast_len(8 * self.N)
        S = np.fft.rfft(self.t, n=K, axis=0)  # the symbol on [0, pi]
        gain = np.linalg.norm(S.reshape(S.shape[0], -1), axis=1)
        k = int(np.argmax(gain))
        w = np.pi * k / (S.shape[0] - 1)
        i = np.arange(self.N)
        win = np.sin(np.pi * (i + 0.5) / self.N)
        _, _, vh = np.linalg.svd(S[k])
        direction = np.real(vh[0].conj())  # the input direction of the peak
        v = (win * np.cos(w * i + 0.3))[:, None] * direction[None, :]
        return v.reshape(-1) + 1e-3 * np.random.default_rng(0).standard_normal(v.size)


def _fast_len(n: int) -> int:
    """The smallest 5-smooth length >= ``n`` (``scipy.fft.next_fast_len(n, real=True)``, without importing scipy.fft:
    numpy's pocketfft is as fast on such lengths, and ``workbench check`` pays no import for it)."""
    best = 1 << max(int(n) - 1, 0).bit_length()
    p5 = 1
    while p5 < best:
        p35 = p5
        while p35 < best:
            k = p35
            while k < n:
                k *= 2
            best = min(best, k)
            p35 *= 3
        p5 *= 5
    return best


def _bconv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The first ``N`` blocks of the block convolution of ``a`` ``(N, p, r)`` and ``b`` ``(N, r, q)``: the first block
    column of the product of two block lower-triangular Toeplitz sections (exact: causal sections compose)."""
    N = a.shape[0]
    L = _fast_len(2 * N - 1)
    A, B = np.fft.rfft(a, n=L, axis=0), np.fft.rfft(b, n=L, axis=0)
    return np.fft.irfft(np.einsum("kab,kbc->kac", A, B), n=L, axis=0)[:N]


def _is_block_toeplitz(A: np.ndarray, p: int, q: int, rows: int = 1024) -> bool:
    """Block ``(i, l)`` depends on ``i - l`` only: ``A[p:, q:] == A[:-p, :-q]`` exactly (chunked)."""
    n = A.shape[0] - p
    return all(np.array_equal(A[p + s:p + min(s + rows, n), q:], A[s:min(s + rows, n), :-q]) for s in range(0, n, rows))


def _is_block_lower(A: np.ndarray, p: int, q: int, blocks: int = 64) -> bool:
    """Every block above the block diagonal is zero (a causal map), checked by chunks of block rows."""
    N = A.shape[0] // p
    for i0 in range(0, N, blocks):
        i1 = min(i0 + blocks, N)
        if np.any(A[i0 * p:i1 * p, i1 * q:]):
            return False
        sub = A[i0 * p:i1 * p, i0 * q:i1 * q].reshape(i1 - i0, p, i1 - i0, q)
        above = np.triu(np.ones((i1 - i0, i1 - i0), dtype=bool), 1)
        if np.any(sub.transpose(0, 2, 1, 3)[above]):
            return False
    return True


def _golub_kahan(mv, rmv, n: int, rtol: float = NORM_RTOL, max_steps: int = NORM_MAX_STEPS, seed: int = 0,
                 start: np.ndarray | None = None) -> tuple[float, float, int]:
    r"""The largest singular value of a matrix-free :math:`M` by Golub-Kahan-Lanczos bidiagonalisation.

    With :math:`\beta_0 = 0` and a unit :math:`v_1` (``start``, else random): :math:`\alpha_j u_j = M v_j -
    \beta_{j-1} u_{j-1}`, :math:`\beta_j v_{j+1} = M^T u_j - \alpha_j v_j` (Golub and Kahan, 1965; Golub and Van
    Loan, *Matrix Computations*, 4th ed., section 10.4), both bases re-orthogonalised in full. Then
    :math:`M V_k = U_k B_k` with :math:`B_k` upper bidiagonal, and the largest singular value :math:`\theta` of
    :math:`B_k = U_k^T M V_k` is a lower bound of :math:`\|M\|_2`. Its Ritz vector has the residual
    :math:`\|M^T M x - \theta^2 x\| = \theta \beta_k |p_k|` (:math:`p` the left singular vector of :math:`B_k`),
    so a singular value of :math:`M` lies within :math:`\beta_k |p_k|` of :math:`\theta`. Beyond
    :data:`ONE_SIDED_SIZE` rows only the right basis is re-orthogonalised (one-sided re-orthogonalisation, Simon
    and Zha, SIAM J. Sci. Comput. 21(6), 2000), which keeps the singular values accurate at half the memory traffic.

    Returns ``(theta, beta_k |p_k|, steps)``; stops when the residual is below ``rtol * theta``.
    """
    k_max = min(n, max_steps)
    full = n <= ONE_SIDED_SIZE
    V, U = np.zeros((k_max + 1, n)), np.zeros((k_max, n))
    alpha, beta = np.zeros(k_max), np.zeros(k_max)
    v = np.random.default_rng(seed).standard_normal(n) if start is None else np.asarray(start, float)
    V[0] = v / np.linalg.norm(v)
    theta, err, j = 0.0, np.inf, 0
    for j in range(k_max):
        u = mv(V[j])
        if j:
            u -= beta[j - 1] * U[j - 1]
            if full:
                u -= U[:j].T @ (U[:j] @ u)
        alpha[j] = np.linalg.norm(u)
        if alpha[j] == 0.0:  # M v_j lies in the span found: the Krylov space is invariant, B_(j-1) exact
            theta = _top_singular(alpha[:j], beta[:j - 1])[0] if j else 0.0
            err = 0.0
            break
        U[j] = u / alpha[j]
        w = rmv(U[j]) - alpha[j] * V[j]
        w -= V[:j + 1].T @ (V[:j + 1] @ w)
        beta[j] = np.linalg.norm(w)
        theta, p_last = _top_singular(alpha[:j + 1], beta[:j])
        err = float(beta[j] * abs(p_last))
        if err <= rtol * theta or beta[j] == 0.0:
            break
        V[j + 1] = w / beta[j]
    return theta, err, j + 1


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

    Examples
    --------
    With a zero-phase low-pass Q-filter (cutoff 2 rad/s) the P-type law on the lag stops at a floor instead of
    zero error; iterating the lifted input map 300 times in numpy reaches the same floor, and without the
    filter the floor is zero.

    >>> import numpy as np
    >>> import workbench as wb
    >>> plant = wb.Plant.from_tf([1.0], [1.0, 1.0]).discretize(0.1)
    >>> trial = wb.lift(plant, N=50)
    >>> ref = lambda t: np.sin(np.pi * t / 5) ** 2
    >>> law = wb.PType(gain=1.0, q_filter={"cutoff": 2.0, "order": 2, "zero_phase": True}).design(trial)
    >>> floor = wb.q_floor(trial, law, ref)
    >>> Q, (L0, _) = law.lifted_q(), law.lifted_matrices()
    >>> r, u = ref(trial.t_output)[:, None], np.zeros((50, 1))
    >>> for _ in range(300):
    ...     u = Q @ (u + L0 @ (r - trial.G @ u))
    >>> print(f"{np.abs(floor).max():.4f} {np.abs(r - trial.G @ u).max():.4f}")
    0.0084 0.0084
    >>> print(np.abs(wb.q_floor(trial, wb.PType(gain=1.0).design(trial), ref)).max() < 1e-12)
    True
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
