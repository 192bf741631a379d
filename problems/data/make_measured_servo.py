"""Make the synthetic measurement data of ``problems/measured_servo.toml`` (run from the repository root).

    .venv/bin/python problems/data/make_measured_servo.py

Every number comes from the problem file's ``[measured_servo]`` table; the noise is seeded (``seed``), so the
files are reproduced bit for bit. "The machine" is ``[true_plant]`` in its ``[controller]`` loop sampled at
``[sampling] T`` (:meth:`workbench.problems.Problem.true_plants`).

``measured_servo_frf.csv``: ``nw`` points on the linear grid :math:`\\omega_k = k \\pi / ((nw - 1) T)`; the loop's
response :math:`G_k` plus complex noise, real and imaginary parts independent Gaussians of standard deviation
:math:`s_k = \\mathrm{noise\\_rel} |G_k| + \\mathrm{noise\\_abs}`; the radius :math:`r_k = \\mathrm{coverage}\\, s_k +
\\mathrm{model\\_error}` (with coverage 4 the noise of a point leaves its disc with probability
:math:`e^{-8} \\approx 3 \\times 10^{-4}`: :math:`|n|` is Rayleigh).

``measured_servo_trials.npz``: ``u`` and ``y``, ``(1, periods x period)``: a random-phase multisine reference of
``period`` samples (every DFT bin of the period excited with one amplitude, RMS ``input_std``) repeated ``periods``
times, into the loop from rest, and the load angle plus white Gaussian noise (``output_noise``); ``dt``.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from workbench.frf import MeasuredFRF
from workbench.problems import load_problem
from workbench.reporting import write_atomic

HERE = Path(__file__).resolve().parent


def make(problem_path: Path = HERE.parent / "measured_servo.toml", out: Path = HERE) -> list[Path]:
    """Write both files into ``out``; returns their paths."""
    prob = load_problem(problem_path)
    s = prob.spec.extensions["measured_servo"]
    T = prob.periods[0]
    machine = prob.true_plants(T)[0]
    rng = np.random.default_rng(int(s["seed"]))
    w = np.linspace(0.0, np.pi / T, int(s["nw"]))
    G = machine.frequency_response(w)[:, 0, 0]
    std = s["noise_rel"] * np.abs(G) + s["noise_abs"]
    noisy = G + std * (rng.standard_normal(w.size) + 1j * rng.standard_normal(w.size))
    frf = MeasuredFRF(w, noisy, T, s["coverage"] * std + s["model_error"], "measured_servo_frf")
    paths = [frf.save(out / "measured_servo_frf.csv")]
    P = int(s["period"])  # a random-phase multisine exciting every DFT bin of the period with one amplitude
    one = np.fft.irfft(np.exp(2j * np.pi * rng.uniform(size=P // 2 + 1)), n=P)
    u = np.tile(one * s["input_std"] / np.std(one), int(s["periods"]))[None]
    y = machine.simulate(u[0][:, None]).y[:, 0][None]
    y = y + rng.normal(scale=s["output_noise"], size=y.shape)
    buf = io.BytesIO()
    np.savez(buf, u=u, y=y, dt=np.array(T))
    paths.append(write_atomic(out / "measured_servo_trials.npz", buf.getvalue()))
    return paths


if __name__ == "__main__":
    for p in make():
        print(p, p.stat().st_size, "bytes")
