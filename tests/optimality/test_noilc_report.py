"""The NOILC report: its numbers against the theory they illustrate (independent checks)."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest

import reports.noilc as rep
from workbench.problems import load_problem


@pytest.fixture(scope="module")
def numbers(tmp_path_factory):
    out = rep.main(out_root=tmp_path_factory.mktemp("noilc"))
    assert (out / "report.md").exists() and (out / "suzuki_error.png").exists()
    return json.loads((out / "numbers.json").read_text())


def test_every_certificate_is_below_1e_6(numbers):
    certs = [c for r in numbers["kim_bien"]["runs"] for c in r["certificates"]]
    certs += [c for r in numbers["suzuki"]["runs"] for c in r["certificates"]]
    assert len(certs) > 50
    assert max(c["max_residual"] for c in certs) < 1e-6


def test_unconstrained_noilc_on_the_exact_model_is_monotone(numbers):
    run = next(r for r in numbers["kim_bien"]["runs"] if r["name"] == "NOILC, exact model")
    e = np.array(run["l2_error"])
    assert np.all(np.diff(e) <= 1e-12 * e[0]) and e[-1] < 1e-4 * e[0]


def test_lifted_inverse_with_gain_error_contracts_by_one_minus_one_over_gain(numbers):
    """ModelInverse with a model whose B is 1.3x the plant's: e_(k+1) = (1 - 1/1.3) e_k exactly."""
    run = next(r for r in numbers["kim_bien"]["runs"] if r["name"].startswith("lifted inverse"))
    e = np.array(run["l2_error"])
    np.testing.assert_allclose(e[1:6] / e[:5], 1 - 1 / 1.3, rtol=1e-6)


def test_bounds_hold_and_bind(numbers):
    v_max = load_problem("noilc").get("suzuki.v_max")
    bounded = [r for r in numbers["suzuki"]["runs"] if r["operator"] == "position_velocity_bounded"]
    free = [r for r in numbers["suzuki"]["runs"] if r["operator"] == "position_velocity"]
    assert len(bounded) == 3
    for b, f in zip(bounded, free, strict=True):
        assert b["v_peak"] <= v_max * (1 + 1e-7)
        assert f["v_peak"] > v_max  # the bound binds: the free optimum needs more
        assert b["sup_position_error"][-1] > f["sup_position_error"][-1]


def test_sampling_zero_shows_in_conditioning_and_in_the_robust_filter(numbers):
    cond = {c["T"]: c for c in numbers["suzuki"]["lifted_condition"]}
    assert cond[0.002]["largest_zero"] > 1 and cond[0.002]["true_position"] > 1e100
    assert all(c["model_position"] < 1e4 for c in cond.values())
    designs = {d["T"]: d for d in numbers["optimal_filter"]["designs"]}
    extra = numbers["optimal_filter"]["extra_lead"]
    d2 = designs[0.002]
    # maximum modulus: a stable H leading by r cannot bring |1 - H G| below 1 with an unstable zero;
    # with m more samples of lead the bound is |z0|^-m (python-control's zero, independently)
    assert d2["position"]["best_on_true"] >= 1 - 1e-6 and d2["position"]["robust_criterion"] >= 1 - 1e-6
    z0 = np.max(np.abs(ct.zeros(ct.ss(*_true_position_channel(0.002)))))
    np.testing.assert_allclose(d2[f"position, lead {1 + extra}"]["best_on_true"], z0 ** -extra, rtol=1e-3)
    for d in designs.values():
        assert d["position_velocity"]["robust_criterion"] < 1
        assert d["position_velocity"]["true_criterion"] < 1
        for key in ("position", "position_velocity"):
            assert d[key]["certificate_max_residual"] < 1e-6
            # the grid optimum on the model is at most the exact value over all of [0, pi/T]
            assert d[key]["grid_criterion"] <= d[key]["model_criterion"] * (1 + 1e-6) + 1e-9
    assert designs[0.03]["position"]["true_criterion"] < 1


def _true_position_channel(T):
    from reports.suzuki_stability import joint_models

    G, _, _, _ = joint_models(load_problem("suzuki_joint"), T)
    p = G.output(0)
    return p.A, p.B, p.C, p.D, T


def test_the_lifted_criterion_predicts_the_long_run(numbers):
    """Position NOILC designed on G' and run on the true joint: spectral radius of I - G L0 above 1 at
    2 ms (the error falls, then grows over the long run), below 1 at 12 and 30 ms (it settles)."""
    runs = {r["T"]: r for r in numbers["suzuki"]["runs"] if r["operator"] == "position"}
    long2 = np.array(runs[0.002]["long_run_sup_error"])
    assert runs[0.002]["spectral_radius"] > 1 and long2[-1] > 1e3 * long2.min()
    for T in (0.012, 0.03):
        long = np.array(runs[T]["long_run_sup_error"])
        assert runs[T]["spectral_radius"] < 1 and long[-1] <= 1e-6 * long[0]
