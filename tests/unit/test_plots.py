"""workbench.plots: the plotted data, read back from the returned Figures, against closed forms and the
history arrays (not merely that a figure was drawn)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import workbench as wb
from workbench import plots
from workbench.exceptions import ArgumentError, ArgumentTypeError, ChoiceError, OutOfRangeError, TimeDomainError

T = 0.01
A_POLE, B_GAIN = 0.9, 0.1  # G(z) = b / (z - a): relative degree 1, G(1) = 1
GAMMA = 5.0  # H(z) = gamma z: leads by one sample (the relative degree)
HIST_GAIN = 2.0  # the P-type gain of the histories: it converges (a gain of 5 grows the input at the trial's end)


def first_order(b=B_GAIN, a=A_POLE, name="model"):
    return wb.Plant.from_tf([b], [1.0, -a], dt=T, name=name)


def G_closed(z, b=B_GAIN, a=A_POLE):
    return b / (z - a)


@pytest.fixture(scope="module")
def histories():
    model, true = first_order(), first_order(b=0.08, name="true")
    ref = np.sin(np.pi * np.arange(1, 51) * T)[:, None]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        h_model = wb.run_trials(wb.lift(model, 50), wb.PType(gain=HIST_GAIN), ref, 6)
        h_true = wb.run_trials(wb.lift(true, 50), wb.PType(gain=HIST_GAIN), ref, 6)
    return h_model, h_true


@pytest.fixture(scope="module")
def H():
    return wb.LearningFilter.from_tf([GAMMA, 0.0], [1.0], dt=T)


def test_error_norms_plots_the_histories_norms_on_a_log_axis(histories):
    h1, h2 = histories
    fig = plots.error_norms({"model": h1, "true": h2}, floors=[None, 0.05])
    ax = fig.axes[0]
    assert ax.get_yscale() == "log"
    lines = ax.get_lines()
    for line, h in zip(lines[:2], (h1, h2), strict=True):
        np.testing.assert_array_equal(line.get_xdata(), np.arange(1, h.n_trials + 1))
        # independent: the 2-norm of each trial's error array
        np.testing.assert_allclose(line.get_ydata(), np.linalg.norm(h.e.reshape(h.n_trials, -1), axis=1), rtol=1e-12)
    np.testing.assert_allclose(lines[2].get_ydata(), [0.05, 0.05])
    assert lines[2].get_color() == lines[1].get_color()  # the floor in its history's colour
    assert [t.get_text() for t in ax.get_legend().get_texts()][:2] == ["model", "true"]
    sup = plots.error_norms(h1, norm="sup").axes[0].get_lines()[0].get_ydata()
    np.testing.assert_allclose(sup, np.abs(h1.e).max(axis=(1, 2)), rtol=1e-12)


def test_error_norms_refuses_bad_input(histories):
    with pytest.raises(ChoiceError, match="norm must be 'l2' or 'sup'; got 'l1'"):
        plots.error_norms(histories[0], norm="l1")
    with pytest.raises(ArgumentError, match="histories must hold at least one History"):
        plots.error_norms([])
    with pytest.raises(ArgumentTypeError, match=r"histories\[1\] must be a History; got ndarray"):
        plots.error_norms([histories[0], np.zeros(3)])
    with pytest.raises(ArgumentError, match="one entry per history"):
        plots.error_norms(list(histories), floors=[0.1])


def test_tracking_plots_reference_output_and_error(histories):
    h = histories[1]
    fig = plots.tracking(h, trial=[1, -1])
    top, bottom = fig.axes[0], fig.axes[1]
    ref_line, y1, y_last = top.get_lines()
    np.testing.assert_allclose(ref_line.get_xdata(), (np.arange(50) + 1) * T)  # output times (i + r) T
    np.testing.assert_allclose(ref_line.get_ydata(), np.sin(np.pi * np.arange(1, 51) * T))
    np.testing.assert_array_equal(y1.get_ydata(), h.y[0, :, 0])
    np.testing.assert_array_equal(y_last.get_ydata(), h.y[-1, :, 0])
    e1, e_last = bottom.get_lines()
    np.testing.assert_allclose(e_last.get_ydata(), ref_line.get_ydata() - y_last.get_ydata(), atol=1e-15)
    np.testing.assert_array_equal(e1.get_ydata(), h.e[0, :, 0])
    with pytest.raises(OutOfRangeError, match=r"trial must be a trial number in 1\.\.6 .* got 7"):
        plots.tracking(h, trial=7)
    with pytest.raises(ArgumentTypeError, match="trial must be a trial number"):
        plots.tracking(h, trial=1.5)


def test_inputs_plots_each_trial_and_the_growth_at_the_end(histories):
    h = histories[0]
    fig = plots.inputs(h, trials=[2, -1], end_fraction=0.2)
    left, right = fig.axes
    u2, u_last = left.get_lines()
    np.testing.assert_allclose(u2.get_xdata(), np.arange(50) * T)  # input times i T
    np.testing.assert_array_equal(u2.get_ydata(), h.u[1, :, 0])
    np.testing.assert_array_equal(u_last.get_ydata(), h.u[-1, :, 0])
    whole, end = right.get_lines()
    np.testing.assert_allclose(whole.get_ydata(), np.abs(h.u).max(axis=(1, 2)))
    np.testing.assert_allclose(end.get_ydata(), np.abs(h.u[:, 40:, :]).max(axis=(1, 2)))  # the last 10 of 50 samples (20 %)
    assert len(plots.inputs(h).axes[0].get_lines()) == 5  # five trials spread from first to last by default
    with pytest.raises(OutOfRangeError, match=r"end_fraction must be a number in \(0, 1\]; got 0"):
        plots.inputs(h, end_fraction=0)


def test_criterion_response_is_the_closed_form_with_the_unit_line(H):
    model, true = first_order(), first_order(b=0.15, name="true")
    w = np.linspace(1.0, np.pi / T, 500)
    fig = plots.criterion_response([model, true], H, w=w)
    ax = fig.axes[0]
    lines = ax.get_lines()
    z = np.exp(1j * w * T)
    for line, b in zip(lines[:2], (B_GAIN, 0.15), strict=True):
        np.testing.assert_allclose(line.get_xdata(), w / (2 * np.pi))
        np.testing.assert_allclose(line.get_ydata(), np.abs(1 - GAMMA * z * G_closed(z, b=b)), rtol=1e-10)
    np.testing.assert_array_equal(lines[2].get_ydata(), [1.0, 1.0])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["model", "true", "1"]
    # the model's curve attains the exact H-infinity criterion of stability.learning_criterion
    crit = wb.learning_criterion(model, H)
    dense = plots.criterion_response(model, H, w=np.linspace(0, np.pi / T, 20001)).axes[0].get_lines()[0]
    np.testing.assert_allclose(dense.get_ydata().max(), crit.value, rtol=1e-6)


def test_criterion_response_with_a_q_filter_multiplies_by_its_modulus(H):
    import control as ct

    p = 0.6  # Q(z) = (1 - p) z / (z - p): a unit-gain first-order low-pass
    Q = wb.LearningFilter.from_tf([1 - p, 0.0], [1.0, -p], dt=T)
    w = np.linspace(1.0, np.pi / T, 300)
    z = np.exp(1j * w * T)
    closed = np.abs((1 - p) * z / (z - p)) * np.abs(1 - GAMMA * z * G_closed(z))
    for q in (Q, ct.tf([1 - p, 0.0], [1.0, -p], T)):
        line = plots.criterion_response(first_order(), H, q_filter=q, w=w).axes[0].get_lines()[0]
        np.testing.assert_allclose(line.get_ydata(), closed, rtol=1e-10)


def test_nyquist_plots_one_minus_HG_inside_the_unit_circle(H):
    model, true = first_order(), first_order(b=0.15, name="true")
    fig = plots.nyquist({"model": model, "true": true}, H, n=801)
    lines = fig.axes[0].get_lines()
    w = np.linspace(0, np.pi / T, 801)
    z = np.exp(1j * w * T)
    c = 1 - GAMMA * z * G_closed(z)
    np.testing.assert_allclose(lines[0].get_xdata(), c.real, atol=1e-12)
    np.testing.assert_allclose(lines[0].get_ydata(), c.imag, atol=1e-12)
    circle = lines[4]  # model curve, its zero-frequency dot, true curve, its dot, then the circle
    np.testing.assert_allclose(np.hypot(circle.get_xdata(), circle.get_ydata()), 1.0, rtol=1e-12)
    # at zero frequency 1 - gamma G(1) = 1 - 5 = -4 for the model: outside the circle (the P-type gain is too large)
    np.testing.assert_allclose(lines[1].get_xdata(), [1 - GAMMA * B_GAIN / (1 - A_POLE)])
    inside = np.max(np.hypot(lines[0].get_xdata(), lines[0].get_ydata()))
    np.testing.assert_allclose(inside, wb.learning_criterion(model, H).value, rtol=1e-4)


def test_frequency_plots_refuse_bad_input(H):
    with pytest.raises(ArgumentTypeError, match=r"plants\['model'\] must be a sampled Plant"):
        plots.criterion_response({"model": "G"}, H)
    with pytest.raises(TimeDomainError, match="needs a discrete-time plant"):
        plots.nyquist(wb.Plant.from_tf([1.0], [1.0, 1.0]), H)
    with pytest.raises(ArgumentTypeError, match="H must be a LearningFilter"):
        plots.nyquist(first_order(), 3.0)
    with pytest.raises(OutOfRangeError, match=r"w must be finite frequencies in \[0, pi/T\]"):
        plots.criterion_response(first_order(), H, w=[1e6])
    with pytest.raises(ArgumentTypeError, match="q_filter must be None"):
        plots.criterion_response(first_order(), H, q_filter=0.5)


def test_plots_accept_a_designed_filter_law(histories, H):
    law = wb.FilterOperator(H=H).design(wb.lift(first_order(), 20))
    a = plots.criterion_response(first_order(), law, w=[1.0, 10.0]).axes[0].get_lines()[0].get_ydata()
    b = plots.criterion_response(first_order(), H, w=[1.0, 10.0]).axes[0].get_lines()[0].get_ydata()
    np.testing.assert_array_equal(a, b)


def test_summary_and_html_are_concise_and_state_the_numbers(histories):
    h = histories[0]
    text = plots.summary(h)
    assert "\n" not in text and len(text) < 400 and "array" not in text and "[[" not in text
    assert f"{h.l2_error[0]:.4g} -> {h.l2_error[-1]:.4g}" in text
    assert f"{np.abs(h.u[-1]).max():.4g}" in text
    crit = wb.learning_criterion(first_order(), wb.LearningFilter.from_tf([2.0, 0.0], [1.0], dt=T))
    assert f"value={crit.value:.4g}" in plots.summary(crit)
    page = plots.html({"design": "a <b>", "criterion": crit.value})
    assert "a &lt;b&gt;" in page and f"{crit.value:.4g}" in page and page.startswith("<table>")
    with pytest.raises(ArgumentTypeError, match="plots.summary: obj must be"):
        plots.summary(3.0)


def test_notebook_views_are_escaped_and_show_the_numbers():
    """``_repr_html_`` of History, CriterionResult and Verdict: the computed numbers, names escaped."""
    import numpy as np

    import workbench as wb
    from workbench.verdict import asymptotic_verdict

    p = wb.Plant.from_ss([[0.5]], [[1.0]], [[1.0]], dt=0.1, name="<b>servo</b>")
    trial = wb.lift(p, 20)
    h = wb.run_trials(trial, wb.PType(0.5), np.ones((20, 1)), 3)
    page = h._repr_html_()
    assert "<b>servo</b>" not in page and "&lt;b&gt;servo&lt;/b&gt;" in page
    assert "<table>" in page and str(h.n_trials) in page
    crit = wb.learning_criterion(p, wb.PType(0.5).design(trial).filter_)
    assert f"{crit.value:.4g}" in crit._repr_html_()
    v = asymptotic_verdict(spectral_radius=1.0 - 1e-15)
    assert v.state == "marginal" and "marginal" in v._repr_html_()
