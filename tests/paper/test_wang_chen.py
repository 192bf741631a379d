"""Wang and Chen, section 4: the adaptive learning loop against Tables 1 and 2, and the report."""

from __future__ import annotations

import json

import control as ct
import numpy as np
import pytest

import reports.wang_chen as rep
from workbench.problems import load_problem
from workbench.simulation.adaptive import chain_plant, memory_factor

pytestmark = pytest.mark.paper


@pytest.fixture(scope="module")
def numbers(tmp_path_factory):
    out = rep.main(out_root=tmp_path_factory.mktemp("wc"))
    assert (out / "report.md").exists() and (out / "wang_chen_nmp2_tracking.png").exists()
    return json.loads((out / "numbers.json").read_text())


@pytest.mark.parametrize("name, poles, zeros", [
    ("wang_chen_nmp2", [7.4051, -0.4051], [10.0]),
    ("wang_chen_nmp3", [3.6274, -0.3137 + 0.4211j, -0.3137 - 0.4211j], [7.0, -3.0]),
])
def test_the_stated_poles_and_zeros(name, poles, zeros):
    ch = load_problem(name).get("chain")
    p = chain_plant(ch["a"], ch["C"])
    sys = ct.ss(p.A, p.B, p.C, p.D)
    np.testing.assert_allclose(np.sort_complex(ct.poles(sys)), np.sort_complex(np.array(poles)), atol=1e-4)
    np.testing.assert_allclose(np.sort(ct.zeros(sys).real), np.sort(zeros), atol=1e-9)


def test_contract_keys_and_the_error_falls(numbers):
    for name in rep.EXAMPLES:
        trials = numbers[name]["trials"]
        assert [t["k"] for t in trials] == [1, 2, 3, 4]
        assert set(trials[0]) >= {"k", "e_inf", "a_hat", "c_hat"}
        e = np.array([t["e_inf"] for t in trials])
        assert e[2] < 1e-2, e  # the target: below 1e-2 by trial 3 ...
        assert np.all(np.diff(e) < 0), e  # ... and decreasing after


def test_estimates_against_the_printed_tables(numbers):
    for name in rep.EXAMPLES:
        prob = load_problem(name)
        table, n = prob.get("paper_table"), len(prob.get("chain.a"))
        a0_true, a0_init = prob.get("chain.a")[0], prob.get("initial.a")[0]
        for t in numbers[name]["trials"]:
            k = t["k"] - 1
            # a_0: the running average of exact estimates, as printed to 3 digits (d_k = k / (k + 1))
            assert abs(t["a_hat"][0] - table["a0"][k]) < 2e-3
            np.testing.assert_allclose(t["a_hat"][0], a0_true - (a0_true - a0_init) / (k + 2), atol=1e-3)
            # C: exact after the first trial, as printed
            np.testing.assert_allclose(t["c_hat"], [table[f"C{i}"][k] for i in range(n)], atol=2e-4)


def test_memory_factor():
    assert [memory_factor("average", k) for k in (1, 2, 3)] == [0.5, 2 / 3, 0.75]
    with pytest.raises(ValueError, match="memory factor"):
        memory_factor(1.0, 1)


def test_lifted_comparison_shows_why_pre_actuation_matters(numbers):
    for name in rep.EXAMPLES:
        lc = numbers[name]["lifted_comparison"]
        assert lc["largest_zero"] > 1  # the sampled loop is nonminimum phase
        assert lc["markov_relative_error"] < 1e-3
        floor = lc["NOILC"]["e_inf"][-1]
        early = lc["NOILC, trial started early"]["e_inf"][-1]
        assert early < 1e-6 * lc["NOILC"]["e_inf"][0] and floor > 1e3 * early
        assert lc["lifted inverse"]["condition"] > 1e30 and lc["lifted inverse"]["diverged_at"] is not None
