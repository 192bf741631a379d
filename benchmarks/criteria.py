"""The criteria of a design check against their yardsticks (issue 14).

Run by hand: ``.venv/bin/python benchmarks/criteria.py [--quick]``. Three targets:

* **the exact criterion** :math:`\\sup_\\omega |1 - H G|`: ``learning_criterion(plant, H)`` (validation, the
  numpy-built state space of :math:`z^{-\\ell}(1 - H G)` and SLICOT's ``AB13DD``) over a direct ``slycot.ab13dd``
  call on the same matrices, built beforehand (limit 2x); python-control's ``linfnorm`` on its own
  interconnection, the previous path, is shown for reference;
* **the lifted criteria at N = 1e4** (seconds, limit 1 s): ``lifted_criteria(G, L0)`` of a causal PD-type law on
  the example servo at 2 ms (spectral radius from the diagonal, induced norm by Golub-Kahan-Lanczos with FFT
  products), its accuracy stated; the dense reference at a smaller N for comparison;
* **``workbench check example_servo``** wall seconds in a fresh interpreter, best of 3 (limit 2 s).

Times are the smallest of several repeats (wall clock; CPU-bound work). A loaded machine inflates them.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def _best(f, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def _servo(T: float):
    from workbench.problems import load_problem

    return load_problem("example_servo").sampled_plant(T)


def exact_criterion(repeats: int = 200) -> dict:
    """Ours against a direct AB13DD call on the same matrices (the example servo at 2 ms, a 14-tap FIR H)."""
    import control as ct
    from slycot import ab13dd

    from workbench import LearningFilter, learning_criterion
    from workbench.operators.optimal_filter import optimal_fir
    from workbench.stability import _as_rows, _check_pair, _criterion_matrices, _criterion_system

    plant = _servo(0.002)
    H: LearningFilter = optimal_fir(plant, 12, 2).filter  # the example's SOCP filter
    rows = _as_rows(H)
    A, B, C, D = _criterion_matrices(plant, rows, _check_pair(plant, rows))
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    args = [np.asfortranarray(x) for x in (A, np.eye(n), B, C, D)]

    def direct():
        return ab13dd("D", "I", "S", "D", n, m, p, *args, 1e-12)

    learning_criterion(plant, H)  # imports and first-call work outside the timing
    ours = _best(lambda: learning_criterion(plant, H), repeats)
    yard = _best(direct, repeats)
    sys_ct, _ = _criterion_system(plant, rows, _check_pair(plant, rows))
    via_control = _best(lambda: ct.linfnorm(_criterion_system(plant, rows, "siso")[0], tol=1e-12), max(5, repeats // 10))
    value = learning_criterion(plant, H).value
    ref = float(direct()[0])
    ref_ct = float(ct.linfnorm(sys_ct, tol=1e-12)[0])
    return {"ours": ours, "yardstick": yard, "control": via_control, "value": value,
            "err": abs(value - ref) / ref, "err_ct": abs(value - ref_ct) / ref_ct, "states": n}


def lifted(N: int, repeats: int = 3, dense_N: int | None = 2000) -> dict:
    """``lifted_criteria`` of a causal PD-type law (the example's gains) at N samples; the dense reference at
    ``dense_N``."""
    from workbench import PDType, lift
    from workbench.stability import lifted_criteria

    plant = _servo(0.002)
    out: dict = {"N": N}
    tr = lift(plant, N)
    L0, _ = PDType(p=5.0, d=0.5).design(tr).lifted_matrices()
    G = tr.G
    lifted_criteria(G[:600, :600], L0[:600, :600])  # first-call imports (scipy.fft, ...) outside the timing
    res = lifted_criteria(G, L0, N=N)
    out.update(seconds=_best(lambda: lifted_criteria(G, L0, N=N), repeats), rho=res.spectral_radius,
               norm=res.induced_norm, err=res.induced_norm_error, method=res.method)
    if dense_N:
        trd = lift(plant, dense_N)
        Gd = trd.G
        L0d, _ = PDType(p=5.0, d=0.5).design(trd).lifted_matrices()
        fast = lifted_criteria(Gd, L0d, N=dense_N)
        out["dense_N"] = dense_N
        out["dense_seconds"] = _best(lambda: lifted_criteria(Gd, L0d, method="dense"), 1)
        out["fast_seconds_dense_N"] = _best(lambda: lifted_criteria(Gd, L0d, N=dense_N), repeats)
        ref = lifted_criteria(Gd, L0d, method="dense")
        out["dense_norm_gap"] = abs(fast.induced_norm - ref.induced_norm) / ref.induced_norm
        out["dense_err_stated"] = fast.induced_norm_error / ref.induced_norm
        out["dense_rho_gap"] = abs(fast.spectral_radius - ref.spectral_radius)
    return out


def check_wall(repeats: int = 3) -> float:
    """``workbench check example_servo`` in a fresh interpreter (wall seconds, best of ``repeats``), as a user runs
    it: with byte-code caching on (an installed wheel has its ``.pyc`` files; ``PYTHONDONTWRITEBYTECODE``, set on some
    machines, would recompile about 40 modules per run, 0.2 s here) after one untimed run that writes them."""
    cmd = [sys.executable, "-m", "workbench", "check", "example_servo"]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, env=env)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=REPO, check=True, capture_output=True, env=env)
        best = min(best, time.perf_counter() - t0)
    return best


def ratios(quick: bool) -> list[dict]:
    """Issue 14's rows: exact criterion ours / direct AB13DD (2x), lifted criteria at N = 1e4 (1 s; quick: 2000,
    no limit), ``workbench check example_servo`` wall (2 s)."""
    ex = exact_criterion(repeats=50 if quick else 300)
    N = 2000 if quick else 10000
    lc = lifted(N, repeats=2 if quick else 3, dense_N=1000 if quick else 2000)
    wall = check_wall(repeats=1 if quick else 3)
    rows = [
        {"target": "exact criterion, learning_criterion / direct slycot ab13dd (same matrices)",
         "measured": ex["ours"] / ex["yardstick"], "limit": 2.0, "unit": "x",
         "detail": f"ours {ex['ours'] * 1e3:.3f} ms, ab13dd {ex['yardstick'] * 1e3:.3f} ms ({ex['states']} states);"
                   f" python-control linfnorm path {ex['control'] * 1e3:.3f} ms; value {ex['value']:.9g}, agrees with"
                   f" ab13dd to {ex['err']:.1e} and with python-control to {ex['err_ct']:.1e}"},
        {"target": f"lifted criteria (causal PD law, example servo), N = {N:.0e}",
         "measured": lc["seconds"], "limit": 1.0 if N >= 10000 else float("nan"), "unit": "s",
         "detail": f"{lc['method']} radius {lc['rho']:.9g}, induced norm {lc['norm']:.12g} +- {lc['err']:.1e}"
                   f" (Lanczos, FFT products); at N = {lc['dense_N']}: {lc['fast_seconds_dense_N']:.3f} s vs dense"
                   f" {lc['dense_seconds']:.2f} s, norm within {lc['dense_norm_gap']:.1e} of dense (stated"
                   f" {lc['dense_err_stated']:.1e}), radius within {lc['dense_rho_gap']:.1e}"},
        {"target": "workbench check example_servo, wall in a fresh interpreter" + (" (1 run)" if quick else
                                                                                     " (best of 3)"),
         "measured": wall, "limit": 2.0, "unit": "s",
         "detail": f"{wall:.2f} s wall, run trials included (15 per design and period)"},
    ]
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes and fewer repeats")
    args = ap.parse_args()
    rows = ratios(args.quick)
    print(f"{'target':<74} {'measured':>9} {'limit':>6}  detail")
    for r in rows:
        unit = "s" if r["unit"] == "s" else "x"
        limit = "-" if r["limit"] != r["limit"] else f"{r['limit']:g}{unit}"
        print(f"{r['target']:<74} {r['measured']:>8.3g}{unit} {limit:>6}  {r['detail']}")


if __name__ == "__main__":
    main()
