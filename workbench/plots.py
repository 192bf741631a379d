r"""Figures of a learning design, for reports and notebooks: each function returns a matplotlib ``Figure``.

No pyplot state is touched (``matplotlib.figure.Figure`` is built directly, so nothing is shown or kept
open behind the caller's back); Jupyter displays a returned ``Figure`` inline, a script saves it with
``fig.savefig(...)``. matplotlib is imported inside the functions: ``import workbench`` stays light.

* :func:`error_norms`: the error norm :math:`\|e_k\|` against the trial :math:`k` (log axis), for several
  histories together (a design on its model and on the true plants), with the error floor of a
  Q-filtered law when given;
* :func:`tracking`: the output :math:`y_k` against the reference :math:`y_d`, and the error;
* :func:`inputs`: the input :math:`u_k` per trial, and :math:`\max|u_k|` over the trial and over its last
  5 % (an input that grows at the end of the trial is a non-causal filter feeding on the last samples);
* :func:`criterion_response`: Suzuki et al.'s :math:`|1 - H G|` (eq. (15)), or :math:`|Q (1 - H G)|`
  with a robustness filter, against frequency with the unit line, for the model and the true plants;
* :func:`nyquist`: the curve of :math:`1 - H G` (or :math:`Q (1 - H G)`) against the unit circle: the
  criterion holds where the curve stays inside it.

Conventions: trials are numbered from 1 (``trial=1`` is the first, ``trial=-1`` the last); frequencies
are plotted in Hz, :math:`f = \omega / 2\pi` on :math:`0 < f \le 1/(2T)`.

Concise text and HTML views of results (no arrays dumped): :func:`summary` and :func:`html` take a
``History``, a ``CriterionResult``, a ``LiftedCriteria``, a verdict or a check row (a dict); the result
classes delegate their ``__repr__`` / ``_repr_html_`` to them where they are wired in.
"""

from __future__ import annotations

import html as _html
from collections.abc import Mapping, Sequence
from dataclasses import fields, is_dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .exceptions import ArgumentError, ArgumentTypeError, ChoiceError, DimensionError, OutOfRangeError, TimeDomainError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from matplotlib.figure import Figure

    from .plants import Plant
    from .simulation.trials import History

__all__ = [
    "END_FRACTION", "FLOOR_OF_AXIS", "criterion_response", "error_norms", "frf_criterion", "html", "inputs", "nyquist",
    "summary", "target_errors", "tracking",
]

#: The last fraction of the trial over which :func:`inputs` shows :math:`\max |u_k|` (the "end"): the tail
#: that the input-growth warning of :func:`workbench.simulation.trials.input_growth` watches (5 %).
END_FRACTION = 0.05

#: The lowest value the log axis of :func:`criterion_response` shows (the plotted data keep every value).
FLOOR_OF_AXIS = 1e-4


# ---------------------------------------------------------------------------- argument handling
def _figure(figsize: tuple[float, float]) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout="constrained")


def _labelled(owner: str, name: str, items: Any, kind: type | tuple[type, ...] | None, what: str,
              default_label) -> list[tuple[str, Any]]:
    """``items`` as ``[(label, item), ...]``: one item, a sequence, or a mapping ``{label: item}``."""
    if isinstance(items, Mapping):
        pairs = [(str(k), v) for k, v in items.items()]
    elif isinstance(items, (list, tuple)):
        pairs = [(None, v) for v in items]
    else:
        pairs = [(None, items)]
    if not pairs:
        raise ArgumentError(f"{owner}: {name} must hold at least one {what}; got an empty {type(items).__name__}")
    out = []
    for i, (label, v) in enumerate(pairs):
        if kind is not None and not isinstance(v, kind):
            raise ArgumentTypeError(f"{owner}: {name}[{i}] must be a {what}; got {type(v).__name__}")
        out.append((label if label is not None else default_label(v, i), v))
    return out


def _history_label(h: Any, i: int) -> str:
    """``"<model> on <plant>"`` when the history says which plant ran, else ``"history <i+1>"``."""
    plant, model = getattr(h, "plant", None), getattr(h, "model", None)
    if isinstance(plant, str) and plant:
        return f"{model} on {plant}" if isinstance(model, str) and model and model != plant else plant
    return f"history {i + 1}"


def _histories(owner: str, histories: Any) -> list[tuple[str, History]]:
    from .simulation.trials import History

    return _labelled(owner, "histories", histories, History, "History", _history_label)


def _trial_index(owner: str, name: str, trial: Any, n: int) -> int:
    """A trial number (1..n, or -n..-1 from the end) as an index from 0."""
    if isinstance(trial, bool) or not isinstance(trial, (int, np.integer)):
        raise ArgumentTypeError(f"{owner}: {name} must be a trial number (int, 1..{n} or -{n}..-1); got"
                                f" {type(trial).__name__} {trial!r}")
    if n == 0:
        raise OutOfRangeError(f"{owner}: {name}: the history holds no trial (it diverged at the first)")
    if not (1 <= trial <= n or -n <= trial <= -1):
        raise OutOfRangeError(f"{owner}: {name} must be a trial number in 1..{n} (or -{n}..-1 from the end);"
                              f" got {trial}")
    return int(trial) - 1 if trial > 0 else n + int(trial)


def _t_input(h: History) -> np.ndarray:
    r"""Input times :math:`iT`: the history's output times are :math:`(i + r) T`, so ``t - t[0]``."""
    t_in = getattr(h, "t_input", None)
    return np.asarray(t_in, dtype=float) if t_in is not None else h.t - h.t[0]


def _max_input(h: History) -> np.ndarray:
    r""":math:`\max_{i,j} |u_k(i)_j|` per trial: ``History.max_input`` when it holds one value per trial."""
    mx = np.asarray(getattr(h, "max_input", np.zeros(0)), dtype=float).reshape(-1)
    return mx if mx.size == h.n_trials else np.max(np.abs(h.u), axis=(1, 2))


def _legend(ax) -> None:
    """A small legend, outside the axes (to the right) when it has many entries."""
    if len(ax.get_legend_handles_labels()[1]) > 4:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    else:
        ax.legend(fontsize=7)


# ---------------------------------------------------------------------------- trials
def error_norms(histories: Any, norm: str = "l2", floors: Any = None, title: str | None = None) -> Figure:
    r"""The error norm per trial, log axis, for one or several histories together.

    Parameters
    ----------
    histories : History, sequence of History, or mapping label -> History
        Labelled ``"<model> on <plant>"`` when the histories say which plant ran, else by position.
    norm : {"l2", "sup"}
        ``"l2"``: :math:`\|\mathrm{vec}(e_k)\|_2` (``History.l2_error``; the norm in which the induced
        norm of the trial-to-trial map bounds the decrease); ``"sup"``: :math:`\max_i |e_k(i)|`
        (``History.sup_error``).
    floors : float, sequence of float (one per history, None for none), optional
        The limit error of a Q-filtered law in the same norm (:func:`workbench.stability.q_floor`),
        drawn as a dotted line in its history's colour: with :math:`Q \ne 1` the error converges to it,
        not to zero.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One axes; line ``j`` is history ``j`` (x: trial 1..K, y: the norm), then the floors.
    """
    owner = "plots.error_norms"
    pairs = _histories(owner, histories)
    if norm not in ("l2", "sup"):
        raise ChoiceError(f"{owner}: norm must be 'l2' or 'sup'; got {norm!r}")
    if floors is None:
        floor_list = [None] * len(pairs)
    elif isinstance(floors, (int, float, np.floating)):
        if len(pairs) != 1:
            raise DimensionError(f"{owner}: floors must have one entry per history ({len(pairs)}); got one number")
        floor_list = [floors]
    else:
        floor_list = list(floors)
        if len(floor_list) != len(pairs):
            raise DimensionError(f"{owner}: floors must have one entry per history ({len(pairs)}); got {len(floor_list)}")
    fig = _figure((6.0, 3.8))
    ax = fig.subplots()
    colors = []
    for label, h in pairs:
        values = h.l2_error if norm == "l2" else h.sup_error
        (line,) = ax.semilogy(np.arange(1, values.size + 1), values, "o-", ms=3, label=label)
        colors.append(line.get_color())
    for (label, _), floor, color in zip(pairs, floor_list, colors, strict=True):
        if floor is None:
            continue
        f = float(floor)
        if not np.isfinite(f) or f < 0:
            raise OutOfRangeError(f"{owner}: floors[{label!r}] must be a finite number >= 0; got {floor!r}")
        ax.axhline(f, ls=":", color=color, lw=1.2, label=f"floor of {label}")
    ax.set(xlabel="trial k", ylabel=r"$\|e_k\|_2$" if norm == "l2" else r"$\max_i |e_k(i)|$",
           title=title or "Error per trial")
    _legend(ax)
    return fig


def tracking(history: History, trial: int | Sequence[int] = -1, output: int | None = None,
             title: str | None = None) -> Figure:
    r"""The output :math:`y_k` against the reference :math:`y_d` (top) and the error :math:`e_k` (bottom).

    Parameters
    ----------
    history : History
    trial : int or sequence of int
        Trial number(s), from 1 (negative: from the end); default the last.
    output : int, optional
        One output channel (from 0); default every channel, one column each.

    Returns
    -------
    matplotlib.figure.Figure
        Axes ``[0, j]``: the reference (line 0) then :math:`y_k` of each trial; axes ``[1, j]``:
        :math:`e_k` of each trial; x is the output time ``history.t`` (s).
    """
    owner = "plots.tracking"
    (_, h), = _histories(owner, [history])
    trials = [trial] if not isinstance(trial, (list, tuple)) else list(trial)
    if not trials:
        raise ArgumentError(f"{owner}: trial must name at least one trial; got an empty {type(trial).__name__}")
    ks = [_trial_index(owner, "trial", k, h.n_trials) for k in trials]
    ny = h.reference.shape[1]
    if output is None:
        channels = list(range(ny))
    else:
        if isinstance(output, bool) or not isinstance(output, (int, np.integer)):
            raise ArgumentTypeError(f"{owner}: output must be an output index (int); got {type(output).__name__}")
        if not 0 <= output < ny:
            raise OutOfRangeError(f"{owner}: output must be in 0..{ny - 1}; got {output}")
        channels = [int(output)]
    fig = _figure((4.8 * len(channels), 5.0))
    axes = fig.subplots(2, len(channels), squeeze=False, sharex=True)
    for col, j in enumerate(channels):
        top, bottom = axes[0, col], axes[1, col]
        top.plot(h.t, h.reference[:, j], "k-", lw=2.0, alpha=0.45, label="reference $y_d$")
        for k in ks:
            top.plot(h.t, h.y[k, :, j], lw=1.0, label=f"$y_{{{k + 1}}}$")
            bottom.plot(h.t, h.e[k, :, j], lw=1.0, label=f"$e_{{{k + 1}}}$")
        top.set(ylabel=f"output {j}", title=title or (f"Tracking, output {j}" if ny > 1 else "Tracking"))
        bottom.set(xlabel="t (s)", ylabel=f"error {j}")
        top.legend(fontsize=7)
        bottom.legend(fontsize=7)
    return fig


def inputs(history: History, trials: Sequence[int] | None = None, end_fraction: float = END_FRACTION,
           title: str | None = None) -> Figure:
    r"""The input :math:`u_k(t)` of some trials (left), and :math:`\max|u_k|` per trial (right).

    The right panel shows the largest input modulus over the whole trial and over its last
    ``end_fraction`` of samples: when the second grows from trial to trial while the error shrinks, a
    non-causal law is feeding on the last samples of the trial (errors after the trial are unknown,
    taken as zero), and the input can grow without bound there.

    Parameters
    ----------
    history : History
    trials : sequence of int, optional
        Trial numbers from 1 (negative: from the end); default up to five spread from first to last.
    end_fraction : float in (0, 1]
        The end of the trial, as a fraction of its samples (at least one sample).

    Returns
    -------
    matplotlib.figure.Figure
        Axes 0: one line per chosen trial and input channel (x: input time :math:`iT`); axes 1: line 0 is
        :math:`\max_i \|u_k(i)\|_\infty` (``History.max_input`` when it has one), line 1 the same over the
        last samples, against the trial 1..K.
    """
    owner = "plots.inputs"
    (_, h), = _histories(owner, [history])
    K = h.n_trials
    if trials is None:
        ks = sorted({int(round(x)) for x in np.linspace(0, K - 1, min(K, 5))}) if K else []
    else:
        if not isinstance(trials, (list, tuple)) or not trials:
            raise ArgumentTypeError(f"{owner}: trials must be a non-empty list of trial numbers; got {trials!r}")
        ks = [_trial_index(owner, "trials", k, K) for k in trials]
    if not K:
        raise OutOfRangeError(f"{owner}: history: holds no trial (it diverged at the first)")
    if isinstance(end_fraction, bool) or not isinstance(end_fraction, (int, float)) or not 0 < end_fraction <= 1:
        raise OutOfRangeError(f"{owner}: end_fraction must be a number in (0, 1]; got {end_fraction!r}")
    N = h.u.shape[1]
    n_end = max(1, int(np.ceil(end_fraction * N)))
    t_in = _t_input(h)
    fig = _figure((10.0, 3.8))
    left, right = fig.subplots(1, 2)
    for k in ks:
        for j in range(h.u.shape[2]):
            left.plot(t_in, h.u[k, :, j], lw=1.0,
                      label=f"$u_{{{k + 1}}}$" + (f" (input {j})" if h.u.shape[2] > 1 else ""))
    left.axvspan(t_in[N - n_end], t_in[-1], color="0.85", zorder=0, label="end of the trial")
    left.set(xlabel="t (s)", ylabel="u", title=title or "Input per trial")
    left.legend(fontsize=7)
    whole = _max_input(h)
    end = np.max(np.abs(h.u[:, N - n_end:, :]), axis=(1, 2))
    trial_no = np.arange(1, K + 1)
    right.plot(trial_no, whole, "o-", ms=3, label=r"$\max |u_k|$ over the trial")
    right.plot(trial_no, end, "s--", ms=3, label=rf"$\max |u_k|$ over the last {n_end} samples")
    if np.all(whole > 0):
        right.set_yscale("log")
    right.set(xlabel="trial k", ylabel=r"$\max |u_k|$", title="Largest input per trial")
    right.legend(fontsize=7)
    return fig


# ---------------------------------------------------------------------------- frequency domain
def _as_plant(owner: str, name: str, p: Any) -> Plant:
    from .plants import as_plant, is_plant_like

    if not is_plant_like(p):
        raise ArgumentTypeError(f"{owner}: {name} must be a sampled Plant (or a python-control LTI system);"
                                f" got {type(p).__name__}")
    return as_plant(p, owner=owner, argument=name)


def _plant_label(p: Any, i: int) -> str:
    name = getattr(p, "name", "")
    return name if isinstance(name, str) and name else ("model" if i == 0 else f"plant {i}")


def _plants(owner: str, plants: Any) -> list[tuple[str, Plant]]:
    pairs = _labelled(owner, "plants", plants, None, "plant", _plant_label)
    out = [(label, _as_plant(owner, f"plants[{label!r}]", p)) for label, p in pairs]
    for label, p in out:
        p.require_discrete(f"{owner} (plants[{label!r}])")
    return out


def _sampled_plants(owner: str, plants: Any) -> tuple[list[tuple[str, Plant]], float]:
    """The labelled sampled plants and their common period (a different period is a ``TimeDomainError``)."""
    pairs = _plants(owner, plants)
    dt = pairs[0][1].dt
    for label, p in pairs[1:]:
        if not np.isclose(p.dt, dt, rtol=1e-12, atol=0):
            raise TimeDomainError(f"{owner}: plants[{label!r}] has dt={p.dt}; the first plant has dt={dt}")
    return pairs, dt


def _as_filter(owner: str, H: Any) -> Any:
    """``H`` as what :func:`workbench.stability.criterion_response` takes: a LearningFilter (or rows of
    them), from a designed law's ``filter_`` or a python-control transfer function."""
    from .filters import LearningFilter

    if isinstance(H, LearningFilter) or (isinstance(H, (list, tuple)) and H
                                         and all(isinstance(h, LearningFilter) for h in H)):
        return H
    filt = getattr(H, "filter_", None)
    if isinstance(filt, LearningFilter):
        return filt
    if (type(H).__module__ or "").startswith("control"):
        from_control = getattr(LearningFilter, "from_control", None)
        if from_control is not None:
            return from_control(H)
        import control as ct

        tf = ct.tf(H)
        if not tf.isdtime(strict=True):
            raise TimeDomainError(f"{owner}: H must be a discrete-time transfer function; got a continuous one")
        return LearningFilter.from_tf(tf.num[0][0], tf.den[0][0], float(tf.dt))
    raise ArgumentTypeError(f"{owner}: H must be a LearningFilter, a designed learning law with a filter_"
                            f" (a learning-filter law), or a python-control transfer function; got {type(H).__name__}")


def _q_response(owner: str, q: Any, w: np.ndarray, dt: float) -> np.ndarray:
    r"""The complex response :math:`Q(e^{j\omega T})` of a robustness filter at ``w`` (rad/s), ``(len(w),)``.

    ``q`` is None (:math:`Q = 1`), a ``QFilterSpec`` mapping (built by :func:`workbench.filters.q_filter`),
    anything with ``frequency_response(w)`` (a :class:`~workbench.filters.LearningFilter`), or a
    python-control LTI system (evaluated at :math:`z = e^{j\omega T}`, or :math:`s = j\omega` when
    continuous). A zero-phase filter applied forward-backward has the real response :math:`|B|^2`.
    """
    if q is None:
        return np.ones(w.size, dtype=complex)
    if isinstance(q, Mapping):
        from . import filters

        build = getattr(filters, "q_filter", None)
        if build is None:  # pragma: no cover - until workbench.filters.q_filter lands
            raise ArgumentTypeError(f"{owner}: q_filter: a spec needs workbench.filters.q_filter; give a filter")
        return _q_response(owner, build(q, dt), w, dt)
    if (type(q).__module__ or "").startswith("control"):
        z = np.exp(1j * w * dt) if q.isdtime(strict=True) else 1j * w
        r = np.asarray(q(z), dtype=complex).reshape(w.size, -1)
        if r.shape[1] != 1:
            raise DimensionError(f"{owner}: q_filter must be single-input single-output; got {r.shape[1]} channels")
        return r[:, 0]
    fr = getattr(q, "frequency_response", None)
    if callable(fr):
        r = np.asarray(fr(w), dtype=complex).reshape(w.size, -1)
        if r.shape[1] != 1:
            raise DimensionError(f"{owner}: q_filter must have one channel; got {r.shape[1]}")
        return r[:, 0]
    raise ArgumentTypeError(f"{owner}: q_filter must be None, a QFilterSpec, a LearningFilter or a python-control"
                            f" transfer function; got {type(q).__name__}")


def _frequencies(owner: str, w: Any, dt: float, n: int) -> np.ndarray:
    if w is None:
        w_n = np.pi / dt
        return np.geomspace(w_n * 1e-4, w_n, int(n))
    w = np.asarray(w, dtype=float).reshape(-1)
    if w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0) or np.any(w > np.pi / dt * (1 + 1e-12)):
        raise OutOfRangeError(f"{owner}: w must be finite frequencies in [0, pi/T] = [0, {np.pi / dt:.6g}] rad/s;"
                              f" got {w.size} values in [{np.min(w) if w.size else 'nan'}, {np.max(w) if w.size else 'nan'}]")
    return w


def _loop_response(owner: str, plant: Plant, H: Any, q: Any, w: np.ndarray) -> np.ndarray:
    r"""Complex :math:`Q(1 - H G)` at ``w`` for a single-input plant (one or more outputs)."""
    from .stability import _as_rows, _check_pair

    rows = _as_rows(H)
    form = _check_pair(plant, rows)
    if form not in ("siso", "simo"):
        raise DimensionError(f"{owner}: the complex curve 1 - H G needs a single-input plant; {plant!r} has"
                             f" {plant.nu} inputs (use criterion_response for the largest singular value)")
    G = plant.frequency_response(w)
    Hm = rows[0].frequency_response(w)
    return _q_response(owner, q, w, plant.dt) * (1.0 - (Hm @ G)[:, 0, 0])


def criterion_response(plants: Any, H: Any, q_filter: Any = None, w: Any = None, n: int = 2000,
                       title: str | None = None) -> Figure:
    r"""Suzuki et al.'s criterion function against frequency, with the unit line, for several plants.

    .. math:: |1 - H(e^{j\omega T}) G(e^{j\omega T})| \quad\text{(eq. (15))}, \qquad
              |Q(e^{j\omega T})\,(1 - H G)| \ \text{with a robustness filter } Q,

    (the largest singular value of :math:`I - G H` for a square MIMO plant,
    :func:`workbench.stability.criterion_response`). The learning converges monotonically in
    :math:`L_2` on a long trial where the curve stays below 1 at every frequency.

    Parameters
    ----------
    plants : Plant, sequence of Plant, or mapping label -> Plant
        Sampled plants (python-control LTI systems accepted), the model first (solid), then the true
        plants (dashed); labelled by their names unless a mapping gives the labels.
    H : LearningFilter, a designed learning-filter law (its ``filter_``), or a python-control transfer function
    q_filter : QFilterSpec, LearningFilter or python-control transfer function, optional
    w : array_like, optional
        Frequencies (rad/s) in :math:`[0, \pi/T]`; default ``n`` log-spaced up to the Nyquist frequency.
    n : int

    Returns
    -------
    matplotlib.figure.Figure
        One axes with log-log scales; line ``j`` is plant ``j`` (x: :math:`\omega/2\pi` in Hz, y: the
        criterion function), the last line the unit line at 1.
    """
    owner = "plots.criterion_response"
    from .stability import criterion_response as response

    pairs, dt = _sampled_plants(owner, plants)
    Hf = _as_filter(owner, H)
    w = _frequencies(owner, w, dt, n)
    fig = _figure((6.0, 3.8))
    ax = fig.subplots()
    for i, (label, p) in enumerate(pairs):
        if q_filter is not None:
            _q_response(owner, q_filter, w, dt)  # refuses what is not a robustness filter, naming plots
        value = response(p, Hf, w, q_filter=q_filter)
        ax.plot(w / (2 * np.pi), value, "-" if i == 0 else "--", lw=1.3, label=label)
    ax.axhline(1.0, color="k", lw=0.8, label="1")
    ax.set_xscale("log" if np.all(w > 0) else "linear")
    ax.set_yscale("log")
    low = min(float(np.min(line.get_ydata())) for line in ax.get_lines())
    if low < FLOOR_OF_AXIS:  # a Q-filter's zero at the Nyquist frequency would stretch the axis to 1e-70
        ax.set_ylim(bottom=FLOOR_OF_AXIS)
    ax.set(xlabel="f (Hz)", ylabel="|Q (1 - H G)|" if q_filter is not None else "|1 - H G|",
           title=title or ("Q-filtered learning criterion" if q_filter is not None else "Learning criterion"))
    ax.legend(fontsize=7)
    return fig


def nyquist(plants: Any, H: Any, q_filter: Any = None, w: Any = None, n: int = 4000,
            title: str | None = None) -> Figure:
    r"""The curve of :math:`1 - H G` (or :math:`Q (1 - H G)`) in the complex plane against the unit circle.

    Over :math:`0 \le \omega \le \pi/T` the curve starts at :math:`1 - H(1) G(1)` (zero frequency) and
    ends at the Nyquist frequency; Suzuki et al.'s criterion :math:`\sup_\omega |1 - H G| < 1` (eq. (15))
    says it stays inside the unit circle. The mirror image (negative frequencies) is omitted.

    Parameters
    ----------
    plants, H, q_filter, w, n
        As in :func:`criterion_response` (single-input plants); default ``w``: ``n`` points spaced
        linearly on :math:`[0, \pi/T]`.

    Returns
    -------
    matplotlib.figure.Figure
        One axes with equal scales; line ``j`` is plant ``j`` (x: real part, y: imaginary part), then the
        unit circle (line ``len(plants)``) and the origin.
    """
    owner = "plots.nyquist"
    pairs, dt = _sampled_plants(owner, plants)
    Hf = _as_filter(owner, H)
    w = np.linspace(0.0, np.pi / dt, int(n)) if w is None else _frequencies(owner, w, dt, n)
    fig = _figure((5.0, 5.0))
    ax = fig.subplots()
    for i, (label, p) in enumerate(pairs):
        c = _loop_response(owner, p, Hf, q_filter, w)
        (line,) = ax.plot(c.real, c.imag, "-" if i == 0 else "--", lw=1.3, label=label)
        ax.plot(c.real[:1], c.imag[:1], "o", ms=4, color=line.get_color())  # zero frequency
    theta = np.linspace(0.0, 2 * np.pi, 721)
    ax.plot(np.cos(theta), np.sin(theta), "k-", lw=0.8, label="unit circle")
    ax.plot([0.0], [0.0], "k+", ms=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="Re", ylabel="Im",
           title=title or ("Q (1 - H G), 0 to the Nyquist frequency" if q_filter is not None
                           else "1 - H G, 0 to the Nyquist frequency"))
    ax.legend(fontsize=7)
    return fig


# ---------------------------------------------------------------------------- concise views of results
def _fmt(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.4g}"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, np.ndarray):
        return f"array{v.shape}"
    if isinstance(v, str):
        return v
    if v is None:
        return "-"
    if is_dataclass(v) and not isinstance(v, type):
        return summary(v)
    if isinstance(v, (list, tuple)) and len(v) <= 4 and all(isinstance(x, (int, float, str)) for x in v):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return f"<{type(v).__name__}>"


def _history_rows(h: Any) -> list[tuple[str, str]]:
    K = h.n_trials
    rows = [("trials", str(K)), ("N", str(h.u.shape[1])), ("inputs, outputs", f"{h.u.shape[2]}, {h.e.shape[2]}")]
    for name in ("plant", "model"):
        v = getattr(h, name, None)
        if isinstance(v, str) and v:
            rows.append((name, v))
    if K:
        rows.append(("l2 error, first -> last", f"{h.l2_error[0]:.4g} -> {h.l2_error[-1]:.4g}"))
        rows.append(("sup error, first -> last", f"{h.sup_error[0]:.4g} -> {h.sup_error[-1]:.4g}"))
        rows.append(("max |u|, last trial", f"{_max_input(h)[-1]:.4g}"))
    runs = getattr(h, "plant_runs", None)
    if runs is not None:
        rows.append(("plant runs", str(int(np.sum(runs)))))
    rows.append(("diverged", "no" if h.diverged_at is None else f"at trial {h.diverged_at + 1}"))
    return rows


def _rows(obj: Any) -> tuple[str, list[tuple[str, str]]]:
    from .simulation.trials import History

    if isinstance(obj, History):
        return "History", _history_rows(obj)
    if isinstance(obj, Mapping):
        return "check row", [(str(k), _fmt(v)) for k, v in obj.items()]
    if is_dataclass(obj) and not isinstance(obj, type):
        return type(obj).__name__, [(f.name, _fmt(getattr(obj, f.name))) for f in fields(obj)
                                    if not f.name.startswith("_")]
    raise ArgumentTypeError(f"plots.summary: obj must be a History, a result dataclass (CriterionResult,"
                            f" LiftedCriteria, Verdict) or a check row (dict); got {type(obj).__name__}")


def summary(obj: Any) -> str:
    """A one-line text view of a result: its scalar fields, arrays by shape only (for ``__repr__``).

    ``History``: trials, ``N``, widths, the plant that ran and the model, the first and last error, the
    last ``max |u|``, divergence; a dataclass result (``CriterionResult``, ``LiftedCriteria``, a
    verdict): its fields; a check row (dict): its entries.
    """
    name, rows = _rows(obj)
    return f"<{name}: " + ", ".join(f"{k} {v}" if name == "History" else f"{k}={v}" for k, v in rows) + ">"


def html(obj: Any) -> str:
    """The same view as :func:`summary` as a small HTML table (for ``_repr_html_`` in notebooks); every
    text is escaped."""
    name, rows = _rows(obj)
    body = "".join(f"<tr><th style='text-align:left'>{_html.escape(k)}</th><td>{_html.escape(v)}</td></tr>"
                   for k, v in rows)
    return f"<table><caption>{_html.escape(name)}</caption>{body}</table>"


# ---------------------------------------------------------------------------- point-to-point (issue 15)
def target_errors(histories: Any, samples: Any, targets: Any, title: str | None = None) -> Figure:
    r"""The error at the target samples per trial, :math:`\max_{i \in \mathcal S} |y^*_i - y_k(i)|` (log
    axis), for one or several histories together: the measure of a point-to-point law
    (:class:`~workbench.operators.point_to_point.PointToPoint`), whose trial is free away from its targets.

    Parameters
    ----------
    histories : History, sequence of History, or mapping label -> History
    samples : sequence of int
        The target samples, indices of the output grid ``History.t`` (``PointToPoint.samples_``).
    targets : array_like ``(len(samples),)`` or ``(len(samples), ny)``
        The target of each sample (``PointToPoint.targets_``).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One axes; line ``j`` is history ``j`` (x: trial 1..K, y: the largest target error of the trial).
    """
    owner = "plots.target_errors"
    pairs = _histories(owner, histories)
    idx = np.asarray(samples)
    if idx.ndim != 1 or idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
        raise ArgumentTypeError(f"{owner}: samples must be a non-empty sequence of sample indices (int); got {samples!r}")
    tgt = np.asarray(targets, dtype=float)
    fig = _figure((6.0, 3.8))
    ax = fig.subplots()
    for label, h in pairs:
        N, ny = h.y.shape[1], h.y.shape[2]
        if idx.min() < 0 or idx.max() >= N:
            raise OutOfRangeError(f"{owner}: samples must lie in 0..{N - 1} (the trial of {label!r}); got"
                                  f" {int(idx.min())}..{int(idx.max())}")
        want = tgt.reshape(idx.size, -1) if tgt.size in (idx.size, idx.size * ny) else None
        if want is None:
            raise DimensionError(f"{owner}: targets must hold one value (or {ny}) per sample ({idx.size}); got shape"
                                 f" {tgt.shape}")
        err = np.max(np.abs(want - h.y[:, idx, :]), axis=(1, 2))
        ax.semilogy(np.arange(1, err.size + 1), err, "o-", ms=3, label=label)
    ax.set(xlabel="trial k", ylabel=r"$\max_{i} |y^*_i - y_k(i)|$ at the targets",
           title=title or "Error at the targets per trial")
    _legend(ax)
    return fig


def frf_criterion(frf: Any, H: Any, q_filter: Any = None, plants: Any = None, title: str | None = None) -> Figure:
    r"""The learning criterion on measured FRF data: :math:`|Q_k (1 - H_k G_k)|` at the measured points with the
    band over each point's uncertainty disc, :math:`|Q_k|\,\big(|1 - H_k G_k| \pm |H_k| r_k\big)` (the upper edge is
    the exact worst case for one input, :func:`workbench.stability.frf_criterion_response`; the lower edge is
    clipped at the axis floor), and the curves of model plants beside it.

    Parameters
    ----------
    frf : MeasuredFRF or control.FrequencyResponseData
    H, q_filter : as :func:`criterion_response`
    plants : Plant, sequence or mapping label -> Plant, optional
        Sampled plants (dashed), evaluated on a fine grid over the data's band.

    Returns
    -------
    matplotlib.figure.Figure
        One axes, log-log: the data points at positive frequencies (line 0; a point at 0 Hz has no place on
        the log axis), the band (a filled area, when the data have a radius), the plants' curves, the unit line.
    """
    owner = "plots.frf_criterion"
    from .frf import MeasuredFRF
    from .stability import criterion_response as response
    from .stability import frf_criterion_response

    data = frf if isinstance(frf, MeasuredFRF) else MeasuredFRF.from_control(frf)
    Hf = _as_filter(owner, H)
    nominal, worst = frf_criterion_response(data, Hf, q_filter)
    keep = data.omega > 0
    if not keep.any():
        raise ArgumentError(f"{owner}: the data have no positive frequency to draw on a log axis")
    f, nominal, worst = data.omega[keep] / (2 * np.pi), nominal[keep], worst[keep]
    fig = _figure((6.0, 3.8))
    ax = fig.subplots()
    ax.plot(f, nominal, ".", ms=2, label=f"{data.name} (measured points)")
    if data.radius is not None:
        lower = np.maximum(2 * nominal - worst, FLOOR_OF_AXIS)
        ax.fill_between(f, lower, worst, alpha=0.3, lw=0, label="uncertainty disc")
    if plants is not None:
        pairs, _ = _sampled_plants(owner, plants)
        w = np.geomspace(2 * np.pi * f[0], 2 * np.pi * f[-1], 2000)
        for label, p in pairs:
            ax.plot(w / (2 * np.pi), response(p, Hf, w, q_filter=q_filter), "--", lw=1.2, label=label)
    ax.axhline(1.0, color="k", lw=0.8, label="1")
    ax.set_xscale("log")
    ax.set_yscale("log")
    positive = nominal[nominal > 0]
    ax.set_ylim(bottom=max(FLOOR_OF_AXIS, 0.5 * float(positive.min()) if positive.size else FLOOR_OF_AXIS),
                top=2.0 * max(1.0, float(worst.max())))
    ax.set(xlabel="f (Hz)", ylabel="|Q (1 - H G)|" if q_filter is not None else "|1 - H G|",
           title=title or "Learning criterion on measured data")
    _legend(ax)
    return fig
