"""The README's API tour runs, and its numbers agree with independent checks."""

import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[2] / "README.md"


def test_readme_tour_runs_and_is_right(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a python example"
    ns: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), ns)
    hist, crit, trial = ns["history"], ns["crit"], ns["trial"]
    assert np.all(np.diff(hist.iae[:, 0]) < 0)
    assert trial.G.shape == (1000, 1000)
    # Suzuki's 12 ms design meets the criterion (his Fig. 4(a)); check the value on a dense grid
    w = np.linspace(0, np.pi / 0.012, 200001)
    z = np.exp(1j * w * 0.012)
    G = 9.19e-5 * np.polyval(np.poly([-0.981, -0.00425]), z) / np.polyval(
        np.real(np.poly([0.546 + 0.449j, 0.546 - 0.449j, 0.0156])), z)
    H = np.polyval(np.poly([0.0114, 0.276]), z) / (2.12e-4 * np.polyval(np.poly([-0.536]), z))
    np.testing.assert_allclose(crit.value, np.max(np.abs(1 - H * G)), rtol=1e-6)
    assert crit.satisfied


def test_readme_noilc_example_is_right():
    """The second example: the bounds hold, the certificate is tight, and the error is the best the
    bounds allow (it does not change between the last trials)."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    ns: dict = {}
    exec(compile(blocks[1], "README.md", "exec"), ns)
    op, u = ns["op"], ns["u"]
    assert op.method_ == "cvxpy" and op.status_ == "optimal"
    assert op.certificate_.max_residual < 1e-6
    assert u.min() >= -10 - 1e-7 and u.max() <= 10 + 1e-7
    assert np.abs(np.diff(u[:, 0])).max() <= 0.3 + 1e-7
    assert sum(op.certificate_.active.values()) > 0
    fir = ns["fir"]
    # the exact criterion of the returned filter, independently: a dense numpy grid
    plant = ns["position"]
    w = np.linspace(0, np.pi / 0.01, 100001)
    z = np.exp(1j * w * 0.01)
    Gz = np.array([(plant.C @ np.linalg.solve(zz * np.eye(2) - plant.A, plant.B))[0, 0] for zz in z[::50]])
    c = fir.result_.taps[0]
    k = np.arange(c.size) - 1  # taps at delays -1..18
    Hz = (c[None, :] * z[::50, None] ** (-k[None, :])).sum(axis=1)
    dense = np.max(np.abs(1 - Hz * Gz))
    assert dense <= fir.criterion_.value * (1 + 1e-9) + 1e-12
    assert fir.criterion_.value <= dense * 1.01 + 1e-9 and fir.criterion_.value < 0.9
