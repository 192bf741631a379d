"""Conformance of every registered learning law to the one contract (scikit-learn's ``parametrize_with_checks``).

The kinds come from the registry itself (``registry.all_operators()``), so a new law is checked the moment it
is registered. Each check runs on every kind; a kind whose constructor needs arguments takes them from the
one table ``CASES`` below, and a kind with neither usable defaults nor an entry there fails every check (a new
law cannot skip the suite).

References are independent of the code under test: the lifted matrices are compared with ``update`` itself
on random signals (the two computations share nothing: ``update`` filters in O(N), ``lifted_matrices``
builds the matrix), the causality tag with the matrix's upper triangle, and the learning criterion
(``stability.learning_criterion``, SLICOT's H-infinity norm) with a brute-force numpy evaluation of
:math:`\\max_\\omega |1 - H G|` from the plant's state-space matrices and the filter's polynomials
(``tests/reference.py``). The robustness filter (every law's ``q_filter``) is checked against ``F^T F`` built from
scipy's Butterworth impulse response, and the update against ``Q (u + du)`` of the same law without Q; a law that
measures on the plant (``tags().experiments > 0``) is given its trial's ``response`` as the experiment and must run
it exactly that many times.

Test trials: a stable minimum-phase SISO plant of relative degree one (N = 30), a single-input two-output
joint (position, velocity; N = 30) for the Bezout laws, and a two-state nonlinear pendulum-like plant in
casadi (N = 20) for the Gauss-Newton law.
"""

from __future__ import annotations

import inspect
import typing
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from tests.reference import criterion_function, dense_sup
from workbench import Plant, lift, vec
from workbench.exceptions import (
    ArgumentError,
    ArgumentTypeError,
    CapabilityError,
    DimensionError,
    NonFiniteError,
    NotDesignedError,
)
from workbench.filters import LearningFilter
from workbench.lifted import LiftedSystem
from workbench.operators import registry
from workbench.operators.base import LearningOperator, OperatorTags
from workbench.stability import learning_criterion

DT = 0.01
N = 30
#: G(z) = 0.5 (z - 0.3) / ((z - 0.8)(z - 0.5)): stable, minimum phase, relative degree 1
SISO = Plant.from_tf([0.5, -0.15], np.polymul([1.0, -0.8], [1.0, -0.5]), DT, name="conformance SISO")
#: Kim and Bien's plant with position and velocity measured (C = I), sampled at 50 ms: one input, two outputs
SIMO = Plant.from_ss([[0.0, 1.0], [-1.0, -2.0]], [[0.0], [1.0]], np.eye(2), name="conformance joint").discretize(0.05)
#: two inputs, two outputs (for the laws that take one input only)
MIMO = Plant.from_ss(np.diag([0.7, 0.4]), np.eye(2), [[1.0, 0.2], [0.0, 1.0]], dt=DT, name="conformance MIMO")
N_NONLINEAR = 20


def nonlinear_trial():
    """x1+ = x1 + h x2, x2+ = x2 + h (-x1 - 0.5 x2 - 0.3 sin x1 + (1 + 0.2 x1^2) u); y = x2 (C B = h)."""
    import casadi as ca

    from workbench.operators.gauss_newton import NonlinearTrial

    h = 0.05
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    xn = ca.vertcat(x[0] + h * x[1], x[1] + h * (-x[0] - 0.5 * x[1] - 0.3 * ca.sin(x[0]) + (1 + 0.2 * x[0] ** 2) * u))
    step = ca.Function("pendulum_step", [x, u], [xn])
    return NonlinearTrial(step, [[0.0, 1.0]], N_NONLINEAR, h, x0=[0.1, 0.0], name="pendulum")


_TRIALS: dict[str, Any] = {}


def trial(name: str):
    """The test trials, built once: ``"siso"``, ``"simo"`` (lifted) and ``"nonlinear"`` (a NonlinearTrial)."""
    if name not in _TRIALS:
        _TRIALS[name] = {"siso": lambda: lift(SISO, N), "simo": lambda: lift(SIMO, N),
                         "nonlinear": nonlinear_trial}[name]()
    return _TRIALS[name]


# The ONE table of constructor arguments (and the trial, when it is not the SISO one). Small grids keep the
# programmes fast; a kind that needs arguments and is missing here fails every check below.
CASES: dict[str, dict[str, Any]] = {
    "Arimoto": {"params": {"p": 30.0, "d": 0.05}},
    "PType": {"params": {"gain": 1.5}},
    "DType": {"params": {"gain": 0.01}},
    "PDType": {"params": {"p": 1.0, "d": 0.005}},
    "KimBien": {"params": {"gamma": 1.2, "lam": 0.5, "phi": 0.3, "theta": 0.8}},
    "NormOptimal": {"params": {"Q": 1.0, "R": 1e-3}},
    "ModelInverse": {"params": {"rho": 0.0, "gain": 0.8}},
    "StableInverseLaw": {"params": {"gain": 0.9}},
    "OptimalFilter": {"params": {"n_causal": 3, "n_noncausal": 2, "n_grid": 64}},
    "FRFFilter": {"params": {"n_causal": 3, "n_noncausal": 2, "n_grid": 64}},
    "Filter": {"params": {"num": [0.5, 0.2, -0.1], "den": [1.0, -0.2], "name": "lead-2 filter"}},
    "PositionInverse": {"params": {}},
    "BezoutOperator": {"params": {"a_zeros": [0.3, 0.2]}, "trial": "simo"},
    "OptimalBezoutOperator": {"params": {"n_grid": 128}, "trial": "simo"},
    "PseudoInverseOperator": {"params": {}, "trial": "simo"},
    "GaussNewtonILC": {"params": {"Q": 1.0, "R": 1e-4}, "trial": "nonlinear"},
    "ModelFree": {"params": {"step": 0.1}},
    # fixed-array bases: they read no reference, so the suite can design it without one (named bases need it)
    "BasisFunctionILC": {"params": {"bases": [np.linspace(0.0, 1.0, N), np.sin(np.linspace(0.0, 3.0, N))], "R": 1e-3}},
    "PointToPoint": {"params": {"points": [0.1, 0.2], "windows": [(0.25, 0.28)]}},
}

KINDS = [kind for kind, _ in registry.all_operators()]


def params_of(kind: str) -> dict[str, Any]:
    return dict(CASES[kind]["params"]) if kind in CASES else {}


def make(kind: str) -> LearningOperator:
    """A law of ``kind`` from ``CASES``, or from its defaults (a clear failure when it has neither)."""
    cls = registry.operator_class(kind)
    if kind not in CASES:
        required = [p.name for p in registry.parameters(cls) if p.required]
        if required:
            pytest.fail(f"registered kind {kind!r} ({cls.__module__}.{cls.__qualname__}) needs {required} and has no"
                        " entry in tests/unit/test_conformance.py CASES: add one (a new law cannot skip the suite)")
    return cls(**params_of(kind))


def trial_of(kind: str):
    return trial(CASES.get(kind, {}).get("trial", "siso"))


def signals(tr, seed: int = 0, scale: float = 1.0):
    rng = np.random.default_rng(seed)
    return (scale * rng.standard_normal((tr.N, tr.nu)), scale * rng.standard_normal((tr.N, tr.ny)),
            scale * rng.standard_normal((tr.N, tr.ny)))


def designed(kind: str) -> LearningOperator:
    return make(kind).design(trial_of(kind))


def step(op: LearningOperator, u, e, history=None):
    """``op.update``; a law that measures on the plant (``tags().experiments > 0``) gets one run of its own
    trial's plant per call (``LiftedSystem.response``: from the trial's x0, on the paired grid)."""
    if op.tags().experiments:
        return op.update(u, e, history=history, experiment=op.lifted_.response)
    return op.update(u, e, history=history)


def same(a: Any, b: Any) -> bool:
    """Equal by value (arrays elementwise, objects by their attributes): a deep copy is the same."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return type(a) is type(b) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if hasattr(a, "__dict__") and type(a) is type(b):
        return same(vars(a), vars(b))
    return bool(a == b)


# --------------------------------------------------------------------------- the checks


def check_constructible_and_schema(kind: str) -> None:
    """Built from CASES or defaults; every constructor parameter is annotated and resolvable at runtime."""
    op = make(kind)
    cls = type(op)
    assert cls.kind == kind and registry.operator_class(kind) is cls
    hints = typing.get_type_hints(cls.__init__)
    for p in inspect.signature(cls.__init__).parameters.values():
        if p.name != "self":
            assert p.name in hints, f"{cls.__name__}.__init__: parameter {p.name!r} has no type hint"
    assert isinstance(op.tags(), OperatorTags) and op.tags().plant in ("linear", "nonlinear")


def check_no_override_of_the_templates(kind: str) -> None:
    """Laws implement hooks (_design, _increment / _update), never design or update themselves."""
    cls = registry.operator_class(kind)
    for klass in cls.__mro__:
        if klass is LearningOperator or not issubclass(klass, LearningOperator):
            continue
        for name in ("design", "update", "get_params", "set_params", "clone"):
            assert name not in vars(klass), f"{klass.__qualname__} overrides {name}; implement the hooks instead"


def check_clone_round_trip(kind: str) -> None:
    params = params_of(kind)
    op = make(kind)
    got = op.get_params()
    for k, v in params.items():
        assert got[k] is v, f"{kind}: parameter {k!r} is not stored as given"
    assert set(got) == {p.name for p in registry.parameters(kind)}
    op.design(trial_of(kind))
    twin = op.clone()
    assert type(twin) is type(op) and twin is not op and not twin.is_designed and op.is_designed
    assert same(twin.get_params(), op.get_params())
    rebuilt = type(op)(**op.get_params())
    assert same(rebuilt.get_params(), op.get_params())


def check_set_params(kind: str) -> None:
    op = designed(kind)
    before = op.get_params()
    with pytest.raises(ArgumentError, match="unknown parameter"):
        op.set_params(no_such_parameter=1.0)
    for name in before:  # every parameter refuses a value of no sensible type, naming the law and itself
        with pytest.raises((ArgumentError, ArgumentTypeError)) as info:
            op.set_params(**{name: object()})
        assert type(op).__name__ in str(info.value) and name in str(info.value), str(info.value)
        assert op.is_designed and same(op.get_params(), before)  # a refused set_params changes nothing
    first = next(iter(before))
    assert op.set_params(**{first: before[first]}) is op
    assert not op.is_designed  # the design is forgotten
    assert same(op.get_params(), before)


def check_update_before_design_raises(kind: str) -> None:
    op = make(kind)
    tr = trial_of(kind)
    u, e, _ = signals(tr)
    with pytest.raises(NotDesignedError, match="design"):
        op.update(u, e)


def check_design_refuses_the_wrong_trial(kind: str) -> None:
    op = make(kind)
    wrong = SISO if op.tags().plant == "linear" else trial("siso")  # a Plant, or a LiftedSystem for a nonlinear law
    with pytest.raises(ArgumentTypeError):
        op.design(wrong)
    with pytest.raises(ArgumentTypeError):
        op.design("a trial")
    if op.tags().plant == "linear" and not op.tags().multi_input:
        with pytest.raises(DimensionError):
            make(kind).design(lift(MIMO, N))


def check_design_returns_self_and_output_shape(kind: str) -> None:
    op = make(kind)
    tr = trial_of(kind)
    assert op.design(tr) is op and op.is_designed and op.lifted_ is tr and op.reference_ is None
    u, e, ep = signals(tr, scale=0.1)
    out = step(op, u, e, history=[ep])
    assert isinstance(out, np.ndarray) and out.shape == (tr.N, tr.nu) and np.all(np.isfinite(out))
    ref = np.ones((tr.N, tr.ny))
    assert op.design(tr, reference=ref) is op and np.array_equal(op.reference_, ref)


def check_deterministic_and_inputs_untouched(kind: str) -> None:
    op = designed(kind)
    u, e, ep = signals(trial_of(kind), seed=3, scale=0.1)
    copies = [a.copy() for a in (u, e, ep)]
    first = step(op, u, e, history=[ep])
    second = step(op, u, e, history=[ep])
    again = step(op.clone().design(trial_of(kind)), u, e, history=[ep])
    assert np.array_equal(first, second) and np.array_equal(first, again)
    for a, c in zip((u, e, ep), copies, strict=True):
        assert np.array_equal(a, c)


def check_bad_signals(kind: str) -> None:
    op = designed(kind)
    tr = op.lifted_
    u, e, ep = signals(tr, scale=0.1)
    for bu, be in ((np.zeros((tr.N, tr.nu + 1)), e), (np.zeros((tr.N - 1, tr.nu)), e),
                   (u, np.zeros((tr.N, tr.ny + 1))), (u, np.zeros((tr.N + 1, tr.ny)))):
        with pytest.raises(DimensionError):
            step(op, bu, be)
    for which in ("u", "e"):
        bu, be = u.copy(), e.copy()
        (bu if which == "u" else be)[tr.N // 2, 0] = np.nan
        with pytest.raises(NonFiniteError, match=which):
            step(op, bu, be)
    if op.tags().two_trial:
        with pytest.raises(DimensionError, match="history"):
            step(op, u, e, history=[np.zeros((tr.N - 1, tr.ny))])


def check_lifted_matrices_reproduce_update(kind: str) -> None:
    op = designed(kind)
    if not op.tags().linear:
        with pytest.raises(CapabilityError):
            op.lifted_matrices()
        return
    tr = op.lifted_
    L0, L1 = op.lifted_matrices()
    assert L0.shape == (tr.N * tr.nu, tr.N * tr.ny)
    for seed in (5, 6):
        u, e, ep = signals(tr, seed=seed)
        want = vec(u) + L0 @ vec(e) + (L1 @ vec(ep) if L1 is not None else 0.0)
        got = vec(step(op, u, e, history=[ep]))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(want))))


def check_causal_tag(kind: str) -> None:
    """``causal`` <=> L0 block lower triangular (u(i) uses e(j), j <= i), for the linear laws."""
    op = designed(kind)
    if not op.tags().linear:
        return
    tr = op.lifted_
    L0, _ = op.lifted_matrices()
    blocks = np.abs(L0).reshape(tr.N, tr.nu, tr.N, tr.ny).max(axis=(1, 3))  # (N, N): sample i against sample j
    upper = float(np.max(np.triu(blocks, 1)))
    scale = float(np.max(blocks))
    if op.tags().causal:
        assert upper <= 1e-12 * scale, f"{kind}: tagged causal, but L0 has {upper:.3g} above the block diagonal"
    else:
        assert upper > 0.0, f"{kind}: L0 is block lower triangular; the causal tag should say so"


def check_learning_filter_criterion(kind: str) -> None:
    """``learning_filter`` -> ``filter_`` exists, its lifted matrix is the law's ``L0``, and its criterion equals a
    brute-force numpy evaluation."""
    op = designed(kind)
    if not op.tags().learning_filter:
        return
    H = op.filter_
    assert isinstance(H, LearningFilter) and H.dt == op.lifted_.dt
    plant = op.lifted_.plant if op.lifted_.ny == H.channels else op.lifted_.plant.output(0)
    value = learning_criterion(plant, H).value
    reference, _ = dense_sup(criterion_function(plant, [(list(H.num), list(H.den))]), 0.0, np.pi / plant.dt,
                             n=20_001)
    assert np.isfinite(value)
    assert value == pytest.approx(reference, rel=1e-6, abs=1e-8)
    # and the filter is the law: its lifted matrix on the trial is L0 (on the channels it reads)
    tr = op.lifted_
    L0, _ = op.lifted_matrices()
    LH = np.zeros_like(L0)
    for j in range(H.channels):
        LH[:, j::tr.ny] = H.lifted(tr.N, shift=tr.r)[:, j::H.channels]
    np.testing.assert_allclose(LH, L0, rtol=0, atol=1e-10 * np.max(np.abs(L0)))


def check_history(kind: str) -> None:
    """``two_trial`` -> e_(k-1) changes the update; every other law ignores it."""
    op = designed(kind)
    u, e, ep = signals(op.lifted_, seed=8, scale=0.1)
    with_history = step(op, u, e, history=[ep])
    without = step(op, u, e)
    if op.tags().two_trial:
        assert op.n_past == 2 and not np.allclose(with_history, without)
    else:
        assert op.n_past == 1 and np.array_equal(with_history, without)


#: The Q-filter of the checks below: a Butterworth low-pass, zero-phase (non-causal), for every trial's period.
Q_SPEC = {"cutoff": 3.0, "order": 2}


def butterworth_forward_backward(N: int, dt: float) -> np.ndarray:
    """F^T F with F the lower-triangular Toeplitz matrix of scipy's Butterworth impulse response (independent of
    workbench.filters: scipy.signal.butter and lfilter on a unit impulse)."""
    import scipy.linalg as sla
    import scipy.signal as sig

    b, a = sig.butter(Q_SPEC["order"], Q_SPEC["cutoff"], fs=1.0 / dt)
    imp = np.zeros(N)
    imp[0] = 1.0
    F = sla.toeplitz(sig.lfilter(b, a, imp), np.zeros(N))
    return F.T @ F


def check_q_filter(kind: str) -> None:
    """Every law takes ``q_filter`` (stored as given, kept by clone); after design ``lifted_q()`` is Q's matrix
    (kron with I_nu) and the update is ``Q (u + du)`` with ``du`` the unfiltered law's increment."""
    plain = designed(kind)
    tr = plain.lifted_
    assert plain.lifted_q() is None
    spec = dict(Q_SPEC)
    op = type(plain)(**{**params_of(kind), "q_filter": spec})
    assert op.get_params()["q_filter"] is spec and same(op.clone().get_params()["q_filter"], spec)
    op.design(tr)
    assert not op.tags().causal  # a zero-phase Q reads later samples
    Qm = np.kron(butterworth_forward_backward(tr.N, tr.dt), np.eye(tr.nu))
    np.testing.assert_allclose(op.lifted_q(), Qm, rtol=0, atol=1e-12)
    u, e, ep = signals(tr, seed=11, scale=0.1)
    want = Qm @ vec(step(plain, u, e, history=[ep]))
    got = vec(step(op, u, e, history=[ep]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * max(1.0, np.max(np.abs(want))))
    if plain.tags().linear:  # (L0, L1) stay the increment's
        for a, b in zip(op.lifted_matrices(), plain.lifted_matrices(), strict=True):
            assert (a is None and b is None) or np.allclose(a, b, rtol=0, atol=1e-12)
    with pytest.raises(ArgumentTypeError, match="q_filter"):
        type(plain)(**{**params_of(kind), "q_filter": "low-pass"})


def check_experiments(kind: str) -> None:
    """A law tagged ``experiments > 0`` refuses an update without ``experiment``, runs the plant exactly that many
    times, and refuses an experiment with the wrong output; any other law never calls it."""
    op = designed(kind)
    tr = op.lifted_
    u, e, ep = signals(tr, seed=12, scale=0.1)
    runs = []

    def experiment(v):
        runs.append(v.copy())
        return tr.response(v)

    n = op.tags().experiments
    if n == 0:
        assert np.array_equal(op.update(u, e, history=[ep], experiment=experiment), op.update(u, e, history=[ep]))
        assert runs == []
        return
    with pytest.raises(ArgumentError, match="experiment"):
        op.update(u, e, history=[ep])
    op.update(u, e, history=[ep], experiment=experiment)
    assert len(runs) == n and all(r.shape == (tr.N, tr.nu) for r in runs)
    with pytest.raises(DimensionError, match="experiment"):
        op.update(u, e, experiment=lambda v: np.zeros((tr.N + 1, tr.ny)))


CHECKS: list[Callable[[str], None]] = [
    check_constructible_and_schema, check_no_override_of_the_templates, check_clone_round_trip, check_set_params,
    check_update_before_design_raises, check_design_refuses_the_wrong_trial,
    check_design_returns_self_and_output_shape, check_deterministic_and_inputs_untouched, check_bad_signals,
    check_lifted_matrices_reproduce_update, check_causal_tag, check_learning_filter_criterion, check_history,
    check_q_filter, check_experiments,
]


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__.removeprefix("check_") for c in CHECKS])
@pytest.mark.parametrize("kind", KINDS)
def test_conformance(kind, check):
    check(kind)


# --------------------------------------------------------------------------- the registry and the table


def test_the_registry_holds_every_law_of_the_issue():
    expected = {"Arimoto", "PType", "DType", "PDType", "KimBien", "NormOptimal", "ModelInverse", "OptimalFilter",
                "StableInverseLaw", "Filter", "PositionInverse", "BezoutOperator", "OptimalBezoutOperator",
                "PseudoInverseOperator", "GaussNewtonILC", "Gradient", "ModelFree"}
    assert expected <= set(KINDS)


def test_the_cases_table_names_registered_kinds_only():
    assert set(CASES) <= set(KINDS), sorted(set(CASES) - set(KINDS))


def test_a_kind_without_defaults_or_an_entry_fails_the_suite():
    class NeedsArguments(LearningOperator):
        def __init__(self, gain: float) -> None:
            self.gain = gain

        def _design(self, lifted: LiftedSystem, reference: np.ndarray | None) -> None:
            pass

    kind = "ConformanceProbeNeedsArguments"
    registry.register(NeedsArguments, kind=kind)
    try:
        with pytest.raises(pytest.fail.Exception, match="no entry in tests/unit/test_conformance.py CASES"):
            make(kind)
    finally:
        registry._REGISTRY.pop(kind)  # noqa: SLF001 - the probe leaves the registry as it was
