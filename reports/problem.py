"""The generic design report of any problem with ``[[design]]`` entries (``workbench report NAME``).

For every design at every sampling period: the learning criteria that apply (Suzuki's
``sup |1 - H G|`` for filters, the lifted spectral radius and induced norm), and the trials on the
sampled plant. Writes ``reports/out/<problem>/``. This is what a user gets for their own plant by
copying ``problems/example_servo.toml``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from workbench.designs import check_case, design_cases, run_case, sampling_periods  # noqa: E402
from workbench.exceptions import LearningDivergenceWarning  # noqa: E402
from workbench.problems import load_problem  # noqa: E402
from workbench.reporting import OUT_DIR, Report, markdown_table  # noqa: E402


def main(out_root: Path = OUT_DIR, problem: str | Path = "example_servo") -> Path:
    """Build the report of ``problem`` into ``out_root / <name>``."""
    prob = load_problem(problem)
    rep = Report(prob.name, title=prob.get("problem.title", prob.name), out_root=out_root)
    plant = prob.plant()
    n_trials = int(prob.get("trial.n_trials", 10))
    rep.section(
        "Problem",
        f"""
File `{prob.path.name}`. Plant: {plant.nx} state(s), {plant.nu} input(s), {plant.ny} output(s),
{'continuous' if plant.dt is None else f'sampled at {plant.dt:g} s'}; poles {np.round(plant.poles(), 4).tolist()}.
Sampling periods {sampling_periods(prob)} s; {n_trials} trials. Every number's source is in the file's
`[sources]` table.
""",
    )
    rows, runs = [], []
    Ts = sampling_periods(prob)
    fig, axes = plt.subplots(1, len(Ts), figsize=(5 * len(Ts), 3.8), squeeze=False, layout="constrained")
    for ax, T in zip(axes[0], Ts, strict=True):
        for case in design_cases(prob, T=T):
            c = check_case(case)
            with warnings.catch_warnings():  # a divergence is a result here: it is in the table
                warnings.simplefilter("ignore", LearningDivergenceWarning)
                h = run_case(case, n_trials)
            rows.append([case.name, case.kind, T, c["N"], c["criterion"], c["spectral_radius"], c["induced_norm"],
                         c["converges"], float(h.sup_error[-1]),
                         "-" if h.diverged_at is None else f"trial {h.diverged_at + 1}"])
            runs.append({**c, "sup_error": h.sup_error, "l2_error": h.l2_error, "diverged_at": h.diverged_at})
            ax.semilogy(np.arange(1, len(h.sup_error) + 1), h.sup_error, "o-", ms=3, label=case.name)
        ax.set(title=f"T = {T:g} s", xlabel="trial", ylabel="sup |e_k|")
        ax.legend(fontsize=7)
    rep.figure("errors", fig, "Largest error per trial, every design, on the sampled plant")
    rep.numbers["runs"] = runs
    rep.section(
        "Designs and their criteria",
        markdown_table(["design", "kind", "T (s)", "N", "sup |1 - H G|", "spectral radius", "induced norm",
                        "meets its criteria", f"sup |e_{n_trials}|", "diverged"], rows)
        + """

`sup |1 - H G|` is Suzuki et al.'s criterion (exact H-infinity norm) for laws that are learning filters;
the spectral radius and induced norm are those of the lifted error map `I - G L0` over the finite trial
(below 1: convergence, and monotone convergence in the 2-norm). A design with a spectral radius
below 1 but an induced norm above 1 converges in the end after a transient that can be enormous.
A constrained norm-optimal design is not linear: its theory (the error never increases on the model)
is what the trials show. The trials run on the sampled plant itself (a design check, not robustness).
""",
    )
    return rep.write()


if __name__ == "__main__":
    import sys

    print(main(problem=sys.argv[1] if len(sys.argv) > 1 else "example_servo"))
